import math

import numpy as np
import pytest

from adpilot.control import make_controller
from adpilot.control.adhdp import (
    ADHDPAgent,
    ADHDPConfig,
    Schedule,
    UpdateOptions,
    actor_step,
    critic_paper_step,
    critic_td_step,
    critic_value,
)
from adpilot.control.networks import mlp_init
from adpilot.errors import ConfigError
from adpilot.metrics import leg_metrics
from adpilot.sim.scenarios import SCENARIOS
from adpilot.simulate import simulate


def test_schedule():
    s = Schedule(0.1, 0.01, 10.0)
    assert s.at(0.0) == pytest.approx(0.1)
    assert s.at(10.0) == pytest.approx(0.01 + 0.09 / math.e)
    assert s.at(1e9) == pytest.approx(0.01)
    assert Schedule(0.3, 0.0).at(1e6) == 0.3
    with pytest.raises(ConfigError, match="time_constant"):
        Schedule(0.1, 0.0, 0.0)


def test_config_validation_and_round_trip():
    cfg = ADHDPConfig(critic_hidden=(4, 3), critic_lr=Schedule(0.2, 0.02, 5.0))
    assert ADHDPConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ConfigError, match=r"adhdp\.critic_update"):
        ADHDPConfig(critic_update="backward")
    with pytest.raises(ConfigError, match=r"adhdp\.alpha"):
        ADHDPConfig(alpha=1.5)
    with pytest.raises(ConfigError, match=r"adhdp\.critic_hidden"):
        ADHDPConfig(critic_hidden=(0,))
    with pytest.raises(ConfigError, match=r"adhdp\.gamma"):
        ADHDPConfig.from_dict({"gamma": 0.9})


def _critic(seed=0):
    return mlp_init(np.random.default_rng(seed), (3, 6, 1), bias=True, init_range=0.5)


def test_td_step_reduces_td_error():
    pc = _critic()
    x, u = np.array([0.5, -0.2]), np.array([0.3])
    q0, _ = critic_value(pc, x, u)
    target = q0 + 1.0
    pc2, e0 = critic_td_step(pc, x, u, target, 0.05, UpdateOptions())
    q1, _ = critic_value(pc2, x, u)
    assert e0 == pytest.approx(-1.0)
    assert abs(q1 - target) < abs(q0 - target)
    # internal cycles with a threshold stop once the error is small
    _, e3 = critic_td_step(pc, x, u, target, 0.2, UpdateOptions(500, 1e-3))
    assert abs(e3) < 1e-3


def test_paper_step_moves_q_toward_the_backward_recursion():
    pc = _critic(1)
    x, u = np.array([0.5, -0.2]), np.array([0.3])
    q_prev, gamma, alpha = 2.0, 0.5, 0.95
    pc2, _ = critic_paper_step(pc, x, u, q_prev, gamma, alpha, 0.2, UpdateOptions(2000, 1e-6))
    # eq (7): αQ(t) → Q(t−1) − γ(t), i.e. Q(t) → (Q(t−1) − γ)/α
    assert critic_value(pc2, x, u)[0] == pytest.approx((q_prev - gamma) / alpha, abs=1e-4)


def test_actor_step_descends_q_and_half_q_squared_reverses_when_q_negative():
    rng = np.random.default_rng(2)
    pa = mlp_init(rng, (2, 6, 1), bias=False, init_range=0.5)
    pc = _critic(3)
    x = np.array([0.4, 0.1])
    from adpilot.control.networks import mlp_forward

    def q_of(p):
        return critic_value(pc, x, mlp_forward(p, x, "bipolar")[0])[0]

    pa2, _ = actor_step(pa, pc, x, "q", 0.05, UpdateOptions(1, -np.inf))
    assert q_of(pa2) < q_of(pa)
    # with Q < 0, the paper's ½Q² objective pushes Q up (toward 0), the opposite of argmin Q
    pc_neg = {**pc, "b1": pc["b1"] - 10.0}

    def qn(p):
        return critic_value(pc_neg, x, mlp_forward(p, x, "bipolar")[0])[0]

    assert qn(pa) < 0
    pa3, _ = actor_step(pa, pc_neg, x, "half-q-squared", 0.05, UpdateOptions(1, -np.inf))
    assert qn(pa3) > qn(pa)


