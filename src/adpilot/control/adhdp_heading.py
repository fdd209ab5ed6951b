"""The ADHDP heading controller (paper Sections 3, 5): the agent of :mod:`.adhdp` on the ship.

Inputs per Section 3: the actor sees x = [e, ė] (scaled by ``input_scale``), the critic
[e, ė, u]; e = wrap(rin − ψ) ∈ (−π, π], ė = ṙin − r. The utility is eq (28),
γ = (4e + 4ė)² in radians. The actor's output u ∈ (−1, 1) becomes the rudder command
δ = rudder_sign · rudder_scale · u, with ``rudder_scale`` = the rudder's angle limit for a
limited rudder, or ``unlimited_rudder_scale_rad`` for the paper's unlimited one.

Named deviations from the paper, with their defaults (``adhdp``, the working variant / ``adhdp-paper``,
the literal one):

- ``input_scale`` = (π/2 rad, 0.05 rad/s) / (1, 1): inputs of order one for the sigmoids;
- ``warm_start`` = "pd" / "none": fit the actor, before learning, to the saturated PD law
  u = clip((k_e·e + k_ė·ė)/rudder_scale, ±0.9) (a prior on the control direction; from random
  weights the actor picks the right turn direction only by chance);
- the agent's options (critic form, biases, schedules, replay, …) in :class:`~.adhdp.ADHDPConfig`.

Options for learning the task from random weights (defaults = the paper's form):

- ``observation`` = "paper" ([e, ė]) / "markov": the normalised vector of
  :mod:`adpilot.control.observation` ``[e/π, ė/0.02, δ/δ_max, ∫e dt/30]`` (the applied rudder makes
  the rate-limited loop Markov; the integral, ``include_integral``, lets the actor remove an offset).
  The critic then sees the *commanded* actor output (with its exploration noise), not the applied
  rudder divided by the scale.
- ``utility`` = "eq28" (γ = (4e + 4ė)², the paper) / "abs-error" (γ = |e|/π) / "settling"
  (γ = 1 while |e| is outside ±``settling_band`` of the present leg's step, plus |e|/π: the
  discounted return counts the time spent outside the settling band, the benchmark's objective).
- ``action`` = "angle" (u·δ_scale is the rudder command, the paper) / "rate": u is the rudder *rate*,
  δ_c = δ + u·δ̇_max·T, with u mapped onto the range reachable within the angle limits
  (:func:`rate_action_command`). A rate-limited rudder makes an angle command's size irrelevant
  beyond one period's travel, so Q hardly depends on it and the actor chatters between ±1; with the
  rate as action every u has its own effect. Needs a rate-limited rudder and "markov".
- ``learning`` = true / false: false is the frozen copy (acts with the weights it has, never
  explores or learns).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import config_from_mapping, config_to_dict
from ..errors import ConfigError, check_finite_positive, check_int, check_nonnegative
from .adhdp import ADHDPAgent, ADHDPConfig
from .base import ControlContext, Controller, Observation, require_rng, rudder_scale, utility_eq28
from .observation import ObservationSpec, observation_vector

__all__ = ["ADHDPController", "ADHDPHeadingConfig"]

WARM_STARTS = ("none", "pd")
OBSERVATIONS = ("paper", "markov")
UTILITIES = ("eq28", "abs-error", "settling")
ACTIONS = ("angle", "rate")


@dataclass(frozen=True)
class ADHDPHeadingConfig:
    """Options of the ADHDP heading controller (see module docstring).

    Parameters
    ----------
    agent : ADHDPConfig
        The learning agent.
    input_scale : tuple of float
        (e_scale rad, ė_scale rad/s): the networks see [e/e_scale, ė/ė_scale].
    unlimited_rudder_scale_rad : float
        |δ| for u = ±1 when the rudder is unlimited (paper mode) [rad].
    warm_start : {"none", "pd"}
        Prior for the actor.
    warm_start_gains : tuple of float
        (k_e, k_ė) of the PD law [rad/rad, rad/(rad/s)] for an unlimited rudder: (k1, k2)/|b21| of
        the adaptive controller's default gains, i.e. its response without adaptation.
    warm_start_gains_limited : tuple of float
        The same for a limited rudder (those of ``pid-fast``).
    warm_start_samples : int
        Number of random states the warm start is fitted on, in [8, 100000] (the first 8 anchor u(0) = 0).
    observation : {"paper", "markov"}
        What the networks see (module docstring); ``input_scale`` applies to "paper" only.
    include_integral : bool
        The "markov" observation includes ∫e dt.
    sqrt_error : bool
        The "markov" observation also includes sign(e)·√(|e|/π): resolution near the set-point (the
        time-optimal switching curve of a double integrator is a square root of the error).
    relative_error : bool
        The "markov" observation also includes e / |step of the present leg| (clipped to ±2): every
        leg's settling band at the same place, ±``settling_band``.
    utility : {"eq28", "abs-error", "settling"}
        The utility the critic learns (module docstring).
    settling_band : float
        Half-width of the "settling" utility's band, as a fraction of the leg's step (the benchmark's 0.02).
    action : {"angle", "rate"}
        What the actor's output commands (module docstring).
    learning : bool
        False: the frozen copy (no exploration, no learning).
    name : str
    """

    agent: ADHDPConfig = field(default_factory=ADHDPConfig)
    input_scale: tuple[float, float] = (math.pi / 2, 0.05)
    unlimited_rudder_scale_rad: float = 10.0
    warm_start: str = "pd"
    warm_start_gains: tuple[float, float] = (21.6, 140.0)
    warm_start_gains_limited: tuple[float, float] = (2.0, 40.0)
    warm_start_samples: int = 256
    observation: str = "paper"
    include_integral: bool = True
    sqrt_error: bool = False
    relative_error: bool = False
    utility: str = "eq28"
    settling_band: float = 0.02
    action: str = "angle"
    learning: bool = True
    name: str = "adhdp"

    def __post_init__(self) -> None:
        if len(self.input_scale) != 2:
            raise ConfigError("controller.input_scale", self.input_scale, "must be [e_scale, edot_scale]")
        for i, v in enumerate(self.input_scale):
            check_finite_positive(f"controller.input_scale[{i}]", v)
        check_finite_positive("controller.unlimited_rudder_scale_rad", self.unlimited_rudder_scale_rad)
        if self.warm_start not in WARM_STARTS:
            raise ConfigError("controller.warm_start", self.warm_start, f"must be one of {list(WARM_STARTS)}")
        for name in ("warm_start_gains", "warm_start_gains_limited"):
            gains = getattr(self, name)
            if len(gains) != 2:
                raise ConfigError(f"controller.{name}", gains, "must be [k_e, k_edot]")
            for i, v in enumerate(gains):
                check_nonnegative(f"controller.{name}[{i}]", v)
        check_int("controller.warm_start_samples", self.warm_start_samples, 8, 100_000)
        if self.observation not in OBSERVATIONS:
            raise ConfigError("controller.observation", self.observation, f"must be one of {list(OBSERVATIONS)}")
        if self.utility not in UTILITIES:
            raise ConfigError("controller.utility", self.utility, f"must be one of {list(UTILITIES)}")
        check_finite_positive("controller.settling_band", self.settling_band)
        if self.action not in ACTIONS:
            raise ConfigError("controller.action", self.action, f"must be one of {list(ACTIONS)}")
        if self.action == "rate" and self.observation != "markov":
            raise ConfigError("controller.action", self.action, "'rate' needs observation = 'markov' (δ observed)")
        for f in ("include_integral", "learning", "sqrt_error", "relative_error"):
            if not isinstance(getattr(self, f), bool):
                raise ConfigError(f"controller.{f}", getattr(self, f), "must be true or false")

    @property
    def obs_spec(self) -> ObservationSpec | None:
        """The "markov" observation's layout (None for the paper's [e, ė])."""
        if self.observation == "paper":
            return None
        return ObservationSpec("normalised", include_integral=self.include_integral)

    @property
    def n_inputs(self) -> int:
        """Size of the networks' state input."""
        spec = self.obs_spec
        return 2 if spec is None else spec.size + int(self.sqrt_error) + int(self.relative_error)

    def to_dict(self) -> dict[str, Any]:
        """TOML/JSON-ready mapping."""
        return config_to_dict(self)

    @classmethod
    def from_dict(cls, data: Any) -> ADHDPHeadingConfig:
        """Build from a mapping (unknown keys rejected)."""
        if isinstance(data, dict) and isinstance(data.get("agent"), dict):
            data = {**data, "agent": ADHDPConfig.from_dict(data["agent"], "controller.agent")}
        return config_from_mapping(cls, data, "controller")


