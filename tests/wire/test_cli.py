"""``adpilot sil`` and ``adpilot autopilot`` on bad input: one line naming the flag, exit 2, no traceback;
and a run stopped by a signal keeps what it computed."""

import itertools
import json
import signal
import time

import pytest

from adpilot.cli import main
from adpilot.plant.ship.fleet import FLEET
from adpilot.wire.loopback import start, wait_port


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["sil", "--speed", "-3"], "--speed"),
        (["sil", "--speed", "fast"], "--speed"),
        (["sil", "--speed", "nan"], "--speed"),
        (["sil", "--nmea", "http://x:1"], "--nmea"),
        (["sil", "--nmea", "tcp-listen://127.0.0.1:99999"], "--nmea"),
        (["sil", "--nmea", "serial://ttyUSB0"], "--nmea"),
        (["sil", "--nmea", "serial:///dev/ttyUSB0?baud=1234"], "--nmea"),
        (["sil", "--duration", "0"], "--duration"),
        (["sil", "--duration", "1e9"], "--duration"),
        (["sil", "--drop", "1.0"], "--drop"),
        (["sil", "--sentences", "HDT,GGA"], "--sentences"),
        (["sil", "--sentences", ""], "--sentences"),
        (["sil", "--talker", "hello"], "--talker"),
        (["sil", "--heading-decimals", "9"], "--heading-decimals"),
        (["sil", "--latency-s", "-1"], "--latency-s"),
        (["sil", "--rudder-from", "nobody"], "--rudder-from"),
        (["sil", "--latency-s", "0.2", "--speed", "max"], "--latency-s"),
        (["sil", "--heading-deg", "inf"], "--heading-deg"),
        (["sil", "--particulars", "no-such-ship"], "ship"),
        (["sil", "--controller", "pid-tunned"], "controller"),
        (["sil", "--nmea", "tcp-listen://192.0.2.1:10110"], "--nmea"),  # an address this host does not have
        (["autopilot"], "--nmea"),
        (["autopilot", "--nmea", "tcp://:10110"], "--nmea"),
        (["autopilot", "--nmea", "tcp://127.0.0.1:1", "--watchdog-s", "0"], "--watchdog-s"),
        (["autopilot", "--nmea", "tcp://127.0.0.1:1", "--rudder-limit-deg", "-5"], "--rudder-limit-deg"),
        (["autopilot", "--nmea", "tcp://127.0.0.1:1", "--accept-talkers", "H"], "--accept-talkers"),
        (["autopilot", "--nmea", "tcp://127.0.0.1:1", "--accept-talkers", ","], "--accept-talkers"),
        (["autopilot", "--nmea", "tcp://127.0.0.1:1", "--clock", "sun"], "--clock"),
        (["autopilot", "--nmea", "tcp://127.0.0.1:1", "--time-factor", "-1"], "--time-factor"),
        (["autopilot", "--nmea", "tcp://127.0.0.1:1", "--duration", "-1"], "--duration"),
        (["autopilot", "--nmea", "serial:///nonexistent/tty"], "--nmea"),
    ],
)
def test_bad_input_is_one_line_naming_the_flag_and_exit_2(capsys, argv, field):
    assert main(argv + (["--quiet"] if "--quiet" not in argv else [])) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("adpilot: error:"), err
    assert field in err[0] and "Traceback" not in err[0]


def test_sigterm_ends_the_sil_and_writes_what_it_ran(tmp_path):
    p = start(["sil", "--nmea", "tcp-listen://127.0.0.1:0", "--speed", "5", "--out", str(tmp_path), "--quiet"])
    wait_port(p)
    time.sleep(1.5)
    p.send_signal(signal.SIGTERM)
    p.wait(60)
    assert p.returncode == 0
    meta = json.loads((tmp_path / "sil.json").read_text())
    assert 2.0 < meta["ship_s"] < 60.0
    trace = (tmp_path / "trace.csv").read_text().splitlines()
    assert len(trace) == round(meta["ship_s"] / 0.01) + 2  # header + every step from t = 0


def test_a_killed_sil_keeps_its_trace_so_far(tmp_path):
    p = start(["sil", "--nmea", "tcp-listen://127.0.0.1:0", "--speed", "5", "--out", str(tmp_path), "--quiet"])
    wait_port(p)
    time.sleep(3.0)
    p.send_signal(signal.SIGKILL)
    p.wait(30)
    rows = (tmp_path / "trace.partial.csv").read_text().splitlines()
    assert rows[0].startswith("t_s,heading_deg,reference_deg")
    t = [float(r.split(",")[0]) for r in rows[1:]]
    assert t[0] == 0.0 and t[-1] > 5.0  # at 5× real time, more than 1 s of wall clock's worth
    assert all(b - a == pytest.approx(0.01) for a, b in itertools.pairwise(t))  # every step, none twice
    assert not (tmp_path / "trace.csv").exists()


@pytest.mark.parametrize("hull", [*sorted(FLEET), "kvlcc2-mmg", "mariner-nl"])
def test_the_documented_sil_command_fits_every_hull(hull, tmp_path, capsys):
    """The README's ``adpilot sil --particulars H --rudder-from external --speed 1`` on any hull: its
    default duration fits the hull's own step (an hour, or as long as the step cap allows), and the
    same command runs (a few seconds, as fast as it can, no client to wait for)."""
    from adpilot.cli import build_parser
    from adpilot.cli.sil import SIL_DURATION_S, default_duration, sil_config, spec_of
    from adpilot.sim.plant import MAX_STEPS
    from adpilot.wire.sil import SilShip

    argv = ["sil", "--particulars", hull, "--rudder-from", "external", "--speed", "1"]
    args = build_parser().parse_args(argv)
    spec = spec_of(args)
    d = default_duration(spec.dt_s)
    ship = SilShip(spec, sil_config(args), d)  # the constructor refused an hour on usv-6 before
    assert ship.n <= MAX_STEPS and (d == SIL_DURATION_S or ship.n >= 0.99 * MAX_STEPS)
    out = tmp_path / "run"
    rc = main([*argv[:-1], "max", "--wait-clients", "0", "--duration", "3", "--nmea", "tcp-listen://127.0.0.1:0",
               "--out", str(out), "--quiet"])  # fmt: skip
    assert rc == 0 and (out / "metrics.json").is_file()
    capsys.readouterr()
