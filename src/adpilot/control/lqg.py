r"""The course-keeping limit: the LQG controller of the steering criterion, and its cost J*.

Course keeping is judged by the steering criterion of Koyama (1967) and van Amerongen & van Nauta
Lemke (1978)::

    J = E[ψ̃²] + λ E[δ²]

on the low-frequency heading error ψ̃ (the hull's, without the first-order wave yaw) and the rudder
δ, both in the same unit; λ = :data:`DEFAULT_LAMBDA` = 0.1 is Koyama's value as quoted by Fossen
(2011, ch. 12), the one the limits moved least under the sensor convention. For a linear hull and
the sea as linear filters of white noise, the controller that minimises J among **all** causal
controllers that see the compass and the rate gyro at the control instants is the LQG controller
(separation: a Kalman filter and the LQ gain), and its cost J* is a lower bound on J for that
linear Gaussian model; rudder angle and rate limits can only raise it.

The model (:func:`keeping_model`) of one hull in one sea on one course:

- the hull: ẋ = A x + B δ, x = [v, r, ψ] (a nonlinear hull's linearisation, marked
  ``linearised``), plus the sea's loads linearised about the course (their dependence on ψ and v
  enters A);
- the first-order wave yaw: the simulator's own filter ẋ₁ = x₂, ẋ₂ = −ω_e² x₁ − 2λ_w ω_e x₂ + w₁,
  ψ_w = K_w x₂, at the course's encounter frequency (:mod:`adpilot.plant.sea`); on the compass
  and, as K_w(−ω_e² x₁ − 2λ_w ω_e x₂), on the rate gyro, as the simulator measures them;
- the wind's gusts: Davenport's spectrum through a rational fit H(s) = k s / ((s + a)(s + b)) of
  two states (:func:`gust_fit`, its error stated), into the loads' derivative by the wind speed;
- the wave drift's slowly varying factor: a first-order Gauss–Markov process of the simulator's
  time constant and standard deviation (the log-normal factor's first two moments);
- the instruments (:data:`adpilot.plant.sensors.SENSORS`): white noise on the compass (plus its resolution's
  quantisation as a uniform error, variance q²/12) and on the rate gyro, per control sample.

The mean loads (mean wind, mean drift) need a mean rudder δ̄ (weather helm) with the heading on
the course; J* includes λ δ̄², and the controller holds δ̄ as a feedforward. Everything is
discretised exactly at the control period (zero-order hold on δ, Van Loan for the noise); the
cost is the sampled one, at the control instants.

:func:`stationary` evaluates any design's closed loop by the discrete Lyapunov equation;
:func:`spectral` by integrating the closed loop's spectra over frequency, an independent
computation of the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ConfigError, check_finite_positive
from ..metrics import STEERING_LAMBDA
from ..plant.sensors import SENSORS, check_sensors
from .base import ControlContext, Controller, Observation

__all__ = [
    "DEFAULT_LAMBDA",
    "SENSORS",
    "KeepingModel",
    "LQGController",
    "LQGDesign",
    "expected_window_cost",
    "gust_fit",
    "keeping_model",
    "lqg_design",
    "spectral",
    "stationary",
]

#: λ of the steering criterion (Koyama 1967, as quoted in Fossen 2011 ch. 12): the metrics' own.
DEFAULT_LAMBDA = STEERING_LAMBDA
#: A floor on the measurement noise of the design [rad, rad/s] (an exact sensor makes the filter
#: singular): far below any real instrument.
_NOISE_FLOOR = 1e-7


# ---------------------------------------------------------------------------------------------
# the gust spectrum's rational fit
# ---------------------------------------------------------------------------------------------


def gust_fit(mean_mps: float) -> tuple[float, float, float, float]:
    """(k, a, b, error) of H(s) = k s / ((s + a)(s + b)) fitted to Davenport's spectrum at ``mean_mps``.

    |H(jω)|²/(2π) (H driven by unit-intensity white noise) is fitted to the two-sided spectrum
    S(ω) = S_f(ω / 2π) / (4π) [m²/s² per rad/s] by
    least squares of log S over the simulator's gust band (:data:`adpilot.plant.sea.GUST_BAND_HZ`,
    log-spaced), with the process's whole variance matched to the band's (what the simulated gusts
    hold). ``error`` is the RMS of log₁₀(fit / Davenport) over the band (0.1 ≈ 26 %).
    """
    from scipy.optimize import least_squares

    from ..plant.sea import GUST_BAND_HZ, davenport

    if mean_mps <= 0.0:
        return 0.0, 1.0, 1.0, 0.0
    f = np.geomspace(*GUST_BAND_HZ, 400)
    w = 2.0 * math.pi * f
    s = davenport(f, mean_mps) / (4.0 * math.pi)
    target_var = float(np.trapezoid(davenport(f, mean_mps), f))

    def shape(p):
        a, b = math.exp(p[0]), math.exp(p[1])
        return w**2 / ((w**2 + a * a) * (w**2 + b * b))

    w_all = np.geomspace(1e-3 * w[0], 1e3 * w[-1], 4000)

    def var_of(k2, p):  # unit-intensity white noise through H: (1/2π) ∫ |H|² dω over all ω
        a, b = math.exp(p[0]), math.exp(p[1])
        return float(np.trapezoid(k2 * w_all**2 / ((w_all**2 + a * a) * (w_all**2 + b * b)), w_all)) / math.pi

    def resid(p):
        k2 = target_var / var_of(1.0, p)
        return np.log10(k2 * shape(p) / (2.0 * math.pi) / s)

    fc = mean_mps / 1200.0 * 2.0 * math.pi  # the Davenport peak's x = 1
    sol = least_squares(resid, [math.log(0.3 * fc), math.log(3.0 * fc)])
    k2 = target_var / var_of(1.0, sol.x)
    a, b = sorted((math.exp(sol.x[0]), math.exp(sol.x[1])))
    return math.sqrt(k2), a, b, float(np.sqrt(np.mean(resid(sol.x) ** 2)))


# ---------------------------------------------------------------------------------------------
# the linear Gaussian model of one hull in one sea on one course
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class KeepingModel:
    """ẋ = F x + G δ + E w (w unit white), y = C x + v (v white per sample, variances ``Rv``).

    States: [v, r, ψ, x₁, x₂ (wave), g₁, g₂ (gust), d (drift)]; ``psi`` and ``delta_mean`` as in
    the module docstring; ``info`` says what was fitted and linearised.
    """

    F: np.ndarray
    G: np.ndarray
    E: np.ndarray
    C: np.ndarray
    Rv: np.ndarray
    delta_mean: float
    linearised: bool
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of states."""
        return self.F.shape[0]


