r"""Model-predictive heading control (the control engineer's baseline), fixed or adaptive.

At every control instant (period T, default 0.5 s) the controller solves the quadratic program

.. math::

    \min_{\Delta}\; \sum_j \ell_j \bigl(w_\psi\, \tilde\psi_j^2 + w_r\, r_j^2\bigr) + w_\Delta \sum_j \ell_j \Delta_j^2
    \quad\text{s.t.}\quad |\Delta_j| \le \dot\delta_{\max} T,\;\; |\delta_j| \le \delta_{\max},

over a horizon of ``horizon_s`` (150 s): Δ_j is the change of rudder angle per period, held over a
*move block* of ℓ_j periods (one period each for the first 12, then 2, 4 and 30: 33 moves cover
300 periods), ψ̃ = ψ − ψ_ref the heading error and r the yaw rate at the end of each block,
δ_j the rudder angle there. The first move is applied (receding horizon): the command is
δ_0 + Δ_0, which the rate-limited rudder reaches within the period. The rudder is a model state
that ramps linearly over each period (first-order hold), as the rate-limited actuator does.

Prediction models (``model``):

``"known"``
    The run's own linear ship (eqs 24–26), state [v, r, ψ̃, δ], discretised exactly.
``"nominal"``
    The paper's ship (Table 1), whatever ship the run has: the case of an unknown ship.
``"nominal-scaled"``
    The paper's hull scaled to the run ship's length and speed (geometrically similar, so the same
    nondimensional model in that ship's own time): an unknown ship of known size and speed. What
    ``"nominal"`` becomes in a run with ``time_scale = "ship"``.

``adaptive = true`` identifies the prediction model online. With ``estimator = "nomoto"`` (the
``mpc-adaptive`` preset) it is the first-order Nomoto model with the effort's lag that the
``learned`` policy identifies, by the same functions and coefficients
(:class:`~adpilot.control.learned.NomotoEstimator`): ṙ = α ũ − β r + c in the ship's own units,
starting from the learned prior in prime units, so it needs only the ship's length and speed
(:func:`nomoto_foh_model`, state [r, ψ̃, ũ, δ, 1]). With ``estimator = "state"``
(``mpc-adaptive-state``) it identifies the sampled 3-state model: the rows of

.. math::

    [v_{k+1},\; r_{k+1},\; \psi_{k+1} - \psi_k] = \Theta\, [v_k,\; r_k,\; \delta_k,\; \Delta_k]^\top

(12 coefficients: the exact structure of the discretised eqs 24–26 with a ramped rudder; sway and
yaw rate are measured) by recursive least squares with forgetting factor λ (:func:`rls_update`),
starting from the ``model`` ship's exact coefficients (:func:`theta_from_model`). The QP is rebuilt
from the identified model every ``update_every`` periods. (An ARX model of the yaw rate alone,
which needs no sway measurement, was tried first: with the default noise its state, built from
differences of noisy yaw rates, made even the exact model settle 1.2× the bound instead of 1.02×.)

The QP (33 moves + 1 slack) is solved by the project's dense interior-point solver
:func:`adpilot.control.qp.solve_qp` (compiled with numba), pinned by tests to the KKT conditions
and to SciPy. Why not OSQP or Clarabel: see docs/benchmark.md (ADMM needs thousands of
iterations on this badly scaled problem; Clarabel is accurate but 7× slower here, 2.9 vs 0.4 ms).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np
from scipy.linalg import expm

from ..errors import ConfigError, check_finite_positive, check_in_range, check_int, check_nonnegative
from .base import ControlContext, Controller, Observation, wrap_angle

__all__ = [
    "MPCConfig",
    "MPCController",
    "default_blocks",
    "foh_model",
    "model_from_theta",
    "nomoto_foh_model",
    "rls_update",
    "theta_from_model",
]

_MODELS = ("known", "nominal", "nominal-scaled")


def default_blocks(n_periods: int) -> tuple[int, ...]:
    """Move blocks covering ``n_periods``: 12 × 1, 6 × 2, 6 × 4, then 30s (the last one shortened).

    At 0.5 s and 150 s: 33 moves, fine for the first 6 s and 30 periods (15 s) each after 24 s (the
    first move is the only one applied; 62 finer blocks gave the same settling times on all 27 turns
    at twice the cost).
    """
    out: list[int] = []
    for count, length in ((12, 1), (6, 2), (6, 4), (10**9, 30)):
        for _ in range(count):
            left = n_periods - sum(out)
            if left <= 0:
                return tuple(out)
            out.append(min(length, left))
    return tuple(out)


@dataclass(frozen=True)
class MPCConfig:
    """MPC options (SI; weights per period).

    Parameters
    ----------
    name : str
    horizon_s : float
        Prediction horizon [s] (default 150 s: longer than the slowest benchmark ship's settle bound).
    weight_heading : float
        w_ψ on ψ̃² [1/rad²].
    weight_yaw_rate : float
        w_r on r² [s²/rad²].
    weight_rudder_rate : float
        w_Δ on Δ² (the rudder change per period) [1/rad²].
    rudder_rate_weight : {"rate-limit", "absolute"}
        ``"rate-limit"`` (default): w_Δ is given for the change per period that the benchmark's rudder
        allows on the paper's ship (7 °/s × 0.5 s = 3.5°) and applied to this loop's own Δ_max =
        δ̇_max T, i.e. the cost is w_Δ (Δ_ref/Δ_max)² Δ²: the same penalty on a move of the same share of
        what the rudder can do. With the ``fast`` rudder at 0.5 s it is the absolute weight exactly; a
        SOLAS rudder (2.32 °/s) on a tanker run in its own time (T = 1 s) gets 2.3×. Without a rate
        limit, and with ``"absolute"``, w_Δ is used as it is.
    blocks : tuple of int
        Move-block lengths in periods; empty: :func:`default_blocks` for the horizon.
    model : {"known", "nominal", "nominal-scaled"}
        The prediction model: the run's ship, the paper's ship whatever the run's ship, or the paper's
        hull scaled to the run ship's length and speed.
    adaptive : bool
        Identify the prediction model online (``estimator``): the sampled 3-state model by RLS
        starting from ``model``, or the learned policy's first-order Nomoto estimate.
    forgetting : float
        RLS forgetting factor λ in (0, 1].
    rls_covariance : float
        Initial RLS covariance of the rudder columns (δ, Δ) of the scaled regressor (see PHI_SCALE).
    rls_state_covariance : float
        Initial RLS covariance of the state columns (v, r).
    max_covariance_trace : float
        Forgetting is suspended while trace(P) exceeds this (no covariance wind-up when nothing excites the ship).
    update_every : int
        Rebuild the QP from the identified model every this many periods.
    max_overshoot_pct : float
        Limit on the predicted heading error, in % of the step of the present leg (a soft
        constraint with an exact-penalty slack): on the far side of the set-point from the start
        of the leg, on both sides once the heading has come that close; 0 switches it off. Without
        it the quadratic cost overshoots by ~3 % and settles 1.3–1.9× the bound.
    max_overshoot_deg : float
        A cap on that limit [deg] (inf: none; default 0.3°): the noise moves the heading by a fraction
        of a degree whatever the step, so on a large step 1 % leaves too little margin (on the slow
        ship's 90° turn, 1 % alone let 2 of 5 seeds overshoot past the 2 % band: 1.21× the bound).
    overshoot_penalty : float
        Weight of the overshoot slack [1/rad] (large: the limit is kept whenever it can be).
    weight_rudder_rate_linearised : float
        w_Δ used instead of ``weight_rudder_rate`` when the prediction model is the linearisation of
        a nonlinear hull (default 0.15, 3.3× the linear hulls' 0.045). Its error grows with the yaw
        rate, and a smoother approach keeps the real overshoot inside the band. The value was chosen
        from 0.045 / 0.1 / 0.15 / 0.2 on the benchmark's 16 nonlinear cells (calm water, seed 0:
        worst cell 1.27 / 1.23 / 1.10 / 1.11× the bound, docs/nonlinear.md), so it is fitted to the
        hulls it is scored on.
    sided : bool
        On a hull with one-sided linearisations (a nonlinear hull whose forces have a kink at zero
        drift, as the MMG rudder's flow straightening), predict each leg with the one on the side
        the leg turns to (default true; no effect on a smooth model).
    estimator : {"state", "nomoto"}
        With ``adaptive``: ``"state"`` identifies the 12 coefficients of the sampled 3-state model
        (module docstring), starting from ``model``; ``"nomoto"`` predicts with the first-order
        Nomoto model with the effort's lag that the ``learned`` policy identifies online
        (:class:`~adpilot.control.learned.NomotoEstimator`, the same functions and coefficients),
        starting from its prior in prime units: it needs only the ship's length and speed.
    estimator_params : tuple of float
        ``"nomoto"``: the learned coefficients whose estimator is used (empty: the shipped
        ``learned`` policy's, filled in when the controller is built).
    """

    name: str = "mpc"
    horizon_s: float = 150.0
    weight_heading: float = 1.0
    weight_yaw_rate: float = 0.0
    weight_rudder_rate: float = 0.045
    rudder_rate_weight: str = "rate-limit"
    blocks: tuple[int, ...] = field(default_factory=tuple)
    model: str = "known"
    adaptive: bool = False
    forgetting: float = 0.99
    rls_covariance: float = 1.0
    rls_state_covariance: float = 1.0
    max_covariance_trace: float = 100.0
    update_every: int = 4
    max_overshoot_pct: float = 1.0
    max_overshoot_deg: float = 0.15
    overshoot_penalty: float = 1000.0
    weight_rudder_rate_linearised: float = 0.15
    sided: bool = True
    estimator: str = "state"
    estimator_params: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        check_in_range("controller.horizon_s", self.horizon_s, 1.0, 3600.0)
        for f in ("weight_heading", "weight_yaw_rate", "weight_rudder_rate", "weight_rudder_rate_linearised"):
            check_nonnegative(f"controller.{f}", getattr(self, f))
        check_finite_positive("controller.weight_heading", self.weight_heading)
        if self.rudder_rate_weight not in ("rate-limit", "absolute"):
            raise ConfigError(
                "controller.rudder_rate_weight", self.rudder_rate_weight, "must be 'rate-limit' or 'absolute'"
            )
        if self.model not in _MODELS:
            raise ConfigError("controller.model", self.model, f"must be one of {list(_MODELS)}")
        check_in_range("controller.forgetting", self.forgetting, 0.5, 1.0)
        check_finite_positive("controller.rls_covariance", self.rls_covariance)
        check_finite_positive("controller.rls_state_covariance", self.rls_state_covariance)
        check_finite_positive("controller.max_covariance_trace", self.max_covariance_trace)
        check_int("controller.update_every", self.update_every, 1, 10_000)
        check_in_range("controller.max_overshoot_pct", self.max_overshoot_pct, 0.0, 100.0)
        if not (isinstance(self.max_overshoot_deg, (int, float)) and self.max_overshoot_deg > 0):
            raise ConfigError("controller.max_overshoot_deg", self.max_overshoot_deg, "must be > 0 (inf for no cap)")
        check_finite_positive("controller.overshoot_penalty", self.overshoot_penalty)
        if len(self.blocks) > 1000:
            raise ConfigError("controller.blocks", f"{len(self.blocks)} blocks", "at most 1000")
        for i, b in enumerate(self.blocks):
            check_int(f"controller.blocks[{i}]", b, 1, 100_000)
        if self.estimator not in ("state", "nomoto"):
            raise ConfigError("controller.estimator", self.estimator, "must be 'state' or 'nomoto'")
        if self.estimator_params:
            from .learned import check_params

            object.__setattr__(
                self, "estimator_params", check_params(self.estimator_params, "controller.estimator_params")
            )


def foh_model(A: np.ndarray, B: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of ẋ = Ax + Bδ over T with δ ramping linearly by Δ over the period.

    Returns ``(F, G)`` for z = [v, r, ψ, δ]: z⁺ = F z + G Δ.
    """
    M = np.zeros((5, 5))
    M[:3, :3] = A
    M[:3, 3] = B
    M[3, 4] = 1.0 / T
    E = expm(M * T)
    F = np.eye(4)
    F[:3, :3] = E[:3, :3]
    F[:3, 3] = E[:3, 3]
    G = np.zeros(4)
    G[:3] = E[:3, 4]
    G[3] = 1.0
    return F, G


def nomoto_foh_model(
    alpha: float, beta: float, c: float, lag_s: float, effort_per_rad: float, T: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation over T of the identified first-order Nomoto model with the effort's lag.

    State z = [r, ψ, ũ, δ, 1]: ṙ = α ũ − β r + c, ψ̇ = r, ũ̇ = (k δ − ũ)/T_f (k = ``effort_per_rad`` =
    rudder_sign/δ_max), δ ramping linearly by Δ over the period; returns ``(F, G)`` with z⁺ = F z + G Δ.
    """
    M = np.zeros((6, 6))
    M[0, 0], M[0, 2], M[0, 4] = -beta, alpha, c
    M[1, 0] = 1.0
    M[2, 2], M[2, 3] = -1.0 / lag_s, effort_per_rad / lag_s
    M[3, 5] = 1.0 / T
    E = expm(M * T)
    return E[:5, :5].copy(), E[:5, 5].copy()


#: Units of the RLS regressor [v, r, δ, Δ] (m/s, rad/s, rad, rad): they make every column O(1).
PHI_SCALE = np.array([1.0, 0.01, 0.1, 0.01])


def theta_from_model(F: np.ndarray, G: np.ndarray) -> np.ndarray:
    """RLS parameters (3 × 4, scaled regressor) of an exact model (F, G) of :func:`foh_model`.

    Row i predicts [v⁺, r⁺, ψ⁺ − ψ][i] from φ = [v, r, δ, Δ] / PHI_SCALE.
    """
    theta = np.empty((3, 4))
    for i in range(3):
        theta[i] = np.array([F[i, 0], F[i, 1], F[i, 3], G[i]]) * PHI_SCALE
    return theta


def model_from_theta(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, G) in :func:`foh_model`'s layout from RLS parameters (the inverse of :func:`theta_from_model`)."""
    F = np.eye(4)
    G = np.zeros(4)
    G[3] = 1.0
    for i in range(3):
        row = theta[i] / PHI_SCALE
        F[i, 0], F[i, 1], F[i, 3], G[i] = row
    F[2, 2] = 1.0
    return F, G


def rls_update(
    theta: np.ndarray, P: np.ndarray, phi: np.ndarray, y: np.ndarray, lam: float, max_trace: float
) -> tuple[np.ndarray, np.ndarray]:
    """One recursive-least-squares step with forgetting factor ``lam`` (pure; returns new θ, P).

    θ has one row per output, all sharing the regressor φ (so one P):
    K = Pφ/(λ + φᵀPφ), θ ← θ + (y − θφ) Kᵀ, P ← (P − Kφᵀ P)/λ; the division by λ is skipped while
    trace(P) > ``max_trace`` (no wind-up without excitation).
    """
    Pphi = P @ phi
    denom = lam + float(phi @ Pphi)
    K = Pphi / denom
    theta = theta + np.outer(np.asarray(y, dtype=float) - theta @ phi, K)
    P = P - np.outer(K, Pphi)
    P = 0.5 * (P + P.T)
    if np.trace(P) <= max_trace:
        P = P / lam
    return theta, P


#: The change of rudder per period the default rudder-rate weight was chosen with [rad]: the ``fast``
#: rudder (7 °/s) over the 0.5 s period, on the paper's ship.
_DU_REF = math.radians(7.0) * 0.5

#: A heading-error limit that never binds [rad].
_FAR = 100.0


class _QP:
    """The condensed QP over move blocks, solved by :func:`adpilot.control.qp.solve_qp`.

    Variables: the rudder at the block ends relative to now, y_j = δ_j − δ_0 (the moves are
    Δ_j = (y_j − y_{j−1})/ℓ_j), and one overshoot slack σ ≥ 0. Constraints: |δ_0 + y_j| ≤ δ_max
    (bounds); |y_j − y_{j−1}| ≤ ℓ_j δ̇_max T (a chain, tridiagonal in the solver); side·ψ̃_j − σ ≤ c
    at every block end (the only dense rows).
    Over a 150 s horizon the heading's sensitivity to the moves spans ~10⁷ (ψ grows like t³ after
    a rudder-rate move): OSQP (ADMM) needed 300–4000 iterations per solve on this problem and still
    missed the band on small turns, an interior-point method needs ~15 whatever the scaling.
    """

    def __init__(self, F, G, psi_row, r_row, blocks, cfg: MPCConfig, T, max_angle, max_rate) -> None:
        self.blocks = np.asarray(blocks, dtype=float)
        nb = self.nb = len(blocks)
        self.nv = nb + 1
        self.rows = (psi_row, r_row)
        self.cfg = cfg
        self.du = max_rate * T if math.isfinite(max_rate) else 1e6
        self.weight_du = cfg.weight_rudder_rate
        if cfg.rudder_rate_weight == "rate-limit" and math.isfinite(max_rate):
            self.weight_du = cfg.weight_rudder_rate * (_DU_REF / self.du) ** 2
        self.amax = max_angle if math.isfinite(max_angle) else 1e6
        self._build(F, G)

    def _build(self, F: np.ndarray, G: np.ndarray) -> None:
        """Prediction at block ends (y_j = Sz_j z0 + Su_j Δ), the Hessian H and the linear map Q."""
        n = F.shape[0]
        cache: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        # F^ℓ and Σ_{i<ℓ} F^i G for every block length, by one recurrence up to the longest block
        # (the adaptive MPC rebuilds this every few periods: matrix powers per term were 40 % of its run)
        lengths = {int(b) for b in self.blocks}
        Fi, acc, Gsum = np.eye(n), np.asarray(G, dtype=float), np.zeros(n)
        for i in range(1, max(lengths) + 1):
            Gsum = Gsum + acc
            acc = F @ acc
            Fi = F @ Fi
            if i in lengths:
                cache[i] = (Fi.copy(), Gsum.copy())
        Zz = np.eye(n)
        Zu = np.zeros((n, self.nb))
        psi_row, r_row = self.rows
        Sz = np.zeros((2, self.nb, n))
        Su = np.zeros((2, self.nb, self.nb))
        for j, ell in enumerate(self.blocks.astype(int)):
            Fl, Gl = cache[ell]
            Zz = Fl @ Zz
            Zu = Fl @ Zu
            Zu[:, j] += Gl
            Sz[0, j], Su[0, j] = psi_row @ Zz, psi_row @ Zu
            Sz[1, j], Su[1, j] = r_row @ Zz, r_row @ Zu
        c = self.cfg
        w = self.blocks
        H = c.weight_heading * (Su[0].T * w) @ Su[0] + c.weight_yaw_rate * (Su[1].T * w) @ Su[1]
        H += np.diag(self.weight_du * w)
        Q = c.weight_heading * (Su[0].T * w) @ Sz[0] + c.weight_yaw_rate * (Su[1].T * w) @ Sz[1]
        # variables y_j = δ_j − δ_0 (the rudder at block ends): Δ = Tm y, Tm = diag(1/ℓ) D
        nb = self.nb
        # the cost to O(1) in the moves' terms (this also sets the overshoot penalty's weight)
        scale = 1.0 / max(float(np.max(np.abs(np.diag(H)))), 1e-300)
        Tm = (np.eye(nb) - np.eye(nb, k=-1)) / w[:, None]
        H = Tm.T @ H @ Tm
        Q = Tm.T @ Q
        Suy = Su[0] @ Tm
        P = np.zeros((self.nv, self.nv))
        P[:nb, :nb] = 2.0 * scale * H
        P[nb, nb] = 1e-6
        self.P, self.Q2, self.scale, self.Sz = P, 2.0 * scale * Q, scale, Sz
        # ψ̃_j − σ ≤ c_up and −ψ̃_j − σ ≤ c_lo at every block end
        self.G = np.vstack([np.hstack([Suy, -np.ones((nb, 1))]), np.hstack([-Suy, -np.ones((nb, 1))])])
        from .qp import qp_workspace

        # the solver's work arrays, made once per model: a solve then allocates only its result
        self.workspace = qp_workspace(self.nv, 2 * nb, nb)

    def update_model(self, F: np.ndarray, G: np.ndarray) -> None:
        """New prediction model."""
        self._build(F, G)

    def solve(self, z0: np.ndarray, delta0: float, side: float, limit: float, inside: bool) -> tuple[float, str]:
        """(The first move Δ_0 [rad], the solver's status) for state z0, the rudder's angle δ_0 and the limits.

        On a failed solve (status ``numerical-failure`` or a non-finite solution) the move is NaN.

        ``side`` = +1 if the heading error ψ̃ = ψ − ψ_ref must stay ≤ ``limit`` (approach from
        below), −1 if it must stay ≥ −``limit``; 0 for no limit. ``inside``: the heading has come
        within ``limit`` of the set-point in this leg, so it must stay within ±``limit`` on both sides.
        """
        from .qp import solve_qp

        nb = self.nb
        free = self.Sz[0] @ z0
        up = side > 0 or (side != 0 and inside)
        lo = side < 0 or (side != 0 and inside)
        # only the rows of a side that can bind: a limit of _FAR never does, and each row costs the
        # solver a dense update per iteration (with no limit at all the QP has only bounds and the chain)
        if up and lo:
            G, h = self.G, np.concatenate([limit - free, limit + free])
        elif up:
            G, h = self.G[:nb], limit - free
        elif lo:
            G, h = self.G[nb:], limit + free
        else:
            G, h = self.G[:0], free[:0]
        q = np.concatenate([self.Q2 @ z0, [self.cfg.overshoot_penalty * self.scale]])
        lb = np.full(self.nv, -self.amax - delta0)
        ub = np.full(self.nv, self.amax - delta0)
        lb[nb], ub[nb] = 0.0, 10.0  # the slack [rad] (a finite bound keeps the tolerances meaningful)
        rate = self.blocks * self.du
        # the solution does not change if the cost is scaled: scale it so that |q| = 1, which keeps the
        # solver's tolerances relative to the present error (near the set-point the cost is ~1e-4)
        kappa = 1.0 / max(float(np.max(np.abs(q[:nb]))), 1e-12)
        x, status, _ = solve_qp(
            self.P * kappa, q * kappa, G, h, lb, ub, -rate, rate, tol=1e-12, workspace=self.workspace
        )
        if status == "numerical-failure" or not np.all(np.isfinite(x)):
            return math.nan, status if status != "solved" else "non-finite solution"
        return float(np.clip(x[0] / self.blocks[0], -self.du, self.du)), status


class MPCController(Controller):
    """Model-predictive heading controller (see module docstring)."""

    family = "mpc"
    #: runs on the reference engine by design (the QP is not in the compiled kernel)
    kernel = False

    def __init__(
        self,
        config: MPCConfig,
        context: ControlContext,
        A: np.ndarray,
        B: np.ndarray,
        sided: tuple | None = None,
        linearised: bool = False,
        ship_time_s: float = math.nan,
    ) -> None:
        super().__init__(context)
        self._nomoto = config.adaptive and config.estimator == "nomoto"
        if self._nomoto:
            from .learned import NomotoEstimator

            if not config.estimator_params:
                raise ConfigError("controller.estimator_params", "()", "the nomoto estimator needs its coefficients")
            if not (math.isfinite(ship_time_s) and ship_time_s > 0.0):
                raise ConfigError("ship", ship_time_s, "the nomoto estimator needs a ship time L/U > 0 s")
            self.estimator = NomotoEstimator(
                config.estimator_params, ship_time_s, context.rudder_sign, context.max_rudder_rad
            )
            linearised = False  # it predicts with its own identified model, not a linearisation
        #: True when (A, B) is a nonlinear hull's linearisation: the QP then uses weight_rudder_rate_linearised
        self.linearised = bool(linearised)
        self._qp_cfg = (
            replace(config, weight_rudder_rate=config.weight_rudder_rate_linearised) if linearised else config
        )
        #: one-sided models ((A, B) toward positive heading, toward negative) of a kinked hull, or None
        self.sided_models = sided if config.sided and not config.adaptive else None
        self.cfg = config
        self.name = config.name
        self.A = np.asarray(A, dtype=float)
        self.B = np.asarray(B, dtype=float)
        T = context.control_period_s
        n_periods = max(1, round(config.horizon_s / T))
        self.blocks = tuple(config.blocks) if config.blocks else default_blocks(n_periods)
        self.theta0 = theta_from_model(*foh_model(self.A, self.B, T)) if config.adaptive and not self._nomoto else None
        self._qp: _QP | None = None
        self.reset()

    # --- model -----------------------------------------------------------------------------------
    def filter_model(self) -> tuple[float, float] | None:
        """Its prediction model as a first-order Nomoto model (K [1/s], T [s]): the prior if it adapts."""
        if self._nomoto:
            return self.estimator.prior_nomoto()
        from ..plant.ship.model import nomoto_from_state_space

        n = nomoto_from_state_space(self.A, self.B)
        return (n.K, n.T) if math.isfinite(n.K) and math.isfinite(n.T) and n.T != 0.0 else None

    def _model(self) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]:
        if self._nomoto:
            est = self.estimator
            a, b, c = est.physical()
            T = self.context.control_period_s
            F, G = nomoto_foh_model(a, b, c, est.lag_s, est.rudder_sign / est.dmax, T)
            return F, G, (np.eye(5)[1], np.eye(5)[0])
        if self.cfg.adaptive:
            F, G = model_from_theta(self.theta)
        elif self.sided_models is not None and self._turn != 0.0:
            F, G = foh_model(*self.sided_models[0 if self._turn > 0 else 1], self.context.control_period_s)
        else:
            F, G = foh_model(self.A, self.B, self.context.control_period_s)
        return F, G, (np.eye(4)[2], np.eye(4)[1])

    def reset(self, rng=None) -> None:  # noqa: D102 - documented in base
        if self._nomoto:
            self.estimator.reset()
        self.theta = None if self.theta0 is None else self.theta0.copy()
        c = self.cfg
        self.P = None if self.theta0 is None else np.diag([c.rls_state_covariance] * 2 + [c.rls_covariance] * 2)
        self._qp = None
        self.begin_episode()

    def begin_episode(self, rng=None) -> None:  # noqa: D102
        if self._nomoto:
            self.estimator.begin_episode()
        self.failure = None
        #: solver statuses of this episode's QPs (``max-iterations`` and ``inaccurate`` still apply the
        #: last iterate)
        self.qp_status_counts: dict[str, int] = {}
        self._delta = 0.0  # rudder angle now (measured at each learn, else the last command)
        self._turn = 0.0  # the present leg's direction (+1 toward positive heading) for a sided model
        self._since_update = 0
        self._ref: float | None = None
        self._side = 0.0
        self._limit = 0.0
        self._inside = False
        self._qp = None  # rebuilt from the present model (an identified one is kept across episodes)

    def _ensure_qp(self) -> _QP:
        if self._qp is None:
            F, G, rows = self._model()
            ctx = self.context
            self._qp = _QP(
                F,
                G,
                *rows,
                self.blocks,
                self._qp_cfg,
                ctx.control_period_s,
                ctx.max_rudder_rad,
                ctx.max_rudder_rate_radps,
            )
        return self._qp

    def learn(self, prev_obs: Observation, applied_rudder: float, utility: float, obs: Observation) -> dict:  # noqa: D102
        # the rudder has moved from self._delta to applied_rudder over the period just ended
        if self._nomoto:
            self.estimator.update(prev_obs.yaw_rate, obs.yaw_rate, applied_rudder, self.context.control_period_s)
        elif self.cfg.adaptive:
            phi = np.array([prev_obs.sway, prev_obs.yaw_rate, self._delta, applied_rudder - self._delta]) / PHI_SCALE
            y = np.array([obs.sway, obs.yaw_rate, wrap_angle(obs.heading - prev_obs.heading)])
            c = self.cfg
            self.theta, self.P = rls_update(self.theta, self.P, phi, y, c.forgetting, c.max_covariance_trace)
        if self.cfg.adaptive:  # the QP rebuilt from the identified model every update_every periods
            self._since_update += 1
            if self._qp is not None and self._since_update >= self.cfg.update_every:
                F, G, _ = self._model()
                self._qp.update_model(F, G)
                self._since_update = 0
        self._delta = applied_rudder
        return {}

    def act(self, obs: Observation) -> float:  # noqa: D102
        qp = self._ensure_qp()
        psi_err = -obs.error  # ψ − ψ_ref, wrapped
        if self._nomoto:
            z0 = np.array([obs.yaw_rate, psi_err, self.estimator.uf, self._delta, 1.0])
        else:
            z0 = np.array([obs.sway, obs.yaw_rate, psi_err, self._delta])
        if self._ref is None or obs.reference != self._ref:  # a new leg: its step sets the overshoot limit
            self._ref = obs.reference
            step = obs.error
            pct = self.cfg.max_overshoot_pct
            self._side = 0.0 if pct == 0.0 or abs(step) < 1e-9 else math.copysign(1.0, step)
            self._limit = min(pct / 100.0 * abs(step), math.radians(self.cfg.max_overshoot_deg))
            self._inside = False
            if self.sided_models is not None:  # predict this leg with the linearisation of its side
                turn = 0.0 if abs(step) < 1e-9 else math.copysign(1.0, step)
                if turn != self._turn:
                    self._turn = turn
                    self._qp = None
                    qp = self._ensure_qp()
        if self._side and abs(obs.error) <= self._limit:
            self._inside = True
        move, status = qp.solve(z0, self._delta, self._side, self._limit, self._inside)
        self.qp_status_counts[status] = self.qp_status_counts.get(status, 0) + 1
        if not math.isfinite(move):  # the safe action: hold the rudder where it is (a move of 0)
            self.failure = f"MPC QP failed ({status}): rudder held at its present angle"
            return self._delta
        return self._delta + move

    def config(self) -> dict:  # noqa: D102
        d = asdict(self.cfg)
        d["blocks"] = list(self.cfg.blocks)
        if self.cfg.estimator == "state":  # the default: not written (the tables of earlier runs unchanged)
            del d["estimator"], d["estimator_params"]
        else:
            d["estimator_params"] = list(self.cfg.estimator_params)
        d["type"] = "mpc"
        d["control_period_s"] = self.context.control_period_s
        return d

    def state_dict(self) -> dict[str, np.ndarray]:  # noqa: D102
        if self._nomoto:
            return {"theta": self.estimator.theta.copy(), "P": self.estimator.P.copy()}
        if self.theta is None:
            return {}
        return {"theta": self.theta.copy(), "P": self.P.copy()}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:  # noqa: D102
        if self._nomoto and "theta" in state:
            self.estimator.theta = np.asarray(state["theta"], dtype=float).copy()
            self.estimator.P = np.asarray(state["P"], dtype=float).copy()
            self._qp = None
        elif self.cfg.adaptive and "theta" in state:
            self.theta = np.asarray(state["theta"], dtype=float).copy()
            self.P = np.asarray(state["P"], dtype=float).copy()
            self._qp = None
