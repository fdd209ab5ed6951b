"""The ``learned`` policy's pure functions against independent computations, and the controller's contract."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from adpilot.control.learned import (
    ALPHA_RANGE,
    PARAM_NAMES,
    START,
    LearnedConfig,
    braking_distance,
    load_policy_file,
    policy_effort,
    rls_init,
    rls_step,
    save_policy_file,
)
from adpilot.control.registry import CONTROLLER_PRESETS, make_controller
from adpilot.errors import ConfigError
from adpilot.plant.actuator import RUDDER_PRESETS
from adpilot.plant.ship.model import ShipModel
from adpilot.sim.reference import simulate
from adpilot.sim.scenarios import Scenario
from adpilot.sim.spec import RunSpec


def _stop_distance(v0: float, alpha: float, beta: float) -> float:
    """Heading turned until v = 0 under v̇ = −α − βv, by scipy's integrator (an independent computation)."""
    ev = lambda t, y: y[0]  # noqa: E731
    ev.terminal, ev.direction = True, -1
    sol = solve_ivp(lambda t, y: [-alpha - beta * y[0], y[0]], (0, 1e6), [v0, 0.0], events=ev, rtol=1e-11, atol=1e-14)
    return float(sol.y_events[0][0][1])


@pytest.mark.parametrize(
    ("v", "alpha", "beta"),
    [(0.01, 3e-4, 0.01), (0.02, 1e-3, 0.0), (0.005, 1e-3, 1e-9), (0.01, 5e-4, -0.02), (0.3, 0.05, 0.4)],
)
def test_braking_distance_matches_integration(v, alpha, beta):
    assert float(braking_distance(np.float64(v), np.float64(alpha), np.float64(beta))) == pytest.approx(
        _stop_distance(v, alpha, beta), rel=1e-6
    )


def test_braking_distance_is_infinite_when_the_turn_cannot_be_stopped():
    # an unstable hull (β < 0) turning faster than full rudder holds: α/|β|
    assert math.isinf(float(braking_distance(np.float64(0.06), np.float64(1e-3), np.float64(-0.02))))
    assert float(braking_distance(np.float64(-0.1), np.float64(1e-3), np.float64(0.01))) == 0.0


def test_series_and_formula_agree_at_the_switch():
    a, v = 1e-3, 0.01
    b_in, b_out = 0.999e-3 * a / v, 1.001e-3 * a / v
    d_in = float(braking_distance(np.float64(v), np.float64(a), np.float64(b_in)))
    d_out = float(braking_distance(np.float64(v), np.float64(a), np.float64(b_out)))
    assert d_in == pytest.approx(d_out, rel=1e-5)


def test_effort_is_full_far_away_and_opposite_when_overrunning():
    p = np.array(START)
    a, b, c = np.float64(3e-4), np.float64(0.005), np.float64(0.0)
    far = policy_effort(
        np.float64(1.5),
        np.float64(0.0),
        np.float64(0.0),
        a,
        b,
        c,
        np.float64(20.0),
        np.float64(10.0),
        p,
        1.0,
    )
    assert float(far) == 1.0
    assert float(policy_effort(np.float64(-1.5), np.float64(0.0), np.float64(0.0), a, b, c, 20.0, 10.0, p, 1.0)) == -1.0
    # close to the set-point, turning fast toward it: brake (full opposite effort)
    near = policy_effort(np.float64(0.02), np.float64(0.02), np.float64(1.0), a, b, c, 20.0, 10.0, p, 0.2)
    assert float(near) == -1.0


def test_swing_distance_matches_a_simulated_ramp():
    """d_sw and v₁ of the module docstring: the heading and rate after a linear swing from u_t to −1 (β = 0)."""
    alpha, v0, t_rev = 4e-4, 0.01, 10.0
    for ut in (1.0, 0.3, -0.5):
        t_sw = t_rev * 0.5 * (1 + ut)
        n = 20000
        dt = t_sw / n
        v, d = v0, 0.0
        for i in range(n):
            u = ut - (ut + 1) * (i + 0.5) / n
            d += v * dt + 0.5 * alpha * u * dt * dt
            v += alpha * u * dt
        # σ with only the swing term (c_sw = 1, k_b = 0, c_lag = 0) is |e| − d_sw: zero effort-edge where |e| = d_sw
        p = np.array(START)
        p[0], p[1], p[2] = 0.0, 1.0, 0.0
        p[3] = math.log(1e-6)  # a thin layer: the sign of σ
        e_hi, e_lo = d * (1 + 1e-4), d * (1 - 1e-4)
        args = (
            np.float64(v0),
            np.float64(ut),
            np.float64(alpha),
            np.float64(0.0),
            np.float64(0.0),
            20.0,
            t_rev,
            p,
            1.0,
        )
        assert float(policy_effort(np.float64(e_hi), *args)) > 0
        assert float(policy_effort(np.float64(e_lo), *args)) < 0
        assert v == pytest.approx(v0 + alpha * t_sw * (ut - 1) / 2, rel=1e-6, abs=1e-12)


