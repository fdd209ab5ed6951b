r"""Time-optimal bounds by linear programming (``adpilot bound``).

For the linear model x⁺ = Φx + Γδ on a zero-order-hold grid of step h ≈ 0.25 s (exact
discretisation), with |δ_k| ≤ δ_max, |δ_k − δ_{k−1}| ≤ δ̇_max h and δ_{−1} = 0 (the rudder starts
at 0, the ship at rest), the state is linear in the rudder sequence, so each question below is a
linear program (SciPy's HiGHS), and the minimum time is found by bisection on the final time T
(N = ⌈T/h⌉ steps of h = T/N):

- **first reach**: the least T at which the heading can first reach the target
  (max s·ψ_N ≥ s·ψ_target, s the sign of the step);
- **reach and stop**: the least T at which the ship can be *at* the target and at rest:
  ψ_N = ψ_target, v_N = r_N = 0 and δ_{N−1} = 0 (the ship then stays there);
- **settle in band**: the least T from which the heading can stay within ±band of the step around
  the target while the ship is brought to rest (v = r = 0, δ = 0) by the end of a tail of
  ``tail_s`` seconds: the bound for a ±band settling time. By default the tail is chosen so that
  it no longer matters: doubled from 60 s until doubling it does not lower the bound by a grid
  step (a slow ship needs a longer one: at half speed 60 s gives 146.9 s, 120 s gives 113.3 s).

Each is a true lower bound for the sampled problem: no controller acting on the same grid with the
same limits can do better. The continuous-time answer differs by at most about one grid step.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linprog

from ..errors import ConfigError, check_finite_positive
from ..plant.integrate import zoh_discretise
from ..sim.result import BoundResult

__all__ = [
    "BoundResult",
    "min_time_first_reach",
    "min_time_reach_and_stop",
    "min_time_settle_in_band",
    "time_optimal_bounds",
]


#: Largest LP horizon (grid steps, including the tail): about 1000 s at the default 0.25 s grid.
MAX_LP_STEPS = 4000
#: Default starting tail of the settle-in-band bound [s] (grown automatically until it no longer matters).
DEFAULT_TAIL_S = 60.0


class _Problem:
    def __init__(self, A, B, x0, target, max_angle, max_rate, grid_s):
        self.A = np.asarray(A, float)
        self.B = np.asarray(B, float)
        self.x0 = np.asarray(x0, float)
        self.target = float(target)
        self.max_angle = float(max_angle)
        self.max_rate = float(max_rate)
        self.grid_s = float(grid_s)
        self.sign = 1.0 if target >= self.x0[2] else -1.0

    def solve(self, N: int, h: float, kind: str, band: float = 0.0, tail: int = 0):
        """Solve the LP for a horizon of N (+ tail) steps; return (feasible, δ, states).

        Sparse formulation: the unknowns are the rudder δ_0..δ_{M−1} and the states x_1..x_M,
        tied by the dynamics x_{k+1} = Φx_k + Γδ_k as equality rows; the band, the terminal
        conditions and the angle limit are bounds on variables, the rate limit two-term rows.
        """
        from scipy.sparse import coo_matrix, hstack, identity, kron, vstack

        M = N + tail
        Phi, Gam = zoh_discretise(self.A, self.B, h)
        nx = 3 * M
        # dynamics: x_{k+1} − Φ x_k − Γ δ_k = 0  (x_0 known: its term goes to the right-hand side)
        sub = coo_matrix((np.ones(M - 1), (np.arange(1, M), np.arange(M - 1))), shape=(M, M))
        Ax = identity(nx, format="csr") - kron(sub, Phi, format="csr")
        Ad = kron(identity(M, format="csr"), Gam.reshape(3, 1), format="csr")
        A_eq = hstack([-Ad, Ax], format="csr")
        b_eq = np.zeros(nx)
        b_eq[:3] = Phi @ self.x0
        A_ub = None
        b_ub = None
        if math.isfinite(self.max_rate):
            lim = self.max_rate * h
            D = (
                identity(M, format="csr")
                - coo_matrix((np.ones(M - 1), (np.arange(1, M), np.arange(M - 1))), shape=(M, M)).tocsr()
            )
            Dz = hstack([D, coo_matrix((M, nx))], format="csr")
            A_ub = vstack([Dz, -Dz], format="csr")
            b_ub = np.full(2 * M, lim)
        amax = self.max_angle if math.isfinite(self.max_angle) else None
        lb = np.full(M + nx, -np.inf)
        ub = np.full(M + nx, np.inf)
        if amax is not None:
            lb[:M], ub[:M] = -amax, amax

        def state(k: int, comp: int) -> int:  # index of x_k[comp], k >= 1
            return M + 3 * (k - 1) + comp

        c = np.zeros(M + nx)
        step = abs(self.target - self.x0[2])
        if kind == "first-reach":
            c[state(N, 2)] = -self.sign  # maximise s·ψ_N
        elif kind in ("reach-and-stop", "settle-in-band"):
            for comp, val in ((0, 0.0), (1, 0.0), (2, self.target)):
                lb[state(M, comp)] = ub[state(M, comp)] = val
            lb[M - 1] = ub[M - 1] = 0.0
            if kind == "settle-in-band" and band > 0:
                tol = band * step
                for k in range(max(N, 1), M + 1):
                    i = state(k, 2)
                    lb[i] = max(lb[i], self.target - tol)
                    ub[i] = min(ub[i], self.target + tol)
        else:  # pragma: no cover - internal
            raise ValueError(kind)
        res = linprog(
            c,
            A_ub=A_ub,
            b_ub=b_ub,
            A_eq=A_eq,
            b_eq=b_eq,
            bounds=np.column_stack([lb, ub]),
            method="highs-ipm",
        )
        if res.status != 0:
            return False, None, None
        delta = res.x[:M]
        X = np.vstack([self.x0[None, :], res.x[M:].reshape(M, 3)])
        if kind == "first-reach":
            ok = self.sign * (X[N, 2] - self.target) >= -1e-9 * max(1.0, step)
            return ok, delta, X
        return True, delta, X

    def grid(self, T: float) -> tuple[int, float]:
        N = max(1, math.ceil(T / self.grid_s - 1e-9))
        return N, T / N

    def feasible(self, T: float, kind: str, band: float, tail_s: float):
        N, h = self.grid(T)
        tail = max(1, round(tail_s / h)) if kind == "settle-in-band" else 0
        if N + tail > MAX_LP_STEPS:
            raise ConfigError(
                "tail_s" if kind == "settle-in-band" else "t_max",
                tail_s if kind == "settle-in-band" else T,
                f"the LP would have {N + tail} steps; at most {MAX_LP_STEPS} (a shorter tail or a coarser grid)",
            )
        return self.solve(N, h, kind, band, tail)

    def bisect(
        self, kind: str, band: float, tail_s: float, t_max: float, tol: float, hi: float | None = None
    ) -> BoundResult:
        t_max = min(t_max, (MAX_LP_STEPS - (tail_s / self.grid_s if kind == "settle-in-band" else 0)) * self.grid_s)
        if hi is None:
            hi = self.grid_s
            while True:
                ok, d, X = self.feasible(hi, kind, band, tail_s)
                if ok:
                    break
                if hi >= t_max:
                    return BoundResult(kind, math.nan, self.grid_s, np.zeros(0), self.x0[None, :])
                hi = min(2.0 * hi, t_max)
        else:
            ok, d, X = self.feasible(hi, kind, band, tail_s)
            if not ok:  # pragma: no cover - a caller's bracket that is not feasible: search from scratch
                return self.bisect(kind, band, tail_s, t_max, tol)
        lo = 0.0
        best = (hi, d, X)
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            ok, d2, X2 = self.feasible(mid, kind, band, tail_s)
            if ok:
                hi, best = mid, (mid, d2, X2)
            else:
                lo = mid
        T, d, X = best
        _, h = self.grid(T)
        return BoundResult(kind, float(T), float(h), d, X)

    def settle_auto_tail(self, band: float, tail_s: float, t_max: float, tol: float) -> tuple[BoundResult, float, bool]:
        """Settle-in-band bound with a tail long enough that it no longer matters.

        Start from ``tail_s``; a tail twice as long can only lower the bound (the ship can rest
        longer), so check whether it makes T − grid_s feasible; if it does, double the tail and
        search again below T. Returns (result, tail used, converged).
        """
        res = self.bisect("settle-in-band", band, tail_s, t_max, tol)
        while math.isfinite(res.time_s):
            longer = 2.0 * tail_s
            probe = res.time_s - self.grid_s
            if longer / self.grid_s + res.time_s / self.grid_s > MAX_LP_STEPS:
                return res, tail_s, False
            if probe <= 0 or not self.feasible(probe, "settle-in-band", band, longer)[0]:
                return res, tail_s, True
            tail_s = longer
            res = self.bisect("settle-in-band", band, tail_s, t_max, tol, hi=probe)
        return res, tail_s, False


def _problem(A, B, heading_from_rad, heading_to_rad, max_angle_rad, max_rate_radps, grid_s):
    if not math.isfinite(max_angle_rad):
        raise ConfigError(
            "max_angle_deg", math.degrees(max_angle_rad), "a finite rudder angle limit is needed for a bound"
        )
    check_finite_positive("grid_s", grid_s)
    if heading_from_rad == heading_to_rad:
        raise ConfigError("to_deg", math.degrees(heading_to_rad), "must differ from the initial heading")
    return _Problem(A, B, np.array([0.0, 0.0, heading_from_rad]), heading_to_rad, max_angle_rad, max_rate_radps, grid_s)


def min_time_first_reach(
    A,
    B,
    heading_from_rad,
    heading_to_rad,
    max_angle_rad,
    max_rate_radps=math.inf,
    *,
    grid_s=0.25,
    t_max=2000.0,
    tol=0.01,
) -> BoundResult:
    """Least time to first reach the target heading (module docstring)."""
    p = _problem(A, B, heading_from_rad, heading_to_rad, max_angle_rad, max_rate_radps, grid_s)
    return p.bisect("first-reach", 0.0, 0.0, t_max, tol)


def min_time_reach_and_stop(
    A,
    B,
    heading_from_rad,
    heading_to_rad,
    max_angle_rad,
    max_rate_radps=math.inf,
    *,
    grid_s=0.25,
    t_max=2000.0,
    tol=0.01,
) -> BoundResult:
    """Least time to be at the target at rest with the rudder at 0 (module docstring)."""
    p = _problem(A, B, heading_from_rad, heading_to_rad, max_angle_rad, max_rate_radps, grid_s)
    return p.bisect("reach-and-stop", 0.0, 0.0, t_max, tol)


def min_time_settle_in_band(
    A,
    B,
    heading_from_rad,
    heading_to_rad,
    max_angle_rad,
    max_rate_radps=math.inf,
    *,
    band=0.02,
    tail_s=None,
    grid_s=0.25,
    t_max=2000.0,
    tol=0.01,
    tail_start_s=DEFAULT_TAIL_S,
) -> BoundResult:
    """Least time from which the heading can stay within ±band while the ship is brought to rest.

    ``tail_s`` = None (default) chooses the tail automatically: starting from ``tail_start_s``
    (:data:`DEFAULT_TAIL_S`; a ship run in its own time starts from it × (L/U)/20 s), it is doubled
    until doubling it no longer lowers the bound by a grid step (``result.tail_s``,
    ``result.tail_converged``). A number fixes the tail.
    """
    if not (0.0 < band < 1.0):
        raise ConfigError("band", band, "must be in (0, 1)")
    p = _problem(A, B, heading_from_rad, heading_to_rad, max_angle_rad, max_rate_radps, grid_s)
    if tail_s is None:
        check_finite_positive("tail_start_s", tail_start_s)
        res, used, ok = p.settle_auto_tail(band, float(tail_start_s), t_max, tol)
    else:
        check_finite_positive("tail_s", tail_s)
        res, used, ok = p.bisect("settle-in-band", band, tail_s, t_max, tol), float(tail_s), False
    return BoundResult(res.kind, res.time_s, res.h, res.rudder, res.states, tail_s=used, tail_converged=ok)


def time_optimal_bounds(
    A,
    B,
    heading_from_rad,
    heading_to_rad,
    max_angle_rad,
    max_rate_radps=math.inf,
    *,
    band=0.02,
    grid_s=0.25,
    tail_s=None,
) -> dict[str, BoundResult]:
    """All three bounds (``tail_s`` None: chosen automatically, see :func:`min_time_settle_in_band`)."""
    kw = dict(grid_s=grid_s)
    return {
        "first-reach": min_time_first_reach(
            A, B, heading_from_rad, heading_to_rad, max_angle_rad, max_rate_radps, **kw
        ),
        "reach-and-stop": min_time_reach_and_stop(
            A, B, heading_from_rad, heading_to_rad, max_angle_rad, max_rate_radps, **kw
        ),
        "settle-in-band": min_time_settle_in_band(
            A, B, heading_from_rad, heading_to_rad, max_angle_rad, max_rate_radps, band=band, tail_s=tail_s, **kw
        ),
    }
