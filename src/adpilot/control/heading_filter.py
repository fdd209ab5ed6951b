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
    period. ω_n is the encounter frequency estimated online from the compass
    (:mod:`adpilot.control.wave_estimator`, sampled every ~0.5 s); unity at DC, so the course is
    kept. A notch above the Nyquist frequency of the control period leaves the signal as it is.
``"observer"``
    A stationary Kalman filter on the compass alone (:func:`observer_matrices`): a first-order
    Nomoto model of the hull, a rudder bias for the slowly varying loads, and Fossen's wave-yaw model
    (damping :data:`DESIGN_WAVE_DAMPING`); the controller is given its estimates of the hull's
    heading and yaw rate, without the wave yaw (Fossen 2011 §11.3). The hull model is the
    **controller's** (:meth:`adpilot.control.base.Controller.filter_model`: its nominal model, or
    the prior of the model it identifies); a controller without a model gets a kinematic filter
    (the yaw rate a random walk, :data:`KINEMATIC_BANDWIDTH_FACTOR`). The sea is **estimated
    online** from the compass: ω̂_e and the high-passed heading's variance pick the filter from a
    precomputed schedule (:func:`schedule_index`, :func:`observer_schedule`), a gain-scheduled
    Kalman filter as adaptive autopilots use. The rudder it predicts with is the rudder angle at
    the previous control instant (a rudder angle indicator).
``"notch-clairvoyant"``, ``"observer-clairvoyant"``
    The same filters built from what the autopilot cannot know: the notch at the sea's true
    encounter frequency at each leg's set-point; the observer from the **run's own hull** (its
    linearisation for a nonlinear hull) and the **true sea** (its ω_e, damping and wave-yaw size).
    For studies of what knowing the sea is worth; labelled as clairvoyant in every result. Both
    leave the signal as it is when the run has no waves.

