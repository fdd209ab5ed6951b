"""``adpilot/HeadingControl-v0``: the paper's heading-control task as a Gymnasium environment.

- Observation: ``[e, ė]`` (float32; e = wrap(rin − ψ) ∈ [−π, π] [rad], ė = −r clipped to ±2 rad/s),
  as the paper's controllers see it (Section 3).
- Action: normalised rudder a ∈ [−1, 1] (float32, shape (1,)); the rudder command is
  δ_c = a · rudder_scale [rad] (the rudder's angle limit, or ``unlimited_rudder_scale_rad`` for the
  unlimited rudder), then the actuator applies rate/angle limits. The sign convention is the
  plant's (paper: positive rudder turns to negative heading): the agent must learn it.
- Reward: −γ with γ = (4e + 4ė)² the paper's utility (eq 28), at each control step.
- Episode: the scenario's duration (``truncated``); ``terminated`` is never set (no failure state).

The environment steps the simulator's own :class:`~adpilot.sim.episode.Episode` (the reference
engine's plant, actuator, set-point schedule and noise): there is no second simulator. The noise
of each episode is drawn at ``reset`` from the environment's ``np_random``.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..actuator import rudder_preset
from ..control.base import rudder_scale, utility_eq28
from ..disturbance import disturbance_preset
from ..scenarios import get_scenario
from ..ship import ShipModel, load_particulars
from ..sim.episode import Episode
from ..sim.plant import check_run_size

__all__ = ["HeadingControlEnv"]

#: |ė| bound of the observation space [rad/s] (observations are clipped to it).
OBS_RATE_LIMIT = 2.0


class HeadingControlEnv(gym.Env):
    """Heading control of the paper's ship (see module docstring).

    Parameters
    ----------
    scenario : str
        Scenario name or TOML path (default ``turn-90``).
    rudder : str
        ``unlimited``, ``fast`` or ``solas``.
    particulars : str or None
        TOML file with the ship; the paper's Table 1 by default.
    disturbance : str
        Disturbance preset (``default`` or ``none``).
    dt : float
        Integration step [s].
    control_period_s : float
        Time per environment step [s] (a multiple of ``dt``).
    unlimited_rudder_scale_rad : float
        |δ| for |a| = 1 with the unlimited rudder [rad].
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(
        self,
        scenario: str = "turn-90",
        rudder: str = "unlimited",
        particulars: str | None = None,
        disturbance: str = "default",
        dt: float = 0.05,
        control_period_s: float = 0.5,
        unlimited_rudder_scale_rad: float = 10.0,
    ) -> None:
        self.ship = ShipModel(load_particulars(particulars)) if particulars else ShipModel()
        self.scenario = get_scenario(scenario)
        self.rudder = rudder_preset(rudder)
        self.noise = disturbance_preset(disturbance)
        n = check_run_size(self.scenario, dt, control_period_s)
        self.dt = float(dt)
        self.control_period_s = float(control_period_s)
        self.substeps = round(control_period_s / dt)
        self.scale = rudder_scale(self.rudder.max_angle_rad, unlimited_rudder_scale_rad)
        self.n_steps = -(-n // self.substeps)
        self.observation_space = spaces.Box(
            np.array([-math.pi, -OBS_RATE_LIMIT], dtype=np.float32),
            np.array([math.pi, OBS_RATE_LIMIT], dtype=np.float32),
            dtype=np.float32,
        )
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self._episode: Episode | None = None

    def _obs(self) -> np.ndarray:
        o = self._episode.observation()
        edot = min(max(o.error_rate, -OBS_RATE_LIMIT), OBS_RATE_LIMIT)
        return np.clip(
            np.array([o.error, edot], dtype=np.float32), self.observation_space.low, self.observation_space.high
        )

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):  # noqa: D102
        super().reset(seed=seed)
        # the same episode machinery as the simulator; the noise of the whole episode comes from np_random
        self._episode = Episode(
            self.ship,
            self.scenario,
            self.rudder,
            self.noise,
            self.dt,
            self.control_period_s,
            "zoh",
            self.np_random,
        )
        return self._obs(), {"t": 0.0}

    def step(self, action):  # noqa: D102
        if self._episode is None:
            raise RuntimeError("call reset() before step()")
        a = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], -1.0, 1.0))
        ep = self._episode
        ep.advance(a * self.scale)
        obs = self._obs()
        reward = -utility_eq28(float(obs[0]), float(obs[1]))
        truncated = ep.done
        k = ep.k
        info = {"t": ep.t, "heading_rad": float(ep.psi[k]), "rudder_rad": ep.applied}
        return obs, float(reward), False, truncated, info
