import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
from gymnasium import spaces  # noqa: E402

import adpilot.envs  # noqa: E402,F401
from adpilot.control.adhdp import ADHDPConfig, Schedule  # noqa: E402
from adpilot.envs import train_on_env  # noqa: E402


@pytest.mark.parametrize("rudder", ["unlimited", "fast"])
def test_gymnasium_check_env(rudder):
    from gymnasium.utils.env_checker import check_env

    env = gym.make("adpilot/HeadingControl-v0", rudder=rudder)
    check_env(env.unwrapped, skip_render_check=True)


def test_sb3_check_env():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env

    check_env(gym.make("adpilot/HeadingControl-v0", rudder="fast").unwrapped, warn=True)


def test_env_matches_the_simulator():
    # a constant action in the env gives the same heading as simulate() with the same rudder and no noise
    from adpilot.control import ControlContext, Controller
    from adpilot.plant.actuator import rudder_preset
    from adpilot.plant.disturbance import DISTURBANCE_PRESETS
    from adpilot.sim.scenarios import SCENARIOS
    from adpilot.simulate import simulate

    class Const(Controller):
        def act(self, obs):
            return -0.3 * np.radians(35.0)

    env = gym.make("adpilot/HeadingControl-v0", rudder="fast", disturbance="none", dt=0.05).unwrapped
    env.reset(seed=0)
    for _ in range(100):
        obs, reward, _, trunc, info = env.step(np.array([-0.3], dtype=np.float32))
    r = simulate(
        Const(ControlContext(control_period_s=0.5, max_rudder_rad=rudder_preset("fast").max_angle_rad)),
        SCENARIOS["turn-90"],
        rudder=rudder_preset("fast"),
        disturbance=DISTURBANCE_PRESETS["none"],
        dt=0.05,
    )
    assert info["heading_rad"] == pytest.approx(r.heading[1000], rel=1e-6)  # the action is float32
    assert reward == pytest.approx(-((4 * obs[0] + 4 * obs[1]) ** 2), rel=1e-5)
    assert trunc  # 100 steps of 0.5 s = the 50 s scenario


