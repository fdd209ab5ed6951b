import csv
import json

import numpy as np
import pytest

from adpilot.cli import main
from adpilot.experiments.paper import PAPER_TABLE2
from adpilot.report.runs import TRACE_COLUMNS

SIM_FAST = ["simulate", "--controller", "pid-fast", "--scenario", "turn-90", "--rudder", "fast"]


def test_ship_json_paper(capsys):
    assert main(["ship", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d) >= {"A", "B", "eigenvalues_real", "eigenvalues_imag", "nomoto", "stable"}
    A = np.array(d["A"])
    assert A.shape == (3, 3) and len(d["B"]) == 3
    # 4 significant figures against paper-reading.md §1
    for got, want in [
        (A[0, 0], -0.03031305),
        (A[0, 1], -1.922150),
        (A[1, 0], -0.001344677),
        (A[1, 1], -0.1030762),
        (d["B"][0], 0.09595095),
        (d["B"][1], -0.003695479),
        (d["nomoto"]["K"], -0.44647),
        (d["nomoto"]["T1"], 239.33),
        (d["nomoto"]["T2"], 7.7393),
        (d["nomoto"]["T3"], 15.331),
    ]:
        assert got == pytest.approx(want, rel=5e-4)
    assert sorted(d["eigenvalues_real"]) == pytest.approx([-0.1292110, -0.004178310, 0.0], rel=5e-4, abs=1e-12)
    assert d["stable"] is True
    assert main(["ship"]) == 0
    assert "Nomoto" in capsys.readouterr().out


def test_ship_json_other_ship(tmp_path, capsys):
    from adpilot.plant.ship import ShipParticulars, state_space_dimensional

    p = tmp_path / "s.toml"
    p.write_text(
        "[ship]\nlength_m = 60.0\nbeam_m = 10.0\ndraught_m = 3.0\nblock_coefficient = 0.55\n"
        "displacement_m3 = 900.0\nspeed_mps = 5.0\nrudder_area_m2 = 4.0\n"
    )
    assert main(["ship", "--json", "--particulars", str(p)]) == 0
    d = json.loads(capsys.readouterr().out)
    A2, B2 = state_space_dimensional(ShipParticulars(60.0, 10.0, 3.0, 0.55, 900.0, 5.0, 4.0))
    np.testing.assert_allclose(d["A"], A2, rtol=1e-10)
    np.testing.assert_allclose(d["B"], B2, rtol=1e-10)


def test_simulate_writes_files_and_reproduces_table2(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(
        [
            "simulate",
            "--controller",
            "pid-paper",
            "--scenario",
            "turn-90",
            "--rudder",
            "unlimited",
            "--seed",
            "0",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    assert len(m["legs"]) == 1 and m["mode"] == "paper"
    for k, v in PAPER_TABLE2["pid"].items():
        assert m["legs"][0][k] == pytest.approx(v, rel=0.03), k
    with open(out / "trace.csv") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == TRACE_COLUMNS and len(rows) == 5002
    assert float(rows[-1][0]) == pytest.approx(50.0)
    import tomllib

    cfg = tomllib.loads((out / "config.toml").read_text())
    assert cfg["controller"]["kp"] == 17.95 and cfg["rudder"]["name"] == "unlimited"
    png = (out / "figure.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_simulate_custom_scenario_and_fast_rudder(tmp_path):
    sc = tmp_path / "sc.toml"
    sc.write_text(
        "[scenario]\nname = 'zig'\nduration_s = 200.0\n[[scenario.setpoint]]\nt_s = 0.0\nheading_deg = 20.0\n"
        "[[scenario.setpoint]]\nt_s = 100.0\nheading_deg = -20.0\n"
    )
    out = tmp_path / "run"
    assert (
        main(["simulate", "--controller", "pid-fast", "--scenario", str(sc), "--rudder", "fast", "--out", str(out)])
        == 0
    )
    m = json.loads((out / "metrics.json").read_text())
    assert [round(leg["setpoint_deg"]) for leg in m["legs"]] == [20, -20]
    assert all(leg["max_rudder_deg"] <= 35.0 + 1e-9 for leg in m["legs"])


@pytest.mark.parametrize(
    "argv,fragment",
    [
        (
            ["simulate", "--controller", "pid-paper", "--scenario", "turn-90", "--rudder", "wooden", "--out", "x"],
            "--rudder",
        ),
        (["simulate", "--controller", "nope", "--scenario", "turn-90", "--rudder", "fast", "--out", "x"], "controller"),
        (["simulate", "--controller", "pid-paper", "--scenario", "nope", "--rudder", "fast", "--out", "x"], "scenario"),
        (
            [
                "simulate",
                "--controller",
                "pid-paper",
                "--scenario",
                "turn-90",
                "--rudder",
                "fast",
                "--seed",
                "-3",
                "--out",
                "x",
            ],
            "--seed",
        ),
        (["ship", "--particulars", "/nonexistent/ship.toml"], "file not found"),
        (["reproduce", "--out", "x", "--seeds", "0"], "--seeds"),
        (["fly"], "invalid choice"),
        ([], "required"),
    ],
)
def test_bad_input_one_line_exit_2(argv, fragment, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("adpilot: error:")
    assert fragment in err and "Traceback" not in err


def test_bad_particulars_file_exit_2(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text(
        "[ship]\nlength_m = 60.0\nbeam_m = 70.0\ndraught_m = 3.0\nblock_coefficient = 0.55\n"
        "displacement_m3 = 900.0\nspeed_mps = 5.0\nrudder_area_m2 = 4.0\n"
    )
    assert main(["ship", "--particulars", str(p)]) == 2
    err = capsys.readouterr().err
    assert "ship.beam_m = 70.0" in err and "B/L" in err and err.count("\n") == 1


def test_dt_must_divide_control_period(tmp_path, capsys):
    assert (
        main(
            [
                "simulate",
                "--controller",
                "pid-fast",
                "--scenario",
                "turn-90",
                "--rudder",
                "fast",
                "--dt",
                "0.03",
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    assert "control_period_s" in capsys.readouterr().err


def test_simulate_explicit_limits_servo_and_control_period(tmp_path):
    out = tmp_path / "r"
    assert (
        main(
            [
                "simulate",
                "--controller",
                "pid-fast",
                "--scenario",
                "turn-90-long",
                "--rudder",
                "fast",
                "--max-angle-deg",
                "20",
                "--servo-tau-s",
                "2.0",
                "--control-period",
                "0.1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    import tomllib

    cfg = tomllib.loads((out / "config.toml").read_text())
    assert cfg["rudder"]["max_angle_deg"] == pytest.approx(20.0)
    assert cfg["rudder"]["servo_time_constant_s"] == 2.0
    assert cfg["controller"]["control_period_s"] == 0.1
    with open(out / "trace.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert max(abs(float(r["rudder_deg"])) for r in rows) <= 20.0 + 1e-9
    cmds = [float(r["rudder_cmd_deg"]) for r in rows]
    assert all(cmds[i] == cmds[i - 1] for i in range(1, len(cmds) - 1) if i % 10)  # held over 0.1 s


def test_simulate_bad_limit(tmp_path, capsys):
    assert (
        main(
            [
                "simulate",
                "--controller",
                "pid-fast",
                "--scenario",
                "turn-90",
                "--rudder",
                "fast",
                "--max-rate-degps",
                "0",
                "--out",
                str(tmp_path / "r"),
            ]
        )
        == 2
    )
    assert "--max-rate-degps" in capsys.readouterr().err


def test_unwritable_out_is_a_one_line_error(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    assert main([*SIM_FAST, "--out", str(f / "sub")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot read or write" in err


@pytest.mark.parametrize(
    "argv,fragment",
    [
        (["--dt", "-0.01"], "--dt"),
        (["--settling-band", "2"], "--settling-band"),
        (["--disturbance", "storm"], "disturbance"),
    ],
)
def test_more_bad_simulate_input(tmp_path, capsys, argv, fragment):
    assert main([*SIM_FAST, *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err