The functions are scalar and pure so that the compiled engine compiles the same code.
"""

from __future__ import annotations

import math

from .wave_estimator import (
    EST_OMEGA,
    EST_VAR,
    estimator_decimation,
    estimator_params,
    estimator_state,
    estimator_step,
)

__all__ = [
    "CLAIRVOYANT_FILTERS",
    "DESIGN_WAVE_DAMPING",
    "FILTER_CODES",
    "HEADING_FILTERS",
    "NOTCH_ZETA",
    "OBSERVER_SIZE",
    "biquad_step",
    "honest_filter",
    "honest_filter_step",
    "notch_coefficients",
    "notch_frequency",
    "observer_matrices",
    "observer_schedule",
    "observer_step",
    "schedule_index",
    "schedule_point",
]

#: The filters ``simulation.heading_filter`` takes.
HEADING_FILTERS = ("none", "notch", "observer", "notch-clairvoyant", "observer-clairvoyant")
#: The filters built from the true hull and sea (module docstring), labelled as such in results.
CLAIRVOYANT_FILTERS = ("notch-clairvoyant", "observer-clairvoyant")
#: The engines' code of each filter.
FILTER_CODES = {"none": 0, "notch-clairvoyant": 1, "observer-clairvoyant": 2, "notch": 3, "observer": 4}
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
#: The kinematic observer's bandwidth (:func:`observer_matrices`) per unit of ω_e. Chosen by measurement
#: (``pid-tuned`` on the paper hull, 300 s of course keeping, worst heading RMS of 3 seeds in
#: ss3/ss4/ss5; none: 0.97° in ss4): ω_e/3 6.4/7.4/12.8° (hard-over cycles: the filter's lag),
#: ω_e/1.5 3.7/4.9/5.4°, 1.4 ω_e 0.07/2.7/2.7°, 2.5 ω_e 0.12/0.26/1.6°.
KINEMATIC_BANDWIDTH_FACTOR = 2.5
#: Size of one leg's packed observer (Φ 5×5, Γ 5, L 5).
OBSERVER_SIZE = 35


def observer_matrices(
    nomoto_k: float, nomoto_t: float, omega_e: float, lam: float, sigma: float, tc: float, kinematic: bool = False
) -> list[float]:
    """The packed steady-state Kalman filter of one leg: Φ (25, row-major), Γ (5), L (5).

    The model (Fossen 2011, §11.3, with a first-order Nomoto hull), at the control period ``tc``::

        ẋ₁ = x₂,  ẋ₂ = −ω_e² x₁ − 2λω_e x₂ + 2λω_e σ w₁     (wave yaw ψ_w = x₂)
        ψ̇ = r,    ṙ = (−r + K (δ + b)) / T + (K/T) σ_δ w₂      (the hull, b a rudder bias)
        ḃ = σ_b w₃,   y = ψ + ψ_w + v                           (the compass)

    discretised exactly (ZOH on δ; Van Loan for the noise), the gain L of the stationary filter from
    the discrete Riccati equation (``scipy.linalg.solve_discrete_are``). The wave yaw's stationary
    variance is λω_e σ².

    ``kinematic``: no hull model (a controller without one): ṙ = q w₂, the yaw rate a random walk
    whose intensity would give a plain heading filter the bandwidth ω_b =
    :data:`KINEMATIC_BANDWIDTH_FACTOR` × ω_e against the compass noise (q = ω_b² σ_c √tc); the wave
    model, not a low-pass, separates the waves. No rudder and no bias (b decays in 1 s with no
    noise). ``nomoto_k`` and ``nomoto_t`` are then ignored.
    """
    from scipy.linalg import expm, solve_discrete_are

    w = max(omega_e, 1e-3)
    kw = 2.0 * lam * w * max(sigma, 1e-6)
    T = nomoto_t if abs(nomoto_t) > 1e-6 else 1e-6
    K = nomoto_k
    A = [[0.0, 1.0, 0.0, 0.0, 0.0], [-w * w, -2.0 * lam * w, 0.0, 0.0, 0.0], [0.0] * 5, [0.0] * 5, [0.0] * 5]
    A[2][3] = 1.0
    import numpy as np

    E = np.zeros((5, 3))
    E[1, 0] = kw
    if kinematic:
        A[4][4] = -1.0
        B = np.zeros(5)
        E[3, 1] = (KINEMATIC_BANDWIDTH_FACTOR * w) ** 2 * OBSERVER_COMPASS_NOISE_RAD * math.sqrt(tc)
    else:
        A[3][3] = -1.0 / T
        A[3][4] = K / T
        B = np.array([0.0, 0.0, 0.0, K / T, 0.0])
        E[3, 1] = abs(K / T) * OBSERVER_RUDDER_NOISE_RAD
        E[4, 2] = OBSERVER_BIAS_WALK_RAD / math.sqrt(abs(T))
    A = np.array(A)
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


# ---------------------------------------------------------------------------------------------
# the honest observer's schedule: one filter per (ω̂_e, wave-yaw size) cell of a log grid
# ---------------------------------------------------------------------------------------------

#: The wave model's relative damping the honest observer is designed with (Fossen 2011: ≈ 0.1 for a
#: JONSWAP sea); the sea's own is not known to the autopilot.
DESIGN_WAVE_DAMPING = 0.1
#: The schedule's encounter frequencies: log-spaced from SCHEDULE_OMEGA[0] to [1] rad/s, [2] points
#: (neighbours 13.7 % apart: the estimate is snapped to within 6.6 %).
SCHEDULE_OMEGA = (0.05, 3.0, 32)
#: The schedule's wave-yaw standard deviations [rad]: log-spaced, [2] points a factor 4 apart
#: (0.01° to 10.24°).
SCHEDULE_STD = (math.radians(0.01), math.radians(10.24), 6)
#: Filters in one schedule.
SCHEDULE_SIZE = SCHEDULE_OMEGA[2] * SCHEDULE_STD[2]


def schedule_index(omega_e: float, wave_yaw_std_rad: float) -> int:
    """The schedule's filter for the estimated sea: the nearest grid point in log ω and log σ."""
    w0, w1, nw = SCHEDULE_OMEGA
    s0, s1, ns = SCHEDULE_STD
    i = 0
    if omega_e >= w1:
        i = nw - 1
    elif omega_e > w0:
        x = math.log(omega_e / w0) / math.log(w1 / w0) * (nw - 1) + 0.5
        i = min(nw - 1, max(0, int(x)))  # x > 0: int() is floor, so nearest
    j = 0
    if wave_yaw_std_rad >= s1:
        j = ns - 1
    elif wave_yaw_std_rad > s0:
        x = math.log(wave_yaw_std_rad / s0) / math.log(s1 / s0) * (ns - 1) + 0.5
        j = min(ns - 1, max(0, int(x)))  # x > 0: int() is floor, so nearest
    return i * ns + j


