"""The batched environment: pinned to the reference engine and the actuator; its distribution covers the fleet."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adpilot.control.learned import START, LearnedConfig, LearnedController
from adpilot.control.registry import make_controller
from adpilot.errors import ConfigError
from adpilot.metrics import step_info
from adpilot.plant.actuator import RUDDER_PRESETS, actuator_step
from adpilot.plant.disturbance import DISTURBANCE_PRESETS
from adpilot.plant.ship.fleet import FLEET, HELD_OUT
from adpilot.plant.ship.model import ShipModel
from adpilot.sim.batched import (
    HullDistribution,
    actuator_steps,
    batch_of,
    load_distribution,
    rollout,
    sample_batch,
)
from adpilot.sim.reference import simulate
from adpilot.sim.scenarios import Scenario


def test_actuator_steps_is_actuator_step_elementwise():
    rng = np.random.default_rng(0)
    a, c = rng.uniform(-1, 1, 500), rng.uniform(-2, 2, 500)
    dt, amax, rate = rng.uniform(0.01, 0.5, 500), rng.uniform(0.1, 0.7, 500), rng.uniform(0.01, 1, 500)
    got = actuator_steps(a, c, dt, amax, rate)
    want = [actuator_step(a[i], c[i], dt[i], amax[i], rate[i], 0.0) for i in range(500)]
    assert np.allclose(got, want, rtol=0, atol=1e-15)


@pytest.mark.parametrize(("name", "rudder_name"), [("paper", "fast"), ("unstable", "fast"), ("usv-6", "small-craft")])
def test_rollout_equals_the_reference_engine(name, rudder_name):
    """The same hull, rudder, course changes and policy: the batched heading is the reference engine's."""
    model = ShipModel(FLEET[name])
    rudder = RUDDER_PRESETS[rudder_name]
    tau = model.particulars.length_m / model.particulars.speed_mps
    h = 0.0125 * tau
    lp = 400
    steps = [30.0, -60.0]
    batch = batch_of([model], [rudder], [steps], lp, [h])
    params = np.array([START])
    out = rollout(params, batch, trace=True)
    # START's coefficients (not the shipped ones): the pin does not depend on training
    ctx = make_controller("learned", ship=model, rudder=rudder, control_period_s=h).inner.context  # the policy alone
    ctrl = LearnedController(LearnedConfig(params=START), ctx, tau)
    sc = Scenario("two", ((0.0, math.radians(30.0)), (lp * h, math.radians(-30.0))), 2 * lp * h)
    res = simulate(ctrl, sc, ship=model, rudder=rudder, disturbance=DISTURBANCE_PRESETS["none"], dt=h / 5, seed=0)
    assert res.heading.size == out["heading"].shape[2]
    assert np.max(np.abs(res.heading - out["heading"][0, 0])) < 1e-9
    assert np.max(np.abs(res.rudder[:-1] - out["rudder"][0, 0])) < 1e-9
    # the first leg's settling time is the metrics module's
    n = lp * 5
    info = step_info(res.t[: n + 1], res.heading[: n + 1], final_value=math.radians(30.0), initial_value=0.0)
    assert bool(out["settled"][0, 0, 0]) == math.isfinite(info.settling_time)
    if math.isfinite(info.settling_time):  # sampled vs interpolated
        assert out["settling"][0, 0, 0] * tau == pytest.approx(info.settling_time, abs=h / 5)


def test_the_distribution_is_wider_than_the_fleet():
    """Every linear benchmark hull's ratios, rudder swing (in its benchmark rudder) lie inside the ranges."""
    from adpilot.experiments.cells import bench_ship

    d = HullDistribution()
    for name, p in FLEET.items():
        L = p.length_m
        tau = L / p.speed_mps
        rud = RUDDER_PRESETS[bench_ship(name).rudder]
        vals = {
            "length_m": L,
            "froude": p.speed_mps / math.sqrt(9.81 * L),
            "beam_ratio": p.beam_m / L,
            "draught_ratio": p.draught_m / p.beam_m,
            "block_coefficient": p.block_coefficient,
            "rudder_ratio": p.rudder_area_m2 / (L * p.draught_m),
            "xg_ratio": p.xg_m / L,
            "swing_ratio": 2 * rud.max_angle_rad / rud.max_rate_radps / tau,
        }
        for k, v in vals.items():
            lo, hi = getattr(d, k)
            assert lo <= v <= hi, (name, k, v)
    assert not set(HELD_OUT) & set(FLEET)


def _ratios(p):
    return np.array([p.beam_m / p.length_m, p.draught_m / p.beam_m, p.block_coefficient, p.xg_m / p.length_m])


