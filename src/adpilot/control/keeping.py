r"""Course keeping as its own mode: the steering criterion's LQ law on the controller's own model.

A real autopilot has two modes. While the set-point is held it **keeps** the course, working for
the steering criterion (Koyama 1967; van Amerongen & van Nauta Lemke 1978; Fossen 2011, §12.2)

.. math::

    J = E[\tilde\psi^2] + \lambda\,E[\delta^2]

(ψ̃ the low-frequency heading error, δ the rudder, radians; λ the "economy/precision" setting,
default :data:`~adpilot.metrics.STEERING_LAMBDA` = 0.1); when the set-point changes it **changes**
course, fast, with the controller's own law, and hands back to keeping without a bump.
:class:`CourseKeeping` wraps any controller (the *inner* one) to give it both modes.

**The keeping law** is the discrete LQ regulator of the first-order Nomoto model that the inner
controller's design knows (:meth:`~adpilot.control.base.Controller.filter_model`: its design model,
or the prior of the one it identifies; without one, the prior the adaptive controllers start from,
:func:`prior_model`), with an integral state for the weather helm (the mean yaw moment of wind and
drift):

.. math::

    x = [z,\ \tilde\psi - \tilde\psi_d,\ r - r_d],\quad \dot z = \tilde\psi - \tilde\psi_d,\qquad
    T\dot r + r = K_u u,\qquad u = -G x + u_{ff}

with the cost ∫ (q_z z² + (ψ̃ − ψ̃_d)² + λ u²) dt sampled exactly at the control period
(:func:`keeping_gains`; zero-order hold, the cost's integral over the period by Van Loan). The
integral's weight q_z = (c_i ω₀)², ω₀ the natural frequency of the loop without it and
c_i = :data:`INTEGRAL_FACTOR`: the weather helm is learned a few times slower than the loop.

It acts on the **low-frequency states of the wave observer** in front of it (the honest
``observer`` of :mod:`adpilot.control.heading_filter`, built from the same model): an LQG-style
design, as the commercial adaptive autopilots do, so the waves are filtered out before the gain
and not fought by the rudder. ``weather_deg`` is the rudder dead band of commercial autopilots: the
rudder command is held until the law asks for more than that change (0: off).

**Small changes are kept, large ones are changed.** A set-point change of at most
:data:`SMALL_CHANGE_DEG` is made by the keeping law itself through a critically damped reference
model (ψ_d'' = −ω_d²(ψ_d − ψ_ref) − 2ω_d ψ_d', ω_d = :data:`REFERENCE_FACTOR`·ω₀, with the
feed-forward u_ff = (T ṙ_d + r_d)/K_u): no overshoot, whatever the observer's lag. A larger one
is made by the inner controller, which hands back to keeping once it has brought the error inside
the settling band (2 % of the change, at least :data:`HANDOVER_MIN_DEG`) with a rate the
reference model can stop inside it and its rudder within :data:`HANDOVER_RUDDER_DEG` of midships
(in calm water: once it has settled, so calm-water settling is the inner law's), or
:data:`HANDOVER_WAIT`/ω₀ after it first came inside half the band, or once the error has crossed
zero twice (an inner law that
oscillates about the course: the limit cycle a seaway causes). At the handover the reference
model starts at the measured heading and rate, the rudder state at the last command (its rate
then limited by the law's own rudder-rate weight) and the integral at zero: no bump.

The inner controller runs at every one of its periods (its state, estimator and warm starts stay
current); its command is used only while changing. Its ``learn`` always gets the applied rudder,
over its own period.

**Where it engages.** The keeping law is designed for the observer's low-frequency states; by
default (``engage = "filtered"``) it runs only behind a wave filter, i.e. at sea, and without one
the inner controller runs alone, exactly as with the mode off (:func:`for_filter`): calm-water and
white-noise results are the inner controller's, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError, check_finite_positive, check_in_range, check_nonnegative
from ..metrics import STEERING_LAMBDA
from .base import Controller, Observation, wrap_angle

__all__ = [
    "HANDOVER_MIN_DEG",
    "INTEGRAL_FACTOR",
    "REFERENCE_FACTOR",
    "SMALL_CHANGE_DEG",
    "CourseKeeping",
    "KeepingConfig",
    "for_filter",
    "keeping_config_from_mapping",
    "keeping_gains",
    "prior_model",
]

#: c_i: the integral's weight q_z = (c_i ω₀)² (the weather helm learned ≈ 1/c_i times slower than the loop).
INTEGRAL_FACTOR = 0.3
#: c_ρ: the rudder rate's weight ρ = λ/(c_ρ ω₀)² (the rudder is smooth above c_ρ ω₀).
RATE_FACTOR = 1.0
#: ω_d = c_d ω₀: the reference model of a small change (critically damped).
REFERENCE_FACTOR = 0.7
#: Set-point changes up to this size [deg] are made by the keeping law (larger ones by the inner controller).
SMALL_CHANGE_DEG = 5.0
#: The handover band is 2 % of the change but at least this [deg].
HANDOVER_MIN_DEG = 0.1
#: The keeping law's control period [s] in the paper ship's time (the benchmark's time step; J* is computed at it).
KEEPING_PERIOD_S = 0.05
#: The inner law hands over once its rudder is within this [deg] of midships (and the heading settled).
HANDOVER_RUDDER_DEG = 0.1
#: ... or at the latest this many 1/ω₀ after it first came inside the band (in a seaway the rudder is never quiet).
HANDOVER_WAIT = 3.0
#: Hysteresis [deg] of the zero crossings of the error that end a change whose inner law oscillates.
CROSSING_HYSTERESIS_DEG = 0.2


def _zoh_cost(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: float, h: float):
    """Exact sampling of ẋ = Ax + Bu and of ∫₀ʰ (xᵀQx + R u²) dt under a zero-order hold (Van Loan)."""
    from scipy.linalg import expm

    n = A.shape[0]
    Ab = np.zeros((n + 1, n + 1))
    Ab[:n, :n] = A
    Ab[:n, n] = B
    Qb = np.zeros((n + 1, n + 1))
    Qb[:n, :n] = Q
    Qb[n, n] = R
    m = 2 * (n + 1)
    M = np.zeros((m, m))
    M[: n + 1, : n + 1] = -Ab.T
    M[: n + 1, n + 1 :] = Qb
    M[n + 1 :, n + 1 :] = Ab
    E = expm(M * h)
    Phi = E[n + 1 :, n + 1 :]
    W = Phi.T @ E[: n + 1, n + 1 :]
    W = 0.5 * (W + W.T)
    return Phi[:n, :n], Phi[:n, n], W[:n, :n], W[:n, n], float(W[n, n])


def _dlqr(Ad, Bd, Qd, Nd, Rd) -> np.ndarray:
    """The discrete LQ gain G (u = −G x) of x⁺ = Ad x + Bd u with the stage cost [x;u]ᵀ[[Qd,Nd];[Ndᵀ,Rd]][x;u]."""
    from scipy.linalg import solve_discrete_are

    B2 = Bd.reshape(-1, 1)
    N2 = Nd.reshape(-1, 1)
    P = solve_discrete_are(Ad, B2, Qd, np.array([[Rd]]), s=N2)
    G = np.linalg.solve(np.array([[Rd]]) + B2.T @ P @ B2, B2.T @ P @ Ad + N2.T)
    return G.ravel()


def keeping_gains(
    Ku: float,
    T: float,
    h: float,
    lam: float = STEERING_LAMBDA,
    integral_factor: float = INTEGRAL_FACTOR,
    rate_factor: float = RATE_FACTOR,
) -> tuple[np.ndarray, float]:
    """The keeping law's gains G = [g_z, g_ψ, g_r, g_u] (u̇ = −G x) and ω₀ [rad/s] (module docstring).

    Parameters
    ----------
    Ku : float
        Nomoto gain in turning-effort units, K·rudder_sign [1/s].
    T : float
        Nomoto time constant [s] (negative for a directionally unstable model).
    h : float
        Control period [s].
    lam : float
        λ of the steering criterion (the rudder's weight; > 0).
    integral_factor : float
        c_i: q_z = (c_i ω₀)²; 0 gives no integral (g_z = 0).
    rate_factor : float
        c_ρ: the rudder rate's weight ρ = λ / (c_ρ ω₀)².
    """
    if not (math.isfinite(Ku) and Ku != 0.0 and math.isfinite(T) and T != 0.0):
        raise ConfigError("keeping.model", (Ku, T), "needs a finite Nomoto model with K ≠ 0 and T ≠ 0")
    a = -1.0 / T
    b = Ku / T
    # ω₀: the loop of the criterion alone (states ψ̃, r; input u)
    A2 = np.array([[0.0, 1.0], [0.0, a]])
    B2 = np.array([0.0, b])
    Ad, Bd, Qd, Nd, Rd = _zoh_cost(A2, B2, np.diag([1.0, 0.0]), lam, h)
    G2 = _dlqr(Ad, Bd, Qd, Nd, Rd)
    poles = np.linalg.eigvals(Ad - np.outer(Bd, G2))
    w0 = float(np.min(np.abs(np.log(poles.astype(complex))))) / h
    # the law: states z, ψ̃, r, u; input u̇; cost q_z z² + ψ̃² + λ u² + ρ u̇²
    A4 = np.zeros((4, 4))
    A4[0, 1] = 1.0
    A4[1, 2] = 1.0
    A4[2, 2] = a
    A4[2, 3] = b
    B4 = np.array([0.0, 0.0, 0.0, 1.0])
    qz = (integral_factor * w0) ** 2
    Q4 = np.diag([qz, 1.0, 0.0, lam])
    rho = lam / (rate_factor * w0) ** 2
    if qz == 0.0:  # no integral: the z state is dropped from the design
        Ad, Bd, Qd, Nd, Rd = _zoh_cost(A4[1:, 1:], B4[1:], Q4[1:, 1:], rho, h)
        return np.concatenate([[0.0], _dlqr(Ad, Bd, Qd, Nd, Rd)]), w0
    Ad, Bd, Qd, Nd, Rd = _zoh_cost(A4, B4, Q4, rho, h)
    return _dlqr(Ad, Bd, Qd, Nd, Rd), w0


def prior_model(ship_time_s: float, rudder_sign: float, max_rudder_rad: float, params) -> tuple[float, float] | None:
    """The first-order Nomoto prior (K [1/s], T [s]) that ``learned`` and ``mpc-adaptive`` start from.

    What a controller that knows only the ship time L/U [s] may assume: the prior of the policy
    coefficients ``params`` (the shipped policy's, given by the registry) in the ship's own time;
    None without them.
    """
    from .learned import NomotoEstimator

    if params is None:
        return None
    return NomotoEstimator(params, ship_time_s, rudder_sign, max_rudder_rad).prior_nomoto()


@dataclass(frozen=True)
class KeepingConfig:
    """The course-keeping mode's settings (``[controller.keeping]`` in a run file; module docstring).

    Parameters
    ----------
    mode : str
        ``"lq"`` (the keeping law) or ``"off"`` (the inner controller alone, as before).
    lam : float
        λ of the steering criterion: small = precision, large = economy (> 0; key ``lambda``).
    weather_deg : float
        Rudder dead band [deg]: the command is held until the law asks for a change larger than
        this (0: off).
    small_change_deg : float
        Set-point changes up to this [deg] are made by the keeping law.
    engage : str
        ``"filtered"`` (default): the mode runs behind a wave filter (``observer``, ``notch``; at
        sea), and without one the inner controller runs alone, as if the mode were off (its
        course changes and its keeping exactly as before); ``"always"``: with or without a filter.
    period_s : float
        The keeping law's control period [s] (the paper ship's time; rescaled with the ship's time
        like every controller time). The inner controller keeps its own period, rounded to a
        multiple of this; a controller faster than this sets it.
    """

    mode: str = "lq"
    lam: float = STEERING_LAMBDA
    weather_deg: float = 0.0
    small_change_deg: float = SMALL_CHANGE_DEG
    engage: str = "filtered"
    period_s: float = KEEPING_PERIOD_S

    def __post_init__(self) -> None:
        if self.mode not in ("lq", "off"):
            raise ConfigError("controller.keeping.mode", self.mode, "must be 'lq' or 'off'")
        if self.engage not in ("filtered", "always"):
            raise ConfigError("controller.keeping.engage", self.engage, "must be 'filtered' or 'always'")
        check_finite_positive("controller.keeping.lambda", self.lam)
        check_in_range("controller.keeping.lambda", self.lam, 1e-6, 1e6)
        check_nonnegative("controller.keeping.weather_deg", self.weather_deg)
        check_in_range("controller.keeping.weather_deg", self.weather_deg, 0.0, 10.0)
        check_in_range("controller.keeping.small_change_deg", self.small_change_deg, 0.0, 45.0)
        check_in_range("controller.keeping.period_s", self.period_s, 1e-3, 60.0)

    def to_dict(self) -> dict[str, Any]:
        """TOML-ready mapping (``lambda`` as in the run files)."""
        d = asdict(self)
        d["lambda"] = d.pop("lam")
        return d


def keeping_config_from_mapping(data: Any) -> KeepingConfig:
    """A :class:`KeepingConfig` from a ``[controller.keeping]`` table (one-line errors naming the key)."""
    if isinstance(data, str):
        data = {"mode": data}
    if not isinstance(data, dict):
        raise ConfigError(
            "controller.keeping",
            data,
            "must be a table (mode, lambda, weather_deg, small_change_deg, engage, period_s) or 'lq'/'off'",
        )
    allowed = ("mode", "lambda", "weather_deg", "small_change_deg", "engage", "period_s")
    for k in data:
        if k not in allowed:
            raise ConfigError(f"controller.keeping.{k}", data[k], f"unknown key; allowed: {list(allowed)}")
    kw: dict[str, Any] = {}
    for k, v in data.items():
        if k in ("mode", "engage"):
            kw[k] = v
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(f"controller.keeping.{k}", v, "must be a number")
        kw["lam" if k == "lambda" else k] = float(v)
    return KeepingConfig(**kw)


class CourseKeeping(Controller):
    """``inner`` with a course-keeping mode (module docstring); the name and the model are the inner one's.

    Parameters
    ----------
    inner : Controller
        The controller that changes course (and whose model the keeping law is designed from).
    cfg : KeepingConfig
        The keeping settings.
    ship_time_s : float
        L/U [s], for the prior model when ``inner`` has none.
    prior_params : sequence of float, optional
        The policy coefficients whose prior that model is (:func:`prior_model`).
    """

    kernel = False

    def __init__(self, inner: Controller, cfg: KeepingConfig, ship_time_s: float, prior_params=None) -> None:
        super().__init__(inner.context)
        self.inner = inner
        self.keeping = cfg
        self.name = inner.name
        #: the inner controller acts every ``n_inner`` periods of the keeping law (1 until engaged)
        self.n_inner = 1
        ctx = self.context
        model = inner.filter_model()
        self.law_model_source = "controller"
        if model is None:
            model = prior_model(ship_time_s, ctx.rudder_sign, ctx.max_rudder_rad, prior_params)
            self.law_model_source = "prior"
        if model is None:
            raise ConfigError(
                "controller.keeping", inner.name, "has no model and no prior is installed: use mode = 'off'"
            )
        self.law_model = (float(model[0]), float(model[1]))
        self.law_Ku = self.law_model[0] * ctx.rudder_sign
        self.law_T = self.law_model[1]
        self._design()
        self._umax = ctx.max_rudder_rad
        self._vmax = ctx.max_rudder_rate_radps
        self.reset()

    def _design(self) -> None:
        """The law's gains at the present control period."""
        h = self.context.control_period_s
        self.law_gains, self.omega0 = keeping_gains(
            self.law_Ku, self.law_T, h, self.keeping.lam, INTEGRAL_FACTOR, RATE_FACTOR
        )
        self.omega_d = REFERENCE_FACTOR * self.omega0

    def engage(self, dt_s: float | None = None) -> None:
        """Run the law at its own period: the finest ``inner period / n`` ≥ ``keeping.period_s``.

        With ``dt_s`` (a simulation's step) the period stays a multiple of it. Until engaged the
        wrapper runs at the inner controller's period (what the run's checks see).
        """
        from dataclasses import replace

        ictx = self.inner.context
        ih = ictx.control_period_s
        target = self.keeping.period_s * (1.0 - 1e-9)
        if dt_s is not None and dt_s > 0.0:
            m = max(1, round(ih / dt_s))
            n = max([d for d in range(1, m + 1) if m % d == 0 and ih / d >= target] or [1])
        else:
            n = max(1, int(ih / target))
        if n != self.n_inner:
            self.n_inner = n
            object.__setattr__(self, "context", replace(ictx, control_period_s=ih / n))
            self._design()

    # -- the inner controller's attributes (its estimate, its gains, ...) read and set through the wrapper
    _OWN = frozenset(
        ("context", "inner", "keeping", "name", "failure", "law_model", "law_model_source", "law_Ku", "law_T",
         "law_gains", "omega0", "omega_d", "n_inner", "phase", "switches")
    )  # fmt: skip

    def __getattr__(self, name: str) -> Any:
        if name == "inner" or name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.inner, name)

    def __setattr__(self, name: str, value: Any) -> None:
        if name.startswith("_") or name in CourseKeeping._OWN or "inner" not in self.__dict__:
            object.__setattr__(self, name, value)
        else:
            setattr(self.inner, name, value)

    # -- protocol ---------------------------------------------------------------------------------
    def filter_model(self) -> tuple[float, float] | None:  # noqa: D102 - the inner controller's
        return self.inner.filter_model()

    def reset(self, rng: np.random.Generator | None = None) -> None:  # noqa: D102
        self.inner.reset(rng)
        self._begin()

    def begin_episode(self, rng: np.random.Generator | None = None) -> None:  # noqa: D102
        self.inner.begin_episode(rng)
        self._begin()

    def _begin(self) -> None:
        #: "keep" or "change"; a run starts keeping its first set-point unless it is a large change
        self.phase = "keep"
        self._ref = math.nan
        self._z = 0.0  # the integral of the tracking error [rad s]
        self._d = 0.0  # ψ_d − ψ_ref [rad] and its rate [rad/s]: the reference model
        self._dv = 0.0
        self._u_last = 0.0  # the last commanded turning effort [rad]
        self._u = 0.0  # the keeping law's effort state [rad]
        self._uff = 0.0  # its feed-forward at the last period [rad]
        self._held = 0.0  # the effort held by the weather dead band [rad]
        self._band = 0.0
        self._glide = 0.0  # the integral waits while |ψ_d − ψ_ref| exceeds this [rad]
        self._cross = 0
        self._t_in = math.nan  # when the change first came inside its band [s]
        self._side = 0
        self.switches = 0
        self._k = 0  # periods acted
        self._u_inner = 0.0  # the inner controller's held command [rad]
        self._inner_obs: Observation | None = None
        self._inner_failure: str | None = None

    def learn(self, prev_obs: Observation, applied_rudder: float, utility: float, obs: Observation) -> dict[str, float]:  # noqa: D102
        # the inner controller learns over its own period: from its last act to the observation before its next
        if self._k % self.n_inner != 0 or self._inner_obs is None:
            return {}
        prev, self._inner_obs = self._inner_obs, None
        return self.inner.learn(prev, applied_rudder, utility, obs)

    def state_dict(self) -> dict[str, np.ndarray]:  # noqa: D102
        return self.inner.state_dict()

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:  # noqa: D102
        self.inner.load_state_dict(state)

    def config(self) -> dict[str, Any]:  # noqa: D102
        d = dict(self.inner.config())
        d["keeping"] = self.keeping.to_dict()
        return d

    # -- the law ----------------------------------------------------------------------------------
    def _start_keeping(self, obs: Observation) -> None:
        """Hand over to keeping: the reference model at the measured heading and rate, the rudder where it is."""
        self.phase = "keep"
        self.switches += 1
        self._d = -obs.error
        self._dv = obs.yaw_rate
        self._uff = self._feedforward()
        self._u = self._u_last  # the rudder continues from where the inner law left it
        self._z = 0.0  # the integral starts again: the inner law's last command is no weather helm
        self._held = self._u_last
        self._glide = self._band

    def _feedforward(self) -> float:
        wd = self.omega_d
        acc = -wd * wd * self._d - 2.0 * wd * self._dv
        return (self.law_T * acc + self._dv) / self.law_Ku

    def act(self, obs: Observation) -> float:  # noqa: D102
        sign = self.context.rudder_sign
        if self._k % self.n_inner == 0:  # the inner controller at its own period, always: its state stays current
            self._u_inner = self.inner.act(obs)
            self._inner_failure = self.inner.take_failure()
            self._inner_obs = obs
        self._k += 1
        u_inner = self._u_inner
        if not (math.isfinite(obs.error) and math.isfinite(obs.yaw_rate)):
            self.failure = self._inner_failure or "non-finite heading or yaw rate: rudder to midships"
            return 0.0
        h = self.context.control_period_s
        if obs.reference != self._ref:  # a new set-point (or the first)
            first = math.isnan(self._ref)
            delta = -obs.error if first else wrap_angle(obs.reference - self._ref)
            self._ref = obs.reference
            if abs(delta) <= math.radians(self.keeping.small_change_deg) and (self.phase == "keep" or first):
                if first:  # the reference model starts at the measured heading and rate
                    self._d, self._dv = -obs.error, obs.yaw_rate
                    self._uff = self._feedforward()
                else:  # ψ_d continuous: its offset from the new set-point grows by the change
                    self._d -= delta
                self._glide = 0.02 * abs(self._d)
                self.phase = "keep"
            else:
                self.phase = "change"
                self._band = max(0.02 * abs(obs.error), math.radians(HANDOVER_MIN_DEG))
                self._cross, self._side = 0, 0
                self._t_in = math.nan
        if self.phase == "change":
            e = obs.error
            hyst = math.radians(CROSSING_HYSTERESIS_DEG)
            side = 1 if e > hyst else (-1 if e < -hyst else 0)
            if side != 0 and self._side != 0 and side != self._side:
                self._cross += 1
            if side != 0:
                self._side = side
            inside = abs(e) < self._band
            if inside and math.isnan(self._t_in):
                self._t_in = obs.t
            settled = (
                inside
                and abs(obs.yaw_rate) < self.omega_d * self._band
                and abs(self._u_last) < math.radians(HANDOVER_RUDDER_DEG)
            )
            late = abs(e) < 0.5 * self._band and obs.t - self._t_in > HANDOVER_WAIT / self.omega0
            if settled or late or self._cross >= 2:
                self._start_keeping(obs)
            else:
                self.failure = self._inner_failure  # its held command failed in each period it is used
                ul = sign * u_inner if math.isfinite(u_inner) else 0.0
                self._u_last = max(-self._umax, min(self._umax, ul)) if math.isfinite(self._umax) else ul
                return u_inner
        # while keeping, the inner command is not used: a failure of it is no failure of the rudder order
        return sign * self._keep(obs, h)

    def _keep(self, obs: Observation, h: float) -> float:
        gz, gp, gr, gu = self.law_gains
        uff = self._feedforward()
        x_psi = -obs.error - self._d
        x_r = obs.yaw_rate - self._dv
        v = (uff - self._uff) / h - (gz * self._z + gp * x_psi + gr * x_r + gu * (self._u - self._uff))
        self._uff = uff
        if math.isfinite(self._vmax):  # the command moves no faster than the steering gear can follow
            v = max(-self._vmax, min(self._vmax, v))
        u = self._u + h * v
        umax = self._umax
        sat = math.isfinite(umax) and abs(u) >= umax
        if math.isfinite(umax):
            u = max(-umax, min(umax, u))
        self._u = u
        # conditional integration: not while the reference model glides to a new set-point (its
        # tracking error would wind the integral up into an overshoot), nor while the rudder is at its
        # limit and the integral would push it further
        gliding = abs(self._d) > self._glide
        if not gliding and not (sat and (v > 0) == (gz * x_psi < 0)):
            self._z += h * x_psi
        # the reference model (semi-implicit Euler; exact enough at the control period ≪ 1/ω_d)
        wd = self.omega_d
        self._dv += h * (-wd * wd * self._d - 2.0 * wd * self._dv)
        self._d += h * self._dv
        if self.keeping.weather_deg > 0.0 and abs(u - self._held) < math.radians(self.keeping.weather_deg):
            u = self._held
        self._held = u
        self._u_last = u
        return u


