"""MPC: the ramped-rudder discretisation, the RLS step, the closed loop against the bound, the limits."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from adpilot.control.mpc import MPCConfig, default_blocks, foh_model, model_from_theta, rls_update, theta_from_model
from adpilot.errors import ConfigError
from adpilot.metrics import leg_metrics
from adpilot.plant.ship import ShipModel
from adpilot.plant.ship.fleet import FLEET
from adpilot.sim import RunSpec, run

T90 = {"name": "t90", "duration_s": 200.0, "setpoint": [{"t_s": 0.0, "heading_deg": 90.0}]}


def test_foh_model_matches_an_ode_solve_of_a_ramped_rudder():
    ship = ShipModel()
    T = 0.5
    F, G = foh_model(ship.A, ship.B, T)
    x0 = np.array([0.3, -0.004, 0.2])
    d0, dd = 0.1, -0.05

    def f(t, x):
        return ship.A @ x + ship.B * (d0 + dd * t / T)

    sol = solve_ivp(f, (0.0, T), x0, rtol=1e-12, atol=1e-14)
    z = F @ np.array([*x0, d0]) + G * dd
    np.testing.assert_allclose(z[:3], sol.y[:, -1], rtol=1e-9, atol=1e-12)
    assert z[3] == pytest.approx(d0 + dd)


def test_theta_round_trips_to_the_model():
    for name in ("paper", "unstable", "mariner"):
        s = ShipModel(FLEET[name])
        F, G = foh_model(s.A, s.B, 0.5)
        F2, G2 = model_from_theta(theta_from_model(F, G))
        np.testing.assert_allclose(F2, F, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(G2, G, rtol=1e-12, atol=1e-15)


def test_rls_without_forgetting_equals_batch_least_squares():
    rng = np.random.default_rng(0)
    true = rng.standard_normal((3, 4))
    X = rng.standard_normal((60, 4))
    Y = X @ true.T + 0.01 * rng.standard_normal((60, 3))
    theta = np.zeros((3, 4))
    P = np.eye(4) * 1e8  # an uninformative prior: RLS → ordinary least squares
    for x, y in zip(X, Y, strict=True):
        theta, P = rls_update(theta, P, x, y, 1.0, 1e12)
    ls = np.linalg.lstsq(X, Y, rcond=None)[0].T
    np.testing.assert_allclose(theta, ls, rtol=1e-5, atol=1e-7)


def test_default_blocks_cover_the_horizon():
    b = default_blocks(300)
    assert sum(b) == 300 and len(b) == 33 and b[:12] == (1,) * 12
    assert sum(default_blocks(7)) == 7


def test_mpc_with_the_known_model_settles_near_the_bound_on_the_paper_ship():
    # bound: 58.0 s for 0 → 90° with the fast rudder (docs/baselines.md, tested in tests/test_bound.py)
    spec = RunSpec.create("mpc", scenario=T90, rudder="fast", dt_s=0.05, seed=3)
    res = run(spec, "python")
    m = leg_metrics(res)[0]
    assert m["settling_time_s"] <= 1.05 * 58.0 and m["overshoot_cmd_pct"] <= 2.5
    # the plan respects the rate limit: no command moves more than 7 °/s × 0.5 s from the applied rudder
    k = np.arange(0, len(res.t) - 1, 10)  # control instants (0.5 s / 0.05 s)
    moves = np.abs(res.rudder_cmd[k[1:]] - res.rudder[k[1:] - 1])
    assert np.max(np.degrees(moves)) <= 3.5 + 1e-6
    assert np.max(np.abs(np.degrees(res.rudder))) <= 35.0 + 1e-9


def test_mpc_is_deterministic_and_mirror_symmetric_without_noise():
    mirrored = {**T90, "setpoint": [{"t_s": 0.0, "heading_deg": -90.0}]}
    a = run(RunSpec.create("mpc", scenario=T90, rudder="fast", dt_s=0.05, disturbance="none"), "python")
    b = run(RunSpec.create("mpc", scenario=T90, rudder="fast", dt_s=0.05, disturbance="none"), "python")
    c = run(RunSpec.create("mpc", scenario=mirrored, rudder="fast", dt_s=0.05, disturbance="none"), "python")
    assert np.array_equal(a.states, b.states)
    np.testing.assert_allclose(c.states[:, 2], -a.states[:, 2], atol=1e-7)


def test_adaptive_mpc_learns_a_slower_ship():
    # from the paper ship's model, on the 0.5×-speed ship: the identified model approaches the true one
    spec = RunSpec.create("mpc-adaptive-state", scenario=T90, ship="slow", rudder="fast", dt_s=0.05, seed=1)
    c = spec.build_controller()
    from adpilot.sim.reference import simulate

    simulate(c, spec.scenario, ship=ShipModel(spec.ship), rudder=spec.rudder, disturbance=spec.disturbance, dt=0.05)
    true = theta_from_model(*foh_model(ShipModel(spec.ship).A, ShipModel(spec.ship).B, 0.5))
    start = theta_from_model(*foh_model(ShipModel().A, ShipModel().B, 0.5))
    assert np.linalg.norm(c.theta[1] - true[1]) < 0.2 * np.linalg.norm(start[1] - true[1])


@pytest.mark.parametrize(
    "key, value",
    [
        ("controller.horizon_s", 0.0),
        ("controller.weight_heading", -1.0),
        ("controller.model", "guess"),
        ("controller.forgetting", 1.5),
        ("controller.blocks", [0, 1]),
        ("controller.max_overshoot_pct", math.nan),
    ],
)
def test_bad_options_are_one_line_errors(key, value):
    with pytest.raises(ConfigError) as e:
        RunSpec.create("mpc", rudder="fast", **{key: value})
    assert key.split(".")[1] in str(e.value) and "\n" not in str(e.value)


def test_config_round_trips():
    spec = RunSpec.create("mpc-adaptive", rudder="fast", **{"controller.blocks": [1, 2, 3]})
    again = RunSpec.from_dict(spec.to_dict())
    assert again.key() == spec.key()
    assert MPCConfig(blocks=(1, 2, 3)).blocks == (1, 2, 3)


def test_the_adaptive_mpc_identifies_the_ship_as_learned_does():
    """mpc-adaptive's estimator is the learned policy's: fed the same periods, the same estimate bit for bit."""
    import numpy as np

    from adpilot.control.base import Observation
    from adpilot.control.registry import CONTROLLER_PRESETS
    from adpilot.sim import RunSpec

    spec = RunSpec.create("mpc-adaptive", ship="kvlcc2", rudder="solas", time_scale="ship")
    # the controllers themselves, without their course-keeping mode (whose learn runs at the inner period)
    mpc = spec.build_controller().inner
    learned = RunSpec.create("learned", ship="kvlcc2", rudder="solas", time_scale="ship").build_controller().inner
    assert mpc.cfg.estimator == "nomoto"
    assert mpc.cfg.estimator_params == tuple(CONTROLLER_PRESETS["learned"][1]["params"])
    assert mpc.estimator.tau_s == learned.tau_s
    h = mpc.context.control_period_s
    learned.context = type(learned.context)(h, *(getattr(learned.context, k) for k in (
        "rudder_sign", "max_rudder_rad", "max_rudder_rate_radps")))  # fmt: skip
    rng = np.random.default_rng(3)
    r = 0.0
    for k in range(400):
        r1 = r + 1e-4 * rng.normal()
        rudder = 0.5 * np.sin(0.01 * k)
        prev = Observation(k * h, 0.0, r, 0.0, 0.0, 0.0, 0.0, 0.0)
        obs = Observation((k + 1) * h, 0.0, r1, 0.0, 0.0, 0.0, 0.0, 0.0)
        mpc.learn(prev, rudder, 0.0, obs)
        learned.learn(prev, rudder, 0.0, obs)
        r = r1
    assert np.array_equal(mpc.estimator.theta, learned.theta) and np.array_equal(mpc.estimator.P, learned.P)
    assert not np.array_equal(learned.theta, RunSpec.create("learned", ship="kvlcc2").build_controller().theta)


def test_the_nomoto_model_discretisation_matches_a_fine_simulation():
    import numpy as np
    from scipy.integrate import solve_ivp

    from adpilot.control.mpc import nomoto_foh_model

    a, b, c, tf, k, T = 0.003, 0.02, 1e-4, 4.0, -1 / 0.61, 2.0
    F, G = nomoto_foh_model(a, b, c, tf, k, T)
    z0, du = np.array([0.01, 0.2, 0.1, 0.05, 1.0]), 0.03

    def f(t, z):
        delta = z[3] + du * t / T
        return [a * z[2] - b * z[0] + c, z[0], (k * delta - z[2]) / tf, 0.0, 0.0]

    sol = solve_ivp(f, (0, T), z0, rtol=1e-12, atol=1e-14)
    want = sol.y[:, -1].copy()
    want[3] += du
    np.testing.assert_allclose(F @ z0 + G * du, want, rtol=1e-9, atol=1e-13)
