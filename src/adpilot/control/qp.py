r"""A small dense convex QP solver: Mehrotra's primal–dual interior-point method.

Solves

.. math::  \min_x \tfrac12 x^\top H x + q^\top x \quad\text{s.t.}\quad G x \le h

for a positive semi-definite H (strictly convex in practice), a few dozen variables and a few
hundred inequality rows: the size of the move-blocked MPC problem (:mod:`adpilot.control.mpc`).
Each iteration factorises the n × n matrix H + Gᵀ diag(z/s) G (Cholesky), so the cost does not
depend on how badly the problem is scaled, which is what defeats first-order methods (ADMM) on
long prediction horizons. Compiled with numba when it is available (the same function runs as
plain NumPy otherwise).

Reference: J. Nocedal, S. Wright, *Numerical Optimization*, 2nd ed., §16.6 (Algorithm 16.4).
"""

from __future__ import annotations

import numpy as np

__all__ = ["QP_STATUS", "solve_qp"]

#: status codes returned by :func:`solve_qp`
QP_STATUS = {0: "solved", 1: "max-iterations", 2: "numerical-failure"}


def _max_step(v: np.ndarray, dv: np.ndarray) -> float:
    a = 1.0
    for i in range(v.shape[0]):
        if dv[i] < 0.0:
            t = -v[i] / dv[i]
            if t < a:
                a = t
    return a


def _chol_solve(Lc: np.ndarray, b: np.ndarray) -> np.ndarray:
    """X with Lc Lcᵀ x = b (forward then back substitution)."""
    n = b.shape[0]
    y = np.empty(n)
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= Lc[i, k] * y[k]
        y[i] = acc / Lc[i, i]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, n):
            acc -= Lc[k, i] * x[k]
        x[i] = acc / Lc[i, i]
    return x


def _diff(x: np.ndarray, nc: int) -> np.ndarray:
    """(Dx)_j = x_j − x_{j−1} for j < nc (x_{−1} = 0)."""
    out = np.empty(nc)
    prev = 0.0
    for j in range(nc):
        out[j] = x[j] - prev
        prev = x[j]
    return out


def _diff_t(v: np.ndarray, n: int) -> np.ndarray:
    """Dᵀv (length n; zero beyond the chain)."""
    nc = v.shape[0]
    out = np.zeros(n)
    for j in range(nc):
        out[j] += v[j]
        if j + 1 < nc:
            out[j] -= v[j + 1]
    return out