def rate_action_command(u: float, applied: float, sign: float, travel: float, limit: float) -> float:
    """The rudder command [rad] of the "rate" action u ∈ (−1, 1).

    In turning-effort terms p = sign·δ, the reachable range in one period is
    [lo, hi] = [max(p − travel, −limit), min(p + travel, limit)]; u maps affinely onto it,
    p_c = lo + (u + 1)(hi − lo)/2, so away from the limits p_c = p + u·travel, and at a limit every u
    still has its own effect (no dead half of the action range for the critic to learn nothing from).
    """
    p = sign * applied
    lo, hi = max(p - travel, -limit), min(p + travel, limit)
    return sign * (lo + 0.5 * (u + 1.0) * (hi - lo))


def heading_features(e: float, e_dot: float, e_scale: float, edot_scale: float) -> np.ndarray:
    """The networks' state input [e/e_scale, ė/ė_scale]."""
    return np.array([e / e_scale, e_dot / edot_scale])


class ADHDPController(Controller):
    """ADHDP heading controller (see module docstring)."""

    family = "adhdp"

    def __init__(self, config: ADHDPHeadingConfig, context: ControlContext) -> None:
        super().__init__(context)
        self.cfg = config
        self.name = config.name
        self.agent = ADHDPAgent(config.agent, config.n_inputs, 1, period=context.control_period_s)
        self.reset_on_simulate = True
        self.warm_start_rms = math.nan  # weights exist after reset(rng) (the warm start runs once per reset)
        self._obs_spec = config.obs_spec
        if config.action == "rate" and not (
            math.isfinite(context.max_rudder_rate_radps) and math.isfinite(context.max_rudder_rad)
        ):
            raise ConfigError("controller.action", "rate", "needs a rudder with angle and rate limits (fast or solas)")
        self._episode_state()

    def _episode_state(self) -> None:
        self._integral = 0.0  # Σ e_k T over the past control instants
        self._applied = 0.0  # the applied rudder at the present instant [rad]
        self._u_last = 0.0  # the last commanded actor output (with exploration)
        self._leg_ref = math.nan  # the present set-point and its step, for the settling utility
        self._leg_step = math.nan
        self._x_prev: np.ndarray | None = None  # the networks' input at the previous instant (markov)

    @property
    def kernel(self) -> bool:
        """True if the compiled engine implements this configuration (the paper's form of the loop)."""
        c = self.cfg
        return c.observation == "paper" and c.utility == "eq28" and c.learning and not c.agent.replay

    @property
    def rudder_scale(self) -> float:
        """|δ| [rad] commanded for an actor output of ±1."""
        return rudder_scale(self.context.max_rudder_rad, self.cfg.unlimited_rudder_scale_rad)

    def features(self, obs: Observation) -> np.ndarray:
        """The networks' input for an observation (the "markov" one uses the controller's δ and ∫e)."""
        if self._obs_spec is None:
            es, eds = self.cfg.input_scale
            return heading_features(obs.error, obs.error_rate, es, eds)
        x = observation_vector(
            self._obs_spec, obs.error, obs.error_rate, self._applied, self._integral, obs.sway, self.rudder_scale
        ).astype(float)
        if self.cfg.sqrt_error:
            x = np.append(x, math.copysign(math.sqrt(abs(obs.error) / math.pi), obs.error))
        if self.cfg.relative_error:
            step = self._leg_step if math.isfinite(self._leg_step) and self._leg_step > 0 else abs(obs.error)
            rel = obs.error / step if step > 0 else 0.0
            x = np.append(x, min(max(rel, -2.0), 2.0))
        return x

    def utility(self, obs: Observation) -> float:
        """The configured utility γ at an observation (eq 28 by default)."""
        u = self.cfg.utility
        if u == "eq28":
            return utility_eq28(obs.error, obs.error_rate)
        err = abs(obs.error)
        if u == "abs-error":
            return err / math.pi
        band = self.cfg.settling_band * (self._leg_step if math.isfinite(self._leg_step) else err)
        return (1.0 if err > band else 0.0) + err / math.pi

    def _track_leg(self, obs: Observation) -> None:
        if obs.reference != self._leg_ref:
            self._leg_ref = obs.reference
            self._leg_step = abs(obs.error)

    def reset(self, rng: np.random.Generator | None = None) -> None:  # noqa: D102
        rng = require_rng(rng, self.name)
        self.agent.reset(rng)
        if self.cfg.warm_start == "pd":
            es, eds = self.cfg.input_scale
            n = self.cfg.warm_start_samples
            pts = np.column_stack([rng.uniform(-1.0, 1.0, n), rng.uniform(-1.0, 1.0, n)])
            pts[:8] = 0.0  # anchor u(0) = 0
            ke, ked = (
                self.cfg.warm_start_gains
                if math.isinf(self.context.max_rudder_rad)
                else self.cfg.warm_start_gains_limited
            )
            law = (ke * pts[:, 0] * es + ked * pts[:, 1] * eds) / self.rudder_scale
            targets = np.clip(law, -0.9, 0.9)[:, None]
            if self._obs_spec is not None:  # the same law on the markov layout's e/π and ė/0.02
                from .observation import ERROR_RATE_SCALE_RADPS

                law = (ke * pts[:, 0] * math.pi + ked * pts[:, 1] * ERROR_RATE_SCALE_RADPS) / self.rudder_scale
                full = np.zeros((n, self.cfg.n_inputs))
                full[:, :2] = pts
                pts, targets = full, np.clip(law, -0.9, 0.9)[:, None]
            self.warm_start_rms = self.agent.warm_start(pts, targets)
        self._episode_state()

    def begin_episode(self, rng: np.random.Generator | None = None) -> None:  # noqa: D102
        if self.cfg.learning:  # the frozen copy leaves its agent (buffer, pending returns) as it is
            self.agent.begin_episode(rng)
        self._episode_state()

    def turn_effort(self, obs: Observation) -> float:
        """Actor output u ∈ (−1, 1) (positive = turn toward positive heading)."""
        return self._effort(self.features(obs))

    def _effort(self, x: np.ndarray) -> float:
        return float((self.agent.act(x) if self.cfg.learning else self.agent.policy(x))[0])

    def act(self, obs: Observation) -> float:  # noqa: D102
        if self._obs_spec is None:
            u = self.turn_effort(obs)
        else:
            self._track_leg(obs)
            x = self.features(obs)
            u = self._effort(x)
            self._x_prev, self._u_last = x, u
            self._integral += obs.error * self.context.control_period_s
            if self.cfg.action == "rate":
                return rate_action_command(
                    u,
                    self._applied,
                    self.context.rudder_sign,
                    self.context.max_rudder_rate_radps * self.context.control_period_s,
                    self.context.max_rudder_rad,
                )
        return self.context.rudder_sign * self.rudder_scale * u

    def learn(self, prev_obs: Observation, applied_rudder: float, utility: float, obs: Observation) -> dict:  # noqa: D102
        if self._obs_spec is None:
            if not self.cfg.learning:
                return {}
            u_prev = np.array([applied_rudder / (self.context.rudder_sign * self.rudder_scale)])
            gamma = utility if self.cfg.utility == "eq28" else self.utility(obs)
            return self.agent.learn(self.features(prev_obs), u_prev, gamma, self.features(obs))
        # markov: x(t−1) was built with the state of the previous instant; δ(t) is ``applied_rudder``
        x_prev = self._x_prev
        self._applied = applied_rudder
        self._track_leg(obs)
        if not self.cfg.learning or x_prev is None:
            return {}
        return self.agent.learn(x_prev, np.array([self._u_last]), self.utility(obs), self.features(obs))

    def frozen_copy(self) -> ADHDPController:
        """A copy with the same weights that neither explores nor learns (``learning = false``)."""
        import copy
        import dataclasses

        new = copy.deepcopy(self)
        new.cfg = dataclasses.replace(self.cfg, learning=False, name=f"{self.cfg.name}-frozen")
        new.name = new.cfg.name
        return new

    @property
    def diverged(self) -> bool:
        """True once the agent detected divergence."""
        return self.agent.diverged

    def config(self) -> dict:  # noqa: D102
        d = self.cfg.to_dict()
        d["type"] = self.family
        d["control_period_s"] = self.context.control_period_s
        return d

    def state_dict(self) -> dict[str, np.ndarray]:  # noqa: D102
        return {f"agent.{k}": v for k, v in self.agent.state_dict().items()}

    def expected_shapes(self) -> dict[str, tuple[int, ...]]:
        """Shapes of :meth:`state_dict`."""
        return {f"agent.{k}": v for k, v in self.agent.expected_shapes().items()}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:  # noqa: D102
        bad = [k for k in state if not k.startswith("agent.")]
        if bad:
            raise ConfigError("state", bad, "unexpected arrays for an adhdp controller")
        self.agent.load_state_dict({k.split(".", 1)[1]: v for k, v in state.items()})
