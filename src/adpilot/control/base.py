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

__all__ = [
    "ControlContext",
    "Controller",
    "Observation",
    "require_rng",
    "rudder_scale",
    "utility_eq28",
    "wrap_angle",
    "wrap_angles",
]


def require_rng(rng: np.random.Generator | None, who: str) -> np.random.Generator:
    """``rng`` itself; a clear error if it is missing (no controller falls back to a fixed seed)."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"{who}.reset needs a numpy Generator (split from the run's seed), got {type(rng).__name__}")
    return rng


def wrap_angle(a: float) -> float:
    """Wrap an angle [rad] to (-π, π]."""
    w = (a + math.pi) % (2.0 * math.pi)  # Python's float modulo: fmod, then + 2π if negative
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


def wrap_angles(a: np.ndarray) -> np.ndarray:
    """:func:`wrap_angle` element-wise (the same formula, for arrays)."""
    w = np.fmod(np.asarray(a, dtype=float) + math.pi, 2.0 * math.pi)
    w = np.where(w <= 0.0, w + 2.0 * math.pi, w)
    return w - math.pi


def rudder_scale(max_rudder_rad: float, unlimited_scale_rad: float) -> float:
    """|δ| [rad] for a normalised command of ±1: the angle limit, or ``unlimited_scale_rad`` without one."""
    return unlimited_scale_rad if math.isinf(max_rudder_rad) else max_rudder_rad


def utility_eq28(e: float, e_dot: float, weight_e: float = 4.0, weight_e_dot: float = 4.0) -> float:
    """Utility γ = (4e + 4ė)² of paper eq (28); e [rad], ė [rad/s] (floats or arrays)."""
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
    max_rudder_rate_radps : float
        The rudder's rate limit (``inf`` if unlimited) [rad/s], for controllers that plan with it (MPC).
    """

    control_period_s: float = 0.01
    rudder_sign: float = -1.0
    max_rudder_rad: float = math.inf
    max_rudder_rate_radps: float = math.inf


class Controller:
    """Base class: ``reset(rng)``, ``act(obs)``, ``learn(...)``, ``state_dict()``."""

    name: str = "controller"
    #: Why the last ``act`` could not produce a valid command (a failed QP, ...), else None; ``act``
    #: then returns its own documented safe action (the MPC holds the rudder) and says which in the
    #: text. The engines read it after every ``act`` (:meth:`take_failure`) and record one
    #: ``controller-failure`` event with the count; a non-finite command gets the engines' own safe
    #: action, rudder to midships.
    failure: str | None = None

    def __init__(self, context: ControlContext) -> None:
        self.context = context

    def take_failure(self) -> str | None:
        """The failure of the last ``act`` (None if it produced a valid command), and clear it."""
        f = self.failure
        if f is not None:
            self.failure = None
        return f

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Re-initialise (weights too); ``rng`` drives any random initialisation and exploration.

        Controllers with random parts require ``rng`` (there is no hidden default generator).
        """

    def begin_episode(self, rng: np.random.Generator | None = None) -> None:
        """Start a new episode keeping what was learned; ``rng``, if given, drives this episode's exploration."""

    def act(self, obs: Observation) -> float:
        """Commanded rudder [rad] for this control period (never changes learned parameters)."""
        raise NotImplementedError

    def learn(self, prev_obs: Observation, applied_rudder: float, utility: float, obs: Observation) -> dict[str, float]:
        """Learn from one transition (the only place parameters change); return diagnostics."""
        return {}

    def filter_model(self) -> tuple[float, float] | None:
        """The first-order Nomoto model (K [1/s], T [s]) the controller's design knows, or None.

        What the honest wave observer in front of it is built from
        (:mod:`adpilot.control.heading_filter`): a controller designed from a model gives that model
        (its nominal one, or the prior of the one it identifies); one without a model gives None
        and gets the kinematic filter. Never the run's plant unless the controller's design is
        given it (``model = "known"``).
        """
        return None

    def config(self) -> dict[str, Any]:
        """The controller's resolved configuration (TOML-ready)."""
        return {"name": self.name}

    def state_dict(self) -> dict[str, np.ndarray]:
        """Learned parameters (empty for fixed controllers)."""
        return {}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore learned parameters."""
