import json
import math
import tomllib

import pytest

from adpilot.cli import main
from adpilot.control import make_controller
from adpilot.errors import ConfigError
from adpilot.metrics import leg_metrics
from adpilot.plant.actuator import rudder_preset
from adpilot.sim.scenarios import SCENARIOS
from adpilot.simulate import simulate


def settle_and_overshoot(spec, seeds):
    fast = rudder_preset("fast")
    out = []
    for s in seeds:
        m = leg_metrics(simulate(make_controller(spec, rudder=fast), SCENARIOS["turn-90-long"], rudder=fast, seed=s))[0]
        out.append((m["settling_time_s"], m["overshoot_cmd_pct"]))
    return out


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    out = tmp_path_factory.mktemp("tune")
    rc = main(
        [
            "tune",
            "--scenario",
            "turn-90-long",
            "--rudder",
            "fast",
            "--max-overshoot-pct",
            "5",
            "--start",
            "pid-fast",
            "--maxiter",
            "6",
            "--popsize",
            "5",
            "--seeds",
            "3",
            "--quiet",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    return out


def test_tuned_pid_beats_hand_set_preset_with_constraint_on_every_seed(tuned):
    preset = str(tuned / "controller.toml")
    seeds = range(3)
    t = settle_and_overshoot(preset, seeds)
    f = settle_and_overshoot("pid-fast", seeds)
    assert all(math.isfinite(st) for st, _ in t)
    assert max(st for st, _ in t) < min(st for st, _ in f)
    assert all(os <= 5.0 for _, os in t)
    d = json.loads((tuned / "tune.json").read_text())
    assert d["feasible"] and d["cost"] < d["start_cost"]
    assert len(d["history"]) == 6 and d["history"][-1]["cost"] <= d["history"][0]["cost"]
    for name in ("history.csv", "history.png", "response.csv", "response.png"):
        assert (tuned / name).stat().st_size > 0


def test_preset_file_is_accepted_by_simulate(tuned, tmp_path):
    cfg = tomllib.loads((tuned / "controller.toml").read_text())["controller"]
    assert cfg["type"] == "pid" and cfg["name"] == "pid-tuned"
    assert (
        main(
            [
                "simulate",
                "--controller",
                str(tuned / "controller.toml"),
                "--scenario",
                "turn-90-long",
                "--rudder",
                "fast",
                "--out",
                str(tmp_path / "r"),
            ]
        )
        == 0
    )


def test_tuning_is_deterministic(tmp_path):
    args = [
        "tune",
        "--scenario",
        "turn-90",
        "--rudder",
        "fast",
        "--maxiter",
        "2",
        "--popsize",
        "3",
        "--seeds",
        "1",
        "--quiet",
        "--objective",
        "itae",
    ]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    a = json.loads((tmp_path / "a" / "tune.json").read_text())
    b = json.loads((tmp_path / "b" / "tune.json").read_text())
    assert a["tuned"] == b["tuned"] and a["history"] == b["history"]


def test_fit_targets_recovers_the_paper_pid(tmp_path):
    # how pid-paper was obtained: fit the three gains to the paper's PID column
    out = tmp_path / "fit"
    assert (
        main(
            [
                "tune",
                "--scenario",
                "turn-90",
                "--rudder",
                "unlimited",
                "--fit-targets",
                "paper-pid",
                "--derivative-on",
                "error",
                "--filter-coefficient",
                "100",
                "--anti-windup",
                "none",
                "--control-period",
                "0.01",
                "--dt",
                "0.01",
                "--kp-bounds",
                "1,100",
                "--ki-bounds",
                "0,2",
                "--kd-bounds",
                "1,300",
                "--seeds",
                "1",
                "--start",
                "pid-paper",
                "--maxiter",
                "4",
                "--popsize",
                "4",
                "--quiet",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    d = json.loads((out / "tune.json").read_text())
    assert d["objective"] == "targets"
    legs = d["per_seed_legs"][0]
    for k, v in d["targets"].items():
        assert legs[0][k] == pytest.approx(v, rel=0.03), k
    assert d["tuned"]["kp"] == pytest.approx(17.95, rel=0.1)


@pytest.mark.parametrize(
    "argv,fragment",
    [
        (["--kp-bounds", "5,1"], "--kp-bounds"),
        (["--kp-bounds", "x"], "--kp-bounds"),
        (["--max-overshoot-pct", "-1"], "--max-overshoot-pct"),
        (["--fit-targets", "/nonexistent.toml"], "--fit-targets"),
        (["--start", "parallel"], "--start"),
        (["--objective", "fastest"], "--objective"),
    ],
)
def test_tune_bad_input(tmp_path, capsys, argv, fragment):
    assert main(["tune", "--scenario", "turn-90", "--rudder", "fast", *argv, "--out", str(tmp_path / "t")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and "Traceback" not in err


def test_fit_targets_file_validation(tmp_path, capsys):
    p = tmp_path / "t.toml"
    p.write_text("[targets]\nwobble = 3.0\n")
    assert (
        main(
            ["tune", "--scenario", "turn-90", "--rudder", "fast", "--fit-targets", str(p), "--out", str(tmp_path / "t")]
        )
        == 2
    )
    assert "targets.wobble" in capsys.readouterr().err


def test_seed_offset_and_aggregate_choose_what_the_cost_is_over():
    import math

    from adpilot.control.pid import PIDConfig
    from adpilot.errors import ConfigError
    from adpilot.experiments.tune import _cost, evaluate_pid, tune_pid
    from adpilot.plant.actuator import RUDDER_PRESETS
    from adpilot.plant.disturbance import DISTURBANCE_PRESETS
    from adpilot.plant.ship import ShipModel
    from adpilot.sim.scenarios import SCENARIOS

    sc, ship, rud = SCENARIOS["turn-90-long"], ShipModel(), RUDDER_PRESETS["fast"]
    cfg = PIDConfig(kp=7.5, ki=0.0, kd=110.0, filter_coefficient=math.inf)
    kw = dict(ship=ship, rudder=rud, control_period_s=0.05, dt=0.05, disturbance=DISTURBANCE_PRESETS["default"])
    runs = evaluate_pid(cfg, sc, seeds=[7, 8, 9], **kw)
    costs = [sum(leg["settling_time_s"] for leg in legs) for legs in runs]
    args = ("settling", sc, math.inf, math.inf, {}, {})
    assert _cost(runs, *args)[0] == pytest.approx(max(costs))
    assert _cost(runs, *args, aggregate="median")[0] == pytest.approx(sorted(costs)[1])
    assert _cost(runs, *args, aggregate="mean")[0] == pytest.approx(sum(costs) / 3)
    res = tune_pid(
        sc,
        start=cfg,
        n_seeds=3,
        seed_offset=7,
        maxiter=1,
        popsize=1,
        quiet=True,
        **{k: v for k, v in kw.items() if k != "disturbance"},
    )
    assert res.start_cost == pytest.approx(max(costs))  # the start was scored on seeds 7, 8, 9
    with pytest.raises(ConfigError, match="aggregate"):
        tune_pid(sc, aggregate="best", quiet=True, **{k: v for k, v in kw.items() if k != "disturbance"})


def _similar_hull(lam):
    """The paper's hull scaled by λ (speed ∝ √λ), its rudder rate in its own time, and its factor s."""
    from adpilot.plant.actuator import RudderLimits
    from adpilot.plant.ship import PAPER_SHIP, ShipModel
    from adpilot.plant.ship.particulars import scaled_paper_ship
    from adpilot.plant.ship.timescale import time_scale_factor

    small = ShipModel(scaled_paper_ship(PAPER_SHIP.length_m * lam, PAPER_SHIP.speed_mps * math.sqrt(lam)))
    s = time_scale_factor(small)
    return small, RudderLimits.from_deg(35.0, 7.0 / s, name="r"), s


def test_a_candidate_in_ship_time_is_the_paper_ships_run_in_that_time():
    """evaluate_pid(time_scale="ship") on a Froude-similar hull: the paper ship's legs, times × s."""
    from adpilot.control.pid import PIDConfig
    from adpilot.experiments.tune import evaluate_pid
    from adpilot.plant.actuator import RudderLimits
    from adpilot.plant.disturbance import DISTURBANCE_PRESETS
    from adpilot.plant.ship import ShipModel
    from adpilot.sim.scenarios import Scenario

    small, rud_s, s = _similar_hull(1 / 30)
    sc = Scenario("t", ((0.0, math.radians(40.0)),), 150.0)
    sc_s = Scenario("t", ((0.0, math.radians(40.0)),), 150.0 * s)
    cfg = PIDConfig(kp=7.5, ki=0.0009, kd=110.0)
    kw = dict(seeds=[0], control_period_s=0.05, dt=0.05, disturbance=DISTURBANCE_PRESETS["none"])
    paper = evaluate_pid(cfg, sc, ship=ShipModel(), rudder=RudderLimits.from_deg(35.0, 7.0, name="r"), **kw)[0][0]
    ship = evaluate_pid(cfg, sc_s, ship=small, rudder=rud_s, time_scale="ship", **kw)[0][0]
    assert math.isfinite(paper["settling_time_s"]) and paper["overshoot_cmd_pct"] > 0.5
    assert ship["settling_time_s"] == pytest.approx(paper["settling_time_s"] * s, rel=1e-9)
    assert ship["overshoot_cmd_pct"] == pytest.approx(paper["overshoot_cmd_pct"], rel=1e-6)
    # as given, the same gains on the small hull are another controller (the times are 1/s too long)
    as_given = evaluate_pid(cfg, sc_s, ship=small, rudder=rud_s, **kw)[0][0]
    assert as_given["overshoot_cmd_pct"] != pytest.approx(paper["overshoot_cmd_pct"], rel=1e-2)


def test_tuning_in_ship_time_finds_the_paper_ships_gains():
    """tune_pid(time_scale="ship") searches in the paper ship's time: on a similar hull it returns the
    gains the paper ship's own search returns, at a cost (a settling time) s times as long."""
    from adpilot.experiments.tune import tune_pid
    from adpilot.plant.actuator import RudderLimits
    from adpilot.plant.disturbance import DISTURBANCE_PRESETS
    from adpilot.plant.ship import ShipModel
    from adpilot.sim.scenarios import Scenario

    small, rud_s, s = _similar_hull(1 / 30)
    sc = Scenario("t", ((0.0, math.radians(40.0)),), 150.0)
    sc_s = Scenario("t", ((0.0, math.radians(40.0)),), 150.0 * s)
    kw = dict(n_seeds=1, maxiter=2, popsize=4, dt=0.05, control_period_s=0.05, quiet=True,
              disturbance=DISTURBANCE_PRESETS["none"], kp_bounds=(0.3, 5.0), kd_bounds=(10.0, 200.0))  # fmt: skip
    paper = tune_pid(sc, ship=ShipModel(), rudder=RudderLimits.from_deg(35.0, 7.0, name="r"), **kw)
    ship = tune_pid(sc_s, ship=small, rudder=rud_s, time_scale="ship", **kw)
    assert paper.feasible and ship.feasible
    for k in ("kp", "ki", "kd"):
        assert getattr(ship.config, k) == pytest.approx(getattr(paper.config, k), rel=1e-9, abs=1e-15)
    assert ship.cost == pytest.approx(paper.cost * s, rel=1e-9)
    with pytest.raises(ConfigError, match="time_scale"):
        tune_pid(sc_s, ship=small, rudder=rud_s, time_scale="hull", **kw)