def _solve_qp(
    H: np.ndarray,
    q: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    clo: np.ndarray,
    chi: np.ndarray,
    tol: float,
    max_iter: int,
) -> tuple[np.ndarray, int, int]:
    # rows: G x + s = h; bounds −x + sl = −lb, x + su = ub; chain −Dx + scl = −clo, Dx + scu = chi
    n = H.shape[0]
    m = G.shape[0]
    nc = clo.shape[0]
    x = np.zeros(n)
    s = np.maximum(h - G @ x, 1.0)
    sl = np.maximum(x - lb, 1e-2)
    su = np.maximum(ub - x, 1e-2)
    dx0 = _diff(x, nc)
    scl = np.maximum(dx0 - clo, 1e-2)
    scu = np.maximum(chi - dx0, 1e-2)
    z = np.ones(m)
    zl = np.ones(n)
    zu = np.ones(n)
    zcl = np.ones(nc)
    zcu = np.ones(nc)
    ntot = m + 2 * n + 2 * nc
    scale_q = 1.0 + np.max(np.abs(q))
    scale_h = 1.0 + max(np.max(np.abs(h)) if m > 0 else 0.0, np.max(np.abs(lb)), np.max(np.abs(ub)))
    if nc > 0:
        scale_h = max(scale_h, 1.0 + max(np.max(np.abs(clo)), np.max(np.abs(chi))))
    Gt = np.ascontiguousarray(G.T)
    status = 1
    it = 0
    for it in range(max_iter):  # noqa: B007 - the count is returned
        Dx = _diff(x, nc)
        rd = H @ x + q + Gt @ z - zl + zu + _diff_t(zcu - zcl, n)
        rp = G @ x + s - h
        rl = -x + sl + lb
        ru = x + su - ub
        rcl_ = -Dx + scl + clo
        rcu_ = Dx + scu - chi
        mu = (s @ z + sl @ zl + su @ zu + scl @ zcl + scu @ zcu) / ntot
        res_p = max(np.max(np.abs(rp)) if m > 0 else 0.0, np.max(np.abs(rl)), np.max(np.abs(ru)))
        if nc > 0:
            res_p = max(res_p, max(np.max(np.abs(rcl_)), np.max(np.abs(rcu_))))
        if np.max(np.abs(rd)) <= tol * scale_q and res_p <= tol * scale_h and mu <= tol:
            status = 0
            break
        w = z / s
        wl = zl / sl
        wu = zu / su
        wcl = zcl / scl
        wcu = zcu / scu
        M = H + Gt @ (G * w.reshape(m, 1))
        for i in range(n):
            M[i, i] += wl[i] + wu[i] + 1e-12
        for j in range(nc):  # Dᵀ diag(wc) D: tridiagonal
            c = wcl[j] + wcu[j]
            M[j, j] += c
            if j > 0:
                M[j - 1, j - 1] += c
                M[j, j - 1] -= c
                M[j - 1, j] -= c
        try:
            Lc = np.linalg.cholesky(M)
        except Exception:  # not positive definite (numerically)
            status = 2
            break
        dx = np.empty(n)
        dz = np.empty(m)
        ds = np.empty(m)
        dzl = np.empty(n)
        dsl = np.empty(n)
        dzu = np.empty(n)
        dsu = np.empty(n)
        dzcl = np.empty(nc)
        dscl = np.empty(nc)
        dzcu = np.empty(nc)
        dscu = np.empty(nc)
        sigma_mu = 0.0
        for phase in range(2):  # 0: affine predictor, 1: Mehrotra corrector
            if phase == 0:
                rc = s * z
                rcl = sl * zl
                rcu = su * zu
                rccl = scl * zcl
                rccu = scu * zcu
            else:
                rc = s * z + ds * dz - sigma_mu
                rcl = sl * zl + dsl * dzl - sigma_mu
                rcu = su * zu + dsu * dzu - sigma_mu
                rccl = scl * zcl + dscl * dzcl - sigma_mu
                rccu = scu * zcu + dscu * dzcu - sigma_mu
            rhs = -rd - Gt @ (w * rp - rc / s) + (wl * rl - rcl / sl) - (wu * ru - rcu / su)
            rhs += _diff_t((wcl * rcl_ - rccl / scl) - (wcu * rcu_ - rccu / scu), n)
            dx = _chol_solve(Lc, rhs)
            dDx = _diff(dx, nc)
            dzcl = wcl * (-dDx + rcl_) - rccl / scl
            dscl = -(rccl + scl * dzcl) / zcl
            dzcu = wcu * (dDx + rcu_) - rccu / scu
            dscu = -(rccu + scu * dzcu) / zcu
            dz = w * (G @ dx + rp) - rc / s
            ds = -(rc + s * dz) / z
            dzl = wl * (-dx + rl) - rcl / sl
            dsl = -(rcl + sl * dzl) / zl
            dzu = wu * (dx + ru) - rcu / su
            dsu = -(rcu + su * dzu) / zu
            a = min(
                min(_max_step(s, ds), _max_step(z, dz)),
                min(min(_max_step(sl, dsl), _max_step(zl, dzl)), min(_max_step(su, dsu), _max_step(zu, dzu))),
            )
            if nc > 0:
                a = min(
                    a,
                    min(
                        min(_max_step(scl, dscl), _max_step(zcl, dzcl)), min(_max_step(scu, dscu), _max_step(zcu, dzcu))
                    ),
                )
            if phase == 0:
                mu_aff = (
                    (s + a * ds) @ (z + a * dz)
                    + (sl + a * dsl) @ (zl + a * dzl)
                    + (su + a * dsu) @ (zu + a * dzu)
                    + (scl + a * dscl) @ (zcl + a * dzcl)
                    + (scu + a * dscu) @ (zcu + a * dzcu)
                ) / ntot
                sigma_mu = (mu_aff / mu) ** 3 * mu
        a = min(0.99 * a, 1.0)
        x = x + a * dx
        s = s + a * ds
        z = z + a * dz
        sl = sl + a * dsl
        zl = zl + a * dzl
        su = su + a * dsu
        zu = zu + a * dzu
        scl = scl + a * dscl
        zcl = zcl + a * dzcl
        scu = scu + a * dscu
        zcu = zcu + a * dzcu
        if not np.all(np.isfinite(x)):
            status = 2
            break
    return x, status, it


