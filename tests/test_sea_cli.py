"""The sea's options on the command line: bad input is one line and exit 2; a good run writes the wave yaw."""

from __future__ import annotations

import csv
import json

import pytest

from adpilot.cli import main

BASE = ["simulate", "--controller", "pid-tuned", "--scenario", "turn-90", "--rudder", "fast", "--dt", "0.05"]


@pytest.mark.parametrize(
    "extra, field",
    [
        (["--disturbance", "ss5", "--hs", "-1"], "--hs"),
        (["--disturbance", "ss5", "--hs", "nan"], "--hs"),
        (["--disturbance", "ss5", "--tp", "0.5"], "--tp"),
        (["--disturbance", "ss5", "--tp", "99"], "--tp"),
        (["--disturbance", "ss6", "--tp", "5"], "--tp"),  # steeper than breaking for Hs = 5 m
        (["--disturbance", "ss5", "--wind-speed", "nan"], "--wind-speed"),
        (["--disturbance", "ss5", "--wind-speed", "inf"], "--wind-speed"),
        (["--disturbance", "ss5", "--wind-speed", "-3"], "--wind-speed"),
        (["--disturbance", "ss5", "--wind-from", "inf"], "--wind-from"),
        (["--disturbance", "ss5", "--current-speed", "9"], "--current-speed"),
        (["--disturbance", "ss9"], "--disturbance"),
        (["--disturbance", "sea-state-5"], "--disturbance"),
        (["--disturbance", "default", "--hs", "2"], "--hs"),
        (["--disturbance", "ss4", "--heading-filter", "kalman"], "--heading-filter"),
    ],
)
def test_bad_sea_options_are_one_line_errors_with_exit_2(tmp_path, capsys, extra, field):
    code = main([*BASE, "--out", str(tmp_path / "o"), *extra])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("adpilot: error:") and err.count("\n") == 1 and field in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "table, field",
    [
        ('type = "sea"\nhs_m = -2.0', "disturbance.hs_m"),
        ('type = "sea"\nhs_m = 3.0\ntp_s = 4.0', "disturbance.tp_s"),
        ('type = "sea"\nwindage = "yacht"', "disturbance.windage"),
        ('type = "sea"\nnoise = "loud"', "disturbance.noise"),
        ('type = "tsunami"', "disturbance.type"),
        ('type = "sea"\nwave_height = 2.0', "disturbance.wave_height"),
    ],
)
def test_bad_sea_tables_in_a_run_file_are_one_line_errors(tmp_path, capsys, table, field):
    cfg = tmp_path / "run.toml"
    cfg.write_text(
        f'controller = "pid-tuned"\nscenario = "turn-90"\nrudder = "fast"\n[disturbance]\n{table}\n', encoding="utf-8"
    )
    code = main(["simulate", "--config", str(cfg), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("adpilot: error:") and err.count("\n") == 1 and field in err


@pytest.mark.slow
def test_a_course_keeping_run_in_a_sea_writes_its_wave_yaw_and_metrics(tmp_path, capsys):
    out = tmp_path / "o"
    args = ["simulate", "--controller", "pid-tuned", "--scenario", "course-keeping", "--rudder", "fast"]
    code = main([*args, "--dt", "0.05", "--disturbance", "ss4", "--hs", "2.0", "--heading-filter", "observer"])
    assert code == 2  # --out is required
    capsys.readouterr()
    code = main(
        [
            *args,
            "--dt",
            "0.05",
            "--disturbance",
            "ss4",
            "--hs",
            "2.0",
            "--heading-filter",
            "observer",
            "--out",
            str(out),
        ]
    )
    printed = capsys.readouterr().out
    assert code == 0 and "keeps 0.0°: heading RMS" in printed
    with open(out / "trace.csv", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    assert rows[0][-1] == "wave_yaw_deg" and len(rows) == 12002
    meta = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    leg = meta["legs"][0]
    assert leg["wave_yaw_rms_deg"] > 0.05 and leg["heading_rms_deg"] > 0.0
    cfg = (out / "config.toml").read_text(encoding="utf-8")
    assert 'heading_filter = "observer"' in cfg and "hs_m = 2.0" in cfg
    assert main(["simulate", "--config", str(out / "config.toml"), "--out", str(tmp_path / "again")]) == 0
    again = json.loads((tmp_path / "again" / "metrics.json").read_text(encoding="utf-8"))
    assert again["legs"][0]["heading_rms_deg"] == leg["heading_rms_deg"]  # rebuilt bit-identically


def test_benchmark_seas_option_is_checked(tmp_path, capsys):
    code = main(["benchmark", "--out", str(tmp_path / "b"), "--quick", "--seas", "ss3,ss7", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "--seas" in err and err.count("\n") == 1


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_a_hull_outside_the_sea_models_range_is_warned_and_counted(engine):
    """usv-6 in ss5: waves half its length high, met at 1.8× its steering band: a recorded warning, both engines."""
    from adpilot.sim import RunSpec, run

    sc = {"name": "k", "duration_s": 60.0, "setpoint": [{"t_s": 0.0, "heading_deg": 0.0}]}

    def events(ship, sea):
        spec = RunSpec.create("pid-tuned", scenario=sc, ship=ship, rudder="fast", disturbance=sea, time_scale="ship")
        return [e for e in run(spec, engine).events if e.startswith("sea-model-validity")]

    (ev,) = events("usv-6", "ss5")
    assert "H_s/L = 0.54 > 0.2" in ev and "1.8× the hull's steering band" in ev
    assert events("paper", "ss5") == [] and events("kvlcc2", "ss6") == [] and events("usv-6", "calm") == []


def test_sea_validity_warnings_are_counted_on_the_leaderboard():
    from adpilot.experiments import benchmark as bm
    from adpilot.experiments.benchmark import BenchCell
    from adpilot.report.leaderboard import cell_rows, sea_lines

    cells = [BenchCell("usv-6", "keep@ss5")]
    plan = bm.benchmark_plan(cells, ("pid-tuned",), 2, {})
    leg = {"settling_time_s": 1.0, "overshoot_cmd_pct": 0.0, "iae_rad_s": 1.0, "rudder_travel_deg": 10.0,
           "t_start_s": 0.0, "t_end_s": 600.0, "heading_rms_deg": 1.0}  # fmt: skip
    p = {"controller": "pid-tuned", "ship": "usv-6", "manoeuvre": "keep@ss5"}
    runs = [{"params": p, "status": "ok", "legs": [leg], "events": ["sea-model-validity: H_s/L = 0.54 > 0.2: …"]},
            {"params": p, "status": "ok", "legs": [leg], "events": []}]  # fmt: skip
    (row,) = cell_rows(plan, runs, {}, cells)
    assert row["runs_sea_invalid"] == 1 and sea_lines([row])[0]["runs_sea_invalid"] == 1