def schedule_point(index: int) -> tuple[float, float]:
    """(ω_e [rad/s], wave-yaw standard deviation [rad]) of the schedule's filter ``index``."""
    i, j = divmod(int(index), SCHEDULE_STD[2])
    w0, w1, nw = SCHEDULE_OMEGA
    s0, s1, ns = SCHEDULE_STD
    return w0 * (w1 / w0) ** (i / (nw - 1)), s0 * (s1 / s0) ** (j / (ns - 1))


#: The schedules built in this process, by (model, control period): a hull model costs ~0.6 s once.
_SCHEDULES: dict[tuple, object] = {}


def observer_schedule(model: tuple[float, float] | None, tc: float):
    """Every filter of the honest observer for the controller's ``model`` (K [1/s], T [s]; None: kinematic).

    An array (:data:`SCHEDULE_SIZE`, :data:`OBSERVER_SIZE`), row ``schedule_index(ω, σ)`` the
    :func:`observer_matrices` of that grid point with the design damping; cached per process.
    """
    import numpy as np

    key = (None if model is None else (float(model[0]), float(model[1])), float(tc))
    tab = _SCHEDULES.get(key)
    if tab is None:
        tab = np.empty((SCHEDULE_SIZE, OBSERVER_SIZE))
        lam = DESIGN_WAVE_DAMPING
        for idx in range(SCHEDULE_SIZE):
            w, sd = schedule_point(idx)
            sigma = sd / math.sqrt(lam * w)
            if model is None:
                tab[idx] = observer_matrices(0.0, 1.0, w, lam, sigma, tc, kinematic=True)
            else:
                tab[idx] = observer_matrices(key[0][0], key[0][1], w, lam, sigma, tc)
        tab.setflags(write=False)
        _SCHEDULES[key] = tab
    return tab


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


# ---------------------------------------------------------------------------------------------
# the honest filters, as the engines and the wire autopilot run them
# ---------------------------------------------------------------------------------------------


def honest_filter(kind: str, tc: float, model: tuple[float, float] | None) -> tuple:
    """A fresh honest ``"notch"`` or ``"observer"`` at control period ``tc`` for a controller's ``model``.

    The state :func:`honest_filter_step` takes: (estimator settings, estimator state, control
    periods per estimate, observer schedule or None, observer state, notch states, notch
    coefficients with their ω). The estimator samples every
    :func:`~adpilot.control.wave_estimator.estimator_decimation` control periods.
    """
    import numpy as np

    if kind not in ("notch", "observer"):
        raise ValueError(f"honest filters are 'notch' and 'observer', not {kind!r}")
    dec = estimator_decimation(tc)
    par = estimator_params(dec * tc)
    sched = observer_schedule(model, tc) if kind == "observer" else None
    fc = np.zeros(6)
    fc[5] = math.nan
    return par, estimator_state(par), dec, sched, np.zeros(5), np.zeros(4), np.zeros(4), fc


def honest_filter_step(f: tuple, kc: int, tc: float, psi: float, r: float, delta_prev: float, first: bool):
    """One control instant of the honest ``notch`` or ``observer`` (the engines' shared sequence).

    ``f`` = (estimator settings, estimator state, samples per estimate, observer schedule or None,
    observer state (5), notch heading and rate states (4, 4), notch coefficients and their ω (6)).
    Every ``f[2]``-th control instant ``kc`` the estimator takes the compass ``psi``; the notch is
    placed at ω̂_e, or the observer's filter picked from the schedule by (ω̂_e, the high-passed
    heading's standard deviation). Returns the (heading, rate) the controller sees.
    """
    par, est, dec, sched, xh, fh, fr, fc = f
    if kc % dec == 0:
        estimator_step(par, est, psi)
    w = est[EST_OMEGA]
    if sched is not None:
        observer_step(sched[schedule_index(w, math.sqrt(est[EST_VAR]))], xh, psi, delta_prev, first)
        return float(xh[2]), float(xh[3])
    if first:
        fh[:] = psi
        fr[:] = r
    if w != fc[5]:
        fc[:5] = notch_coefficients(w, NOTCH_ZETA, tc)
        fc[5] = w
    return float(biquad_step(fc, fh, psi)), float(biquad_step(fc, fr, r))
