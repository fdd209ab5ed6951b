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
    from adpilot.actuator import rudder_preset
    from adpilot.control import ControlContext, Controller
    from adpilot.disturbance import DISTURBANCE_PRESETS
    from adpilot.scenarios import SCENARIOS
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
