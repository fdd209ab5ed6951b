r"""The encounter frequency of the waves, estimated online from the measured heading alone.

A wave filter in front of a heading controller needs the frequency at which the waves meet the
ship, ω_e. It depends on the sea (its peak period), the ship's speed and its heading to the waves,
none of which an autopilot on a boat is told. Commercial adaptive autopilots estimate it from the
compass (Källström et al. 1979: a recursive fit of an ARMA model to the high-pass filtered yaw);
this module does a simple form of that:

1. the compass heading, unwrapped, through a Butterworth high-pass at ``cutoff_radps`` (two
   second-order sections, Tustin, at the sampling period h), which removes the ship's own slow
   heading changes and keeps the first-order wave yaw;
2. recursive least squares with forgetting (memory ``memory_s``) of the ARMA(2, 1) model
   y_k = a₁ y_{k−1} + a₂ y_{k−2} + c₁ e_{k−1} + e_k (extended least squares: e the a-posteriori
   residual): a narrow-band process at ω_e has the poles r e^{±iω_e h}, so a₁ = 2r cos(ω_e h) and
   a₂ = −r²;
3. ω̂_e = arccos(a₁ / 2√(−a₂)) / h, held at the previous estimate while the fit is not that of a
   resonance (a₂ ≥ 0 or |a₁| ≥ 2√(−a₂)), and kept in [``min_radps``, π/h).

It knows only the compass and the sampling period (no ship, no sea). Its limits: the waves must be
faster than the steering (the high-pass cannot separate them otherwise: a small boat in a long
sea), and a sea with two systems gives the stronger one's frequency. Measured on ten minutes of
course keeping (pid-tuned, seed 0, h = 0.5 s) on the paper hull, `kvlcc2-mmg`, `mariner-nl`,
`kvlcc2` and `ulcv-400` in ss3–ss6: the final estimate within 7.7 % of the sea's ω_e in 19 of 20
cases, 12 % high on `ulcv-400` in ss6; it stays within 10 % after 80–570 s.

Besides ω̂_e it keeps the exponentially weighted variance of the high-passed heading (the same
memory), the wave yaw's size as the compass shows it: with ω̂_e, the sea the honest wave filters of
:mod:`adpilot.control.heading_filter` are designed for.

The arithmetic is in pure scalar functions on flat arrays (:func:`estimator_params`,
:func:`estimator_state`, :func:`estimator_step`) so that the compiled engine compiles the same
code; :class:`EncounterFrequencyEstimator` wraps them.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError, check_finite_positive, check_in_range

__all__ = [
    "ESTIMATOR_PERIOD_S",
    "EST_OMEGA",
    "EST_STATE_SIZE",
    "EST_VAR",
    "EncounterFrequencyEstimator",
    "estimator_decimation",
    "estimator_params",
    "estimator_state",
    "estimator_step",
    "highpass_coefficients",
]

#: The sampling period the simulator's and the wire autopilot's estimator aims at [s]: the
#: controller's period times the whole number nearest to this (at least 1). Short enough for waves
#: up to ~6 rad/s, long enough that a resonance of 0.5–2 rad/s is far from z = 1 in the fit.
ESTIMATOR_PERIOD_S = 0.5
#: Size of the estimator's flat state (:func:`estimator_state`); where ω̂_e and the variance are.
EST_STATE_SIZE = 28
EST_OMEGA = 1
EST_VAR = 27


def highpass_coefficients(cutoff_radps: float, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(b, a) of the second-order Butterworth high-pass at ``cutoff_radps``, Tustin at ``period_s`` (a[0] = 1).

    The cutoff is pre-warped, so the discrete filter's −3 dB point is at ``cutoff_radps``.
    """
    k = 2.0 / period_s
    wc = k * math.tan(cutoff_radps * period_s / 2.0)  # pre-warped analogue cutoff
    # H(s) = s² / (s² + √2 wc s + wc²), s = k (1 − z⁻¹)/(1 + z⁻¹)
    a0 = k * k + math.sqrt(2.0) * wc * k + wc * wc
    b = np.array([k * k, -2.0 * k * k, k * k]) / a0
    a = np.array([a0, 2.0 * (wc * wc - k * k), k * k - math.sqrt(2.0) * wc * k + wc * wc]) / a0
    return b, a