def keeping_model(plant: Any, sea: Any, course_rad: float = 0.0, sensors: str = "marine") -> KeepingModel:
    """The linear Gaussian model of ``plant`` keeping ``course_rad`` in ``sea`` (module docstring).

    ``plant``: a linear :class:`~adpilot.plant.ship.ShipModel` or a nonlinear hull (then its
    linearisation, ``linearised = True``). ``sea``: a :class:`~adpilot.plant.sea.SeaState`.
    """
    from ..plant.sea import (
        DRIFT_SPREAD,
        DRIFT_TIME_TP,
        SeaState,
        sea_inputs,
        sea_rates,
    )

    if not isinstance(sea, SeaState):
        raise ConfigError("disturbance", type(sea).__name__, "the course-keeping limit needs a sea state")
    sc, sq, sg = check_sensors(sensors)
    nonlinear = getattr(plant, "kind", "linear") != "linear"
    lin = plant.linearised if nonlinear else plant
    A = np.asarray(lin.A, dtype=float)
    B = np.asarray(lin.B, dtype=float)
    U = float(plant.particulars.speed_mps)
    si = sea_inputs(sea, plant, 1, 0.1, np.random.default_rng(0))  # the packed constants (draws unused)
    sp = si.sp
    wind0 = float(sea.wind_speed_mps)

    def loads(psi, v, wind, drift):
        out = np.zeros(6)
        sea_rates(sp, psi, U, v, wind, drift, out)
        return out[:2]

    base = loads(course_rad, 0.0, wind0, 1.0)
    h = 1e-6
    d_psi = (loads(course_rad + h, 0.0, wind0, 1.0) - loads(course_rad - h, 0.0, wind0, 1.0)) / (2 * h)
    d_v = (loads(course_rad, h, wind0, 1.0) - loads(course_rad, -h, wind0, 1.0)) / (2 * h)
    d_wind = (loads(course_rad, 0.0, wind0 + h, 1.0) - loads(course_rad, 0.0, wind0 - h, 1.0)) / (2 * h)
    if wind0 <= 0.0:
        d_wind = np.zeros(2)
    d_drift = loads(course_rad, 0.0, wind0, 2.0) - base  # linear in the factor
    # the mean rudder: r = 0 and ψ on the course in the steady state: A[:2,:2] [v, 0] + B δ + base = 0
    M = np.column_stack([A[:2, 0] + d_v, B[:2]])
    vbar, dbar = np.linalg.solve(M, -base)
    n = 8
    F = np.zeros((n, n))
    F[:3, :3] = A
    F[0, 0] += d_v[0]
    F[1, 0] += d_v[1]
    F[0, 2] += d_psi[0]
    F[1, 2] += d_psi[1]
    # waves (the simulator's filter at the course's encounter frequency)
    beta = sp[4] - course_rad
    we = max(abs(sp[1] - sp[1] ** 2 * U * math.cos(beta) / 9.81), 1e-3)
    att = min(1.0, sp[5] / sp[6])
    kw = 2.0 * sp[2] * we * sp[3] * abs(math.sin(beta)) * att if sp[0] != 0.0 else 0.0
    F[3, 4] = 1.0
    F[4, 3] = -we * we
    F[4, 4] = -2.0 * sp[2] * we
    E = np.zeros((n, 3))
    E[4, 0] = 1.0 if kw != 0.0 else 0.0
    # gusts: H(s) = k s / ((s + a)(s + b)) in controllable form, output g = k ẋ_g
    k, a, b, gerr = gust_fit(wind0) if sea.gusts else (0.0, 1.0, 1.0, 0.0)
    F[5, 6] = 1.0
    F[6, 5] = -a * b
    F[6, 6] = -(a + b)
    E[6, 1] = 1.0 if k != 0.0 else 0.0
    F[:2, 6] += k * d_wind  # the gust ΔV = k g₂ through the loads
    # drift factor − 1: Gauss–Markov of std DRIFT_SPREAD, time constant DRIFT_TIME_TP · T_p
    tau = DRIFT_TIME_TP * sea.tp_s
    drift_on = sp[7] != 0.0
    F[7, 7] = -1.0 / tau
    E[7, 2] = DRIFT_SPREAD * math.sqrt(2.0 / tau) if drift_on else 0.0
    F[:2, 7] += d_drift
    G = np.zeros(n)
    G[:3] = B
    C = np.zeros((2, n))
    C[0, 2] = 1.0
    C[0, 4] = kw
    C[1, 1] = 1.0
    C[1, 3] = -kw * we * we
    C[1, 4] = -kw * 2.0 * sp[2] * we
    rc = math.radians(sc) ** 2 + math.radians(sq) ** 2 / 12.0
    rg = math.radians(sg) ** 2
    Rv = np.array([max(rc, _NOISE_FLOOR**2), max(rg, _NOISE_FLOOR**2)])
    info = {
        "encounter_radps": we,
        "wave_gain": kw,
        "gust_fit": (k, a, b, gerr),
        "mean_sway_mps": float(vbar),
        "sensors": sensors,
        "linearised": nonlinear,
    }
    return KeepingModel(F, G, E, C, Rv, float(dbar), nonlinear, info)


