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
cases, 12 % high on `ulcv-400` in ss6; it stays within 10 % after 80–570 s. It is not yet the
observer's (the limits issue): the simulator's wave observer still takes the sea's ω_e.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import check_finite_positive, check_in_range

__all__ = ["EncounterFrequencyEstimator", "highpass_coefficients"]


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
    sections : int
        Second-order sections of the high-pass (default 2: fourth order, so that the ship's own
        slow heading changes do not pull the fit below the waves' frequency).
    ma_order : int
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
        self.h = check_finite_positive("period_s", period_s)
        nyquist = math.pi / self.h
        self.cutoff = check_in_range("cutoff_radps", cutoff_radps, 0.0, nyquist, lo_open=True, hi_open=True)
        self.memory = check_finite_positive("memory_s", memory_s)
        self.min = check_in_range("min_radps", min_radps, 0.0, nyquist, lo_open=True, hi_open=True)
        self.initial = check_in_range("initial_radps", initial_radps, self.min, nyquist, hi_open=True)
        self.b, self.a = highpass_coefficients(self.cutoff, self.h)
        self.sections = int(sections)
        self.q = int(ma_order)
        self.lam = math.exp(-self.h / self.memory)
        self.reset()

    def reset(self) -> None:
        """Forget everything: no samples, the initial estimate."""
        self.n = 0
        self.omega = self.initial
        self._unwrapped = 0.0
        self._prev = math.nan
        self._hx = [[0.0, 0.0] for _ in range(self.sections)]  # each section's last two inputs
        self._hy = [[0.0, 0.0] for _ in range(self.sections)]  # and outputs
        self._y = [0.0, 0.0]  # the high-passed heading's last two samples
        r = 0.9
        self.theta = np.concatenate([[2.0 * r * math.cos(self.initial * self.h), -r * r], np.zeros(self.q)])
        self.P = np.eye(2 + self.q) * 1e3
        self._e = [0.0] * self.q  # the last residuals (the MA part's regressors: extended least squares)

    def update(self, heading_rad: float) -> float:
        """Take one compass heading [rad]; return ω̂_e [rad/s] (the previous estimate for a non-finite heading)."""
        if not math.isfinite(heading_rad):
            return self.omega
        if math.isnan(self._prev):
            self._unwrapped = heading_rad
        else:
            self._unwrapped += (heading_rad - self._prev + math.pi) % (2.0 * math.pi) - math.pi
        self._prev = heading_rad
        x = self._unwrapped
        if self.n == 0:  # start the high-pass at rest on the first heading (no step into it)
            self._hx[0] = [x, x]
        b, a = self.b, self.a
        for hx, hy in zip(self._hx, self._hy, strict=True):
            yk = b[0] * x + b[1] * hx[0] + b[2] * hx[1] - a[1] * hy[0] - a[2] * hy[1]
            hx[1], hx[0] = hx[0], x
            hy[1], hy[0] = hy[0], yk
            x = yk
        y = x
        y1, y2 = self._y
        self._y = [y, y1]
        self.n += 1
        if self.n < 4:
            return self.omega
        phi = np.array([y1, y2, *self._e])
        Pphi = self.P @ phi
        denom = self.lam + float(phi @ Pphi)
        K = Pphi / denom
        self.theta = self.theta + K * (y - float(self.theta @ phi))
        if self.q:  # the a-posteriori residual
            self._e = [y - float(self.theta @ phi), *self._e[:-1]]
        self.P = (self.P - np.outer(K, Pphi)) / self.lam
        self.P = 0.5 * (self.P + self.P.T)
        if np.trace(self.P) > 1e6:  # no wind-up without excitation (a calm sea)
            self.P *= 1e6 / np.trace(self.P)
        a1, a2 = float(self.theta[0]), float(self.theta[1])
        if a2 < 0.0:
            r = math.sqrt(-a2)
            c = a1 / (2.0 * r)
            if -1.0 < c < 1.0:
                w = math.acos(c) / self.h
                self.omega = min(max(w, self.min), math.pi / self.h * 0.999)
        return self.omega