def test_paper_critic_form_diverges_on_the_ship():
    # eqs (7)-(8) as printed: Q runs away within seconds; detected, reported, learning stopped
    r = simulate(make_controller("adhdp-paper"), SCENARIOS["turn-90"], seed=0)
    assert any(e.startswith("diverged") for e in r.events)
    d = r.diagnostics
    assert d["diverged"].max() == 1.0
    i = int(np.argmax(d["diverged"]))
    assert abs(d["q"][i]) > 1e6 or not np.isfinite(d["q"][i])
    assert np.all(np.isfinite(r.rudder))  # the last finite weights are kept


def test_paper_critic_form_diverges_without_a_limit():
    # the agent alone: Q grows like (1/α)^t; with no practical limit it passes 1e20
    agent = ADHDPAgent(
        ADHDPConfig(
            critic_update="paper",
            critic_bias=False,
            actor_objective="half-q-squared",
            critic_lr=Schedule(0.05, 0.05),
            q_limit=1e300,
            weight_limit=1e300,
        ),
        2,
        1,
    )
    agent.reset(np.random.default_rng(0))
    x = np.array([1.0, 0.0])
    qs = []
    for _ in range(3000):
        d = agent.learn(x, agent.policy(x), 10.0, x)
        qs.append(abs(d["q"]))
        if not math.isfinite(d["q"]) or agent.diverged:
            break
    assert max(q for q in qs if math.isfinite(q)) > 1e6


def test_td_form_stays_bounded_on_the_ship():
    r = simulate(make_controller("adhdp"), SCENARIOS["narrow-river"], seed=0)
    assert not r.events
    assert np.all(np.abs(r.diagnostics["q"]) < 1e4)


def test_divergence_detection_freezes_and_reports():
    agent = ADHDPAgent(ADHDPConfig(q_limit=1e-3), 2, 1)
    agent.reset(np.random.default_rng(0))
    w_before = agent.state_dict()
    d = agent.learn(np.array([1.0, 0.0]), np.array([0.1]), 5.0, np.array([0.9, 0.0]))
    assert d["diverged"] == 1.0 and agent.diverged and "q_limit" in agent.diverged_reason
    w_after = agent.state_dict()
    for k in w_before:
        if k != "time":
            np.testing.assert_array_equal(w_before[k], w_after[k])
    assert agent.learn(np.array([1.0, 0.0]), np.array([0.1]), 5.0, np.array([0.9, 0.0]))["diverged"] == 1.0


def test_warm_start_fits_the_pd_law_with_the_right_sign():
    c = make_controller("adhdp")
    assert math.isnan(c.warm_start_rms)  # no weights before reset(rng): the warm start runs once per reset
    c.reset(np.random.default_rng(0))
    assert c.warm_start_rms < 0.1  # a saturated PD law (corners) fitted by a 6-unit network
    from adpilot.control.base import Observation

    u = c.act(Observation(0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.5, 0.0))
    assert u < 0  # positive error → negative rudder for the paper's ship
    assert c.act(Observation(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)) == 0.0  # odd actor


@pytest.mark.slow
def test_determinism():
    for spec in ("adhdp", "parallel", "adhdp-paper"):
        a = simulate(make_controller(spec), SCENARIOS["turn-90"], seed=5)
        b = simulate(make_controller(spec), SCENARIOS["turn-90"], seed=5)
        c = simulate(make_controller(spec), SCENARIOS["turn-90"], seed=6)
        assert np.array_equal(a.rudder_cmd, b.rudder_cmd) and np.array_equal(a.states, b.states)
        assert not np.array_equal(a.states, c.states)


@pytest.mark.slow
def test_working_adhdp_alone_succeeds_on_s1_in_paper_mode():
    ok = 0
    for seed in range(20):
        r = simulate(make_controller("adhdp"), SCENARIOS["turn-90"], seed=seed)
        ok += all(math.isfinite(leg["settling_time_s"]) for leg in leg_metrics(r))
    assert ok >= 18


@pytest.mark.slow
def test_parallel_delay_within_20pct_of_the_paper():
    d = [
        leg_metrics(simulate(make_controller("parallel"), SCENARIOS["turn-90"], seed=s))[0]["delay_time_s"]
        for s in range(20)
    ]
    assert np.median(d) == pytest.approx(7.5535, rel=0.2)
