"""Issue 10 at the edges: `adpilot train --curriculum`, ship changes mid-run, scores, the adapt command."""

import math

import numpy as np
import pytest

from adpilot.cli import main
from adpilot.control.saved import load_controller, read_meta
from adpilot.errors import ConfigError
from adpilot.experiments.benchmark import BenchCell
from adpilot.experiments.learning import (
    ADAPTATION_SCENARIOS,
    adaptation_summary,
    curve_summary,
    score_controller,
    variant_table,
)
from adpilot.plant.actuator import RUDDER_PRESETS
from adpilot.plant.ship import ShipModel
from adpilot.plant.ship.fleet import FLEET
from adpilot.sim import RunSpec, run
from adpilot.sim.plant import discretise
from adpilot.sim.scenarios import Scenario, ShipChange, scenario_from_mapping

TRAIN = ["train", "--controller", "adhdp-rl", "--rudder", "fast", "--curriculum", "--dt", "0.1"]


def test_cli_trains_a_fleet_controller_that_simulate_and_benchmark_accept(tmp_path, capsys):
    out = tmp_path / "rl.npz"
    args = [*TRAIN, "--episodes", "2", "--legs", "1", "--leg-s", "30", "--ships", "paper,slow", "--quiet"]
    assert main([*args, "--out", str(out)]) == 0
    assert "trained adhdp-rl for 2 episodes" in capsys.readouterr().out
    meta, _ = read_meta(out)
    assert meta["ship"] == {} and [h["ship"] for h in meta["history"]] == [h["ship"] for h in meta["history"]]
    assert {h["ship"] for h in meta["history"]} <= {"paper", "slow"}
    # simulate accepts it on any fleet ship
    res = run(RunSpec.create(str(out), scenario="turn-90", ship="mariner", rudder="fast", dt_s=0.1), "compiled")
    # the agent has no kernel: it runs in Python, its plant stepped by the compiled engine's inner loop
    assert res.engine == "compiled" and np.all(np.isfinite(res.states))
    # resume to 3 episodes continues the history
    assert main([*args, "--episodes", "3", "--resume", "--out", str(out)]) == 0
    assert len(read_meta(out)[0]["history"]) == 3


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--scenario", "turn-90"], "--scenario"),  # both a scenario and a curriculum
        (["--ships", "paper,titanic"], "titanic"),
        (["--step-range-deg", "10"], "--step-range-deg"),
        (["--step-range-deg", "0,90"], "--step-range-deg"),
        (["--leg-s", "nan"], "--leg-s"),
    ],
)
def test_cli_train_refuses_bad_curricula(tmp_path, capsys, extra, message):
    assert main([*TRAIN, *extra, "--episodes", "1", "--out", str(tmp_path / "x.npz")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.npz").exists()


def test_cli_train_needs_a_scenario_or_a_curriculum(tmp_path, capsys):
    cmd = ["train", "--controller", "adhdp-rl", "--rudder", "fast", "--out", str(tmp_path / "x.npz")]
    assert main(cmd) == 2
    assert "--curriculum" in capsys.readouterr().err


def test_cli_adapt_refuses_bad_controller_lists(tmp_path, capsys):
    assert main(["adapt", "--out", str(tmp_path), "--controllers", "pid-tuned"]) == 2
    assert "LABEL=SPEC" in capsys.readouterr().err
    assert main(["adapt", "--out", str(tmp_path), "--controllers", "a=pid-tunedd"]) == 2
    assert "pid-tunedd" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------
# ship changes during a run
# ---------------------------------------------------------------------------------------------


def _open_loop(scenario, ship="paper"):
    table = {"type": "pid", "kp": 0.0, "ki": 0.0, "kd": 0.0, "control_period_s": 0.5}
    spec = RunSpec.create(table, scenario=scenario, ship=ship, rudder="unlimited", disturbance="none", dt_s=0.1)
    return run(spec, "compiled")


def test_a_ship_change_switches_the_discretised_plant_at_its_time():
    sc = Scenario("c", ((0.0, 0.5),), 20.0, 0.0, ShipChange(8.0, (("speed_mps", 4.5),)))
    table = {"type": "pid", "kp": 0.2, "ki": 0.0, "kd": 0.0, "control_period_s": 0.1}
    spec = RunSpec.create(table, scenario=sc, ship="paper", rudder="unlimited", disturbance="none", dt_s=0.1)
    res = run(spec, "compiled")
    assert res.engine == "python"  # the kernel has one plant
    # replay the recorded rudder through the two discretisations by hand
    A = discretise(ShipModel(FLEET["paper"]), 0.1)
    B = discretise(ShipModel(FLEET["slow"]), 0.1)
    x = np.zeros(3)
    for k in range(len(res.t) - 1):
        phi, gd, _ = A if k < 80 else B
        x = phi @ x + gd * res.rudder[k]
        np.testing.assert_allclose(res.states[k + 1], x, rtol=1e-9, atol=1e-12)
    # and the run differs from one without the change only after 8 s
    plain = Scenario("c", ((0.0, 0.5),), 20.0)
    ref = run(
        RunSpec.create(table, scenario=plain, ship="paper", rudder="unlimited", disturbance="none", dt_s=0.1),
        "compiled",
    )
    np.testing.assert_array_equal(res.states[:81], ref.states[:81])
    assert not np.allclose(res.states[100:], ref.states[100:])


def test_scenario_change_round_trips_through_toml_mapping_and_is_validated():
    sc = ADAPTATION_SCENARIOS["speed-halved"][0]
    again = scenario_from_mapping(sc.to_dict())
    assert again == sc
    with pytest.raises(ConfigError, match=r"scenario\.change\.speed_mpss"):
        ShipChange(10.0, (("speed_mpss", 4.5),))
    with pytest.raises(ConfigError, match=r"scenario\.change\.t_s"):
        Scenario("c", ((0.0, 0.5),), 20.0, 0.0, ShipChange(30.0, (("speed_mps", 4.5),)))
    with pytest.raises(ConfigError, match=r"scenario\.change"):
        scenario_from_mapping({**sc.to_dict(), "change": {"speed_mps": 4.5}})
    with pytest.raises(ConfigError, match="speed_mps"):
        scenario_from_mapping({**sc.to_dict(), "change": {"t_s": 100.0, "speed_mps": "fast"}})


def test_changed_particulars_are_validated_when_the_run_starts():
    sc = Scenario("c", ((0.0, 0.5),), 20.0, 0.0, ShipChange(8.0, (("speed_mps", -4.5),)))
    with pytest.raises(ConfigError, match="speed"):
        _open_loop(sc)


def test_adaptation_scenarios_change_to_the_named_fleet_ship():
    for name, (sc, ship) in ADAPTATION_SCENARIOS.items():
        assert sc.change is not None, name
        assert sc.change.apply(FLEET["paper"]) == FLEET[ship]


# ---------------------------------------------------------------------------------------------
# scores
# ---------------------------------------------------------------------------------------------


def test_score_matches_the_leaderboard_definition_for_a_fixed_controller():
    cells = [BenchCell("paper", "stbd-10"), BenchCell("slow", "stbd-10")]
    bounds = {"paper:10": 20.0, "slow:10": 40.0}
    s = score_controller("pid-tuned", cells, bounds, seeds=(0, 1))
    from adpilot.metrics import leg_metrics

    ratios = []
    for c in cells:
        st = []
        for seed in (0, 1):
            spec = RunSpec.create(
                "pid-tuned",
                scenario=c.scenario,
                ship=c.ship,
                rudder="fast",
                disturbance="default",
                dt_s=0.05,
                seed=seed,
            )
            st.append(leg_metrics(run(spec, "compiled"))[0]["settling_time_s"] / bounds[f"{c.ship}:10"])
        ratios.append(float(np.median(st)))
    assert [c["ratio"] for c in s["cells"]] == pytest.approx(ratios, rel=1e-12)
    assert s["score"] == pytest.approx(math.sqrt(ratios[0] * ratios[1]), rel=1e-12)
    assert s["worst"] == pytest.approx(max(ratios))


def test_curve_and_adaptation_summaries_are_medians_over_seeds():
    rows = [{"algo": "adhdp", "episode": 10, "env_steps": 100, "score": v, "good_share": 1.0} for v in (1.0, 2.0, 9.0)]
    (s,) = curve_summary(rows)
    assert s["score_median"] == 2.0 and s["seeds"] == 3 and s["score_p10"] == pytest.approx(1.2)
    a = [
        {
            "scenario": "x",
            "controller": "c",
            "ratio_after": r,
            "iae_after_rad_s": 1.0,
            "settled_after": math.isfinite(r),
        }
        for r in (1.0, math.inf, math.inf)
    ]
    (t,) = adaptation_summary(a)
    assert math.isinf(t["ratio_after_median"]) and t["settled_share"] == pytest.approx(1 / 3)


def test_variant_table_applies_dotted_overrides_without_touching_the_preset():
    from adpilot.control.registry import ADHDP_RL

    t = variant_table("adhdp-rl", {"agent.n_step": 1, "action": "angle"})
    assert t["agent"]["n_step"] == 1 and t["action"] == "angle" and t["type"] == "adhdp"
    assert ADHDP_RL["agent"]["n_step"] != 1
    ctrl = RunSpec.create(t, rudder="fast").build_controller()
    assert ctrl.cfg.agent.n_step == 1


def test_fleet_controller_file_is_refused_for_another_rudder(tmp_path):
    out = tmp_path / "rl.npz"
    assert main([*TRAIN, "--episodes", "1", "--legs", "1", "--leg-s", "10", "--quiet", "--out", str(out)]) == 0
    with pytest.raises(ConfigError, match="rudder"):
        load_controller(out, rudder=RUDDER_PRESETS["solas"])


def test_frozen_prefix_runs_the_saved_controller_without_learning(tmp_path):
    out = tmp_path / "rl.npz"
    assert main([*TRAIN, "--episodes", "1", "--legs", "1", "--leg-s", "300", "--quiet", "--out", str(out)]) == 0
    on = RunSpec.create(str(out), scenario="turn-90-long", rudder="fast", dt_s=0.1)
    off = RunSpec.create(f"frozen:{out}", scenario="turn-90-long", rudder="fast", dt_s=0.1)
    assert off.controller["learning"] is False and on.key() != off.key()
    c_on, c_off = on.build_controller(), off.build_controller()
    assert c_off.cfg.learning is False and c_on.cfg.learning is True
    before = c_off.state_dict()
    run(off, "compiled", controller=c_off, reset=False)
    for k, v in c_off.state_dict().items():
        np.testing.assert_array_equal(v, before[k])
    with pytest.raises(ConfigError, match="frozen:"):
        RunSpec.create("frozen:pid-tuned", rudder="fast")


def test_packaged_names_resolve_only_for_known_names():
    from adpilot.control.saved import packaged_controller_path

    assert packaged_controller_path("pid-tuned") is None
    p = packaged_controller_path("adhdp-trained")
    assert p is not None and p.name == "adhdp-trained.npz"


def test_the_packaged_trained_controller_is_fleet_trained_adhdp_rl():
    from adpilot.control.registry import ADHDP_RL
    from adpilot.control.saved import packaged_controller_path

    path = packaged_controller_path("adhdp-trained")
    meta, arrays = read_meta(path)
    assert meta["ship"] == {} and meta["family"] == "adhdp"
    assert meta["config"]["agent"]["replay_size"] == ADHDP_RL["agent"]["replay_size"]
    assert arrays["agent.replay.g"].shape == (0,)  # shipped without its replay buffer
    hist = meta["history"]
    assert hist and all("ship" in h for h in hist)
    # it runs on every fleet ship, learning on and frozen
    for spec in ("adhdp-trained", "frozen:adhdp-trained"):
        res = run(RunSpec.create(spec, scenario="turn-90", ship="unstable", rudder="fast", dt_s=0.1), "compiled")
        assert np.all(np.isfinite(res.states))


def test_sac_trains_on_the_same_episodes_and_is_scored_through_the_policy_wrapper(tmp_path):
    pytest.importorskip("stable_baselines3")
    from adpilot.experiments.learning import _train_sac

    cells = [("paper", "stbd-10")]
    rows = _train_sac((0, 1, 1, str(tmp_path), {"paper:10": 19.4}, cells, 0.5))
    (row,) = rows
    assert row["algo"] == "sac" and row["episode"] == 1 and row["env_steps"] == 600  # 2 legs × 150 s / 0.5 s
    assert (tmp_path / "sac-seed0-600.zip").is_file()
    assert row["score"] > 0 and 0.0 <= row["good_share"] <= 1.0


def test_learning_curves_and_ablation_write_their_files(tmp_path, monkeypatch):
    import csv

    import adpilot.experiments.learning as L

    def fake_bounds(out, cells, **kw):
        return {f"{c.ship}:{s:g}": 30.0 for c in cells for s in c.steps_deg()}

    monkeypatch.setattr(L, "bench_bounds", fake_bounds)
    s = L.learning_curves(tmp_path / "c", seeds=1, episodes=2, eval_every=1, sac=False, quiet=True)
    assert s["rows"] == 2
    rows = list(csv.DictReader(open(tmp_path / "c" / "curves.csv")))
    assert [int(r["episode"]) for r in rows] == [1, 2] and rows[1]["env_steps"] == "1200"
    assert (tmp_path / "c" / "learning-curves.png").stat().st_size > 1000
    assert (tmp_path / "c" / "curves-summary.csv").is_file()
    assert (tmp_path / "c" / "adhdp-seed0-best.npz").is_file()
    out = L.ablation(tmp_path / "a", seeds=1, episodes=1, eval_every=1, variants=("1-step targets",), quiet=True)
    assert [r["variant"] for r in out] == ["1-step targets"]
    assert "| 1-step targets |" in (tmp_path / "a" / "ablation.md").read_text()
    with pytest.raises(ConfigError, match="--eval-every"):
        L.learning_curves(tmp_path / "c", seeds=1, episodes=3, eval_every=2, sac=False, quiet=True)