@pytest.mark.parametrize(
    ("v0", "ut"),
    [(0.0008, 0.0), (0.0004, -0.6), (0.0002, 0.8), (-0.0004, 0.9), (0.0006, 0.2)],
)
def test_swing_distance_is_the_heading_extreme_when_the_turn_stops_during_the_swing(v0, ut):
    """d_sw is the most the heading advances during the swing (simulated ramp), not where the swing ends.

    The cases stop turning toward the set-point before the rudder reaches the other side (a small
    change, a slow rudder) or turn away first; the effort's edge (c_sw = 1, k_b = 0, c_lag = 0) is at
    |e| = max over the swing of the advance, which the format-1 law put at the swing's end.
    """
    alpha, t_rev = 4e-4, 10.0
    t_sw = t_rev * 0.5 * (1 + ut)
    n = 200_000
    dt = t_sw / n
    v, d, d_max = v0, 0.0, 0.0
    for i in range(n):
        u = ut - (ut + 1) * (i + 0.5) / n
        d += v * dt + 0.5 * alpha * u * dt * dt
        v += alpha * u * dt
        d_max = max(d_max, d)
    assert v < 0.0 or v0 < 0.0  # the turn toward the set-point stopped (or never started) within the swing
    p = np.array(START)
    p[0], p[1], p[2] = 0.0, 1.0, 0.0
    p[3] = math.log(1e-9)
    p[10] = math.log(10.0)
    args = (np.float64(v0), np.float64(ut), np.float64(alpha), np.float64(0.0), np.float64(0.0), 20.0, t_rev, p, 1.0)
    assert d_max > 0.0
    assert float(policy_effort(np.float64(d_max * (1 + 1e-3)), *args)) > 0
    assert float(policy_effort(np.float64(d_max * (1 - 1e-3)), *args)) < 0


def test_effort_is_continuous_in_the_yaw_rate():
    """No jump where the yaw rate toward the set-point changes sign (the format-1 law had one: chatter)."""
    rng = np.random.default_rng(5)
    p = np.array(START)
    for _ in range(200):
        e, ut = rng.uniform(0.001, 0.05), rng.uniform(-1, 1)
        alpha, beta = rng.uniform(1e-4, 1e-2), rng.uniform(-0.01, 0.05)
        tau, t_rev = rng.uniform(3, 40), rng.uniform(1, 30)
        us = [
            float(policy_effort(np.float64(e), np.float64(r), np.float64(ut), alpha, beta, 0.0, tau, t_rev, p, 0.2))
            for r in (-1e-9, 1e-9)
        ]
        assert abs(us[0] - us[1]) < 1e-4


def test_rls_recovers_a_first_order_model():
    """Noise-free data from ṙ = α u − β r + c (exact discretisation): the estimate converges to it."""
    tau, h = 20.0, 0.25
    alpha, beta, c = 4e-4, 0.006, 2e-5
    theta, P = rls_init(np.array(START))
    rng = np.random.default_rng(3)
    r = 0.0
    u_prev = 0.0
    for _ in range(3000):
        u = float(np.clip(u_prev + rng.normal(0, 0.3), -1, 1))
        # r over one period with u held: exact; the regression uses the period's mean rate
        ss = (alpha * u + c) / beta
        r1 = ss + (r - ss) * math.exp(-beta * h)
        theta, P = rls_step(
            theta, P, np.float64(u), np.float64(r), np.float64(r1), np.float64(h), np.float64(tau), np.float64(START[7])
        )
        r, u_prev = r1, u
    est = theta
    got = (theta[0] / tau**2, theta[1] / tau, theta[2] / tau**2)
    assert got[0] == pytest.approx(alpha, rel=2e-3)
    assert got[1] == pytest.approx(beta, rel=2e-2)
    assert got[2] == pytest.approx(c, rel=2e-2)
    assert np.all(np.isfinite(est))


