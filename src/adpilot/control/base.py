"""The controller protocol shared by every heading controller.

A controller is built for a :class:`ControlContext` (the control period, the rudder sign of the
ship and the rudder's angle limit, if any). The simulator calls, at each control instant,
``learn(prev_obs, applied_rudder, utility, obs)`` (after the first) and then ``act(obs)``.
Controllers are deterministic given the generator passed to :meth:`Controller.reset`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

__all__ = ["ControlContext", "Controller", "Observation", "utility_eq28", "wrap_angle"]


def wrap_angle(a: float) -> float:
    """Wrap an angle [rad] to (-π, π]."""
    w = math.fmod(a + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


def utility_eq28(e: float, e_dot: float, weight_e: float = 4.0, weight_e_dot: float = 4.0) -> float:
    """Utility γ = (4e + 4ė)² of paper eq (28); e [rad], ė [rad/s]."""
    s = weight_e * e + weight_e_dot * e_dot
    return s * s


class Observation(NamedTuple):
    """What a heading controller sees at a control instant (SI units, radians).

    ``error`` = wrap(reference − heading) ∈ (−π, π]; ``error_rate`` = ṙin − r.
    """

    t: float
    heading: float
    yaw_rate: float
    sway: float
    reference: float
    reference_rate: float
    error: float
    error_rate: float


@dataclass(frozen=True)
class ControlContext:
    """What a controller is told about the loop it is placed in.

    Parameters
    ----------
    control_period_s : float
        Period at which ``act`` is called (zero-order hold in between) [s].
    rudder_sign : float
        +1 if a positive rudder turns to positive heading, −1 otherwise (the paper's ship: −1).
        A controller computes a "turning effort" toward positive heading and multiplies it by
        this sign to obtain the rudder command.
    max_rudder_rad : float
        The rudder's angle limit (``inf`` if unlimited), for anti-windup.
    """

    control_period_s: float = 0.01
    rudder_sign: float = -1.0
    max_rudder_rad: float = math.inf


class Controller:
    """Base class: ``reset(rng)``, ``act(obs)``, ``learn(...)``, ``state_dict()``."""

    name: str = "controller"

    def __init__(self, context: ControlContext) -> None:
        self.context = context

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Reset the per-episode state; ``rng`` drives any random initialisation."""

    def begin_episode(self) -> None:
        """Start a new episode keeping what was learned (called when not reset)."""

    def act(self, obs: Observation) -> float:
        """Commanded rudder [rad] for this control period."""
        raise NotImplementedError

    def learn(self, prev_obs: Observation, applied_rudder: float, utility: float, obs: Observation) -> dict[str, float]:
        """Learn from one transition; return diagnostics (empty for fixed controllers)."""
        return {}

    def config(self) -> dict[str, Any]:
        """The controller's resolved configuration (TOML-ready)."""
        return {"name": self.name}

    def state_dict(self) -> dict[str, np.ndarray]:
        """Learned parameters (empty for fixed controllers)."""
        return {}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore learned parameters."""