@pytest.mark.slow
def test_no_training_or_validation_episode_is_a_held_out_hull():
    """Every hull the shipped policy's training drew (each generation's batch and the validation
    episodes, re-drawn from its seeds) differs from every held-out hull: in length by > 5 % or in a
    shape ratio (B/L, T/B, Cb, x_G/L) by > 2 % of the ratio's range."""
    import json
    import re
    from importlib import resources

    from adpilot.experiments.policy_search import SearchConfig, generation_draws, validation_batch

    data = json.loads(resources.files("adpilot.control").joinpath("presets", "learned.json").read_text())
    cfg = SearchConfig(**data["trained"]["config"])
    dist = HullDistribution.from_mapping(data["trained"]["distribution"])
    names = list(validation_batch(cfg, dist).names)
    for g in range(cfg.generations):  # the trainer's own batches (policy_search.train_policy)
        names += generation_draws(cfg, dist, g, len(START))[1].names
    assert len(names) == cfg.validation_episodes + cfg.generations * cfg.episodes
    pat = r"L=([\d.]+) m, B/L=([\d.]+), T/B=([\d.]+), Cb=([\d.]+), xg/L=([+-][\d.]+)"
    drawn = np.array([[float(x) for x in re.match(pat, n).groups()] for n in names])
    span = np.array(
        [np.ptp(getattr(dist, k)) for k in ("beam_ratio", "draught_ratio", "block_coefficient", "xg_ratio")]
    )
    for name, p in HELD_OUT.items():
        near_l = np.abs(drawn[:, 0] / p.length_m - 1.0) <= 0.05
        near_shape = np.all(np.abs(drawn[:, 1:] - _ratios(p)) <= 0.02 * span, axis=1)
        assert not np.any(near_l & near_shape), (name, [names[i] for i in np.flatnonzero(near_l & near_shape)])


def test_sampling_is_deterministic_and_the_seed_matters():
    a = sample_batch(np.random.SeedSequence(5), 4, HullDistribution(), 1, 2.0)
    b = sample_batch(np.random.SeedSequence(5), 4, HullDistribution(), 1, 2.0)
    c = sample_batch(np.random.SeedSequence(6), 4, HullDistribution(), 1, 2.0)
    assert np.array_equal(a.phi, b.phi) and np.array_equal(a.xi, b.xi) and a.names == b.names
    assert not np.array_equal(a.phi, c.phi)
    ra, rb = rollout(np.array([START]), a), rollout(np.array([START]), b)
    assert np.array_equal(ra["score"], rb["score"])


@pytest.mark.parametrize(
    ("text", "word"),
    [
        ("[distribution]\nfroude = [0.3, 0.1]\n", "low must be <= high"),
        ("[distribution]\nlength_m = [1.0, 100.0]\n", "must lie within"),
        ("[distribution]\nlenght_m = [5.0, 100.0]\n", "unknown key"),
        ("[distribution]\nbias = 0.1\n", "[low, high] pair"),
        ("[distribution]\nstep_deg = [5, nan]\n", "finite"),
        ("nothing = 1\n", "distribution"),
    ],
)
def test_bad_distribution_files(tmp_path, text, word):
    f = tmp_path / "d.toml"
    f.write_text(text)
    with pytest.raises(ConfigError) as ei:
        load_distribution(f)
    assert word in str(ei.value) and "\n" not in str(ei.value)


def test_distribution_file_round_trip(tmp_path):
    import json

    d = HullDistribution(length_m=(10.0, 50.0), name="small")
    f = tmp_path / "d.json"
    f.write_text(json.dumps({"distribution": d.to_dict()}))
    assert load_distribution(f) == d


def test_the_gymnasium_task_is_the_batched_one():
    """adpilot/RandomHulls-v0 stepped with the learned law gives the batched rollout's settling and overshoot."""
    pytest.importorskip("gymnasium")
    from adpilot.control.learned import physical_estimate, policy_effort
    from adpilot.envs.random_hulls import RandomHullsEnv

    batch = sample_batch(np.random.SeedSequence(11), 3, HullDistribution(), 1, 6.0)
    out = rollout(np.array([START]), batch)
    env = RandomHullsEnv(episodes=batch)
    p = np.array(START)
    for j in range(3):
        obs, _ = env.reset(seed=j)
        done = trunc = False
        while not (done or trunc):
            a, b, c = physical_estimate(env.theta, np.float64(env.tau))
            step = max(abs(env.step_rad), math.radians(1.0))
            trev = 2 * env.amax / env.rate
            e = obs[0] * step
            u = policy_effort(np.float64(e), np.float64(env.x[1]), np.float64(env.u_now), a, b, c,
                              np.float64(env.tau), np.float64(trev), p, np.float64(step))  # fmt: skip
            obs, _, done, trunc, _ = env.step([float(u)])
        s, o, ok = env.score()
        assert ok == bool(out["settled"][0, j, 0])
        assert s == pytest.approx(out["settling"][0, j, 0], rel=1e-9)
        assert o == pytest.approx(out["overshoot"][0, j, 0], rel=1e-6, abs=1e-9)
