"""Against Signal K: every sentence the project writes through the Signal K project's own parser
(checksums validated), and a real signalk-server, on loopback only, reading ``adpilot sil`` and
passing a chart plotter's target (an APB from a client, a destination set through its course API) on
to ``adpilot autopilot``."""

import json
import math
import os
import time

import pytest

from adpilot.wire import nmea
from adpilot.wire.loopback import start, wait_port
from adpilot.wire.sil import SilConfig, SilShip
from tests.helpers import signalk
from tests.helpers.wire import Peer
from tests.wire.test_nmea import writers

#: CI sets ADPILOT_REQUIRE_SIGNALK=1 where npm is: then a missing server fails instead of skipping.
REQUIRED = os.environ.get("ADPILOT_REQUIRE_SIGNALK") == "1"

pytestmark = pytest.mark.skipif(
    not REQUIRED and (signalk.node() is None or signalk.parser_dir() is None),
    reason="node or @signalk/nmea0183-signalk missing (make signalk installs them); pynmea2 still checks every "
    "sentence in test_nmea.py",
)

#: What the Signal K parser makes of each sentence type: (path, our value from our parse, tolerance).
#: Speeds: Signal K reads VTG/VHW's km/h field and we read the knots, each rounded to 0.01.
PATHS = {
    "HDT": ("navigation.headingTrue", lambda m: m.heading_rad, 1e-6),
    "ROT": ("navigation.rateOfTurn", lambda m: m.rate_radps, 1e-6),
    "RSA": ("steering.rudderAngle", lambda m: m.starboard_rad, 1e-6),
    "HSC": ("steering.autopilot.target.headingTrue", lambda m: m.heading_rad, 1e-6),
    "VTG": ("navigation.speedOverGround", lambda m: m.speed_mps, 0.01 / 3.6),
    "VHW": ("navigation.speedThroughWater", lambda m: m.speed_mps, 0.01 / 3.6),
}


def _values(delta) -> dict:
    out = {}
    for u in delta["updates"]:
        for v in u["values"]:
            out[v["path"]] = v["value"]
    return out


def _sil_sentences() -> list[str]:
    """A minute of what `adpilot sil` writes in a sea with every sentence on, the ship turning."""
    from adpilot.sim import RunSpec

    spec = RunSpec.create("pid-nomoto", rudder="fast", disturbance="ss4", integrator="zoh")
    cfg = SilConfig(sentences=("HDT", "HDG", "HDM", "ROT", "RSA", "RMC", "VTG", "VHW"), variation_rad=-0.05)
    ship = SilShip(spec, cfg, duration_s=60.0, target_rad=math.radians(45.0))
    out = []
    while not ship.done:
        out += ship.sentences_now()
        ship.act_internal()
        ship.step_to(ship.next_event())
    return out


def test_every_sentence_we_write_passes_the_signalk_parser_with_checksums_validated():
    ours = list(writers().values()) + _sil_sentences()[::7]
    res = signalk.sk_parse(ours)
    assert len(res) == len(ours)
    for r in res:
        assert "error" not in r, r
        kind = r["line"][3:6]
        if kind == "ROR":  # Signal K has no ROR parser: it passes the valid sentence by, unparsed
            assert r["delta"] is None
            continue
        assert r["delta"] is not None, r
        if kind in PATHS:
            path, ours_of, tol = PATHS[kind]
            got = _values(r["delta"])[path]
            want = ours_of(nmea.parse(r["line"]))
            if kind == "HDT":
                want %= 2 * math.pi
            assert got == pytest.approx(want, abs=tol), r["line"]
        if kind == "RMC":
            pos = _values(r["delta"])["navigation.position"]
            m = nmea.parse(r["line"])
            assert pos["latitude"] == pytest.approx(m.lat_deg, abs=1e-7)
            assert pos["longitude"] == pytest.approx(m.lon_deg, abs=1e-7)
        if kind == "APB":
            got = _values(r["delta"])["steering.autopilot.target.headingTrue"]
            assert got == pytest.approx(nmea.parse(r["line"]).heading_rad, abs=1e-6)


def test_the_signalk_parser_refuses_each_of_our_sentences_with_a_wrong_checksum():
    ours = list(writers().values())
    broken = [s[:-2] + f"{(int(s[-2:], 16) ^ 0x5A):02X}" for s in ours]
    for r in signalk.sk_parse(broken):
        assert "error" in r and "invalid" in r["error"], r