def estimator_decimation(control_period_s: float) -> int:
    """How many control periods one estimator sample spans: round(:data:`ESTIMATOR_PERIOD_S` / period), ≥ 1."""
    return max(1, round(ESTIMATOR_PERIOD_S / float(control_period_s)))


def estimator_params(
    period_s: float,
    cutoff_radps: float = 0.3,
    memory_s: float = 120.0,
    initial_radps: float = 0.6,
    min_radps: float = 0.05,
    sections: int = 2,
    ma_order: int = 1,
) -> np.ndarray:
    """The estimator's packed settings (validated; :class:`EncounterFrequencyEstimator` says what they mean).

    Layout: [h, forgetting factor, min, max, b0, b1, b2, a1, a2, sections, ma order, initial].
    """
    h = check_finite_positive("period_s", period_s)
    nyquist = math.pi / h
    cutoff = check_in_range("cutoff_radps", cutoff_radps, 0.0, nyquist, lo_open=True, hi_open=True)
    memory = check_finite_positive("memory_s", memory_s)
    lo = check_in_range("min_radps", min_radps, 0.0, nyquist, lo_open=True, hi_open=True)
    initial = check_in_range("initial_radps", initial_radps, lo, nyquist, hi_open=True)
    if isinstance(sections, bool) or sections not in (1, 2):
        raise ConfigError("sections", sections, "must be 1 or 2 (second-order sections of the high-pass)")
    if isinstance(ma_order, bool) or ma_order not in (0, 1):
        raise ConfigError("ma_order", ma_order, "must be 0 (an AR(2) fit) or 1 (ARMA(2, 1))")
    b, a = highpass_coefficients(cutoff, h)
    return np.array(
        [h, math.exp(-h / memory), lo, nyquist * 0.999, b[0], b[1], b[2], a[1], a[2], sections, ma_order, initial]
    )


def estimator_state(par: np.ndarray) -> np.ndarray:
    """A fresh state for ``par``: no samples, the initial estimate (layout in :func:`estimator_step`)."""
    st = np.zeros(EST_STATE_SIZE)
    h, initial, q = par[0], par[11], int(par[10])
    st[1] = initial
    st[3] = math.nan
    r = 0.9
    st[14] = 2.0 * r * math.cos(initial * h)
    st[15] = -r * r
    n = 2 + q
    for i in range(n):
        st[17 + 3 * i + i] = 1e3
    return st


