import json
import math
import tomllib

import pytest

from adpilot.cli import main
from adpilot.control import make_controller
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
