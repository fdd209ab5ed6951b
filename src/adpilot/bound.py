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
  ``tail_s`` seconds: the bound for a ±band settling time.

Each is a true lower bound for the sampled problem: no controller acting on the same grid with the
same limits can do better. The continuous-time answer differs by at most about one grid step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from .errors import ConfigError, check_finite_positive
from .integrate import zoh_discretise

__all__ = [
    "BoundResult",
    "min_time_first_reach",
    "min_time_reach_and_stop",
    "min_time_settle_in_band",
    "time_optimal_bounds",
]


@dataclass(frozen=True)
class BoundResult:
    """A time-optimal solution.

    Attributes
    ----------
    kind : str
        "first-reach", "reach-and-stop" or "settle-in-band".
    time_s : float
        The minimum time [s] (NaN if infeasible within the search horizon).
    h : float
        Grid step of the solution [s].
    rudder : ndarray (N,)
        Optimal rudder sequence [rad], δ_k held over [k h, (k+1) h].
    states : ndarray (N+1, 3)
        [v, r, ψ] on the grid.
    """

    kind: str
    time_s: float
    h: float
    rudder: np.ndarray
    states: np.ndarray

    @property
    def t(self) -> np.ndarray:
        """Grid times [s]."""
        return np.arange(self.states.shape[0]) * self.h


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

    def matrices(self, N: int, h: float):
        """Free response F[k] = Φ^k x0 and impulse responses G[i] = Φ^i Γ."""
        Phi, Gam = zoh_discretise(self.A, self.B, h)
        F = np.empty((N + 1, 3))
        G = np.empty((N, 3))
        x = self.x0.copy()
        g = Gam.copy()
        for k in range(N + 1):
            F[k] = x
            x = Phi @ x
        for i in range(N):
            G[i] = g
            g = Phi @ g
        return F, G

    @staticmethod
    def state_row(G: np.ndarray, k: int, comp: int, N: int) -> np.ndarray:
        """Row a with x_k[comp] = F[k][comp] + a·δ."""
        row = np.zeros(N)
        if k > 0:
            row[:k] = G[k - 1 :: -1, comp][:k]
        return row

    def solve(self, N: int, h: float, kind: str, band: float = 0.0, tail: int = 0):
        """Solve the LP for a horizon of N (+ tail) steps; return (feasible, δ, states)."""
        M = N + tail
        F, G = self.matrices(M, h)
        A_ub, b_ub, A_eq, b_eq = [], [], [], []
        # rate limit: |δ_k − δ_{k−1}| ≤ rate h, δ_{−1} = 0
        if math.isfinite(self.max_rate):
            lim = self.max_rate * h
            for k in range(M):
                row = np.zeros(M)
                row[k] = 1.0
                if k > 0:
                    row[k - 1] = -1.0
                A_ub += [row, -row]
                b_ub += [lim, lim]
        bounds = [(-self.max_angle, self.max_angle) if math.isfinite(self.max_angle) else (None, None)] * M
        c = np.zeros(M)
        step = abs(self.target - self.x0[2])
        if kind == "first-reach":
            row = self.state_row(G, N, 2, M)
            c = -self.sign * row  # maximise s·ψ_N
        elif kind in ("reach-and-stop", "settle-in-band"):
            end = M
            for comp, val in ((0, 0.0), (1, 0.0), (2, self.target)):
                A_eq.append(self.state_row(G, end, comp, M))
                b_eq.append(val - F[end][comp])
            row = np.zeros(M)
            row[M - 1] = 1.0
            A_eq.append(row)
            b_eq.append(0.0)
            if kind == "settle-in-band" and band > 0:
                tol = band * step
                for k in range(N, M + 1):
                    row = self.state_row(G, k, 2, M)
                    A_ub += [row, -row]
                    b_ub += [self.target + tol - F[k][2], -(self.target - tol - F[k][2])]
        else:  # pragma: no cover - internal
            raise ValueError(kind)
        res = linprog(
            c,
            A_ub=np.array(A_ub) if A_ub else None,
            b_ub=np.array(b_ub) if b_ub else None,
            A_eq=np.array(A_eq) if A_eq else None,
            b_eq=np.array(b_eq) if b_eq else None,
            bounds=bounds,
            method="highs",
        )
        if res.status != 0:
            return False, None, None
        delta = res.x
        X = F + np.array([[0.0] * 3] + [G[k - 1 :: -1][:k].T @ delta[:k] for k in range(1, M + 1)])
        if kind == "first-reach":
            ok = self.sign * (X[N, 2] - self.target) >= -1e-9 * max(1.0, step)
            return ok, delta, X
        return True, delta, X

    def grid(self, T: float) -> tuple[int, float]:
        N = max(1, math.ceil(T / self.grid_s - 1e-9))
        return N, T / N

    def bisect(self, kind: str, band: float, tail_s: float, t_max: float, tol: float) -> BoundResult:
        def feasible(T):
            N, h = self.grid(T)
            tail = round(tail_s / h) if kind == "settle-in-band" else 0
            return self.solve(N, h, kind, band, tail)

        hi = self.grid_s
        while True:
            ok, d, X = feasible(hi)
            if ok:
                break
            if hi >= t_max:
                return BoundResult(kind, math.nan, self.grid_s, np.zeros(0), self.x0[None, :])
            hi = min(2.0 * hi, t_max)
        lo = 0.0
        best = (hi, d, X)
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            ok, d2, X2 = feasible(mid)
            if ok:
                hi, best = mid, (mid, d2, X2)
            else:
                lo = mid
        T, d, X = best
        _, h = self.grid(T)
        return BoundResult(kind, float(T), float(h), d, X)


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
    tail_s=60.0,
    grid_s=0.25,
    t_max=2000.0,
    tol=0.01,
) -> BoundResult:
    """Least time from which the heading can stay within ±band while the ship is brought to rest."""
    if not (0.0 < band < 1.0):
        raise ConfigError("band", band, "must be in (0, 1)")
    check_finite_positive("tail_s", tail_s)
    p = _problem(A, B, heading_from_rad, heading_to_rad, max_angle_rad, max_rate_radps, grid_s)
    return p.bisect("settle-in-band", band, tail_s, t_max, tol)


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
    tail_s=60.0,
) -> dict[str, BoundResult]:
    """All three bounds."""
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
