"""Heading control as a Gymnasium environment: ``adpilot/HeadingControl-v0`` (the paper) and ``-v1`` (for RL).

- Observation: see :mod:`adpilot.control.observation`. ``observation="paper"`` (v0): ``[e, ė]``
  (float32, rad and rad/s); ``"normalised"`` (v1): ``[e/π, ė/0.02, δ/δ_max, ∫e dt/30]`` (+ ``v`` with
  ``include_sway``), clipped to ±5: the applied rudder makes the rate-limited task Markov, the
  integral lets a policy remove a steady offset.
- Action: normalised rudder a ∈ [−1, 1] (float32, shape (1,)); the command is δ_c = a · rudder_scale
  [rad] (the rudder's angle limit, or ``unlimited_rudder_scale_rad`` for the unlimited rudder), then
  the actuator applies its rate and angle limits. The sign convention is the plant's (paper: positive
  rudder turns to negative heading): the agent must learn it.
- Reward (``reward``): ``"eq28"`` −(4e + 4ė)², the paper's utility (default of v0; it barely notices
  a steady offset); ``"abs-error"`` −|e|/π per step (a steady offset costs in proportion); ``"band"``
  −1 per step while the heading is outside ±2 % of the present leg's step around the set-point, 0
  inside (the return is minus the time spent outside the band: the settling objective).
- Episodes: the scenario's duration (``truncated``); ``terminated`` is never set. With
  ``random_setpoints`` each episode starts at a random heading (±180°) and gets ``legs`` random course
  changes of ``step_range_deg`` (both directions), one per ``duration_s / legs``; with
  ``random_ships`` the ship is drawn from :data:`adpilot.plant.ship.fleet.ORIGINAL_FLEET` (or ``ships``) per episode.
  Both are drawn from the env's ``np_random``.
- Noise: ``reset(seed=s)`` draws the episode's noise exactly as ``simulate(..., seed=s)`` does (the
  first generator of ``SeedSequence(s)``), so an agent and a controller can be compared on the same
  disturbance; without a seed the episode seed is drawn from ``np_random``.
- ``info``: ``t``, ``heading_rad``, ``rudder_rad``, ``setpoint_rad``, ``error_rad``, ``ship``; at the
  end of an episode also ``legs`` (the per-leg metrics of :func:`adpilot.metrics.leg_metrics`).

The environment steps the simulator's own :class:`~adpilot.sim.episode.Episode` (the reference
engine's plant, actuator, set-point schedule and noise): there is no second simulator.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..control.base import rudder_scale, utility_eq28
from ..control.observation import ObservationSpec, observation_vector
from ..errors import ConfigError
from ..plant.actuator import rudder_preset
from ..plant.sea import disturbance_preset
from ..plant.ship.fleet import ORIGINAL_FLEET, fleet_ship
from ..plant.ship.nonlinear import NONLINEAR_HULLS, plant_by_name
from ..sim.episode import Episode, build_result
from ..sim.plant import MAX_SEED, check_run_size, spawn_generators
from ..sim.scenarios import Scenario, get_scenario, random_scenario

__all__ = ["REWARDS", "HeadingControlEnv"]

REWARDS = ("eq28", "abs-error", "band")
#: the ±band of the "band" reward (fraction of the leg's step)
BAND = 0.02


class HeadingControlEnv(gym.Env):
    """Heading control of a ship (see module docstring).

    Parameters
    ----------
    scenario : str
        Scenario name or TOML path (default ``turn-90``); ignored with ``random_setpoints``.
    rudder : str
        ``unlimited``, ``fast`` or ``solas``.
    particulars : str or None
        A fleet ship name or a TOML file; the paper's Table 1 by default.
    disturbance : str
        Disturbance preset: ``default`` or ``none`` (the eq-27 white noise), or a sea state
        (``calm``, ``ss3``–``ss6``: docs/sea.md).
    heading_filter : {"none", "notch", "observer"}
        The wave filter between the compass and the agent (:mod:`adpilot.control.heading_filter`).
    dt : float
        Integration step [s].
    control_period_s : float
        Time per environment step [s] (a multiple of ``dt``).
    unlimited_rudder_scale_rad : float
        |δ| for |a| = 1 with the unlimited rudder [rad].
    observation : {"paper", "normalised"}
    include_integral, include_sway : bool
        Extra entries of the normalised observation.
    reward : {"eq28", "abs-error", "band"}
    random_setpoints : bool
        Draw the start heading and the course changes per episode.
    legs : int
        Course changes per episode (with ``random_setpoints``).
    step_range_deg : (float, float)
        Range of |course change| [deg].
    duration_s : float
        Episode length with ``random_setpoints`` [s].
    random_ships : bool
        Draw the ship from ``ships`` per episode.
    ships : tuple of str, optional
        Fleet names to draw from (default: the nine of :data:`ORIGINAL_FLEET`).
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
        observation: str = "paper",
        include_integral: bool = True,
        include_sway: bool = False,
        reward: str = "eq28",
        random_setpoints: bool = False,
        legs: int = 1,
        step_range_deg: tuple[float, float] = (5.0, 180.0),
        duration_s: float = 300.0,
        random_ships: bool = False,
        ships: tuple[str, ...] | None = None,
        heading_filter: str = "none",
    ) -> None:
        self.ship = plant_by_name(particulars)
        self.ship_name = particulars or "paper"
        self.rudder = rudder_preset(rudder)
        self.noise = disturbance_preset(disturbance)
        from ..sim.episode import check_heading_filter

        self.heading_filter = check_heading_filter(heading_filter)
        if reward not in REWARDS:
            raise ConfigError("reward", reward, f"must be one of {list(REWARDS)}")
        self.reward_kind = reward
        self.obs_spec = ObservationSpec(observation, include_integral, include_sway)
        self.random_setpoints = bool(random_setpoints)
        if not (isinstance(legs, int) and 1 <= legs <= 100):
            raise ConfigError("legs", legs, "must be an integer in [1, 100]")
        lo, hi = (float(x) for x in step_range_deg)
        if not (0.0 < lo <= hi <= 360.0):
            raise ConfigError("step_range_deg", list(step_range_deg), "must satisfy 0 < LOW <= HIGH <= 360")
        self.legs, self.step_range_deg, self.duration_s = legs, (lo, hi), float(duration_s)
        self.random_ships = bool(random_ships)
        self.ships = tuple(ships) if ships else ORIGINAL_FLEET
        for s in self.ships:
            if s not in NONLINEAR_HULLS:
                fleet_ship(s)
        self.scenario = (
            self._random_scenario(np.random.default_rng(0)) if self.random_setpoints else get_scenario(scenario)
        )
        n = check_run_size(self.scenario, dt, control_period_s)
        self.dt = float(dt)
        self.control_period_s = float(control_period_s)
        self.substeps = round(control_period_s / dt)
        self.unlimited_scale = float(unlimited_rudder_scale_rad)
        self.scale = rudder_scale(self.rudder.max_angle_rad, self.unlimited_scale)
        self.n_steps = -(-n // self.substeps)
        low, high = self.obs_spec.bounds()
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self._episode: Episode | None = None

    # -- episode construction --------------------------------------------------------------------
    def _random_scenario(self, rng: np.random.Generator) -> Scenario:
        return random_scenario(rng, self.step_range_deg, self.legs, self.duration_s)

    def _obs(self) -> np.ndarray:
        o = self._episode.observation()
        return observation_vector(
            self.obs_spec, o.error, o.error_rate, self._episode.applied, self._integral, o.sway, self.scale
        )

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):  # noqa: D102
        super().reset(seed=seed)
        if self.random_ships:
            self.ship_name = self.ships[int(self.np_random.integers(len(self.ships)))]
            self.ship = plant_by_name(self.ship_name)
        if self.random_setpoints:
            self.scenario = self._random_scenario(self.np_random)
        ep_seed = seed if seed is not None else int(self.np_random.integers(0, MAX_SEED))
        rng_noise, _ = spawn_generators(ep_seed, 2)  # the same split as simulate(seed=ep_seed)
        integrator = "zoh" if self.ship.kind == "linear" else "rk4"
        self._episode = Episode(
            self.ship,
            self.scenario,
            self.rudder,
            self.noise,
            self.dt,
            self.control_period_s,
            integrator,
            rng_noise,
            self.heading_filter,
        )
        self._integral = 0.0
        self._leg_step = self._step_of_leg(0)
        return self._obs(), self._info()

    def _step_of_leg(self, k: int) -> float:
        """|step| of the leg the sample k belongs to [rad]."""
        t = k * self.dt
        prev = self.scenario.initial_heading_rad
        step = 0.0
        for t0, _, target in self.scenario.legs:
            if t0 > t + 1e-12:
                break
            step = abs(target - prev)
            prev = target
        return step

    def _info(self) -> dict[str, Any]:
        ep = self._episode
        k = ep.k
        o = ep.observation()
        return {
            "t": ep.t,
            "heading_rad": float(ep.psi[k]),
            "rudder_rad": ep.applied,
            "setpoint_rad": float(o.reference),
            "error_rad": float(o.error),
            "ship": self.ship_name,
        }

    def step(self, action):  # noqa: D102
        if self._episode is None:
            raise RuntimeError("call reset() before step()")
        a = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], -1.0, 1.0))
        ep = self._episode
        e_before = ep.observation().error
        ep.advance(a * self.scale)
        self._integral += e_before * self.control_period_s
        o = ep.observation()
        if self.reward_kind == "eq28":
            reward = -utility_eq28(o.error, o.error_rate)
        elif self.reward_kind == "abs-error":
            reward = -abs(o.error) / math.pi
        else:
            self._leg_step = self._step_of_leg(ep.k)
            reward = -1.0 if abs(o.error) > BAND * max(self._leg_step, 1e-9) else 0.0
        truncated = ep.done
        info = self._info()
        if truncated:
            from ..metrics import leg_metrics

            X, ref, cmd, app = ep.arrays(ep.n)
            dims = ep.plant.particulars
            res = build_result(
                X, ref, cmd, app, ep.dt, self.scenario, 0, {}, {}, [], "python", hull=(dims.length_m, dims.speed_mps)
            )
            info["legs"] = [{k: v for k, v in leg.items() if k != "reasons"} for leg in leg_metrics(res)]
        return self._obs(), float(reward), False, truncated, info