def for_filter(controller: Controller, heading_filter: str, dt_s: float | None = None) -> Controller:
    """The controller a run steers with behind ``heading_filter``.

    A :class:`CourseKeeping` whose mode engages only behind a wave filter (``engage = "filtered"``)
    is its inner controller when there is none; an engaged one runs its law at its own period
    (:meth:`CourseKeeping.engage`, a multiple of ``dt_s``). Both engines and the wire autopilot call
    this before anything else touches the controller.
    """
    if not isinstance(controller, CourseKeeping):
        return controller
    if controller.keeping.engage == "filtered" and heading_filter == "none":
        return controller.inner
    controller.engage(dt_s)
    return controller


# ---------------------------------------------------------------------------------------------
# the loop with the observer: its stability margins on the controller's own model
# ---------------------------------------------------------------------------------------------


def keeping_loop(K: float, T: float, rudder_sign: float, gains: np.ndarray, observer_row: np.ndarray, h: float):
    """The open loop (A, B, C) from the rudder command into the hull to the keeping law's command.

    The hull is the controller's own model T ṙ + r = K δ (ZOH at ``h``); the compass feeds the
    packed observer ``observer_row`` (:func:`~adpilot.control.heading_filter.observer_matrices`,
    given ψ and the previous rudder, as the engines run it), whose ψ̂ and r̂ feed the keeping law
    with its integral and rudder states, exactly as :meth:`CourseKeeping._keep` steps them (no
    reference change, no saturation). States [ψ, r, x̂⁻ (5), δ_{k−1}, z, u_{k−1}]; D = 0. The loop
    closes with δ_in = δ_out: its loop gain for the usual negative-feedback margins is −C(zI−A)⁻¹B.
    """
    from scipy.linalg import expm

    gz, gp, gr, gu = (float(g) for g in gains)
    Ac = np.array([[0.0, 1.0], [0.0, -1.0 / T]])
    Bc = np.array([0.0, K / T])
    M = np.zeros((3, 3))
    M[:2, :2] = Ac * h
    M[:2, 2] = Bc * h
    E = expm(M)
    Ap, Bp = E[:2, :2], E[:2, 2]
    m = np.asarray(observer_row, dtype=float)
    Phi = m[:25].reshape(5, 5)
    Gam = m[25:30]
    L = m[30:35]
    C = np.array([0.0, 1.0, 1.0, 0.0, 0.0])
    IL = np.eye(5) - np.outer(L, C)
    Mo = IL @ Phi
    No = IL @ Gam

    # x̂_k = Mo s + No q + L ψ  (affine in the state): rows of ψ̂ (2) and r̂ (3)
    def xhat_row(i: int) -> np.ndarray:
        row = np.zeros(10)
        row[0] = L[i]
        row[2:7] = Mo[i]
        row[7] = No[i]
        return row

    psi_h, r_h = xhat_row(2), xhat_row(3)
    e_z = np.zeros(10)
    e_z[8] = 1.0
    e_w = np.zeros(10)
    e_w[9] = 1.0
    v = -(gz * e_z + gp * psi_h + gr * r_h + gu * e_w)
    u_row = e_w + h * v
    A = np.zeros((10, 10))
    B = np.zeros(10)
    A[0:2, 0:2] = Ap
    B[0:2] = Bp
    for i in range(5):  # s⁺ = x̂_k
        A[2 + i] = xhat_row(i)
    B[7] = 1.0  # q⁺ = δ_k
    A[8] = e_z + h * psi_h  # z⁺
    A[9] = u_row  # w⁺ = u_k
    Cout = rudder_sign * u_row
    return A, B, Cout