def test_rls_projects_and_does_not_forget_without_excitation():
    theta, P = rls_init(np.array(START))
    # a wild sample: the estimate stays in its box
    th, _ = rls_step(
        theta,
        P,
        np.float64(1.0),
        np.float64(0.0),
        np.float64(50.0),
        np.float64(0.25),
        np.float64(20.0),
        np.float64(START[7]),
    )
    assert ALPHA_RANGE[0] <= th[0] <= ALPHA_RANGE[1]
    # no excitation (u = 0, r = 0): the covariance of α, β does not grow
    th, P3 = rls_step(
        theta,
        P,
        np.float64(0.0),
        np.float64(0.0),
        np.float64(0.0),
        np.float64(0.25),
        np.float64(20.0),
        np.float64(START[7]),
    )
    assert P3[0, 0] <= P[0, 0] + 1e-15 and P3[1, 1] <= P[1, 1] + 1e-15


def _run(spec: str, seed: int = 0, scenario: str = "turn-90-long"):
    rs = RunSpec.create(spec, scenario=scenario, rudder="fast", dt_s=0.05, seed=seed)
    return rs, simulate(
        rs.build_controller(),
        rs.scenario,
        ship=ShipModel(),
        rudder=RUDDER_PRESETS["fast"],
        disturbance=rs.disturbance,
        dt=rs.dt_s,
        seed=seed,
    )


def test_presets_are_shipped_and_settle_a_turn():
    assert "learned" in CONTROLLER_PRESETS and "learned-frozen" in CONTROLLER_PRESETS
    _, res = _run("learned")
    final = math.degrees(res.heading[-1])
    assert final == pytest.approx(90.0, abs=1.8)
    assert math.degrees(float(np.max(res.heading))) < 90.0 * 1.05  # overshoot under 5 %


def test_same_seed_same_run_and_frozen_keeps_its_prior():
    _, a = _run("learned", seed=4)
    _, b = _run("learned", seed=4)
    assert np.array_equal(a.heading, b.heading)
    ctrl = make_controller("learned-frozen", ship=ShipModel(), rudder=RUDDER_PRESETS["fast"])
    on = make_controller("learned", ship=ShipModel(), rudder=RUDDER_PRESETS["fast"])
    th0 = ctrl.theta.copy()
    for c in (ctrl, on):
        simulate(
            c,
            Scenario("t", ((0.0, math.radians(30)),), 100.0),
            ship=ShipModel(),
            rudder=RUDDER_PRESETS["fast"],
            dt=0.05,
        )
    assert np.array_equal(ctrl.theta, th0)
    assert not np.array_equal(on.theta, th0)


def test_the_policy_uses_the_ship_time_only():
    """Two hulls of the same L/U: the controller is built the same (no model of the ship inside)."""
    from dataclasses import replace

    from adpilot.plant.ship.particulars import PAPER_SHIP

    a = make_controller("learned", ship=ShipModel(), rudder=RUDDER_PRESETS["fast"])
    b = make_controller("learned", ship=ShipModel(replace(PAPER_SHIP, xg_m=-8.0)), rudder=RUDDER_PRESETS["fast"])
    assert a.tau_s == b.tau_s and np.array_equal(a.theta, b.theta) and a.t_rev == b.t_rev


def test_policy_file_round_trip_and_damage(tmp_path):
    f = tmp_path / "p.json"
    save_policy_file(f, START, {"name": "x"})
    assert load_policy_file(f)["params"] == list(START)
    ctrl = make_controller(str(f), ship=ShipModel(), rudder=RUDDER_PRESETS["fast"])
    assert ctrl.cfg.params == START
    frozen = make_controller(f"frozen:{f}", ship=ShipModel(), rudder=RUDDER_PRESETS["fast"])
    assert frozen.cfg.learning is False
    data = json.loads(f.read_text())
    for bad, word in (
        ({**data, "format_version": 99}, "format_version"),
        ({**data, "format_version": 1}, "retrain"),  # the earlier switching law's files
        ({**data, "params": data["params"][:3]}, "params"),
        ({**data, "params": [*data["params"][:-1], float("nan")]}, PARAM_NAMES[-1]),
        ({**data, "params": [99.0, *data["params"][1:]]}, "brake_margin"),
        ({"format": "other"}, "format"),
    ):
        f.write_text(json.dumps(bad))
        with pytest.raises(ConfigError) as ei:
            load_policy_file(f)
        assert word in str(ei.value) and "\n" not in str(ei.value)
    f.write_text("{ not json")
    with pytest.raises(ConfigError, match="not a readable policy file"):
        load_policy_file(f)


def test_config_checks_each_field():
    with pytest.raises(ConfigError, match="learning"):
        LearnedConfig(learning="yes")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="ship_time_s"):
        LearnedConfig(ship_time_s=-1.0)
    with pytest.raises(ConfigError, match=PARAM_NAMES[3]):
        LearnedConfig(params=(*START[:3], 50.0, *START[4:]))
