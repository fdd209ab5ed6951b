"""Observation vectors for learned policies: one definition shared by the Gymnasium env and the policy wrapper.

Layouts (``layout``):

``"paper"``
    ``[e, ė]`` in rad and rad/s (ė clipped to ±2 rad/s): what the paper's controllers see.
``"normalised"``
    ``[e/π, ė/0.02, δ/δ_scale]`` and optionally ``∫e dt / 30`` (``include_integral``) and ``v / 1``
    (``include_sway``); every entry clipped to ±5. δ is the *applied* rudder (with a rate-limited
    rudder the state is otherwise only partly observed), δ_scale the rudder's angle limit (or the
    wrapper's scale for an unlimited rudder), 0.02 rad/s ≈ 1.1 °/s a typical turning rate, 30 rad·s
    the integral of a 1-rad error over 30 s. Without the normalisation ė is ~30× smaller than e.

The integral is Σ e_k T over the past control instants (the present one excluded), kept by the
caller: :class:`~adpilot.envs.heading.HeadingControlEnv` and
:class:`~adpilot.control.policy.PolicyController` update it the same way. (In the core package, so
the wrapper needs no Gymnasium.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

__all__ = ["LAYOUTS", "ObservationSpec", "observation_vector"]

LAYOUTS = ("paper", "normalised")
#: Scales of the normalised layout.
ERROR_RATE_SCALE_RADPS = 0.02
INTEGRAL_SCALE_RAD_S = 30.0
SWAY_SCALE_MPS = 1.0
CLIP = 5.0
#: |ė| bound of the paper layout [rad/s].
PAPER_RATE_LIMIT = 2.0


@dataclass(frozen=True)
class ObservationSpec:
    """Which observation a policy sees (see module docstring)."""

    layout: str = "normalised"
    include_integral: bool = True
    include_sway: bool = False

    def __post_init__(self) -> None:
        if self.layout not in LAYOUTS:
            raise ConfigError("observation", self.layout, f"must be one of {list(LAYOUTS)}")
        for f in ("include_integral", "include_sway"):
            if not isinstance(getattr(self, f), bool):
                raise ConfigError(f, getattr(self, f), "must be true or false")

    @property
    def size(self) -> int:
        """Length of the vector."""
        if self.layout == "paper":
            return 2
        return 3 + int(self.include_integral) + int(self.include_sway)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of the observation box."""
        if self.layout == "paper":
            return (
                np.array([-math.pi, -PAPER_RATE_LIMIT], dtype=np.float32),
                np.array([math.pi, PAPER_RATE_LIMIT], dtype=np.float32),
            )
        return np.full(self.size, -CLIP, dtype=np.float32), np.full(self.size, CLIP, dtype=np.float32)


def observation_vector(
    spec: ObservationSpec,
    error: float,
    error_rate: float,
    applied_rudder: float,
    integral: float,
    sway: float,
    rudder_scale: float,
) -> np.ndarray:
    """The observation (float32) of one control instant (SI inputs: rad, rad/s, rad, rad·s, m/s, rad)."""
    if spec.layout == "paper":
        edot = min(max(error_rate, -PAPER_RATE_LIMIT), PAPER_RATE_LIMIT)
        return np.array([min(max(error, -math.pi), math.pi), edot], dtype=np.float32)
    vals = [error / math.pi, error_rate / ERROR_RATE_SCALE_RADPS, applied_rudder / rudder_scale]
    if spec.include_integral:
        vals.append(integral / INTEGRAL_SCALE_RAD_S)
    if spec.include_sway:
        vals.append(sway / SWAY_SCALE_MPS)
    return np.clip(np.array(vals, dtype=np.float64), -CLIP, CLIP).astype(np.float32)
