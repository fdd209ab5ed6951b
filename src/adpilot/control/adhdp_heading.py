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
- the agent's options (critic form, biases, schedules, …) in :class:`~.adhdp.ADHDPConfig`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import config_from_mapping, config_to_dict
from ..errors import ConfigError, check_finite_positive, check_int, check_nonnegative
from .adhdp import ADHDPAgent, ADHDPConfig
from .base import ControlContext, Controller, Observation, require_rng, rudder_scale

__all__ = ["ADHDPController", "ADHDPHeadingConfig"]

WARM_STARTS = ("none", "pd")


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
    name : str
    """

    agent: ADHDPConfig = field(default_factory=ADHDPConfig)
    input_scale: tuple[float, float] = (math.pi / 2, 0.05)
    unlimited_rudder_scale_rad: float = 10.0
    warm_start: str = "pd"
    warm_start_gains: tuple[float, float] = (21.6, 140.0)
    warm_start_gains_limited: tuple[float, float] = (2.0, 40.0)
    warm_start_samples: int = 256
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

    def to_dict(self) -> dict[str, Any]:
        """TOML/JSON-ready mapping."""
        return config_to_dict(self)

    @classmethod
    def from_dict(cls, data: Any) -> ADHDPHeadingConfig:
        """Build from a mapping (unknown keys rejected)."""
        if isinstance(data, dict) and isinstance(data.get("agent"), dict):
            data = {**data, "agent": ADHDPConfig.from_dict(data["agent"], "controller.agent")}
        return config_from_mapping(cls, data, "controller")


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
        self.agent = ADHDPAgent(config.agent, 2, 1, period=context.control_period_s)
        self.reset_on_simulate = True
        self.warm_start_rms = math.nan  # weights exist after reset(rng) (the warm start runs once per reset)

    @property
    def rudder_scale(self) -> float:
        """|δ| [rad] commanded for an actor output of ±1."""
        return rudder_scale(self.context.max_rudder_rad, self.cfg.unlimited_rudder_scale_rad)

    def features(self, obs: Observation) -> np.ndarray:
        """The networks' input for an observation."""
        es, eds = self.cfg.input_scale
        return heading_features(obs.error, obs.error_rate, es, eds)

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
            self.warm_start_rms = self.agent.warm_start(pts, targets)

    def begin_episode(self, rng: np.random.Generator | None = None) -> None:  # noqa: D102
        self.agent.begin_episode(rng)

    def turn_effort(self, obs: Observation) -> float:
        """Actor output u ∈ (−1, 1) (positive = turn toward positive heading)."""
        return float(self.agent.act(self.features(obs))[0])

    def act(self, obs: Observation) -> float:  # noqa: D102
        return self.context.rudder_sign * self.rudder_scale * self.turn_effort(obs)

    def learn(self, prev_obs: Observation, applied_rudder: float, utility: float, obs: Observation) -> dict:  # noqa: D102
        u_prev = np.array([applied_rudder / (self.context.rudder_sign * self.rudder_scale)])
        return self.agent.learn(self.features(prev_obs), u_prev, utility, self.features(obs))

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
