"""``adpilot trials`` and the nonlinear hulls' files: outputs, IMO verdicts, and every bad input as a one-line error."""

import csv
import json
import math

import pytest

from adpilot.cli import main
from adpilot.io import dumps_toml
from adpilot.plant.ship.nonlinear import nonlinear_hull


def test_trials_write_figure_csv_and_json_and_check_imo(tmp_path, capsys):
    out = tmp_path / "trials"
    assert main(["trials", "--ships", "kvlcc2,kvlcc2-mmg", "--out", str(out)]) == 0
    for f in ("trials.png", "trials.svg", "trials.csv", "trials.json", "trials.md"):
        assert (out / f).stat().st_size > 0, f
    s = json.loads((out / "trials.json").read_text())
    by = {x["ship"]: x for x in s["ships"]}
    assert by["kvlcc2-mmg"]["imo_all_met"] is True  # the MMG tanker meets every MSC.137(76) criterion
    assert by["kvlcc2"]["imo_all_met"] is False  # the linear model's zig-zags overshoot far past them
    tc = by["kvlcc2-mmg"]["trials"]["turning-35"]
    assert tc["advance_L"] == pytest.approx(tc["advance_m"] / 320.0)
    # the CSV holds every sample of every trial: its last turning-circle row is the JSON's end state
    rows = [
        r
        for r in csv.DictReader((out / "trials.csv").open())
        if r["ship"] == "kvlcc2-mmg" and r["trial"] == "turning-35"
    ]
    assert math.hypot(float(rows[-1]["u_mps"]), float(rows[-1]["v_mps"])) == pytest.approx(
        tc["steady_speed_mps"], rel=1e-6
    )
    assert "kvlcc2-mmg (mmg)" in capsys.readouterr().out


def _hull_file(tmp_path, **change):
    d = nonlinear_hull("kvlcc2-mmg").to_dict()
    for k, v in change.items():
        sect, key = k.split("__")
        if v is None:
            del d[sect][key]
        else:
            d[sect][key] = v
    p = tmp_path / "hull.toml"
    p.write_text(dumps_toml({"ship": d}))
    return p


