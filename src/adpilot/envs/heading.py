"""``adpilot/HeadingControl-v0``: the paper's heading-control task as a Gymnasium environment.

- Observation: ``[e, ė]`` (float32; e = wrap(rin − ψ) ∈ [−π, π] [rad], ė = −r clipped to ±2 rad/s),
  as the paper's controllers see it (Section 3).
- Action: normalised rudder a ∈ [−1, 1] (float32, shape (1,)); the rudder command is
  δ_c = a · rudder_scale [rad] (the rudder's angle limit, or ``unlimited_rudder_scale_rad`` for the
  unlimited rudder), then the actuator applies rate/angle limits. The sign convention is the
  plant's (paper: positive rudder turns to negative heading): the agent must learn it.
- Reward: −γ with γ = (4e + 4ė)² the paper's utility (eq 28), at each control step.
- Episode: the scenario's duration (``truncated``); ``terminated`` is never set (no failure state).

The plant is stepped with the same exact ZOH matrices and actuator function as
:func:`adpilot.simulate.simulate`; noise comes from the environment's ``np_random``.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..actuator import actuator_step, rudder_preset
from ..control.base import utility_eq28, wrap_angle
from ..disturbance import disturbance_preset
from ..errors import ConfigError
from ..integrate import zoh_discretise
from ..scenarios import get_scenario
from ..ship import ShipModel, load_particulars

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
        m = round(control_period_s / dt)
        if m < 1 or abs(m * dt - control_period_s) > 1e-9:
            raise ConfigError("control_period_s", control_period_s, f"must be a positive multiple of dt = {dt:g}")
        self.dt = float(dt)
        self.substeps = int(m)
        self.control_period_s = float(control_period_s)
        self.scale = unlimited_rudder_scale_rad if math.isinf(self.rudder.max_angle_rad) else self.rudder.max_angle_rad
        Phi, G = zoh_discretise(self.ship.A, np.column_stack([self.ship.B, np.eye(3)]), self.dt)
        self._Phi, self._Gb, self._Ge = Phi, G[:, 0], G[:, 1:]
        self.n_steps = round(self.scenario.duration_s / self.control_period_s)
        self.observation_space = spaces.Box(
            np.array([-math.pi, -OBS_RATE_LIMIT], dtype=np.float32),
            np.array([math.pi, OBS_RATE_LIMIT], dtype=np.float32),
            dtype=np.float32,
        )
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self._x = np.zeros(3)
        self._delta = 0.0
        self._k = 0

    def _reference(self, t: float) -> float:
        ref = self.scenario.setpoints[0][1]
        for ts, h in self.scenario.setpoints:
            if t + 1e-9 >= ts:
                ref = h
        return ref

    def _obs(self) -> np.ndarray:
        t = self._k * self.control_period_s
        e = wrap_angle(self._reference(t) - self._x[2])
        edot = min(max(-self._x[1], -OBS_RATE_LIMIT), OBS_RATE_LIMIT)
        return np.clip(np.array([e, edot], dtype=np.float32), self.observation_space.low, self.observation_space.high)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):  # noqa: D102
        super().reset(seed=seed)
        self._x = np.array([0.0, 0.0, self.scenario.initial_heading_rad])
        self._delta = 0.0
        self._k = 0
        return self._obs(), {"t": 0.0}

    def step(self, action):  # noqa: D102
        a = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], -1.0, 1.0))
        cmd = a * self.scale
        r = self.rudder
        w = self.noise.sample(self.np_random, self.substeps, self.dt)
        x = self._x
        for j in range(self.substeps):
            self._delta = (
                cmd
                if r.unlimited
                else actuator_step(
                    self._delta, cmd, self.dt, r.max_angle_rad, r.max_rate_radps, r.servo_time_constant_s
                )
            )
            x = self._Phi @ x + self._Gb * self._delta + self._Ge @ w[j]
        self._x = x
        self._k += 1
        obs = self._obs()
        reward = -utility_eq28(float(obs[0]), float(obs[1]))
        truncated = self._k >= self.n_steps
        info = {"t": self._k * self.control_period_s, "heading_rad": float(x[2]), "rudder_rad": self._delta}
        return obs, float(reward), False, truncated, info
