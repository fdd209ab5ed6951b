r"""A small dense convex QP solver: Mehrotra's primal–dual interior-point method.

Solves

.. math::  \min_x \tfrac12 x^\top H x + q^\top x \quad\text{s.t.}\quad G x \le h

for a positive semi-definite H (strictly convex in practice), a few dozen variables and a few
hundred inequality rows: the size of the move-blocked MPC problem (:mod:`adpilot.control.mpc`).
Each iteration factorises the n × n matrix H + Gᵀ diag(z/s) G (Cholesky), so the cost does not
depend on how badly the problem is scaled, which is what defeats first-order methods (ADMM) on
long prediction horizons.

Two forms of the one iteration: :func:`_solve_qp` in NumPy (the readable one, and the solver
without numba) and :func:`_solve_qp_loops`, the same steps as loops over work arrays made once
(:func:`qp_workspace`), which numba compiles into a solve that allocates nothing; a test pins the
two to each other, and both to SciPy, OSQP and the KKT conditions.

Reference: J. Nocedal, S. Wright, *Numerical Optimization*, 2nd ed., §16.6 (Algorithm 16.4).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["QP_STATUS", "qp_workspace", "solve_qp"]

#: status codes returned by :func:`solve_qp`
#: "inaccurate": the normal matrix stopped being positive definite (the iterate is at the precision
#: floor) with every residual within √tol: the iterate is a solution to that accuracy
QP_STATUS = {0: "solved", 1: "max-iterations", 2: "numerical-failure", 3: "inaccurate"}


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
        res_d = np.max(np.abs(rd))
        if res_d <= tol * scale_q and res_p <= tol * scale_h and mu <= tol:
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
            rt = tol**0.5
            status = 3 if res_d <= rt * scale_q and res_p <= rt * scale_h and mu <= rt else 2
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


def _max_step_n(v: np.ndarray, dv: np.ndarray, n: int) -> float:
    """The largest a ≤ 1 with v + a·dv ≥ 0 over the first n entries."""
    a = 1.0
    for i in range(n):
        if dv[i] < 0.0:
            t = -v[i] / dv[i]
            if t < a:
                a = t
    return a


def _dot_rows(A: np.ndarray, i: int, B: np.ndarray, j: int, n: int) -> float:
    """Σ_{k<n} A[i, k] B[j, k] in four interleaved partial sums (summed in a fixed order)."""
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = 0.0
    k = 0
    while k + 4 <= n:
        a0 += A[i, k] * B[j, k]
        a1 += A[i, k + 1] * B[j, k + 1]
        a2 += A[i, k + 2] * B[j, k + 2]
        a3 += A[i, k + 3] * B[j, k + 3]
        k += 4
    while k < n:
        a0 += A[i, k] * B[j, k]
        k += 1
    return (a0 + a1) + (a2 + a3)


def _dot_vec(A: np.ndarray, i: int, x: np.ndarray, n: int) -> float:
    """Σ_{k<n} A[i, k] x[k] in four interleaved partial sums."""
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = 0.0
    k = 0
    while k + 4 <= n:
        a0 += A[i, k] * x[k]
        a1 += A[i, k + 1] * x[k + 1]
        a2 += A[i, k + 2] * x[k + 2]
        a3 += A[i, k + 3] * x[k + 3]
        k += 4
    while k < n:
        a0 += A[i, k] * x[k]
        k += 1
    return (a0 + a1) + (a2 + a3)


#: rows of the work array V: the iterates, the steps, the residuals, the weights and the scratch
_N_WORK = 40


def qp_workspace(n: int, m: int, nc: int) -> tuple[np.ndarray, np.ndarray]:
    """The work arrays of :func:`solve_qp` for up to ``n`` variables, ``m`` rows and ``nc`` chain differences.

    Made once (e.g. per controller) and passed as ``workspace=``, they make a solve allocate nothing
    but its result.
    """
    k = max(int(n), int(m), int(nc), 1)
    return np.zeros((_N_WORK, k)), np.zeros((int(n), int(n)))


def _solve_qp_loops(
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
    V: np.ndarray,
    M: np.ndarray,
) -> tuple[int, int]:
    """:func:`_solve_qp` as loops over the work arrays ``V`` (rows) and ``M`` (the normal matrix).

    The same iteration, the same starting point and the same stopping rule; the sums run in a
    different order (four interleaved partial sums, the normal matrix's lower triangle, an in-place
    Cholesky), so the iterates agree with :func:`_solve_qp`'s to rounding (a test pins them). It
    allocates nothing: the solution is left in ``V[0, :n]``. Returns (status code, iterations).
    """
    n = H.shape[0]
    m = G.shape[0]
    nc = clo.shape[0]
    x = V[0]
    s = V[1]
    z = V[2]
    sl = V[3]
    su = V[4]
    zl = V[5]
    zu = V[6]
    scl = V[7]
    scu = V[8]
    zcl = V[9]
    zcu = V[10]
    dx = V[11]
    ds = V[12]
    dz = V[13]
    dsl = V[14]
    dsu = V[15]
    dzl = V[16]
    dzu = V[17]
    dscl = V[18]
    dscu = V[19]
    dzcl = V[20]
    dzcu = V[21]
    rd = V[22]
    rp = V[23]
    rl = V[24]
    ru = V[25]
    rcl_ = V[26]
    rcu_ = V[27]
    w = V[28]
    wl = V[29]
    wu = V[30]
    wcl = V[31]
    wcu = V[32]
    rc = V[33]
    rcl = V[34]
    rcu = V[35]
    rccl = V[36]
    rccu = V[37]
    rhs = V[38]
    tm = V[39]
    for i in range(n):
        x[i] = 0.0
        sl[i] = max(-lb[i], 1e-2)
        su[i] = max(ub[i], 1e-2)
        zl[i] = 1.0
        zu[i] = 1.0
    for i in range(m):
        s[i] = max(h[i], 1.0)
        z[i] = 1.0
    for j in range(nc):
        scl[j] = max(-clo[j], 1e-2)
        scu[j] = max(chi[j], 1e-2)
        zcl[j] = 1.0
        zcu[j] = 1.0
    ntot = m + 2 * n + 2 * nc
    aq = 0.0
    for i in range(n):
        aq = max(aq, abs(q[i]))
    scale_q = 1.0 + aq
    ah = 0.0
    for i in range(m):
        ah = max(ah, abs(h[i]))
    ab = 0.0
    for i in range(n):
        ab = max(ab, abs(lb[i]), abs(ub[i]))
    scale_h = 1.0 + max(ah, ab)
    if nc > 0:
        ac = 0.0
        for j in range(nc):
            ac = max(ac, abs(clo[j]), abs(chi[j]))
        scale_h = max(scale_h, 1.0 + ac)
    status = 1
    it = 0
    for it in range(max_iter):  # noqa: B007 - the count is returned
        # residuals
        for i in range(n):
            rd[i] = _dot_vec(H, i, x, n) + q[i] - zl[i] + zu[i]
        for i in range(m):
            zi = z[i]
            for k in range(n):
                rd[k] += G[i, k] * zi
            rp[i] = _dot_vec(G, i, x, n) + s[i] - h[i]
        prev = 0.0
        for j in range(nc):
            v = zcu[j] - zcl[j]
            rd[j] += v
            if j > 0:
                rd[j - 1] -= v
            d = x[j] - prev
            prev = x[j]
            rcl_[j] = -d + scl[j] + clo[j]
            rcu_[j] = d + scu[j] - chi[j]
        mu = 0.0
        res_p = 0.0
        res_d = 0.0
        for i in range(m):
            mu += s[i] * z[i]
            res_p = max(res_p, abs(rp[i]))
        for i in range(n):
            rl[i] = -x[i] + sl[i] + lb[i]
            ru[i] = x[i] + su[i] - ub[i]
            mu += sl[i] * zl[i] + su[i] * zu[i]
            res_p = max(res_p, abs(rl[i]), abs(ru[i]))
            res_d = max(res_d, abs(rd[i]))
        for j in range(nc):
            mu += scl[j] * zcl[j] + scu[j] * zcu[j]
            res_p = max(res_p, abs(rcl_[j]), abs(rcu_[j]))
        mu /= ntot
        if res_d <= tol * scale_q and res_p <= tol * scale_h and mu <= tol:
            status = 0
            break
        # the normal matrix M = H + Gᵀ diag(w) G + diag(wl + wu) + Dᵀ diag(wcl + wcu) D (lower triangle)
        for i in range(m):
            w[i] = z[i] / s[i]
        for i in range(n):
            wl[i] = zl[i] / sl[i]
            wu[i] = zu[i] / su[i]
            for k in range(i + 1):
                M[i, k] = H[i, k]
        for r in range(m):
            wr = w[r]
            for i in range(n):
                gi = G[r, i] * wr
                if gi != 0.0:
                    for k in range(i + 1):
                        M[i, k] += gi * G[r, k]
        for i in range(n):
            M[i, i] += wl[i] + wu[i] + 1e-12
        for j in range(nc):
            wcl[j] = zcl[j] / scl[j]
            wcu[j] = zcu[j] / scu[j]
            c = wcl[j] + wcu[j]
            M[j, j] += c
            if j > 0:
                M[j - 1, j - 1] += c
                M[j, j - 1] -= c
        # Cholesky in place (lower triangle): M = L Lᵀ
        ok = True
        for j in range(n):
            d = M[j, j] - _dot_rows(M, j, M, j, j)
            if not d > 0.0:
                ok = False
                break
            d = math.sqrt(d)
            M[j, j] = d
            for i in range(j + 1, n):
                M[i, j] = (M[i, j] - _dot_rows(M, i, M, j, j)) / d
        if not ok:  # not positive definite (numerically)
            rt = tol**0.5
            status = 3 if res_d <= rt * scale_q and res_p <= rt * scale_h and mu <= rt else 2
            break
        sigma_mu = 0.0
        a = 1.0
        for phase in range(2):  # 0: affine predictor, 1: Mehrotra corrector
            if phase == 0:
                for i in range(m):
                    rc[i] = s[i] * z[i]
                for i in range(n):
                    rcl[i] = sl[i] * zl[i]
                    rcu[i] = su[i] * zu[i]
                for j in range(nc):
                    rccl[j] = scl[j] * zcl[j]
                    rccu[j] = scu[j] * zcu[j]
            else:
                for i in range(m):
                    rc[i] = s[i] * z[i] + ds[i] * dz[i] - sigma_mu
                for i in range(n):
                    rcl[i] = sl[i] * zl[i] + dsl[i] * dzl[i] - sigma_mu
                    rcu[i] = su[i] * zu[i] + dsu[i] * dzu[i] - sigma_mu
                for j in range(nc):
                    rccl[j] = scl[j] * zcl[j] + dscl[j] * dzcl[j] - sigma_mu
                    rccu[j] = scu[j] * zcu[j] + dscu[j] * dzcu[j] - sigma_mu
            for i in range(n):
                rhs[i] = -rd[i] + (wl[i] * rl[i] - rcl[i] / sl[i]) - (wu[i] * ru[i] - rcu[i] / su[i])
            for r in range(m):
                t = w[r] * rp[r] - rc[r] / s[r]
                for i in range(n):
                    rhs[i] -= G[r, i] * t
            for j in range(nc):
                v = (wcl[j] * rcl_[j] - rccl[j] / scl[j]) - (wcu[j] * rcu_[j] - rccu[j] / scu[j])
                rhs[j] += v
                if j > 0:
                    rhs[j - 1] -= v
            # dx = M⁻¹ rhs (forward then back substitution)
            for i in range(n):
                tm[i] = (rhs[i] - _dot_vec(M, i, tm, i)) / M[i, i]
            for i in range(n - 1, -1, -1):
                acc = tm[i]
                for k in range(i + 1, n):
                    acc -= M[k, i] * dx[k]
                dx[i] = acc / M[i, i]
            prev = 0.0
            for j in range(nc):
                d = dx[j] - prev
                prev = dx[j]
                dzcl[j] = wcl[j] * (-d + rcl_[j]) - rccl[j] / scl[j]
                dscl[j] = -(rccl[j] + scl[j] * dzcl[j]) / zcl[j]
                dzcu[j] = wcu[j] * (d + rcu_[j]) - rccu[j] / scu[j]
                dscu[j] = -(rccu[j] + scu[j] * dzcu[j]) / zcu[j]
            for r in range(m):
                dz[r] = w[r] * (_dot_vec(G, r, dx, n) + rp[r]) - rc[r] / s[r]
                ds[r] = -(rc[r] + s[r] * dz[r]) / z[r]
            for i in range(n):
                dzl[i] = wl[i] * (-dx[i] + rl[i]) - rcl[i] / sl[i]
                dsl[i] = -(rcl[i] + sl[i] * dzl[i]) / zl[i]
                dzu[i] = wu[i] * (dx[i] + ru[i]) - rcu[i] / su[i]
                dsu[i] = -(rcu[i] + su[i] * dzu[i]) / zu[i]
            a = min(
                min(_max_step_n(s, ds, m), _max_step_n(z, dz, m)),
                min(
                    min(_max_step_n(sl, dsl, n), _max_step_n(zl, dzl, n)),
                    min(_max_step_n(su, dsu, n), _max_step_n(zu, dzu, n)),
                ),
            )
            if nc > 0:
                a = min(
                    a,
                    min(
                        min(_max_step_n(scl, dscl, nc), _max_step_n(zcl, dzcl, nc)),
                        min(_max_step_n(scu, dscu, nc), _max_step_n(zcu, dzcu, nc)),
                    ),
                )
            if phase == 0:
                acc = 0.0
                for i in range(m):
                    acc += (s[i] + a * ds[i]) * (z[i] + a * dz[i])
                for i in range(n):
                    acc += (sl[i] + a * dsl[i]) * (zl[i] + a * dzl[i]) + (su[i] + a * dsu[i]) * (zu[i] + a * dzu[i])
                for j in range(nc):
                    acc += (scl[j] + a * dscl[j]) * (zcl[j] + a * dzcl[j]) + (scu[j] + a * dscu[j]) * (
                        zcu[j] + a * dzcu[j]
                    )
                mu_aff = acc / ntot
                sigma_mu = (mu_aff / mu) ** 3 * mu
        a = min(0.99 * a, 1.0)
        finite = True
        for i in range(n):
            x[i] += a * dx[i]
            sl[i] += a * dsl[i]
            zl[i] += a * dzl[i]
            su[i] += a * dsu[i]
            zu[i] += a * dzu[i]
            if not math.isfinite(x[i]):
                finite = False
        for i in range(m):
            s[i] += a * ds[i]
            z[i] += a * dz[i]
        for j in range(nc):
            scl[j] += a * dscl[j]
            zcl[j] += a * dzcl[j]
            scu[j] += a * dscu[j]
            zcu[j] += a * dzcu[j]
        if not finite:
            status = 2
            break
    return status, it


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
    _max_step_n = njit(cache=True, nogil=True, inline="always")(_max_step_n)
    _dot_rows = njit(cache=True, nogil=True, inline="always")(_dot_rows)
    _dot_vec = njit(cache=True, nogil=True, inline="always")(_dot_vec)
    _solve_qp_loops_fast = njit(cache=True, nogil=True, error_model="numpy")(_solve_qp_loops)
    COMPILED = True
except ImportError:  # pragma: no cover - depends on the environment
    _solve_qp_fast = _solve_qp
    _solve_qp_loops_fast = None
    COMPILED = False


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
    workspace: tuple[np.ndarray, np.ndarray] | None = None,
    method: str = "auto",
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
    workspace : tuple, optional
        :func:`qp_workspace` arrays at least this problem's size: with numba, the solve then
        allocates nothing but its result (a controller keeps one); made for the call if absent or
        too small. Without numba the NumPy form runs and this is not used.
    method : {"auto", "loops", "numpy"}
        The form of the iteration: ``"loops"`` (compiled, allocation-free; needs numba), ``"numpy"``
        (compiled when numba is there), ``"auto"`` the loops where numba is.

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
    q = np.ascontiguousarray(q, dtype=float)
    h = np.ascontiguousarray(h, float).reshape(-1)
    if method not in ("auto", "loops", "numpy"):
        raise ValueError(f"method = {method!r}: allowed 'auto', 'loops', 'numpy'")
    if method == "loops" and not COMPILED:
        raise ValueError("method = 'loops' needs numba, which is not importable here")
    if method == "numpy" or not COMPILED:
        x, code, it = _solve_qp_fast(H, q, G, h, lb, ub, clo, chi, tol, max_iter)
        return x, QP_STATUS[int(code)], int(it)
    m, nc = G.shape[0], clo.shape[0]
    V, M = workspace if workspace is not None else (None, None)
    if V is None or V.shape[1] < max(n, m, nc, 1) or M.shape != (n, n):
        V, M = qp_workspace(n, m, nc)
    code, it = _solve_qp_loops_fast(H, q, G, h, lb, ub, clo, chi, float(tol), int(max_iter), V, M)
    return V[0, :n].copy(), QP_STATUS[int(code)], int(it)
