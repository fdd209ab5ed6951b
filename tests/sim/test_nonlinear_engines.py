"""Nonlinear hulls (MMG KVLCC2, the Mariner) on both engines: pinned to 1e-9, every controller family."""

import math

import numpy as np
import pytest

from adpilot.control.registry import CONTROLLER_PRESETS
from adpilot.errors import ConfigError
from adpilot.metrics import leg_metrics
from adpilot.plant.ship.nonlinear import NonlinearShip, nonlinear_hull
from adpilot.sim import RunSpec, compiled_available, run, run_batch
from tests.sim.test_engines import _close  # the same tolerance as the linear plant's pin

pytestmark = pytest.mark.skipif(not compiled_available(), reason="numba is not installed")

# MPC and the LQG have no kernel (their engines' equivalence is the sea engines' test's: tests/sim/test_sea_engines.py)
PRESETS = sorted(
    p for p, (family, _, _) in CONTROLLER_PRESETS.items() if family not in ("mpc", "lqg") and p != "adhdp-rl"
)
SHIPS = {"kvlcc2-mmg": "solas", "mariner-nl": "fast"}
#: two legs long enough for the tanker to settle (the scenario's times are absolute seconds)
TURN = {
    "name": "t",
    "duration_s": 800.0,
    "setpoint": [{"t_s": 0.0, "heading_deg": 30.0}, {"t_s": 400.0, "heading_deg": -20.0}],
}


#: the same two legs, shorter, for the literal presets that act every 0.01 s: five times the steps per
#: second of the others and no code path of their own beyond their period (the 800 s of TURN took 33 s)
TURN_FINE = {
    "name": "t",
    "duration_s": 300.0,
    "setpoint": [{"t_s": 0.0, "heading_deg": 30.0}, {"t_s": 150.0, "heading_deg": -20.0}],
}


def _spec(preset, ship, seed=7, **kw):
    fine = preset.endswith("-paper")  # the literal presets act every 0.01 s
    return RunSpec.create(
        preset,
        scenario=TURN_FINE if fine else TURN,
        ship=ship,
        rudder=SHIPS[ship],
        dt_s=0.01 if fine else 0.05,
        time_scale="ship",
        seed=seed,
        **kw,
    )


@pytest.mark.parametrize("ship", sorted(SHIPS))
@pytest.mark.parametrize("preset", PRESETS)
def test_compiled_engine_matches_the_reference_on_nonlinear_hulls(preset, ship):
    spec = _spec(preset, ship)
    ref, cmp = run(spec, "python"), run(spec, "compiled")
    assert ref.engine == "python" and cmp.engine == "compiled"
    assert ref.states.shape[1] == 6  # [v, r, psi, u, x, y]
    _close(ref.states, cmp.states)
    _close(ref.rudder, cmp.rudder)
    assert ref.events == cmp.events
    for k, v in ref.diagnostics.items():
        fin = np.isfinite(v)
        if fin.any():
            _close(v[fin], cmp.diagnostics[k][fin])


@pytest.mark.parametrize("preset", ["adhdp", "parallel", "rbf"])
def test_learning_leaves_the_same_controller_on_both_engines(preset):
    spec = _spec(preset, "kvlcc2-mmg", seed=3)
    a, b = spec.build_controller(), spec.build_controller()
    run(spec, "python", controller=a)
    run(spec, "compiled", controller=b)
    sa, sb = a.state_dict(), b.state_dict()
    for k in sa:
        np.testing.assert_allclose(sa[k], sb[k], rtol=1e-9, atol=1e-12, err_msg=k)


def test_the_ship_loses_speed_in_the_turn_and_sails_its_track():
    res = run(_spec("pid-nomoto", "kvlcc2-mmg"), "compiled")
    u, x, y = res.states[:, 3], res.states[:, 4], res.states[:, 5]
    U0 = nonlinear_hull("kvlcc2-mmg").speed_mps
    assert u[0] == pytest.approx(U0) and u.min() < 0.99 * U0
    # the position is the integral of the velocity over the ground (trapezoid, to the RK4's accuracy)
    vx = u * np.cos(res.heading) - res.states[:, 0] * np.sin(res.heading)
    assert x[-1] == pytest.approx(np.trapezoid(vx, res.t), rel=1e-4)
    assert y[-1] != 0.0