# ---------------------------------------------------------------------------------------------
# the design and its cost
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LQGDesign:
    """The sampled LQG controller of a :class:`KeepingModel` at period ``tc`` and weight ``lam``.

    Φ, Γ, Qd: the exact discretisation; K: the LQ gain (δ_k = δ̄ − K x̂_{k|k}); L: the Kalman gain of
    the current estimator; P: the prior error covariance.
    """

    model: KeepingModel
    tc: float
    lam: float
    Phi: np.ndarray
    Gam: np.ndarray
    Qd: np.ndarray
    K: np.ndarray
    L: np.ndarray
    P: np.ndarray


def discretise(model: KeepingModel, tc: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Φ, Γ, Qd): ZOH on δ, Van Loan for the noise covariance over one period ``tc``."""
    from scipy.linalg import expm

    n = model.n
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = model.F
    M[:n, n] = model.G
    eM = expm(M * tc)
    Phi, Gam = eM[:n, :n], eM[:n, n]
    V = np.zeros((2 * n, 2 * n))
    V[:n, :n] = -model.F
    V[:n, n:] = model.E @ model.E.T
    V[n:, n:] = model.F.T
    eV = expm(V * tc)
    Qd = Phi @ eV[:n, n:]
    return Phi, Gam, 0.5 * (Qd + Qd.T)


#: The shipped controller's filter adds this rudder-equivalent white noise to the hull's yaw
#: acceleration [rad √s] (a model error it allows for): without it a hull whose only excitation is
#: the weak gusts is estimated almost open loop and a start away from the stationary state never
#: decays (measured: J 2400× its prediction in a mean wind). J* is computed without it.
REGULARISATION_RAD = math.radians(0.05)


def lqg_design(
    model: KeepingModel, lam: float = DEFAULT_LAMBDA, tc: float = 0.5, regularise: bool = False
) -> LQGDesign:
    """The LQG controller minimising E[ψ_k²] + λ E[δ_k²] (SciPy's discrete Riccati solver).

    ``regularise``: the Kalman filter designed with :data:`REGULARISATION_RAD` of extra hull noise
    (the ``lqg`` controller's); False: the optimal filter of the model, whose cost is J*.
    """
    from scipy.linalg import solve_discrete_are

    lam = check_finite_positive("lambda", lam)
    tc = check_finite_positive("control_period_s", tc)
    Phi, Gam, Qd = discretise(model, tc)
    n = model.n
    Qf = Qd
    if regularise:
        reg = KeepingModel(model.F, model.G, REGULARISATION_RAD * model.G[:, None], model.C, model.Rv, 0.0, False)
        Qf = Qd + discretise(reg, tc)[2]
    Q = np.zeros((n, n))
    Q[2, 2] = 1.0
    S = solve_discrete_are(Phi, Gam[:, None], Q, np.array([[lam]]))
    K = np.linalg.solve(np.array([[lam]]) + Gam[None, :] @ S @ Gam[:, None], Gam[None, :] @ S @ Phi)[0]
    Rd = np.diag(model.Rv)
    P = solve_discrete_are(Phi.T, model.C.T, Qf + 1e-18 * np.eye(n), Rd)
    L = P @ model.C.T @ np.linalg.inv(model.C @ P @ model.C.T + Rd)
    return LQGDesign(model, tc, lam, Phi, Gam, Qd, K, L, P)


def _closed_loop(d: LQGDesign, K: np.ndarray | None = None):
    """The closed loop z_{k+1} = A z + B_w w + B_v v, z = [x, x̂⁻, δ_{k−1}], and the outputs ψ, δ, δ̇."""
    m = d.model
    n = m.n
    K = d.K if K is None else K
    C, L, Phi, Gam = m.C, d.L, d.Phi, d.Gam
    ILC = np.eye(n) - L @ C
    # δ_k = −K (I − L C) x̂⁻ − K L C x − K L v  (the mean δ̄ is added outside)
    dz = np.concatenate([-K @ L @ C, -K @ ILC, [0.0]])
    dv = -K @ L
    N = 2 * n + 1
    A = np.zeros((N, N))
    A[:n, :n] = Phi
    A[:n, :] += np.outer(Gam, dz)
    A[n : 2 * n, :n] = Phi @ L @ C
    A[n : 2 * n, n : 2 * n] = Phi @ ILC
    A[n : 2 * n, :] += np.outer(Gam, dz)
    A[2 * n, :] = dz
    Bw = np.zeros((N, n))
    Bw[:n, :n] = np.eye(n)
    Bv = np.zeros((N, 2))
    Bv[:n, :] = np.outer(Gam, dv)
    Bv[n : 2 * n, :] = Phi @ L + np.outer(Gam, dv)
    Bv[2 * n, :] = dv
    psi = np.zeros(N)
    psi[2] = 1.0
    rate_z = (dz - np.eye(N)[2 * n]) / d.tc
    outs = {"psi": (psi, np.zeros(2)), "delta": (dz, dv), "rate": (rate_z, dv / d.tc)}
    return A, Bw, Bv, outs


def _cost(d: LQGDesign, var: dict[str, float]) -> dict[str, float]:
    dm = d.model.delta_mean
    J = var["psi"] + d.lam * (var["delta"] + dm * dm)
    return {
        "J": J,
        "heading_var": var["psi"],
        "rudder_var": var["delta"],
        "rudder_mean": dm,
        "rudder_rate_var": var["rate"],
    }


def stationary(d: LQGDesign) -> dict[str, float]:
    """The closed loop's stationary variances and J (discrete Lyapunov equation, SciPy) [rad², rad²/s²]."""
    from scipy.linalg import solve_discrete_lyapunov

    A, Bw, Bv, outs = _closed_loop(d)
    Rd = np.diag(d.model.Rv)
    W = Bw @ d.Qd @ Bw.T + Bv @ Rd @ Bv.T
    X = solve_discrete_lyapunov(A, 0.5 * (W + W.T))
    var = {k: float(c @ X @ c + dv @ Rd @ dv) for k, (c, dv) in outs.items()}
    return _cost(d, var)


def expected_window_cost(d: LQGDesign, n_steps: int, first: int) -> float:
    """E[J] over the control instants ``first`` … ``n_steps − 1`` of a run that starts as the simulator's does.

    The hull at rest on the course (its sway −v̄ from the mean state, rudder at δ̄ from the first
    command), the sea's states drawn from their stationary distributions (as the simulator draws
    the wave filter's start, the gusts' phases and the drift), the controller's estimate starting
    on the first compass reading; then the closed loop's mean and covariance propagated exactly. The
    finite-run prediction a simulation is checked against; it tends to the stationary J of
    :func:`stationary` as the window grows.
    """
    from scipy.linalg import solve_continuous_lyapunov

    m = d.model
    n = m.n
    A, Bw, Bv, outs = _closed_loop(d)
    Rd = np.diag(m.Rv)
    W = Bw @ d.Qd @ Bw.T + Bv @ Rd @ Bv.T
    Sx = np.zeros((n, n))
    Fd, Ed = m.F[3:, 3:], m.E[3:, :]
    Sx[3:, 3:] = solve_continuous_lyapunov(Fd, -(Ed @ Ed.T))
    mx = np.zeros(n)
    mx[0] = -m.info.get("mean_sway_mps", 0.0)
    # the first estimate: ψ̂ = the compass (ψ + K_w x₂), everything else 0
    M = np.zeros((n, n))
    M[2, :] = m.C[0, :]
    T = np.vstack([np.eye(n), M, np.zeros((1, n))])
    mz = T @ mx
    Sz = T @ Sx @ T.T
    cp, _ = outs["psi"]
    cd, dv = outs["delta"]
    dm = m.delta_mean
    total = 0.0
    for k in range(n_steps):
        if k >= first:
            e_psi2 = (cp @ mz) ** 2 + cp @ Sz @ cp
            md = cd @ mz
            e_d2 = md * md + cd @ Sz @ cd + dv @ Rd @ dv
            total += e_psi2 + d.lam * (e_d2 + 2.0 * dm * md + dm * dm)
        mz = A @ mz
        Sz = A @ Sz @ A.T + W
    return float(total / max(n_steps - first, 1))


def spectral(d: LQGDesign, points: int = 400_000) -> dict[str, float]:
    """The same numbers as :func:`stationary`, by integrating the closed loop's spectra over frequency.

    var y = (1/2π) ∫_{−π}^{π} Σ |H_i(e^{jθ})|² q_i dθ over independent unit inputs (the
    eigen-decomposed process noise, the measurement noises), on a grid dense near θ = 0 where the
    slow drift and gust poles are (log-spaced from 1e-7 to π, trapezoidal).
    """
    A, Bw, Bv, outs = _closed_loop(d)
    ev, evec = np.linalg.eigh(d.Qd)
    keep = ev > 1e-300
    Bin = np.hstack([Bw @ evec[:, keep] * np.sqrt(ev[keep]), Bv * np.sqrt(d.model.Rv)])
    Din = {k: np.concatenate([np.zeros(int(keep.sum())), dv * np.sqrt(d.model.Rv)]) for k, (_, dv) in outs.items()}
    theta = np.concatenate([[0.0], np.geomspace(1e-7, math.pi, points)])
    N = A.shape[0]
    # H(z) = c (zI − A)⁻¹ B + D via the eigen-decomposition of A (diagonalisable: distinct poles)
    lam_a, V = np.linalg.eig(A)
    Vi = np.linalg.inv(V)
    VB = Vi @ Bin
    out = {}
    for k, (c, _) in outs.items():
        cV = c @ V
        acc = np.zeros(theta.size)
        for j in range(Bin.shape[1]):
            z = np.exp(1j * theta)[:, None]
            H = (cV[None, :] * VB[None, :, j] / (z - lam_a[None, :])).sum(axis=1) + Din[k][j]
            acc += np.abs(H) ** 2
        out[k] = float(np.trapezoid(acc, theta) / math.pi)  # (1/2π)·2∫₀^π
    del N
    return _cost(d, out)


# ---------------------------------------------------------------------------------------------
# the controller
# ---------------------------------------------------------------------------------------------


class LQGController(Controller):
    """``lqg``: the course-keeping limit's own controller (module docstring).

    It knows the hull (its linear model) **and the sea** (its spectra, mean loads and direction):
    it is the bound's controller, a baseline for studies, not an autopilot anyone could fit. It
    must see the raw compass and rate gyro (``heading_filter = "none"``). On a new set-point it
    keeps the new course with the same design (it is no course-changing autopilot).

    Parameters
    ----------
    design : LQGDesign
    context : ControlContext
    name : str
    """

    name = "lqg"
    #: No compiled kernel (the engines run it in Python without a notice, as the MPC).
    kernel = False

    def __init__(self, design: LQGDesign, context: ControlContext, name: str = "lqg") -> None:
        super().__init__(context)
        if abs(design.tc - context.control_period_s) > 1e-12:
            raise ConfigError("controller.control_period_s", context.control_period_s, f"must be {design.tc} s")
        self.design = design
        self.name = name
        m = design.model
        self._Phi, self._Gam, self._K, self._L, self._C = design.Phi, design.Gam, design.K, design.L, m.C
        self.reset()

    def filter_model(self) -> tuple[float, float] | None:  # noqa: D102 - it has its own filter
        from ..plant.ship.model import nomoto_from_state_space

        nm = nomoto_from_state_space(self.design.model.F[:3, :3], self.design.model.G[:3])
        return nm.K, nm.T

    def reset(self, rng: np.random.Generator | None = None) -> None:  # noqa: D102
        self.begin_episode(rng)

    def begin_episode(self, rng: np.random.Generator | None = None) -> None:  # noqa: D102
        self._xp: np.ndarray | None = None  # the prior estimate x̂_{k|k−1} (course-relative ψ)
        self._ref = math.nan

    def act(self, obs: Observation) -> float:  # noqa: D102
        y = np.array([-obs.error, obs.yaw_rate])  # ψ − set-point (wrapped), r: the raw instruments
        if self._xp is None or obs.reference != self._ref:
            xp = np.zeros(self.design.model.n)
            xp[2] = y[0]
            if self._xp is not None:  # a new set-point: the estimate carries over, ψ re-referenced
                xp = self._xp.copy()
                xp[2] += self._ref - obs.reference
            self._xp = xp
            self._ref = obs.reference
        xf = self._xp + self._L @ (y - self._C @ self._xp)
        delta = self.design.model.delta_mean - float(self._K @ xf)
        self._xp = self._Phi @ xf + self._Gam * (delta - self.design.model.delta_mean)
        return delta

    def config(self) -> dict[str, Any]:  # noqa: D102
        return {
            "name": self.name,
            "type": "lqg",
            "lambda": self.design.lam,
            "control_period_s": self.design.tc,
            **getattr(self, "_table", {}),
        }
