r"""``learned``: a heading policy that identifies the ship online, its coefficients learned on random hulls.

Issue 19. One policy for any hull, trained once on a distribution of hulls wider than the benchmark
(:mod:`adpilot.sim.batched`, :mod:`adpilot.experiments.policy_search`), with no model of the run's
ship at run time: what it knows of the ship is its length and speed (the ship time τ_s = L/U, the
prime system's unit of time) and the rudder's limits, and what it measures.

**The adaptation module** (Kumar et al. 2021's role, by recursive least squares): every control
period it regresses the first-order Nomoto model in prime units on the measured yaw rate and the
applied rudder,

.. math::

    \frac{r_{k+1}-r_k}{h}\,\tau_s^2 = \alpha'\,\tilde u_k - \beta'\,\bar r_k\,\tau_s + c',
    \qquad u = \frac{\text{rudder\_sign}\cdot\delta}{\delta_{max}},

(r̄ the period's mean rate, ũ the period's mean effort through a first-order lag T_f: the hull's
fast lag, the T₂ of the second-order Nomoto model, which a plain first-order fit would put into
c), so α = α'/τ_s² is the yaw acceleration of full rudder,
β = β'/τ_s = 1/T the yaw damping (negative on a directionally unstable hull) and c = c'/τ_s² a
steady yaw acceleration (a current, the wind, an asymmetry). It starts from a learned prior (the
same for every hull in prime units), forgets with a learned time constant, only while the data
excite it, and the estimate is projected onto a box (so a bad stretch of data cannot make it
unbounded or give α the wrong sign: safe by construction).

**The policy**: the time-optimal structure of a course change with a rate-limited rudder, a
switching curve, with coefficients learned by policy search. With the heading error e toward the
set-point and v the yaw rate toward it, the distance needed to stop the turn with full opposite
rudder from the first-order model is

.. math::

    D(v) = \frac{\alpha}{\beta^2}\Big(x - \ln(1+x)\Big),\quad x = \frac{\beta v}{\alpha}
    \qquad(\to v^2/2\alpha \text{ as } \beta \to 0;\ \infty \text{ if } 1 + x \le 0),

Before it, while the rudder swings over from the toward-effort u_t now (t_rev = 2δ_max/δ̇_max),
the rate is v(t) = v + α(u_t t − t²/t_rev) and the heading advances d(t) = v t + α t² (u_t/2 −
t/3t_rev) for the swing's t_sw = t_rev (1 + u_t)/2; d_sw is the most it advances, d_sw = max(0,
d(t_e)), at t_e = t_sw or at the later root t* of v(t) if the turn stops during the swing (a small
course change or a slow rudder: the heading's extreme is at t*, not at t_sw), or now if it only
turns away; it leaves the swing at v₁ = v(t_e); the hull's own lag adds c_lag τ_s v. (Format 1
policies took the swing to its end even when the turn had stopped, which underestimates the
stop on small changes and slow rudders, the policy's most frequent overshoot.) (Modelling the lag as a
delay during which the yaw acceleration goes on was tried and trained worse: 1.05 against 0.87 on
validation; the sway–yaw coupling answers a rudder reversal at once in part.) The switching
function and the command are

.. math::

    \sigma = |e| - c_{sw} d_{sw} - k_b D(v_1) - c_{lag}\tau_s v,\qquad
    u = \mathrm{sign}(e)\,\mathrm{sat}\!\Big(\frac{\sigma}{\varepsilon}\Big) - c_{ff}\,\frac{c}{\alpha},
    \qquad \varepsilon = c_\varepsilon\,\alpha\,\tau_s^2,

a full-rudder turn that brakes along the curve, a PD law inside the boundary layer ε near the
set-point (ε also at most c_Δ × the leg's course change, in a harmonic mean: the settling band is
2 % of it), and the estimated steady moment cancelled. The eleven coefficients of :data:`PARAM_NAMES`
(the two priors, the forgetting time, the initial uncertainty, the lag and the layers included) are what training
learns; every one is dimensionless, so one set serves a 6 m USV and a 400 m tanker.

The functions below are pure and take arrays: the batched training environment
(:mod:`adpilot.sim.batched`) and this controller call the same ones.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from .base import ControlContext, Controller, Observation

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "PARAM_NAMES",
    "LearnedConfig",
    "LearnedController",
    "NomotoEstimator",
    "braking_distance",
    "lag_step",
    "load_policy_file",
    "policy_effort",
    "rls_init",
    "rls_step",
    "save_policy_file",
]

#: The learned coefficients, in this order (see module docstring).
PARAM_NAMES = (
    "brake_margin",  # k_b ≥ 0
    "swing_factor",  # c_sw
    "lag_factor",  # c_lag
    "log_layer",  # ln c_ε
    "feedforward",  # c_ff
    "log_alpha_prior",  # ln α'₀
    "beta_prior",  # β'₀
    "log_forget",  # ln(τ_forget / τ_s)
    "log_p0",  # ln of the prior's variance of α', β' (c': × C_PRIOR_RATIO)
    "log_lag",  # ln(T_f / τ_s): the hull's lag the regressor's effort is filtered with
    "log_layer_step",  # ln c_Δ: the boundary layer is at most c_Δ × the leg's course change
)
#: A hand-set start for training (and the prior of the search).
START = (
    1.0,
    1.0,
    0.3,
    math.log(0.05),
    0.5,
    math.log(0.45),
    0.05,
    math.log(5.0),
    math.log(0.1),
    math.log(0.35),
    math.log(0.1),
)
#: The box the estimate is projected onto, in prime units: α' (≥, ≤), β', |c'|.
ALPHA_RANGE = (0.005, 5.0)
BETA_RANGE = (-0.5, 3.0)
C_MAX = 0.5
#: The steady acceleration c' starts this much more certain (× the variance of α', β'): a steady yaw
#: moment is rare and small, and with the same prior variance the first seconds of a turn (before
#: the rate builds up) are explained by c' instead of α'.
C_PRIOR_RATIO = 1e-2
#: No forgetting while the regressor is this small (the loop holds a course: nothing to learn from).
EXCITATION = 1e-4
#: The covariance is kept at or below this trace.
P_MAX = 100.0
#: The smallest course change the layer is scaled by [rad] (course keeping: a leg that starts on course).
MIN_STEP_RAD = math.radians(1.0)
#: The unlimited rudder's scale of a normalised effort of 1 [rad] (paper mode) and its swing time.
UNLIMITED_SCALE_RAD = math.radians(35.0)

FORMAT = "adpilot-learned-policy"
#: 2: the swing's heading extreme (the turn stopping during the swing); format 1 files were trained for
#: the earlier switching law and are refused (retrain them).
FORMAT_VERSION = 2

_PARAM_RANGES = {
    "brake_margin": (0.0, 5.0),
    "swing_factor": (-2.0, 5.0),
    "lag_factor": (-2.0, 5.0),
    "log_layer": (math.log(1e-4), math.log(10.0)),
    "feedforward": (0.0, 2.0),
    "log_alpha_prior": (math.log(ALPHA_RANGE[0]), math.log(ALPHA_RANGE[1])),
    "beta_prior": BETA_RANGE,
    "log_forget": (math.log(0.1), math.log(1e4)),
    "log_p0": (math.log(1e-6), math.log(P_MAX / 3.0)),
    "log_lag": (math.log(1e-3), math.log(3.0)),
    "log_layer_step": (math.log(1e-3), math.log(10.0)),
}


def clip_params(p: np.ndarray) -> np.ndarray:
    """``p`` (…, 11) clipped into each coefficient's allowed range (the search's box)."""
    lo = np.array([_PARAM_RANGES[n][0] for n in PARAM_NAMES])
    hi = np.array([_PARAM_RANGES[n][1] for n in PARAM_NAMES])
    return np.clip(p, lo, hi)


def check_params(values: Any, where: str = "controller.params") -> tuple[float, ...]:
    """The 11 coefficients as floats, each finite and in its range; else a one-line error naming it."""
    if not isinstance(values, (list, tuple, np.ndarray)) or len(values) != len(PARAM_NAMES):
        raise ConfigError(where, values, f"must be a list of {len(PARAM_NAMES)} numbers: {list(PARAM_NAMES)}")
    out = []
    for name, v in zip(PARAM_NAMES, values, strict=True):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
            raise ConfigError(f"{where}.{name}", v, "must be a finite number")
        lo, hi = _PARAM_RANGES[name]
        if not lo <= float(v) <= hi:
            raise ConfigError(f"{where}.{name}", v, f"must be in [{lo:.4g}, {hi:.4g}]")
        out.append(float(v))
    return tuple(out)


# ---------------------------------------------------------------------------------------------
# the pure functions (arrays or floats): one implementation for the controller and the batched trainer
# ---------------------------------------------------------------------------------------------


def braking_distance(v: np.ndarray, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """Heading [rad] turned while stopping a turn of rate ``v`` ≥ 0 [rad/s] with full opposite effort.

    First-order model v̇ = −α − β v (α > 0 [rad/s²], β [1/s]; module docstring): (α/β²)(x − ln(1 + x)),
    x = βv/α; the series v²/2α (1 − 2x/3 + x²/2) for |x| < 10⁻³; ∞ when the turn cannot be stopped
    (1 + x ≤ 0, an unstable hull turning faster than full rudder can hold).
    """
    v = np.maximum(v, 0.0)
    x = beta * v / alpha
    small = np.abs(x) < 1e-3
    xs = np.where(small | (x <= -1.0), 0.5, x)  # placeholders where the formula is not used
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        exact = (alpha / (beta * beta)) * (xs - np.log1p(xs))
    series = v * v / (2.0 * alpha) * (1.0 - 2.0 * x / 3.0 + 0.5 * x * x)
    return np.where(x <= -1.0, np.inf, np.where(small, series, exact))


def policy_effort(
    e: np.ndarray,
    r: np.ndarray,
    u_applied: np.ndarray,
    alpha: np.ndarray,
    beta: np.ndarray,
    c: np.ndarray,
    tau_s: np.ndarray,
    t_rev: np.ndarray,
    params: np.ndarray,
    step: np.ndarray,
) -> np.ndarray:
    """The normalised turning effort u ∈ [−1, 1] (module docstring).

    Parameters
    ----------
    e : array
        Heading error wrap(set-point − heading) [rad].
    r : array
        Measured yaw rate [rad/s] (positive: toward positive heading).
    u_applied : array
        The applied effort rudder_sign·δ/δ_max now.
    alpha, beta, c : array
        The estimate: yaw acceleration of full effort [rad/s²] (> 0), damping [1/s], steady
        acceleration [rad/s²].
    tau_s : array
        Ship time L/U [s].
    t_rev : array
        Time to swing the rudder from one limit to the other [s] (0 for an unlimited rudder).
    params : array, shape (..., 11)
        The coefficients of :data:`PARAM_NAMES` (the leading axes broadcast against the others).
    step : array
        |course change| of the running leg [rad] (|e| when its set-point was given; > 0).
    """
    kb, csw, clag, loglayer, cff = (params[..., i] for i in range(5))
    s = np.where(e < 0.0, -1.0, 1.0)
    err = np.abs(e)
    v = s * r
    ut = s * u_applied
    t_sw = t_rev * 0.5 * (1.0 + ut)
    # the swing from effort ut toward −1 at the rudder's rate (first-order model without damping):
    # v(t) = v + α(ut·t − t²/t_rev), heading advance d(t); d_sw is the most it advances during the
    # swing (t_sw), at t_e: t_sw, or the later root t* of v (the turn stops during the swing), or
    # now (t_e = 0: it only turns away); the rate it leaves; then the full-rudder stop from that rate
    tr = np.maximum(t_rev, 1e-300)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        disc = ut * ut + 4.0 * v / (alpha * tr)
        t_stop = np.where(disc >= 0.0, 0.5 * tr * (ut + np.sqrt(np.maximum(disc, 0.0))), 0.0)
    t_end = np.clip(t_stop, 0.0, t_sw)
    d_sw = v * t_end + alpha * t_end * t_end * (0.5 * ut - t_end / (3.0 * tr))
    t_end = np.where(d_sw > 0.0, t_end, 0.0)
    d_sw = np.maximum(d_sw, 0.0)
    v1 = v + alpha * t_end * (ut - t_end / tr)
    brake = kb * braking_distance(np.maximum(v1, 0.0), alpha, beta)
    sigma = err - csw * d_sw - brake - clag * tau_s * v
    eps = np.exp(loglayer) * alpha * tau_s * tau_s
    eps = 1.0 / (1.0 / eps + 1.0 / (np.exp(params[..., 10]) * step))
    u = s * np.clip(sigma / eps, -1.0, 1.0) - cff * c / alpha
    return np.clip(u, -1.0, 1.0)


def lag_step(uf: np.ndarray, u_mean: np.ndarray, h: np.ndarray, tau_s: np.ndarray, log_lag: np.ndarray) -> np.ndarray:
    """The lag-filtered effort after one period: ũ ← ũ + (1 − e^{−h/T_f})(ū − ũ), T_f = τ_s e^{log_lag}."""
    return uf + (1.0 - np.exp(-h / (tau_s * np.exp(log_lag)))) * (u_mean - uf)


def rls_init(params: np.ndarray, shape: tuple[int, ...] = ()) -> tuple[np.ndarray, np.ndarray]:
    """(θ, P): the prior estimate [α', β', c'] (prime units) and its covariance, of leading ``shape``."""
    p = np.asarray(params, dtype=float)
    theta = np.stack([np.exp(p[..., 5]), p[..., 6], np.zeros_like(p[..., 6])], axis=-1)
    theta = np.broadcast_to(theta, (*shape, 3)).copy() if shape else theta.copy()
    var = np.exp(p[..., 8])
    P = np.diag([1.0, 1.0, C_PRIOR_RATIO]) * np.asarray(var)[..., None, None]
    P = np.broadcast_to(P, (*shape, 3, 3)).copy() if shape else P.copy()
    return theta, P


def rls_step(
    theta: np.ndarray,
    P: np.ndarray,
    u_mean: np.ndarray,
    r0: np.ndarray,
    r1: np.ndarray,
    h: np.ndarray,
    tau_s: np.ndarray,
    log_forget: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """One RLS update of θ = [α', β', c'] (…, 3) and P (…, 3, 3) from one control period (module docstring).

    ``u_mean`` the period's mean effort, ``r0``/``r1`` the measured yaw rate [rad/s] at its start and
    end, ``h`` its length [s]. Forgetting factor λ = exp(−h / (τ_s e^{log_forget})) while the
    regressor excites (|φ|² > :data:`EXCITATION` beyond the constant), else 1; θ projected onto the
    box of :data:`ALPHA_RANGE`, :data:`BETA_RANGE`, ±:data:`C_MAX`; trace P ≤ :data:`P_MAX`.
    Returns new arrays.
    """
    y = (r1 - r0) / h * tau_s * tau_s
    rb = -0.5 * (r0 + r1) * tau_s
    phi = np.stack([u_mean, rb, np.ones_like(rb)], axis=-1)
    excite = u_mean * u_mean + rb * rb > EXCITATION
    lam = np.where(excite, np.exp(-h / (tau_s * np.exp(log_forget))), 1.0)
    Pphi = np.einsum("...ij,...j->...i", P, phi)
    denom = lam + np.einsum("...i,...i->...", phi, Pphi)
    K = Pphi / denom[..., None]
    resid = y - np.einsum("...i,...i->...", phi, theta)
    theta = theta + K * resid[..., None]
    P = (P - K[..., :, None] * Pphi[..., None, :]) / lam[..., None, None]
    P = 0.5 * (P + np.swapaxes(P, -1, -2))
    tr = np.trace(P, axis1=-2, axis2=-1)
    P = P * np.minimum(1.0, P_MAX / np.maximum(tr, 1e-300))[..., None, None]
    theta = np.stack(
        [
            np.clip(theta[..., 0], *ALPHA_RANGE),
            np.clip(theta[..., 1], *BETA_RANGE),
            np.clip(theta[..., 2], -C_MAX, C_MAX),
        ],
        axis=-1,
    )
    return theta, P


def physical_estimate(theta: np.ndarray, tau_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(α [rad/s²], β [1/s], c [rad/s²]) of the prime estimate θ for ship time ``tau_s``."""
    return theta[..., 0] / (tau_s * tau_s), theta[..., 1] / tau_s, theta[..., 2] / (tau_s * tau_s)


class NomotoEstimator:
    """The adaptation module alone: the online first-order Nomoto estimate of :class:`LearnedController`.

    The same pure functions (:func:`rls_init`, :func:`lag_step`, :func:`rls_step`,
    :func:`physical_estimate`) in the same order as the controller's ``learn``, so that another
    controller (the adaptive MPC) identifies the ship exactly as ``learned`` does; a test pins the
    two estimates to each other over a run.

    Parameters
    ----------
    params : array (11,)
        The learned coefficients (:data:`PARAM_NAMES`); the estimator uses the priors, the
        forgetting time, the prior's variance and the lag (indices 5–9).
    tau_s : float
        Ship time L/U [s].
    rudder_sign, max_rudder_rad : float
        The effort is u = rudder_sign·δ/δ_max.
    """

    def __init__(self, params, tau_s: float, rudder_sign: float, max_rudder_rad: float) -> None:
        self._p = np.asarray(params, dtype=float)
        self.tau_s = float(tau_s)
        self.rudder_sign = float(rudder_sign)
        self.dmax = UNLIMITED_SCALE_RAD if math.isinf(max_rudder_rad) else float(max_rudder_rad)
        self.reset()

    def reset(self) -> None:
        """The prior estimate; the rudder midships."""
        self.theta, self.P = rls_init(self._p)
        self.begin_episode()

    def begin_episode(self) -> None:
        """The rudder midships and the lag's state at 0 (the estimate is kept)."""
        self.u_now = 0.0
        self.uf = 0.0

    @property
    def lag_s(self) -> float:
        """T_f [s], the lag of the effort in the regression."""
        return float(self.tau_s * math.exp(self._p[9]))

    def update(self, r0: float, r1: float, applied_rudder: float, h: float, learning: bool = True) -> None:
        """One control period of ``h`` [s]: the yaw rate went r0 → r1 [rad/s], the rudder ended at applied_rudder."""
        u_end = self.rudder_sign * applied_rudder / self.dmax if math.isfinite(applied_rudder) else self.u_now
        u_mean = 0.5 * (self.u_now + u_end)
        self.u_now = u_end
        uf0 = self.uf
        self.uf = float(
            lag_step(np.float64(uf0), np.float64(u_mean), np.float64(h), np.float64(self.tau_s), self._p[9])
        )
        u_reg = 0.5 * (uf0 + self.uf)
        if not learning or not (math.isfinite(r0) and math.isfinite(r1)):
            return
        th, P = rls_step(
            self.theta, self.P, np.float64(u_reg), np.float64(r0), np.float64(r1), np.float64(h),
            np.float64(self.tau_s), self._p[7],
        )  # fmt: skip
        if np.all(np.isfinite(th)) and np.all(np.isfinite(P)):
            self.theta, self.P = th, P

    def physical(self) -> tuple[float, float, float]:
        """(α [rad/s² per unit effort], β [1/s], c [rad/s²]) now."""
        a, b, c = physical_estimate(self.theta, np.float64(self.tau_s))
        return float(a), float(b), float(c)

    def prior_nomoto(self) -> tuple[float, float] | None:
        """The prior estimate as a first-order Nomoto model (K [1/s], T = 1/β [s]; T < 0 for an unstable prior).

        None if β is 0 (no Nomoto form) or the prior is not finite.
        """
        th, _ = rls_init(self._p)
        a, b, _ = physical_estimate(th, np.float64(self.tau_s))
        a, b = float(a), float(b)
        if not (math.isfinite(a) and math.isfinite(b) and b != 0.0):
            return None
        return a * self.rudder_sign / (self.dmax * b), 1.0 / b


# ---------------------------------------------------------------------------------------------
# the controller
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LearnedConfig:
    """Options of the ``learned`` controller.

    Parameters
    ----------
    params : tuple of 11 floats
        The learned coefficients (:data:`PARAM_NAMES`).
    learning : bool
        True: the estimator adapts online; False: the frozen copy, which keeps its prior estimate.
    ship_time_s : float
        τ_s = L/U [s]; 0 (default): the run ship's, from its length and speed.
    name : str
    source : str
        Where the coefficients came from (a training run), recorded with results.
    """

    params: tuple[float, ...] = START
    learning: bool = True
    ship_time_s: float = 0.0
    name: str = "learned"
    source: str = "start"

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", check_params(self.params))
        if not isinstance(self.learning, bool):
            raise ConfigError("controller.learning", self.learning, "must be true or false")
        st = self.ship_time_s
        if isinstance(st, bool) or not isinstance(st, (int, float)) or not math.isfinite(st) or st < 0:
            raise ConfigError("controller.ship_time_s", st, "must be a finite number >= 0 (0: the run ship's L/U)")
        for f in ("name", "source"):
            if not isinstance(getattr(self, f), str):
                raise ConfigError(f"controller.{f}", getattr(self, f), "must be a string")


class LearnedController(Controller):
    """The ``learned`` heading policy (module docstring): ``act`` uses the estimate, ``learn`` updates it."""

    #: No compiled kernel (the engines run it in Python without a notice, as the MPC and the policies).
    kernel = False

    def __init__(self, cfg: LearnedConfig, context: ControlContext, ship_time_s: float) -> None:
        super().__init__(context)
        self.cfg = cfg
        self.name = cfg.name
        if not (math.isfinite(ship_time_s) and ship_time_s > 0.0):
            raise ConfigError("ship", ship_time_s, "the learned policy needs a ship time L/U > 0 s")
        self.tau_s = float(cfg.ship_time_s or ship_time_s)
        self._p = np.asarray(cfg.params, dtype=float)
        ctx = context
        self._dmax = UNLIMITED_SCALE_RAD if math.isinf(ctx.max_rudder_rad) else ctx.max_rudder_rad
        rate = ctx.max_rudder_rate_radps
        self.t_rev = 0.0 if math.isinf(rate) else 2.0 * self._dmax / rate
        self._est = NomotoEstimator(self._p, self.tau_s, ctx.rudder_sign, ctx.max_rudder_rad)
        self.reset()

    def filter_model(self) -> tuple[float, float] | None:
        """The prior of the model it identifies, as a first-order Nomoto model (K [1/s], T [s])."""
        return self._est.prior_nomoto()

    # -- state ------------------------------------------------------------------------------------
    @property
    def theta(self) -> np.ndarray:
        """The estimate [α', β', c'] in prime units (the adaptation module's, :class:`NomotoEstimator`)."""
        return self._est.theta

    @theta.setter
    def theta(self, value: np.ndarray) -> None:
        self._est.theta = value

    @property
    def P(self) -> np.ndarray:  # noqa: N802 - the covariance's usual name
        """The estimate's covariance (3 × 3)."""
        return self._est.P

    @P.setter
    def P(self, value: np.ndarray) -> None:  # noqa: N802
        self._est.P = value

    def reset(self, rng: np.random.Generator | None = None) -> None:  # noqa: D102 - deterministic: rng unused
        self._est.reset()
        self.begin_episode(rng)

    def begin_episode(self, rng: np.random.Generator | None = None) -> None:  # noqa: D102 - keeps the estimate
        self._est.begin_episode()  # the rudder midships, the lag-filtered effort at 0
        self._ref = math.nan  # the running leg's set-point, and its course change
        self._step = 1.0

    def learn(self, prev_obs: Observation, applied_rudder: float, utility: float, obs: Observation) -> dict:  # noqa: D102
        # the period is the control period (obs.t − prev_obs.t, without its rounding); frozen: the prior stays
        learning = self.cfg.learning and obs.t > prev_obs.t
        self._est.update(prev_obs.yaw_rate, obs.yaw_rate, applied_rudder, self.context.control_period_s, learning)
        return {}

    def act(self, obs: Observation) -> float:  # noqa: D102
        if not (math.isfinite(obs.error) and math.isfinite(obs.yaw_rate)):
            self.failure = "non-finite heading or yaw rate: rudder to midships"
            return 0.0
        if obs.reference != self._ref:  # a new leg (or the first): its course change
            self._ref = obs.reference
            self._step = max(abs(obs.error), MIN_STEP_RAD)
        a, b, c = physical_estimate(self.theta, np.float64(self.tau_s))
        u = policy_effort(
            np.float64(obs.error),
            np.float64(obs.yaw_rate),
            np.float64(self._est.u_now),
            a,
            b,
            c,
            np.float64(self.tau_s),
            np.float64(self.t_rev),
            self._p,
            np.float64(self._step),
        )
        return float(self.context.rudder_sign * float(u) * self._dmax)

    # -- records ----------------------------------------------------------------------------------
    def config(self) -> dict[str, Any]:  # noqa: D102
        return {
            "type": "learned",
            "name": self.cfg.name,
            "params": list(self.cfg.params),
            "learning": self.cfg.learning,
            "ship_time_s": self.cfg.ship_time_s,
            "source": self.cfg.source,
            "control_period_s": self.context.control_period_s,
        }

    def state_dict(self) -> dict[str, np.ndarray]:  # noqa: D102
        return {"theta": self.theta.copy(), "P": self.P.copy()}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:  # noqa: D102
        self.theta = np.asarray(state["theta"], dtype=float).copy()
        self.P = np.asarray(state["P"], dtype=float).copy()


# ---------------------------------------------------------------------------------------------
# the policy file (JSON, versioned)
# ---------------------------------------------------------------------------------------------


def save_policy_file(path: str | Path, params: Any, meta: dict[str, Any]) -> None:
    """Write a policy file (JSON, format :data:`FORMAT` v:data:`FORMAT_VERSION`) atomically."""
    from ..io import atomic_write_text

    data = {"format": FORMAT, "format_version": FORMAT_VERSION, "params": list(check_params(list(params))), **meta}
    atomic_write_text(Path(path), json.dumps(data, indent=2, sort_keys=True) + "\n")


#: The ``learned`` policy's control period on the paper's ship [s] (0.0125 L/U: what it is trained at).
CONTROL_PERIOD_S = 0.25


def policy_table(path: str | Path, learning: bool = True) -> dict[str, Any]:
    """The controller table of a policy file (``learning=False``: its frozen copy)."""
    data = load_policy_file(path)
    name = Path(path).stem + ("" if learning else "-frozen")
    return {
        "type": "learned",
        "name": name,
        "params": list(data["params"]),
        "learning": learning,
        "source": str(path),
        "control_period_s": CONTROL_PERIOD_S,
    }


def load_policy_file(path: str | Path) -> dict[str, Any]:
    """Read and validate a policy file; a one-line :class:`ConfigError` naming what is wrong."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError("controller", str(path), "no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError("controller", str(path), f"not a readable policy file ({type(exc).__name__})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ConfigError("controller", str(path), f"not an {FORMAT} file (no 'format': {FORMAT!r})")
    if data.get("format_version") != FORMAT_VERSION:
        got = data.get("format_version")
        why = " (format 1 was trained for the earlier switching law: retrain with adpilot train-policy)"
        raise ConfigError(f"{path}: format_version", got, f"must be {FORMAT_VERSION}" + why * (got == 1))
    data["params"] = list(check_params(data.get("params"), f"{path}: params"))
    return data