def test_a_coefficient_file_runs_like_the_named_hull(tmp_path):
    p = _hull_file(tmp_path)
    out = tmp_path / "o"
    assert main(["trials", "--ships", f"{p},kvlcc2-mmg", "--out", str(out)]) == 0
    s = {x["ship"]: x for x in json.loads((out / "trials.json").read_text())["ships"]}
    assert s["hull"]["trials"] == s["kvlcc2-mmg"]["trials"]


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"coefficients__Nrrr": None}, "ship.coefficients.Nrrr = None: missing value"),
        ({"coefficients__Yv": math.nan}, "ship.coefficients.Yv = nan: must be a finite number"),
        ({"coefficients__Yq": 0.1}, "ship.coefficients.Yq = 0.1: unknown key"),
        ({"particulars__rudder_span_m": -1.0}, "ship.particulars.rudder_span_m = -1.0: must be > 0"),
        ({"particulars__beam_m": 300.0}, "ship.particulars.beam_m = 300.0"),
    ],
)
def test_bad_coefficient_files_are_one_line_errors(tmp_path, capsys, change, words):
    p = _hull_file(tmp_path, **change)
    assert main(["trials", "--ships", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("adpilot: error: ") and words in err and "\n" not in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("rps", "words"),
    [
        (0.05, "cannot propel the ship"),
        (0.0, "must be > 0"),
        (-3.0, "must be > 0"),
        ("fast", "must be a number [1/s] or 'self-propulsion'"),
    ],
)
def test_an_rps_that_cannot_propel_the_ship_is_refused(tmp_path, capsys, rps, words):
    d = nonlinear_hull("kvlcc2-mmg").to_dict()
    d["propeller_rps"] = rps
    run = {"controller": "pid-tuned", "ship": d, "rudder": "solas", "scenario": "turn-90"}
    p = tmp_path / "run.toml"
    p.write_text(dumps_toml(run))
    assert main(["simulate", "--config", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "ship.propeller_rps" in err and words in err and "\n" not in err


def test_the_ship_command_says_whether_the_rps_was_given(tmp_path, capsys):
    d = nonlinear_hull("kvlcc2-mmg").to_dict()
    d["propeller_rps"] = 1.5
    p = tmp_path / "given.toml"
    p.write_text(dumps_toml({"ship": d}))
    assert main(["ship", "--particulars", str(p)]) == 0
    out = capsys.readouterr().out
    assert "propeller 1.5 rps (given; it sets the approach speed)" in out and "self-propulsion" not in out
    assert main(["ship", "--particulars", "kvlcc2-mmg"]) == 0
    assert "rps (self-propulsion)" in capsys.readouterr().out


def test_a_given_rps_sets_the_approach_speed(tmp_path):
    from adpilot.plant.ship.nonlinear import NonlinearHull, NonlinearShip

    h = nonlinear_hull("kvlcc2-mmg")
    slower = NonlinearHull("mmg", h.particulars, h.coefficients, 0.8 * h.rps, "slow")
    assert slower.speed_mps < h.speed_mps
    ud, _, _ = NonlinearShip(slower).rates(slower.speed_mps, 0.0, 0.0, 0.0)
    assert abs(ud) < 1e-9  # straight and steady at the speed it solved for


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["trials", "--ships", "kvlcc3", "--out", "x"], "unknown ship"),
        (["trials", "--ships", "kvlcc2-mmg,", "--out", "x"], "--ships"),
        (["trials", "--ships", "kvlcc2-mmg", "--rudder", "huge", "--out", "x"], "--rudder = 'huge'"),
        (["trials", "--ships", "kvlcc2-mmg", "--rudder", "unlimited", "--out", "x"], "finite rate that reaches 35°"),
        (["trials", "--ships", "kvlcc2-mmg", "--dt", "-1", "--out", "x"], "--dt = -1.0"),
        (["trials", "--ships", "kvlcc2-mmg", "--dt", "nan", "--out", "x"], "--dt = nan"),
    ],
)
def test_bad_trials_arguments(tmp_path, capsys, argv, words, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err


def test_zoh_for_a_nonlinear_hull_in_a_run_file_is_refused(tmp_path, capsys):
    p = tmp_path / "run.toml"
    run = {"controller": "pid-tuned", "ship": "kvlcc2-mmg", "rudder": "solas", "simulation": {"integrator": "zoh"}}
    p.write_text(dumps_toml(run))
    assert main(["simulate", "--config", str(p), "--out", str(tmp_path / "o")]) == 2
    assert "simulation.integrator = 'zoh': a nonlinear hull needs 'rk4'" in capsys.readouterr().err


def test_ship_command_prints_the_linearisation_of_a_nonlinear_hull(capsys):
    assert main(["ship", "--particulars", "kvlcc2-mmg", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["nonlinear"]["model"] == "mmg" and s["source"] == "linearised kvlcc2-mmg"
    assert s["nonlinear"]["propeller_rps"] == pytest.approx(nonlinear_hull("kvlcc2-mmg").rps)


def test_the_tank_model_is_froude_similar_to_its_full_scale_ship(tmp_path, capsys):
    """kvlcc2-mmg-l7 runs with its ship's SOLAS gear Froude-scaled (15.69 °/s): the dimensionless trials agree."""
    import json
    import math

    from adpilot.cli import main
    from adpilot.plant.actuator import RUDDER_PRESETS, rudder_for_ship

    assert rudder_for_ship(7.0, 1.179, "kvlcc2-mmg-l7") == "solas-l7"
    assert math.degrees(RUDDER_PRESETS["solas-l7"].max_rate_radps) == pytest.approx(2.32 * math.sqrt(320 / 7))
    assert main(["trials", "--ships", "kvlcc2-mmg,kvlcc2-mmg-l7", "--out", str(tmp_path)]) == 0
    full, model = json.loads((tmp_path / "trials.json").read_text())["ships"]
    assert (full["ship"], model["ship"]) == ("kvlcc2-mmg", "kvlcc2-mmg-l7")
    n = 0
    for trial, vals in full["trials"].items():
        for k, v in vals.items():
            if isinstance(v, bool) or not isinstance(v, float) or k.endswith(("_m", "_mps", "_s", "_degps")):
                continue  # dimensional: lengths, speeds, times and rates scale with the model
            assert model["trials"][trial][k] == pytest.approx(v, rel=1e-3), (trial, k)
            n += 1
    assert n >= 15
    # the overrides simulate has: a published test condition can be set on trials too
    out = tmp_path / "o"
    assert main(["trials", "--ships", "kvlcc2-mmg-l7", "--max-rate-degps", "40", "--out", str(out)]) == 0
    fast = json.loads((out / "trials.json").read_text())["ships"][0]["trials"]["zigzag-10"]
    assert fast["first_overshoot_deg"] < model["trials"]["zigzag-10"]["first_overshoot_deg"] - 0.3
    assert main(["trials", "--ships", "kvlcc2-mmg", "--max-angle-deg", "-3", "--out", str(out)]) == 2
    assert "--max-angle-deg" in capsys.readouterr().err