@pytest.mark.skipif(not REQUIRED and signalk.why_no_server() is not None, reason=str(signalk.why_no_server()))
def test_a_real_signalk_server_reads_the_sil_and_passes_targets_to_the_autopilot(tmp_path):
    sil = start(
        [
            "sil",
            "--nmea",
            "tcp-listen://127.0.0.1:0",
            "--speed",
            "1",
            "--duration",
            "900",
            "--quiet",
            "--sentences",
            "HDT,ROT,RSA,RMC,VTG",
            "--initial-heading-deg",
            "40",
            "--heading-deg",
            "70",
        ]
    )
    server = mon = ap = None
    try:
        port = wait_port(sil)
        mon = Peer(port)
        server = signalk.Server(tmp_path, port)
        log = tmp_path / "autopilot.jsonl"
        ap = start(
            [
                "autopilot",
                "--nmea",
                f"tcp://127.0.0.1:{port}",
                "--nmea",
                f"tcp://127.0.0.1:{server.nmea}",
                "--log",
                str(log),
                "--quiet",
                "--reconnect-s",
                "0.5",
            ]
        )
        api = "/signalk/v1/api/vessels/self/"
        server.wait_value(api + "navigation/headingTrue")
        time.sleep(1.0)
        # the server's values are the ones the sil wrote (the ship is turning: they change)
        first = None
        for kind, path in (
            ("HDT", "navigation/headingTrue"),
            ("ROT", "navigation/rateOfTurn"),
            ("RSA", "steering/rudderAngle"),
        ):
            rec = server.get(api + path)
            assert rec["sentence"] == kind and rec["$source"] == "sil.II"
            _, ours_of, _ = PATHS[kind]
            written = [ours_of(m) for m in mon.messages(kind, 3.0)]
            assert written, kind
            assert min(abs(rec["value"] - w) for w in written) <= 1e-6, (kind, rec["value"], written[-3:])
            if kind == "HDT":
                first = rec["value"]
        time.sleep(1.5)
        assert server.get(api + "navigation/headingTrue")["value"] != first  # live, not a stale value
        # a chart plotter's APB on the bus reaches the server and the autopilot
        mon.send(nmea.apb("GP", math.radians(77.0)))
        t_end = time.monotonic() + 10
        while time.monotonic() < t_end:
            try:
                tgt = server.get(api + "steering/autopilot/target/headingTrue")["value"]
                if abs(tgt - math.radians(77.0)) < 1e-6:
                    break
            except Exception:
                pass
            time.sleep(0.2)
        assert tgt == pytest.approx(math.radians(77.0), abs=1e-6)
        # a destination set through the server's course API: it emits APB, the autopilot steers for it
        server.put(
            "/signalk/v2/api/vessels/self/navigation/course/destination",
            {"position": {"latitude": 60.1, "longitude": 11.2}},
        )
        t_end = time.monotonic() + 15
        bearing = None
        targets = []
        while time.monotonic() < t_end:
            targets = [json.loads(x) for x in log.read_text().splitlines() if '"target"' in x] if log.exists() else []
            if targets and abs(targets[-1]["target_deg"] - 77.0) > 1.0:
                bearing = server.get("/signalk/v1/api/vessels/self/navigation/course/calcValues/bearingTrue")["value"]
                break
            time.sleep(0.3)
        assert any(abs(t["target_deg"] - 77.0) < 1e-6 and t["source"] == "APB" for t in targets), targets
        assert bearing is not None, f"the course API's APB did not reach the autopilot: {targets}"
        assert targets[-1]["source"] == "APB"
        assert abs(targets[-1]["target_deg"] - math.degrees(bearing)) <= 1.0  # Signal K writes whole degrees
        # and it kept to loopback
        bad, checked = signalk.non_loopback_sockets(server.proc.pid)
        assert checked >= 3 and bad == []  # its HTTP and NMEA listeners and its client of the sil, all on lo
    finally:
        for p in (ap, sil):
            if p is not None and p.poll() is None:
                p.terminate()
                p.wait(30)
        if server is not None:
            server.stop()
        if mon is not None:
            mon.close()
