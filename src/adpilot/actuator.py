"""Rudder actuator: angle saturation, rate limit, optional first-order servo lag.

The actuator is separate from the plant. :func:`actuator_step` is a pure function: given the
applied rudder at the previous step and the command, it returns the applied rudder held over the
next integration step (zero-order hold), so a command sequence on a grid of step ``dt`` maps
exactly onto the same grid (this is what the time-optimal bound of ``adpilot bound`` assumes).

Presets (paper-reading.md §2):

========== ============ ==============
name        max angle    max rate
========== ============ ==============
unlimited   ∞            ∞               (the paper)
fast        35°          7 °/s
solas       35°          2.32 °/s        (SOLAS: 35° port to 30° starboard in 28 s)
========== ============ ==============
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .config import exact_degrees
from .errors import ConfigError, check_nonnegative

__all__ = ["RUDDER_PRESETS", "RudderLimits", "actuator_step", "rudder_preset"]


@dataclass(frozen=True)
class RudderLimits:
    """Rudder limits (radians and seconds inside).

    Parameters
    ----------
    max_angle_rad : float
        |δ| ≤ max_angle_rad; ``inf`` for none.
    max_rate_radps : float
        |δ̇| ≤ max_rate_radps; ``inf`` for none.
    servo_time_constant_s : float
        First-order servo lag τ [s] (δ̇ = (δ_c − δ)/τ before the rate limit); 0 for none.
    name : str
        Preset name or ``"custom"``.
    """

    max_angle_rad: float = math.inf
    max_rate_radps: float = math.inf
    servo_time_constant_s: float = 0.0
    name: str = "custom"

    def __post_init__(self) -> None:
        for f in ("max_angle_rad", "max_rate_radps"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0):
                raise ConfigError(f"rudder.{f}", v, "must be > 0 (inf for no limit)")
        check_nonnegative("rudder.servo_time_constant_s", self.servo_time_constant_s)
        if math.isinf(self.servo_time_constant_s):
            raise ConfigError("rudder.servo_time_constant_s", self.servo_time_constant_s, "must be finite")

    @property
    def unlimited(self) -> bool:
        """True when no limit and no lag applies (the paper's rudder)."""
        return math.isinf(self.max_angle_rad) and math.isinf(self.max_rate_radps) and self.servo_time_constant_s == 0.0

    @classmethod
    def from_deg(
        cls,
        max_angle_deg: float = math.inf,
        max_rate_degps: float = math.inf,
        servo_time_constant_s: float = 0.0,
        name: str = "custom",
    ) -> RudderLimits:
        """Build from degrees (the edge unit)."""
        for f, v in (("max_angle_deg", max_angle_deg), ("max_rate_degps", max_rate_degps)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0):
                raise ConfigError(f"rudder.{f}", v, "must be > 0 (inf for no limit)")
        return cls(math.radians(max_angle_deg), math.radians(max_rate_degps), servo_time_constant_s, name)

    def to_dict(self) -> dict:
        """Degrees at the edge, for configs and results."""
        return {
            "name": self.name,
            "max_angle_deg": exact_degrees(self.max_angle_rad),
            "max_rate_degps": exact_degrees(self.max_rate_radps),
            "servo_time_constant_s": self.servo_time_constant_s,
        }


RUDDER_PRESETS: dict[str, RudderLimits] = {
    "unlimited": RudderLimits(name="unlimited"),
    "fast": RudderLimits.from_deg(35.0, 7.0, name="fast"),
    "solas": RudderLimits.from_deg(35.0, 2.32, name="solas"),
}


def rudder_preset(name: str) -> RudderLimits:
    """Look up a rudder preset by name."""
    try:
        return RUDDER_PRESETS[name]
    except KeyError:
        raise ConfigError("rudder", name, f"unknown preset; allowed: {sorted(RUDDER_PRESETS)}") from None


def actuator_step(
    delta_prev: float,
    command: float,
    dt: float,
    max_angle: float,
    max_rate: float,
    tau: float,
) -> float:
    """Applied rudder [rad] over the next step, from the previous one and the command.

    Saturate the command to ±``max_angle``; if ``tau`` > 0 move toward it along the exact
    first-order response over ``dt``; limit the change to ±``max_rate``·dt.
    """
    target = min(max(command, -max_angle), max_angle)
    if tau > 0.0:
        target = target + (delta_prev - target) * math.exp(-dt / tau)
    step = target - delta_prev
    lim = max_rate * dt
    if step > lim:
        step = lim
    elif step < -lim:
        step = -lim
    return delta_prev + step