def test_mpc_is_given_the_linearisation_not_the_truth():
    spec = _spec("mpc", "kvlcc2-mmg")
    ctrl = spec.build_controller()
    lin = NonlinearShip(nonlinear_hull("kvlcc2-mmg")).linearised
    np.testing.assert_allclose(ctrl.A, lin.A)
    np.testing.assert_allclose(ctrl.B, lin.B)
    # a linearisation is an approximate model: the QP weights rudder moves by weight_rudder_rate_linearised
    assert ctrl.linearised and ctrl._qp_cfg.weight_rudder_rate == ctrl.cfg.weight_rudder_rate_linearised == 0.15
    assert ctrl.config()["weight_rudder_rate"] == 0.045  # the table keeps both options as given
    paper = RunSpec.create("mpc", rudder="fast").build_controller()
    assert not paper.linearised and paper._qp_cfg is paper.cfg
    res = run(spec, "compiled")  # MPC has no kernel: the reference loop runs it, the kernel steps its plant
    assert res.engine == "compiled" and res.states.shape[1] == 6
    m = leg_metrics(res)
    assert all(math.isfinite(leg["settling_time_s"]) for leg in m)


def test_batch_and_seeds_on_a_nonlinear_hull_are_deterministic():
    specs = [_spec("pid-nomoto", "mariner-nl", seed=s) for s in range(4)]
    one = run_batch(specs, threads=1)
    two = run_batch(specs, threads=2)
    for a, b in zip(one, two, strict=True):
        assert np.array_equal(a.states, b.states)
    assert not np.array_equal(one[0].states, one[1].states)


def test_a_nonlinear_run_round_trips_through_its_mapping():
    spec = RunSpec.create("pid-tuned", scenario=TURN, ship="kvlcc2-mmg", rudder="solas", dt_s=0.05)
    again = RunSpec.from_dict(spec.to_dict())
    assert again.key() == spec.key() and again.integrator == "rk4"
    assert np.array_equal(run(again, "compiled").states, run(spec, "compiled").states)


def test_zoh_on_a_nonlinear_hull_is_refused():
    with pytest.raises(ConfigError, match=r"simulation\.integrator.*rk4"):
        RunSpec.create("pid-tuned", ship="kvlcc2-mmg", rudder="solas", integrator="zoh")


def test_gym_env_runs_on_a_nonlinear_hull():
    pytest.importorskip("gymnasium")
    from adpilot.envs.heading import HeadingControlEnv

    env = HeadingControlEnv(particulars="kvlcc2-mmg", rudder="solas", dt=0.1, control_period_s=1.0, scenario="turn-90")
    obs, _ = env.reset(seed=0)
    total = 0.0
    for _ in range(20):
        obs, rew, _term, _trunc, _info = env.step(np.array([0.5], dtype=np.float32))
        total += rew
    assert np.all(np.isfinite(obs)) and math.isfinite(total)
    assert (
        env._episode.extra is not None
        and env._episode.extra[0][env._episode.k] < nonlinear_hull("kvlcc2-mmg").speed_mps
    )


def test_a_sweep_over_the_propeller_speed_of_a_nonlinear_hull(tmp_path):
    import csv

    from adpilot.cli import main

    sweep = tmp_path / "s.toml"
    sweep.write_text(
        '[sweep]\nseeds = 2\n[base]\nscenario = "turn-90"\nrudder = "solas"\nship = "kvlcc2-mmg"\n'
        'controller = "pid-nomoto"\n'
        '[base.simulation]\ndt_s = 0.05\ntime_scale = "ship"\n[grid]\n"ship.propeller_rps" = [1.5, 1.75]\n'
    )
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "o"), "--workers", "1"]) == 0
    rows = [r for r in csv.DictReader((tmp_path / "o" / "summary.csv").open()) if r["metric"] == "max_response_deg"]
    peak = {float(r["ship.propeller_rps"]): float(r["median"]) for r in rows}
    # the slower propeller gives a slower ship, which the turn-90 window leaves further from 90°
    assert set(peak) == {1.5, 1.75} and peak[1.5] < peak[1.75]