class UnstableScalar(gym.Env):
    """x⁺ = 1.05 x + 0.2 a + noise, reward −x², failure (reward −100) when |x| > 2."""

    def __init__(self):
        self.observation_space = spaces.Box(-2.0, 2.0, (1,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.x = 0.0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = self.np_random.uniform(-1, 1)
        return np.array([self.x], np.float32), {}

    def step(self, a):
        self.x = 1.05 * self.x + 0.2 * float(a[0]) + 0.01 * self.np_random.standard_normal()
        failed = abs(self.x) > 2
        obs = np.array([np.clip(self.x, -2, 2)], np.float32)
        return obs, (-100.0 if failed else -(self.x**2)), failed, False, {}


def test_train_on_env_learns_another_environment():
    cfg = ADHDPConfig(
        actor_lr=Schedule(0.05, 0.01, 1000),
        critic_lr=Schedule(0.1, 0.01, 1000),
        exploration_std=Schedule(0.2, 0.0, 500.0),
    )
    learned = 0
    for seed in range(5):
        env = gym.wrappers.TimeLimit(UnstableScalar(), 100)
        st = train_on_env(env, cfg, n_trials=30, max_steps=100, seed=seed)
        first = np.mean([s.steps for s in st[:3]])
        last = st[-5:]
        # early trials fail quickly; once learned, the agent balances every trial to the time limit
        learned += first < 100 and all(s.steps == 100 and not s.terminated for s in last)
    assert learned >= 4


def test_train_on_env_is_deterministic_and_rejects_discrete():
    cfg = ADHDPConfig()
    a = train_on_env(gym.wrappers.TimeLimit(UnstableScalar(), 50), cfg, n_trials=3, max_steps=50, seed=1)
    b = train_on_env(gym.wrappers.TimeLimit(UnstableScalar(), 50), cfg, n_trials=3, max_steps=50, seed=1)
    assert a == b
    from adpilot.errors import ConfigError

    with pytest.raises(ConfigError, match="Box"):
        train_on_env(gym.make("CartPole-v1"), cfg, n_trials=1)


def test_v1_has_realistic_defaults_and_passes_the_checkers():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("adpilot/HeadingControl-v1")
    assert env.spec.max_episode_steps == 600
    u = env.unwrapped
    assert u.rudder.name == "fast" and u.obs_spec.layout == "normalised" and u.observation_space.shape == (4,)
    check_env(u, skip_render_check=True)


def test_v1_random_setpoints_are_seeded_and_cover_both_directions():
    env = gym.make("adpilot/HeadingControl-v1").unwrapped
    steps = []
    for s in range(20):
        env.reset(seed=s)
        sc = env.scenario
        steps.append(np.degrees(sc.setpoints[0][1] - sc.initial_heading_rad))
    env.reset(seed=3)
    again = np.degrees(env.scenario.setpoints[0][1] - env.scenario.initial_heading_rad)
    assert again == steps[3]
    mags = np.abs(np.array(steps)) % 360
    assert min(steps) < 0 < max(steps) and np.all((mags >= 5 - 1e-9) & (mags <= 180 + 1e-9))


def test_random_ships_are_drawn_per_episode():
    env = gym.make("adpilot/HeadingControl-v1", random_ships=True).unwrapped
    names = set()
    for s in range(12):
        _, info = env.reset(seed=s)
        names.add(info["ship"])
    assert len(names) >= 4


def _drive_pd(env, spec):
    """The PD policy of tests.helpers.policies through ``env`` on ``spec``'s scenario and seed: headings, last info."""
    from tests.helpers import policies

    env.scenario = spec.scenario
    obs, _ = env.reset(seed=spec.seed)
    headings = []
    done = False
    while not done:
        obs, _, _, done, info = env.step(np.array([policies.pd(obs)], dtype=np.float32))
        headings.append(info["heading_rad"])
    return headings, info


def test_env_and_simulate_see_the_same_noise_and_the_same_policy_acts_identically():
    # the same callable policy, driven through the env and through simulate() with the same seed
    from adpilot.sim import RunSpec, run

    scen = {"name": "t", "duration_s": 60.0, "setpoint": [{"t_s": 0.0, "heading_deg": 30.0}]}
    spec = RunSpec.create("callable:tests.helpers.policies:pd", scenario=scen, rudder="fast", dt_s=0.05, seed=11)
    res = run(spec, "python")
    env = gym.make(
        "adpilot/HeadingControl-v0", rudder="fast", observation="normalised", dt=0.05, control_period_s=0.5
    ).unwrapped
    headings, info = _drive_pd(env, spec)
    np.testing.assert_allclose(headings, res.states[10::10, 2], rtol=0, atol=1e-12)
    from adpilot.metrics import leg_metrics

    want = leg_metrics(res)[0]
    assert info["legs"][0]["settling_time_s"] == pytest.approx(want["settling_time_s"], nan_ok=True)
    assert info["legs"][0]["iae_rad_s"] == pytest.approx(want["iae_rad_s"], rel=1e-9)


@pytest.mark.parametrize("reward", ["eq28", "abs-error", "band"])
def test_reward_options(reward):
    env = gym.make("adpilot/HeadingControl-v1", reward=reward, disturbance="none").unwrapped
    env.reset(seed=0)
    _, r, *_ = env.step(np.array([0.0], dtype=np.float32))
    e = env._episode.observation().error
    if reward == "abs-error":
        assert r == pytest.approx(-abs(e) / np.pi)
    elif reward == "band":
        assert r == -1.0  # just after a course change of ≥ 5° the heading is outside the ±2 % band
    else:
        assert r <= 0.0


def test_bad_env_options_are_one_line_errors():
    from adpilot.errors import ConfigError

    for kw in (
        {"reward": "fun"},
        {"observation": "pixels"},
        {"legs": 0},
        {"step_range_deg": (0.0, 10.0)},
        {"ships": ("titanic",)},
    ):
        with pytest.raises(ConfigError):
            gym.make("adpilot/HeadingControl-v1", **kw)


@pytest.mark.parametrize("sea, hf", [("ss4", "observer"), ("ss5", "notch"), ("calm", "none")])
def test_env_runs_in_a_sea_state_and_matches_simulate(sea, hf):
    # the policy wrapper and the env see the same sea (and the same wave filter) for the same seed
    from adpilot.sim import RunSpec, run

    scen = {"name": "t", "duration_s": 60.0, "setpoint": [{"t_s": 0.0, "heading_deg": 30.0}]}
    spec = RunSpec.create(
        "callable:tests.helpers.policies:pd",
        scenario=scen,
        rudder="fast",
        dt_s=0.05,
        seed=3,
        disturbance=sea,
        heading_filter=hf,
    )
    res = run(spec, "python")
    env = gym.make(
        "adpilot/HeadingControl-v0",
        rudder="fast",
        observation="normalised",
        dt=0.05,
        control_period_s=0.5,
        disturbance=sea,
        heading_filter=hf,
    ).unwrapped
    headings, _ = _drive_pd(env, spec)
    np.testing.assert_allclose(headings, res.states[10::10, 2], rtol=0, atol=1e-12)
    with pytest.raises(Exception, match=r"simulation\.heading_filter"):
        gym.make("adpilot/HeadingControl-v0", heading_filter="kalman")