def loop_margins(A: np.ndarray, B: np.ndarray, C: np.ndarray, h: float, points: int = 3000) -> dict[str, float]:
    """The stability margins of the loop gain L = −C(zI−A)⁻¹B (negative unity feedback).

    Evaluated on a log grid from 10⁻⁴ rad/s to the Nyquist frequency π/h, the crossings refined by
    linear interpolation. Returns ``gain_margin_db`` (how much the gain may grow: the phase
    crossovers where |L| < 1), ``gain_reduction_margin_db`` (how much it may shrink: the crossovers
    where |L| > 1, which a loop with an integral and a double-integrator hull has at low
    frequency), ``phase_margin_deg`` and the gain crossover ``crossover_radps``; inf where there is
    no such crossing on the grid.
    """
    w = np.geomspace(1e-4, math.pi / h, points)
    zs = np.exp(1j * w * h)
    n = A.shape[0]
    eye = np.eye(n)
    Lg = -(np.linalg.solve(zs[:, None, None] * eye - A, B[None, :, None])[:, :, 0] @ C)  # one batched solve
    mag = np.abs(Lg)
    ph = np.unwrap(np.angle(Lg))
    out = {"gain_margin_db": math.inf, "gain_reduction_margin_db": math.inf, "phase_margin_deg": math.inf,
           "crossover_radps": math.nan}  # fmt: skip
    for k in range(points - 1):
        lo, hi = ph[k], ph[k + 1]
        for m0 in range(math.floor(min(lo, hi) / math.pi) - 1, math.ceil(max(lo, hi) / math.pi) + 2):
            if m0 % 2 == 0:
                continue
            target = m0 * math.pi
            if (lo - target) * (hi - target) <= 0.0 and lo != hi:
                f = (target - lo) / (hi - lo)
                g = mag[k] + f * (mag[k + 1] - mag[k])
                db = 20.0 * math.log10(g)
                if g < 1.0:
                    out["gain_margin_db"] = min(out["gain_margin_db"], -db)
                else:
                    out["gain_reduction_margin_db"] = min(out["gain_reduction_margin_db"], db)
        if (mag[k] - 1.0) * (mag[k + 1] - 1.0) <= 0.0 and mag[k] != mag[k + 1]:
            f = (1.0 - mag[k]) / (mag[k + 1] - mag[k])
            p = lo + f * (hi - lo)
            pm_k = math.degrees((p + math.pi) % (2.0 * math.pi))
            pm_k = pm_k - 360.0 if pm_k > 180.0 else pm_k
            if pm_k < out["phase_margin_deg"]:
                out["phase_margin_deg"] = pm_k
                out["crossover_radps"] = float(w[k] + f * (w[k + 1] - w[k]))
    return out