try:  # the compiled version, when numba is importable (the same source)
    import os

    if os.environ.get("ADPILOT_NO_NUMBA"):
        raise ImportError("ADPILOT_NO_NUMBA is set")
    from numba import njit

    _max_step = njit(cache=True, nogil=True)(_max_step)
    _chol_solve = njit(cache=True, nogil=True)(_chol_solve)
    _diff = njit(cache=True, nogil=True)(_diff)
    _diff_t = njit(cache=True, nogil=True)(_diff_t)
    _solve_qp_fast = njit(cache=True, nogil=True)(_solve_qp)
except ImportError:  # pragma: no cover - depends on the environment
    _solve_qp_fast = _solve_qp


def solve_qp(
    H: np.ndarray,
    q: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    lb: np.ndarray | None = None,
    ub: np.ndarray | None = None,
    chain_lo: np.ndarray | None = None,
    chain_hi: np.ndarray | None = None,
    *,
    tol: float = 1e-9,
    max_iter: int = 60,
) -> tuple[np.ndarray, str, int]:
    """Minimise ½xᵀHx + qᵀx subject to Gx ≤ h, lb ≤ x ≤ ub and chain_lo ≤ x_j − x_{j−1} ≤ chain_hi.

    Parameters
    ----------
    H : ndarray (n, n)
        Symmetric positive (semi-)definite.
    q : ndarray (n,)
        Linear term.
    G : ndarray (m, n)
        Inequality rows (m may be 0).
    h : ndarray (m,)
        Right-hand sides.
    lb, ub : ndarray (n,), optional
        Finite bounds on x (default ±1e8); bounds cost nothing per iteration beyond a diagonal.
    chain_lo, chain_hi : ndarray (k,), optional
        Bounds on the differences x_j − x_{j−1} of the first k variables (x_{−1} = 0): a rate
        limit on a sequence, at the cost of a tridiagonal term.
    tol : float
        Stopping tolerance on the scaled residuals and the duality measure sᵀz/m.
    max_iter : int
        Iteration limit (status "max-iterations" when reached; the last iterate is returned).

    Returns
    -------
    x : ndarray (n,)
        The solution (the last iterate if not converged).
    status : str
        A value of :data:`QP_STATUS`.
    iterations : int
    """
    H = np.ascontiguousarray(H, dtype=float)
    G = np.ascontiguousarray(G, dtype=float)
    n = H.shape[0]
    lb = np.full(n, -1e8) if lb is None else np.ascontiguousarray(lb, dtype=float)
    ub = np.full(n, 1e8) if ub is None else np.ascontiguousarray(ub, dtype=float)
    G = G.reshape(-1, n)
    clo = np.zeros(0) if chain_lo is None else np.ascontiguousarray(chain_lo, dtype=float)
    chi = np.zeros(0) if chain_hi is None else np.ascontiguousarray(chain_hi, dtype=float)
    if clo.shape != chi.shape or clo.shape[0] > n:
        raise ValueError("chain_lo and chain_hi must have the same length, at most the number of variables")
    x, code, it = _solve_qp_fast(
        H,
        np.ascontiguousarray(q, dtype=float),
        G,
        np.ascontiguousarray(h, float).reshape(-1),
        lb,
        ub,
        clo,
        chi,
        tol,
        max_iter,
    )
    return x, QP_STATUS[int(code)], int(it)
