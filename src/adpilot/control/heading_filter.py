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
``"observer"``
    A stationary Kalman filter on the compass alone (:func:`observer_matrices`): a first-order Nomoto
    model of the hull (from the controller's linear model), a rudder bias for the slowly varying
    loads, and Fossen's wave-yaw model at the leg's encounter frequency; the controller is given its
    estimates of the hull's heading and yaw rate, without the wave yaw (Fossen 2011 §11.3). It also
    removes the bias-free noise of the compass. The rudder it predicts with is the rudder angle at
    the previous control instant (a rudder angle indicator).

The functions are scalar and pure so that the compiled engine compiles the same code.
"""

from __future__ import annotations

import math

__all__ = [
    "HEADING_FILTERS",
    "NOTCH_ZETA",
    "OBSERVER_SIZE",
    "biquad_step",
    "notch_coefficients",
    "notch_frequency",
    "observer_matrices",
    "observer_step",
]

#: The filters ``simulation.heading_filter`` takes.
HEADING_FILTERS = ("none", "notch", "observer")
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


# ---------------------------------------------------------------------------------------------
# the observer: a Kalman filter that splits the compass heading into the hull's and the waves'
# ---------------------------------------------------------------------------------------------

#: Design noise of the observer (``heading_filter = "observer"``): the yaw rate's model error as a
#: rudder-equivalent [rad], the slowly varying yaw-moment bias's random walk as a rudder angle per
#: √(ship's Nomoto time) [rad], and the compass's white noise [rad].
OBSERVER_RUDDER_NOISE_RAD = math.radians(1.0)
OBSERVER_BIAS_WALK_RAD = math.radians(1.0)
OBSERVER_COMPASS_NOISE_RAD = math.radians(0.05)
#: Size of one leg's packed observer (Φ 5×5, Γ 5, L 5).
OBSERVER_SIZE = 35


def observer_matrices(
    nomoto_k: float, nomoto_t: float, omega_e: float, lam: float, sigma: float, tc: float
) -> list[float]:
    """The packed steady-state Kalman filter of one leg: Φ (25, row-major), Γ (5), L (5).

    The model (Fossen 2011, §11.3, with a first-order Nomoto hull), at the control period ``tc``::

        ẋ₁ = x₂,  ẋ₂ = −ω_e² x₁ − 2λω_e x₂ + 2λω_e σ w₁     (wave yaw ψ_w = x₂)
        ψ̇ = r,    ṙ = (−r + K (δ + b)) / T + (K/T) σ_δ w₂      (the hull, b a rudder bias)
        ḃ = σ_b w₃,   y = ψ + ψ_w + v                           (the compass)

    discretised exactly (ZOH on δ; Van Loan for the noise), the gain L of the stationary filter from
    the discrete Riccati equation (``scipy.linalg.solve_discrete_are``).
    """
    from scipy.linalg import expm, solve_discrete_are

    w = max(omega_e, 1e-3)
    kw = 2.0 * lam * w * max(sigma, 1e-6)
    T = nomoto_t if abs(nomoto_t) > 1e-6 else 1e-6
    K = nomoto_k
    A = [[0.0, 1.0, 0.0, 0.0, 0.0], [-w * w, -2.0 * lam * w, 0.0, 0.0, 0.0], [0.0] * 5, [0.0] * 5, [0.0] * 5]
    A[2][3] = 1.0
    A[3][3] = -1.0 / T
    A[3][4] = K / T
    import numpy as np

    A = np.array(A)
    B = np.array([0.0, 0.0, 0.0, K / T, 0.0])
    E = np.zeros((5, 3))
    E[1, 0] = kw
    E[3, 1] = abs(K / T) * OBSERVER_RUDDER_NOISE_RAD
    E[4, 2] = OBSERVER_BIAS_WALK_RAD / math.sqrt(abs(T))
    n = 5
    M = np.zeros((2 * n + 1, 2 * n + 1))  # Van Loan: [[-A, E Eᵀ], [0, Aᵀ]] and the input column
    M[:n, :n] = -A
    M[:n, n : 2 * n] = E @ E.T
    M[n : 2 * n, n : 2 * n] = A.T
    F = expm(M * tc)
    Phi = F[n : 2 * n, n : 2 * n].T
    Qd = Phi @ F[:n, n : 2 * n]
    Qd = 0.5 * (Qd + Qd.T)
    G = np.zeros((n + 1, n + 1))
    G[:n, :n] = A
    G[:n, n] = B
    Gam = expm(G * tc)[:n, n]
    H = np.array([[0.0, 1.0, 1.0, 0.0, 0.0]])
    R = np.array([[OBSERVER_COMPASS_NOISE_RAD**2]])
    P = solve_discrete_are(Phi.T, H.T, Qd + 1e-14 * np.eye(n), R)
    L = (P @ H.T) / float((H @ P @ H.T + R)[0, 0])
    return [*Phi.ravel().tolist(), *Gam.tolist(), *L[:, 0].tolist()]


def observer_step(m, x, y: float, delta_prev: float, first: bool) -> None:
    """One step of the packed observer ``m`` on the compass ``y`` [rad]; ``x`` (5) is updated in place.

    Predict from the previous estimate with the rudder ``delta_prev`` held over the period, then
    correct with ``y``: x⁻ = Φ x + Γ δ, x = x⁻ + L (y − ψ_w⁻ − ψ⁻). ``first``: start at ψ = y, the rest 0.
    The controller is given ψ̂ = x[2], r̂ = x[3].
    """
    if first:
        x[0] = 0.0
        x[1] = 0.0
        x[2] = y
        x[3] = 0.0
        x[4] = 0.0
        return
    p0 = m[0] * x[0] + m[1] * x[1] + m[2] * x[2] + m[3] * x[3] + m[4] * x[4] + m[25] * delta_prev
    p1 = m[5] * x[0] + m[6] * x[1] + m[7] * x[2] + m[8] * x[3] + m[9] * x[4] + m[26] * delta_prev
    p2 = m[10] * x[0] + m[11] * x[1] + m[12] * x[2] + m[13] * x[3] + m[14] * x[4] + m[27] * delta_prev
    p3 = m[15] * x[0] + m[16] * x[1] + m[17] * x[2] + m[18] * x[3] + m[19] * x[4] + m[28] * delta_prev
    p4 = m[20] * x[0] + m[21] * x[1] + m[22] * x[2] + m[23] * x[3] + m[24] * x[4] + m[29] * delta_prev
    innov = y - p1 - p2
    x[0] = p0 + m[30] * innov
    x[1] = p1 + m[31] * innov
    x[2] = p2 + m[32] * innov
    x[3] = p3 + m[33] * innov
    x[4] = p4 + m[34] * innov
