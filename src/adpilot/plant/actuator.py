"""Rudder actuator: angle saturation, rate limit, optional first-order servo lag.

The actuator is separate from the plant. :func:`actuator_step` is a pure function: given the
applied rudder at the previous step and the command, it returns the applied rudder held over the
next integration step (zero-order hold), so a command sequence on a grid of step ``dt`` maps
exactly onto the same grid (this is what the time-optimal bound of ``adpilot bound`` assumes).

Presets (paper-reading.md §2), by craft class:

============ ============ ============== ==================================================================
name          max angle    max rate       what / source
============ ============ ============== ==================================================================
unlimited     ∞            ∞              the paper (no real rudder)
small-craft   35°          40 °/s         electric rudder servo of a small USV or a fast craft: hard over to
                                          hard over (70°) in 1.75 s. Our choice, in the range of the
                                          electric servos of small USVs (hobby and industrial servos do
                                          60° in 0.2–1 s); leisure-boat hydraulic drives are slower
                                          (6–12 s hard over to hard over)
fast          35°          7 °/s          a fast-acting steering gear of a mid-size ship (the benchmark's
                                          rudder; 2–3× the SOLAS minimum, as two pumps give)
solas         35°          2.32 °/s       SOLAS II-1 Reg. 29.3.2: 35° on one side to 30° on the other in
                                          ≤ 28 s, the rate of large ships (SIMMAN's KVLCC2 uses it)
============ ============ ============== ==================================================================

Which fits which hull (:func:`rudder_for_ship`): ``small-craft`` below 24 m (the ISO small-craft
limit of hull length) and for high-speed craft (Froude number U/√(gL) ≥ 0.4: planing and
semi-planing hulls, whose ship time L/U is a few seconds); ``solas`` from 200 m (the steering gear
of the largest ships is sized to the SOLAS minimum); ``fast`` between. The rule keeps the time to
reverse the rudder at 0.25–0.9 ship times L/U on every hull of the fleet (the paper's ship with
``fast``: 10 s / 20 s), so that no hull is steered by a rudder far slower than it answers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..config import exact_degrees
from ..errors import ConfigError, check_nonnegative

__all__ = [
    "HIGH_SPEED_FROUDE",
    "LARGE_SHIP_LENGTH_M",
    "RUDDER_PRESETS",
    "SCALE_MODEL_RUDDERS",
    "SMALL_CRAFT_LENGTH_M",
    "RudderLimits",
    "actuator_step",
    "rudder_for_ship",
    "rudder_preset",
]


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
    "small-craft": RudderLimits.from_deg(35.0, 40.0, name="small-craft"),
    # the full-scale KVLCC2's SOLAS gear Froude-scaled to SIMMAN's 7 m tank model (λ = 320/7):
    # time scales with √λ, so the rate is 2.32 °/s × √(320/7) = 15.69 °/s (SIMMAN 2008 used 15.8 °/s)
    "solas-l7": RudderLimits.from_deg(35.0, 2.32 * math.sqrt(320.0 / 7.0), name="solas-l7"),
}

#: Hulls that are Froude-scaled models of a full-scale ship run with that ship's rudder, scaled
#: (:data:`RUDDER_PRESETS`), not with the rule of their own length.
SCALE_MODEL_RUDDERS: dict[str, str] = {"kvlcc2-mmg-l7": "solas-l7"}

#: Hulls at or above this Froude number U/√(gL) take the ``small-craft`` rudder (high-speed craft).
HIGH_SPEED_FROUDE = 0.4

#: Hulls shorter than this take the ``small-craft`` rudder [m] (ISO small craft: hull length ≤ 24 m).
SMALL_CRAFT_LENGTH_M = 24.0
#: Hulls of this length and longer take the ``solas`` rudder [m].
LARGE_SHIP_LENGTH_M = 200.0


def rudder_for_ship(length_m: float, speed_mps: float = 0.0, name: str | None = None) -> str:
    """The rudder preset that fits a hull of ``length_m`` sailing at ``speed_mps`` (the module docstring's rule).

    A hull ``name`` of :data:`SCALE_MODEL_RUDDERS` (a scale model) gets its full-scale ship's rudder,
    Froude-scaled, whatever its length.
    """
    if name in SCALE_MODEL_RUDDERS:
        return SCALE_MODEL_RUDDERS[name]
    if length_m < SMALL_CRAFT_LENGTH_M or speed_mps / math.sqrt(9.81 * length_m) >= HIGH_SPEED_FROUDE:
        return "small-craft"
    if length_m >= LARGE_SHIP_LENGTH_M:
        return "solas"
    return "fast"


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
