"""Wave filtering of the measured heading: a notch at the wave encounter frequency.

A heading autopilot in a seaway sees the first-order wave yaw on its compass and rate gyro
(:mod:`adpilot.plant.sea`); chasing it works the rudder for nothing (IMO MSC.64(67): "prevent
unnecessary activation of the rudder due to normal yaw motion"). ``simulation.heading_filter``
puts a filter between the sensors and any controller, in both engines:

``"none"``
    The controller sees the measured heading and rate.
``"notch"``
    Heading and rate each pass a second-order notch H(s) = (s² + ω_n²)/(s² + 2ζω_n s + ω_n²),
    ζ = :data:`NOTCH_ZETA`, discretised by Tustin's rule prewarped at ω_n, run at the control
    period. ω_n is the encounter frequency of the wave-slope peak at the leg's set-point and the
    ship's nominal speed (the sea state's peak period and direction are the autopilot's "sea"
    setting; recomputed at each new set-point). Unity at DC: the course is kept, the wave yaw at
    ω_n removed. A notch above the Nyquist frequency of the control period, or a sea without
    waves, leaves the signal as it is.

The functions are scalar and pure so that the compiled engine compiles the same code.
"""

from __future__ import annotations

import math

__all__ = ["HEADING_FILTERS", "NOTCH_ZETA", "biquad_step", "notch_coefficients", "notch_frequency"]

#: The filters ``simulation.heading_filter`` takes.
HEADING_FILTERS = ("none", "notch")
#: The notch's damping: wide enough for the wave spectrum around the peak (λ = 0.1) and the spread
#: of the encounter frequency over a leg.
NOTCH_ZETA = 0.5


def notch_frequency(omega_s: float, speed_mps: float, wave_to_rad: float, heading_rad: float) -> float:
    """The notch's ω_n [rad/s]: the encounter frequency of ``omega_s`` at ``heading_rad`` and ``speed_mps``."""
    return abs(omega_s - omega_s * omega_s * speed_mps * math.cos(wave_to_rad - heading_rad) / 9.81)


def notch_coefficients(omega_n: float, zeta: float, tc: float) -> tuple[float, float, float, float, float]:
    """(b0, b1, b2, a1, a2) of the Tustin-discretised notch (a0 = 1); the identity if ω_n is 0 or above Nyquist."""
    if not (omega_n > 0.0) or omega_n * tc >= 0.9 * math.pi:
        return 1.0, 0.0, 0.0, 0.0, 0.0
    k = omega_n / math.tan(0.5 * omega_n * tc)
    w2 = omega_n * omega_n
    k2 = k * k
    a0 = k2 + 2.0 * zeta * omega_n * k + w2
    b0 = (k2 + w2) / a0
    b1 = 2.0 * (w2 - k2) / a0
    a2 = (k2 - 2.0 * zeta * omega_n * k + w2) / a0
    return b0, b1, b0, b1, a2


def biquad_step(c, s, x: float) -> float:
    """Y of one step of the biquad ``c`` = (b0, b1, b2, a1, a2) on input ``x``; ``s`` = [x₁, x₂, y₁, y₂] is updated."""
    y = c[0] * x + c[1] * s[0] + c[2] * s[1] - c[3] * s[2] - c[4] * s[3]
    s[1] = s[0]
    s[0] = x
    s[3] = s[2]
    s[2] = y
    return y