def estimator_step(par, st, heading_rad: float) -> float:
    """Take one compass heading [rad] into the state ``st``; return ω̂_e [rad/s] (module docstring).

    ``st``: [samples, ω̂_e, unwrapped heading, previous heading, high-pass inputs (2 × 2) and
    outputs (2 × 2), the high-passed heading's last two samples, θ = (a₁, a₂, c₁), P (3 × 3,
    row-major), the last residual, the high-passed heading's variance [rad²]]. A non-finite
    heading changes nothing.
    """
    if not math.isfinite(heading_rad):
        return st[1]
    if math.isnan(st[3]):
        st[2] = heading_rad
    else:
        st[2] += (heading_rad - st[3] + math.pi) % (2.0 * math.pi) - math.pi
    st[3] = heading_rad
    x = st[2]
    if st[0] == 0.0:  # start the high-pass at rest on the first heading (no step into it)
        st[4] = x
        st[5] = x
    lam = par[1]
    for s in range(int(par[9])):
        i = 4 + 2 * s
        o = 8 + 2 * s
        yk = par[4] * x + par[5] * st[i] + par[6] * st[i + 1] - par[7] * st[o] - par[8] * st[o + 1]
        st[i + 1] = st[i]
        st[i] = x
        st[o + 1] = st[o]
        st[o] = yk
        x = yk
    y = x
    y1 = st[12]
    y2 = st[13]
    st[13] = y1
    st[12] = y
    st[0] += 1.0
    st[27] = lam * st[27] + (1.0 - lam) * y * y
    if st[0] < 4.0:
        return st[1]
    q = int(par[10])
    n = 2 + q
    phi0 = y1
    phi1 = y2
    phi2 = st[26]
    # P φ, φᵀ P φ
    pp0 = st[17] * phi0 + st[18] * phi1 + (st[19] * phi2 if q else 0.0)
    pp1 = st[20] * phi0 + st[21] * phi1 + (st[22] * phi2 if q else 0.0)
    pp2 = (st[23] * phi0 + st[24] * phi1 + st[25] * phi2) if q else 0.0
    denom = lam + phi0 * pp0 + phi1 * pp1 + phi2 * pp2
    g0 = pp0 / denom
    g1 = pp1 / denom
    g2 = pp2 / denom
    pred = st[14] * phi0 + st[15] * phi1 + (st[16] * phi2 if q else 0.0)
    err = y - pred
    st[14] += g0 * err
    st[15] += g1 * err
    if q:
        st[16] += g2 * err
        st[26] = y - (st[14] * phi0 + st[15] * phi1 + st[16] * phi2)  # the a-posteriori residual
    g = (g0, g1, g2)
    pv = (pp0, pp1, pp2)
    tr = 0.0
    for i in range(n):
        for j in range(n):
            st[17 + 3 * i + j] = (st[17 + 3 * i + j] - g[i] * pv[j]) / lam
    for i in range(n):
        for j in range(i + 1, n):
            m = 0.5 * (st[17 + 3 * i + j] + st[17 + 3 * j + i])
            st[17 + 3 * i + j] = m
            st[17 + 3 * j + i] = m
        tr += st[17 + 4 * i]
    if tr > 1e6:  # no wind-up without excitation (a calm sea)
        f = 1e6 / tr
        for i in range(9):
            st[17 + i] *= f
    a1 = st[14]
    a2 = st[15]
    if a2 < 0.0:
        r = math.sqrt(-a2)
        c = a1 / (2.0 * r)
        if -1.0 < c < 1.0:
            w = math.acos(c) / par[0]
            st[1] = min(max(w, par[2]), par[3])
    return st[1]


class EncounterFrequencyEstimator:
    """Online ω_e [rad/s] from compass headings sampled every ``period_s`` (module docstring).

    Parameters
    ----------
    period_s : float
        The sampling period h [s] of :meth:`update` (the controller's period).
    cutoff_radps : float
        The high-pass cutoff [rad/s] (default 0.3: below the encounter frequencies of sea states 3–6
        met head on to abeam, 0.7–1.6 rad/s, above the steering of ships longer than ~50 m).
    memory_s : float
        The RLS memory [s]: forgetting factor exp(−h / memory).
    initial_radps : float
        The estimate before the fit has found a resonance [rad/s].
    min_radps : float
        The smallest estimate [rad/s].
    sections : {1, 2}
        Second-order sections of the high-pass (default 2: fourth order, so that the ship's own
        slow heading changes do not pull the fit below the waves' frequency).
    ma_order : {0, 1}
        The order of the moving-average part fitted with the AR(2) by extended least squares
        (default 1): the sampled wave yaw is an ARMA(2, 1) process, and a plain AR(2) fit of it is
        biased (measured: 10–25 % high on the sea states here).
    """

    def __init__(
        self,
        period_s: float,
        cutoff_radps: float = 0.3,
        memory_s: float = 120.0,
        initial_radps: float = 0.6,
        min_radps: float = 0.05,
        sections: int = 2,
        ma_order: int = 1,
    ) -> None:
        self.par = estimator_params(period_s, cutoff_radps, memory_s, initial_radps, min_radps, sections, ma_order)
        self.h = float(self.par[0])
        self.reset()

    def reset(self) -> None:
        """Forget everything: no samples, the initial estimate."""
        self.state = estimator_state(self.par)

    @property
    def omega(self) -> float:
        """ω̂_e now [rad/s]."""
        return float(self.state[EST_OMEGA])

    @property
    def wave_yaw_std_rad(self) -> float:
        """The high-passed heading's standard deviation now [rad] (the wave yaw the compass shows)."""
        return math.sqrt(self.state[EST_VAR])

    @property
    def n(self) -> int:
        """Headings taken since the last reset."""
        return int(self.state[0])

    def update(self, heading_rad: float) -> float:
        """Take one compass heading [rad]; return ω̂_e [rad/s] (the previous estimate for a non-finite heading)."""
        return float(estimator_step(self.par, self.state, float(heading_rad)))
