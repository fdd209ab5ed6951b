"""ADHDP trained from random weights (issue 10): replay, n-step returns, targets, Adam, the heading options."""

import math

import numpy as np
import pytest

from adpilot.control.adhdp import (
    ADHDPAgent,
    ADHDPConfig,
    ReplayBuffer,
    Schedule,
    actor_batch_grads,
    adam_step,
    critic_batch_grads,
    n_step_return,
    polyak,
)
from adpilot.control.base import Observation
from adpilot.control.networks import mlp_forward, mlp_init
from adpilot.control.registry import make_controller
from adpilot.control.saved import load_controller, read_meta
from adpilot.errors import ConfigError
from adpilot.experiments.train import Curriculum, train_controller
from adpilot.plant.actuator import RUDDER_PRESETS
from adpilot.plant.ship import ShipModel
from adpilot.plant.ship.fleet import FLEET, ORIGINAL_FLEET

FAST = RUDDER_PRESETS["fast"]


def _fd(f, p, eps=1e-6):
    """Central finite differences of the scalar f(p) with respect to every parameter array."""
    out = {}
    for k, w in p.items():
        g = np.zeros_like(w)
        for idx in np.ndindex(w.shape):
            hi = {**p, k: w.copy()}
            lo = {**p, k: w.copy()}
            hi[k][idx] += eps
            lo[k][idx] -= eps
            g[idx] = (f(hi) - f(lo)) / (2 * eps)
        out[k] = g
    return out


def test_critic_batch_gradient_matches_finite_differences():
    rng = np.random.default_rng(0)
    pc = mlp_init(rng, (4, 5, 3, 1), bias=True, init_range=0.5)
    xs, us, y = rng.normal(size=(7, 3)), rng.uniform(-1, 1, (7, 1)), rng.normal(size=7)

    def loss(p):
        q, _ = mlp_forward(p, np.concatenate([xs, us], axis=1), "linear")
        return 0.5 * float(np.mean((q[:, 0] - y) ** 2))

    g, val = critic_batch_grads(pc, xs, us, y)
    assert val == pytest.approx(loss(pc), rel=1e-12)
    num = _fd(loss, pc)
    for k in pc:
        np.testing.assert_allclose(g[k], num[k], rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("objective", ["q", "half-q-squared"])
def test_actor_batch_gradient_matches_finite_differences(objective):
    rng = np.random.default_rng(1)
    pc = mlp_init(rng, (4, 6, 1), bias=True, init_range=0.8)
    pa = mlp_init(rng, (3, 4, 1), bias=False, init_range=0.8)
    xs = rng.normal(size=(9, 3))

    def obj(p):
        u, _ = mlp_forward(p, xs, "bipolar")
        q, _ = mlp_forward(pc, np.concatenate([xs, u], axis=1), "linear")
        return float(np.mean(q)) if objective == "q" else 0.5 * float(np.mean(q * q))

    g, val = actor_batch_grads(pa, pc, xs, objective)
    assert val == pytest.approx(obj(pa), rel=1e-12)
    num = _fd(obj, pa)
    for k in pa:
        np.testing.assert_allclose(g[k], num[k], rtol=1e-5, atol=1e-9)


def test_adam_first_step_is_lr_times_sign_and_matches_the_recursion():
    p = {"W0": np.array([[1.0, -2.0]])}
    g = {"W0": np.array([[0.5, -3.0]])}
    z = {"W0": np.zeros((1, 2))}
    p1, m, v = adam_step(p, g, z, z, 1, 0.1)
    np.testing.assert_allclose(p1["W0"], [[0.9, -1.9]], atol=1e-7)  # bias-corrected: lr·g/|g|
    # second step by hand (Kingma & Ba, Algorithm 1)
    g2 = {"W0": np.array([[1.0, 1.0]])}
    p2, _, _ = adam_step(p1, g2, m, v, 2, 0.1)
    m2 = 0.9 * m["W0"] + 0.1 * g2["W0"]
    v2 = 0.999 * v["W0"] + 0.001 * g2["W0"] ** 2
    want = p1["W0"] - 0.1 * (m2 / (1 - 0.9**2)) / (np.sqrt(v2 / (1 - 0.999**2)) + 1e-8)
    np.testing.assert_allclose(p2["W0"], want, rtol=1e-14)


def test_polyak_and_n_step_return():
    a, b = {"W": np.array([0.0, 10.0])}, {"W": np.array([1.0, 0.0])}
    np.testing.assert_allclose(polyak(a, b, 0.25)["W"], [0.25, 7.5])
    assert n_step_return([1.0, 2.0, 4.0], 0.5) == pytest.approx(1 + 0.5 * 2 + 0.25 * 4)


def test_replay_stores_n_step_returns_and_flushes_at_episode_end():
    cfg = ADHDPConfig(replay_size=100, n_step=3, alpha=0.5, learning_starts=1000, utility_scale=2.0)
    ag = ADHDPAgent(cfg, 1, 1)
    ag.reset(np.random.default_rng(0))
    xs = [np.array([float(i)]) for i in range(6)]
    for i in range(5):  # utilities 2, 4, 6, 8, 10 → scaled 1..5
        ag.learn(xs[i], np.array([0.1 * i]), 2.0 * (i + 1), xs[i + 1])
    b = ag.buffer
    assert b.size == 3  # transitions 0, 1, 2 have their 3 steps
    np.testing.assert_allclose(b.g[:3], [1 + 0.5 * 2 + 0.25 * 3, 2 + 0.5 * 3 + 0.25 * 4, 3 + 0.5 * 4 + 0.25 * 5])
    np.testing.assert_allclose(b.x1[:3, 0], [3, 4, 5])
    np.testing.assert_allclose(b.disc[:3], 0.125)
    ag.begin_episode()  # 3 and 4 get their 2- and 1-step returns, bootstrapped from x5
    assert b.size == 5
    np.testing.assert_allclose(b.g[3:5], [4 + 0.5 * 5, 5])
    np.testing.assert_allclose(b.disc[3:5], [0.25, 0.5])
    np.testing.assert_allclose(b.x1[3:5, 0], [5, 5])
    # a failure (terminal) bootstraps nothing
    ag.learn(xs[0], np.array([0.0]), 2.0, xs[1], terminal=True)
    assert b.size == 6 and b.disc[5] == 0.0 and b.g[5] == 1.0


def test_replay_buffer_round_trip_after_wrapping():
    b = ReplayBuffer(4, 2, 1)
    for i in range(7):
        b.push(np.array([i, -i]), np.array([0.5]), float(i), np.array([i + 1, 0]), 0.9)
    d = b.arrays()
    np.testing.assert_allclose(d["g"], [3, 4, 5, 6])  # oldest first
    c = ReplayBuffer(4, 2, 1)
    c.load(d)
    assert c.count == 7 and c.size == 4
    np.testing.assert_array_equal(c.g, b.g)
    np.testing.assert_array_equal(c.x, b.x)
    c.push(np.array([9, 9]), np.array([0.0]), 9.0, np.array([0, 0]), 0.0)
    b.push(np.array([9, 9]), np.array([0.0]), 9.0, np.array([0, 0]), 0.0)
    np.testing.assert_array_equal(c.g, b.g)


def test_replay_learning_reduces_the_td_error_on_a_fixed_problem():
    # a 1-state chain with constant utility 1: Q → 1/(1 − α) for every (x, u)
    cfg = ADHDPConfig(
        replay_size=500,
        batch_size=32,
        learning_starts=32,
        alpha=0.8,
        optimizer="adam",
        target_tau=0.05,
        critic_lr=Schedule(0.01, 0.01),
        actor_lr=Schedule(0.0, 0.0),
        critic_hidden=(8,),
    )
    ag = ADHDPAgent(cfg, 1, 1)
    rng = np.random.default_rng(3)
    ag.reset(rng)
    for _ in range(1500):
        x0, x1 = rng.uniform(-1, 1, 1), rng.uniform(-1, 1, 1)
        ag.learn(x0, rng.uniform(-0.9, 0.9, 1), 1.0, x1)
    assert not ag.diverged
    assert ag.q(np.array([0.3]), np.array([0.2])) == pytest.approx(5.0, rel=0.1)


@pytest.mark.parametrize(
    ("field", "value"),
    [("n_step", 3), ("target_tau", 0.01), ("optimizer", "adam")],
)
def test_replay_options_without_replay_are_refused(field, value):
    with pytest.raises(ConfigError, match=f"adhdp.{field}.*replay_size > 0"):
        ADHDPConfig(**{field: value})


def test_bad_replay_values_are_one_line_errors():
    for kw, pat in [
        ({"replay_size": -1}, "replay_size"),
        ({"replay_size": 10, "batch_size": 0}, "batch_size"),
        ({"replay_size": 10, "target_tau": 1.5}, "target_tau"),
        ({"replay_size": 10, "utility_scale": math.nan}, "utility_scale"),
        ({"replay_size": 10, "optimizer": "adamw"}, "optimizer"),
        ({"replay_size": 10, "critic_update": "paper"}, "critic_update"),
    ]:
        with pytest.raises(ConfigError, match=pat):
            ADHDPConfig(**kw)


def _obs(t, err, r=0.0, ref=1.0):
    return Observation(t, ref - err, r, 0.0, ref, 0.0, err, -r)


def test_settling_utility_counts_time_outside_the_band():
    c = make_controller("adhdp-rl", rudder=FAST)
    c.reset(np.random.default_rng(0))
    c.act(_obs(0.0, 1.0))  # a leg of step 1 rad starts: band ±0.02 rad
    assert c.utility(_obs(0.5, 0.5)) == pytest.approx(1.0 + 0.5 / math.pi)
    assert c.utility(_obs(1.0, 0.01)) == pytest.approx(0.01 / math.pi)
    assert c.utility(_obs(1.0, -0.03)) == pytest.approx(1.0 + 0.03 / math.pi)


def test_rate_action_maps_onto_the_reachable_rudder_range():
    from adpilot.control.adhdp_heading import rate_action_command

    lim, travel = 0.6, 0.06
    for sign in (-1.0, 1.0):
        # interior: δ moves by u·travel in turning-effort terms
        assert rate_action_command(0.5, 0.1, sign, travel, lim) == pytest.approx(0.1 + sign * 0.03)
        assert rate_action_command(0.0, 0.1, sign, travel, lim) == pytest.approx(0.1)
        # at a limit every u still has its own effect: +1 holds, −1 moves back a full travel
        at = sign * lim
        assert rate_action_command(1.0, at, sign, travel, lim) == pytest.approx(at)
        assert rate_action_command(-1.0, at, sign, travel, lim) == pytest.approx(at - sign * travel)
        us = np.linspace(-0.999, 0.999, 41)
        for d in (-lim, -0.58, 0.0, 0.59, lim):
            cmds = np.array([rate_action_command(u, d, sign, travel, lim) for u in us])
            assert np.all(np.abs(cmds) <= lim + 1e-15)
            assert np.all(np.abs(cmds - d) <= travel + 1e-15)
            assert np.all(np.diff(sign * cmds) > 0)  # strictly increasing effort: no dead zone


def test_rate_action_controller_commands_through_the_mapping():
    from adpilot.control.adhdp_heading import rate_action_command

    c = make_controller("adhdp-rl", rudder=FAST)
    c.reset(np.random.default_rng(0))
    ctx = c.context
    travel = ctx.max_rudder_rate_radps * ctx.control_period_s
    cmd = c.act(_obs(0.0, 0.4))
    assert cmd == rate_action_command(c._u_last, 0.0, ctx.rudder_sign, travel, ctx.max_rudder_rad)


def test_frozen_copy_neither_explores_nor_learns():
    from adpilot.control.registry import ADHDP_RL, controller_from_mapping

    table = {**ADHDP_RL, "learning": False, "type": "adhdp", "control_period_s": 0.5}
    c = controller_from_mapping(table, ShipModel(), FAST)
    c.reset(np.random.default_rng(0))
    before = {k: v.copy() for k, v in c.state_dict().items()}
    for k in range(20):
        c.act(_obs(0.5 * k, 0.3))
        assert c.learn(_obs(0.5 * k, 0.3), 0.0, 1.0, _obs(0.5 * k + 0.5, 0.3)) == {}
    a1 = c.act(_obs(20.0, 0.3))
    a2 = c.act(_obs(20.0, 0.3))
    assert a1 == a2
    for k, v in c.state_dict().items():
        np.testing.assert_array_equal(v, before[k])


# ---------------------------------------------------------------------------------------------
# training: determinism, resume, save/load of a fleet-trained controller
# ---------------------------------------------------------------------------------------------

SHORT = Curriculum(ships=("paper", "unstable"), legs=1, leg_s=150.0)


def _train(tmp_path, name, episodes, seed=0, resume=False):
    return train_controller(
        "adhdp-rl",
        None,
        ship=ShipModel(),
        rudder=FAST,
        episodes=episodes,
        seed=seed,
        out=tmp_path / name,
        curriculum=SHORT,
        dt=0.1,
        quiet=True,
        resume=resume,
    )


@pytest.mark.slow
def test_training_is_deterministic_for_a_seed_and_resumes_exactly(tmp_path):
    a, ha = _train(tmp_path, "a.npz", 4)
    b, hb = _train(tmp_path, "b.npz", 4)
    c, _ = _train(tmp_path, "c.npz", 4, seed=1)
    sa, sb, sc = a.state_dict(), b.state_dict(), c.state_dict()
    assert a.agent.updates > 0 and a.agent.buffer.size > 0
    for k in sa:
        np.testing.assert_array_equal(sa[k], sb[k])
    assert not np.array_equal(sa["agent.actor.W0"], sc["agent.actor.W0"])
    assert [h["ship"] for h in ha] == [h["ship"] for h in hb]
    # interrupted after 2 episodes, resumed to 4: the same controller, bit for bit
    _train(tmp_path, "d.npz", 2)
    d, hd = _train(tmp_path, "d.npz", 4, resume=True)
    sd = d.state_dict()
    assert len(hd) == 4
    for k in sa:
        np.testing.assert_array_equal(sa[k], sd[k], err_msg=k)


def test_fleet_trained_controller_loads_for_any_fleet_ship(tmp_path):
    ctrl, _ = _train(tmp_path, "f.npz", 2)
    meta, _ = read_meta(tmp_path / "f.npz")
    assert meta["ship"] == {} and meta["format_version"] == 3
    for name in ("paper", "mariner", "unstable"):
        c = load_controller(tmp_path / "f.npz", ship=ShipModel(FLEET[name]), rudder=FAST)
        for k, v in ctrl.state_dict().items():
            np.testing.assert_array_equal(c.state_dict()[k], v)
    with pytest.raises(ConfigError, match="rudder"):
        load_controller(tmp_path / "f.npz", rudder=RUDDER_PRESETS["solas"])


def test_curriculum_is_a_function_of_seed_and_episode():
    cur = Curriculum()
    assert cur.episode(3, 7) == cur.episode(3, 7)
    assert cur.episode(3, 7) != cur.episode(3, 8)
    ships = {cur.episode(0, k)[0] for k in range(60)}
    assert ships == set(ORIGINAL_FLEET)  # the nine: the scale fleet needs its own time scale
    for k in range(30):
        _, sc = cur.episode(1, k)
        prev = sc.initial_heading_rad
        for _, h in sc.setpoints:
            step = abs(math.degrees(h - prev))
            assert 5.0 - 1e-9 <= step <= 180.0 + 1e-9 or abs(step - 360) <= 180  # wrapped inside ±360°
            prev = h
    with pytest.raises(ConfigError, match="ship"):
        Curriculum(ships=("paper", "titanic"))
    with pytest.raises(ConfigError, match="step-range"):
        Curriculum(step_range_deg=(0.0, 10.0))


def test_log_uniform_curriculum_draws_as_many_small_steps_as_large_ones():
    def sizes(cur):
        out = []
        for k in range(400):
            _, sc = cur.episode(5, k)
            prev = sc.initial_heading_rad
            for _, h in sc.setpoints:
                d = abs(math.degrees(h - prev))
                out.append(min(d, abs(d - 360.0)))
                prev = h
        return np.array(out)

    log, lin = sizes(Curriculum()), sizes(Curriculum(log_uniform=False))
    # log-uniform on [5, 180]: P(< 10°) = ln 2 / ln 36 ≈ 0.19; uniform: 5/175 ≈ 0.03
    assert np.mean(log < 10.0) == pytest.approx(math.log(2) / math.log(36), abs=0.05)
    assert np.mean(lin < 10.0) == pytest.approx(5 / 175, abs=0.03)


def test_the_best_validation_checkpoint_is_kept(tmp_path):
    from adpilot.experiments.train import best_path

    scores = iter([3.0, 2.0, 2.5])

    def evaluate(ctrl):
        return {"score": 0.0, "validation": next(scores)}

    out = tmp_path / "v.npz"
    train_controller(
        "adhdp-rl",
        None,
        ship=ShipModel(),
        rudder=FAST,
        episodes=3,
        seed=0,
        out=out,
        curriculum=Curriculum(ships=("paper",), legs=1, leg_s=20.0),
        dt=0.1,
        quiet=True,
        evaluate=evaluate,
        eval_every=1,
    )
    best = read_meta(best_path(out))[0]["history"]
    assert len(best) == 2 and best[-1]["eval"]["validation"] == 2.0  # saved after episode 2, not 3
    assert len(read_meta(out)[0]["history"]) == 3
