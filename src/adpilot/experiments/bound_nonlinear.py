r"""The settle-in-band bound on a nonlinear hull, by direct multiple shooting with CasADi/IPOPT.

The question is the LP bound's (:mod:`adpilot.experiments.bound`), asked of the nonlinear model
itself: the least time T from which the heading can stay within ±band of the step around the
target while the ship is brought back to a straight course (v = v_trim, r = 0, rudder at its
trim) by the end of a tail, with |δ| ≤ δ_max and |δ_k − δ_{k−1}| ≤ δ̇_max h_k, δ_{−1} = δ_trim, from
the straight-course trim at the approach speed. The surge speed is free: the ship loses speed in
the turn, as it does in the runs.

Formulation: N_T intervals of length h = T/N_T up to T and N_tail intervals of the LP's grid step
in the tail; the rudder piecewise constant; the states [v, r, ψ, u] at every node; one RK4 step per
interval as the equality constraints (multiple shooting); minimise T (plus 10⁻⁶ × the squared rudder
steps, which only picks one of the equally fast rudder sequences). The start is the linearised
model's LP solution (same grid), the nonlinear model simulated under its rudder. The tail is the
nonlinear hull's own: from the LP's, doubled until doubling it changes the bound by < 0.5 %
(:data:`TAIL_CONVERGENCE`; the linearisation's tail alone left the bound 1.2 % long on
``kvlcc2-mmg`` +90°). The optimum is
re-simulated on the plant with 8 RK4 sub-steps per interval to check that the heading stays in
the band (``resim_band_excess_deg``).

What it is: the least time IPOPT finds from two starts (the LP's rudder on its own time, and
stretched by 1.25; a quasi-Newton Hessian if both fail), on a nonconvex problem. A feasible
solution is a rudder sequence that does it, so no controller needs to be faster than it; but a
local optimiser cannot prove that nothing faster exists, so unlike the LP bound it is an upper
estimate of the true minimum. Cross-checked against the linearised LP bound on 5–10° steps
(docs/nonlinear.md).

CasADi is an optional extra (``pip install 'adpilot[nonlinear]'``); :func:`casadi_available` says
whether it is installed. The symbolic rate functions here transcribe
:func:`~adpilot.plant.ship.mmg.mmg_rates` and :func:`~adpilot.plant.ship.abkowitz.abkowitz_rates`;
a test pins them to those at random states to 1e-12.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..plant.integrate import rk4_step
from ..plant.ship.nonlinear import NonlinearShip

__all__ = [
    "TAIL_CONVERGENCE",
    "NonlinearBound",
    "casadi_available",
    "min_time_settle_in_band_nonlinear",
    "symbolic_rates",
]


def casadi_available() -> bool:
    """True if CasADi (with IPOPT) can be imported."""
    try:
        import casadi  # noqa: F401
    except Exception:
        return False
    return True


def _casadi():
    try:
        import casadi as ca
    except Exception as exc:
        raise ConfigError(
            "bound", "nonlinear", f"needs CasADi ({type(exc).__name__}); pip install 'adpilot[nonlinear]'"
        ) from None
    return ca


def symbolic_rates(kind: str, c: np.ndarray, u, v, r, delta):
    """(u̇, v̇, ṙ) as CasADi expressions: the transcription of the plant's rate function (module docstring)."""
    ca = _casadi()
    if kind == "abkowitz":
        L, U0 = c[0], c[1]
        U2 = u * u + v * v
        U = ca.sqrt(U2)
        du, vv, rr, d = (u - U0) / U, v / U, r * L / U, delta
        X = (
            c[7] * du + c[8] * du**2 + c[9] * du**3 + c[10] * vv**2 + c[11] * rr**2 + c[12] * rr * vv
            + c[13] * d**2 + c[14] * du * d**2 + c[15] * vv * d + c[16] * du * vv * d
        )  # fmt: skip
        Y = (
            c[17] * vv + c[18] * rr + c[19] * vv**3 + c[20] * vv**2 * rr + c[21] * vv * du + c[22] * rr * du
            + c[23] * d + c[24] * d**3 + c[25] * du * d + c[26] * du**2 * d + c[27] * vv * d**2
            + c[28] * vv**2 * d + (c[29] + c[30] * du + c[31] * du**2)
        )  # fmt: skip
        N = (
            c[32] * vv + c[33] * rr + c[34] * vv**3 + c[35] * vv**2 * rr + c[36] * vv * du + c[37] * rr * du
            + c[38] * d + c[39] * d**3 + c[40] * du * d + c[41] * du**2 * d + c[42] * vv * d**2
            + c[43] * vv**2 * d + (c[44] + c[45] * du + c[46] * du**2)
        )  # fmt: skip
        m11, m22, m23, m32, m33 = c[2], c[3], c[4], c[5], c[6]
        det = m22 * m33 - m23 * m32
        return (
            X * (U2 / L) / m11,
            (m33 * Y - m23 * N) * (U2 / L) / det,
            (m22 * N - m32 * Y) * (U2 / (L * L)) / det,
        )
    L, d_, rho, m11, m22, mxg, m66 = (float(c[i]) for i in range(7))
    U = ca.sqrt(u * u + v * v)
    vp, rp = v / U, r * L / U
    beta = ca.atan2(-v, u)
    qx = 0.5 * rho * L * d_ * U * U
    XH = qx * (-c[7] + c[8] * vp**2 + c[9] * vp * rp + c[10] * rp**2 + c[11] * vp**4)
    YH = qx * (c[12] * vp + c[13] * rp + c[14] * vp**3 + c[15] * vp**2 * rp + c[16] * vp * rp**2 + c[17] * rp**3)
    NH = qx * L * (c[18] * vp + c[19] * rp + c[20] * vp**3 + c[21] * vp**2 * rp + c[22] * vp * rp**2 + c[23] * rp**3)
    tP, wP0, k0, k1, k2, C1, DP, nP = c[24], c[25], c[26], c[27], c[28], c[29], c[33], c[34]
    betaP = beta - c[32] * rp
    C2 = ca.if_else(betaP > 0, c[30], c[31])
    one_wP = (1.0 - wP0) * (1.0 + (1.0 - ca.exp(-C1 * ca.fabs(betaP))) * (C2 - 1.0))
    JP = u * one_wP / (nP * DP)
    KT = k0 + k1 * JP + k2 * JP**2
    XP = (1.0 - tP) * rho * nP**2 * DP**4 * KT
    tR, aH, xH, xR = c[35], c[36], c[37] * L, c[38] * L
    lR, eps, kappa, f_alpha, AR, eta = c[41], c[42], c[43], c[44], c[45], c[46]
    betaR = beta - lR * rp
    gammaR = ca.if_else(betaR > 0, c[40], c[39])
    vR = U * gammaR * betaR
    inner = 1.0 + kappa * (ca.sqrt(1.0 + 8.0 * KT / (math.pi * JP**2)) - 1.0)
    uR = eps * u * one_wP * ca.sqrt(eta * inner**2 + (1.0 - eta))
    FN = 0.5 * rho * AR * f_alpha * ca.sqrt(uR**2 + vR**2) * (uR * ca.sin(delta) - vR * ca.cos(delta))
    XR = -(1.0 - tR) * FN * ca.sin(delta)
    YR = -(1.0 + aH) * FN * ca.cos(delta)
    NR = -(xR + aH * xH) * FN * ca.cos(delta)
    X = XH + XR + XP + m22 * v * r + mxg * r * r
    Y = YH + YR - m11 * u * r
    N = NH + NR - mxg * u * r
    det = m22 * m66 - mxg * mxg
    return X / m11, (m66 * Y - mxg * N) / det, (m22 * N - mxg * Y) / det


@dataclass(frozen=True)
class NonlinearBound:
    """The nonlinear settle-in-band solution (module docstring). Times [s], angles [rad]."""

    time_s: float
    status: str
    linearised_s: float
    h: float
    tail_s: float
    rudder: np.ndarray
    states: np.ndarray  # [v, r, ψ, u] at the nodes
    resim_band_excess_deg: float
    wall_s: float
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when IPOPT converged and the re-simulated heading stays in the band (to 1 % of it)."""
        return math.isfinite(self.time_s)


def _simulate(plant: NonlinearShip, x0: np.ndarray, rudder: np.ndarray, hs: np.ndarray, sub: int) -> np.ndarray:
    """The plant's [v, r, ψ, u] at the nodes under a piecewise-constant rudder (``sub`` RK4 steps per interval)."""
    x = np.array([x0[0], x0[1], x0[2], x0[3], 0.0, 0.0])
    out = [x[:4].copy()]
    for d, h in zip(rudder, hs, strict=True):
        for _ in range(sub):
            x = rk4_step(lambda xx, uu: plant.derivatives(xx, uu), x, float(d), float(h) / sub)
        out.append(x[:4].copy())
    return np.array(out)


#: The nonlinear bound's tail is doubled until doubling it changes the bound by less than this fraction.
TAIL_CONVERGENCE = 0.005


def min_time_settle_in_band_nonlinear(
    plant: NonlinearShip,
    heading_from_rad: float,
    heading_to_rad: float,
    max_angle_rad: float,
    max_rate_radps: float,
    *,
    band: float = 0.02,
    grid_s: float = 0.25,
    tail_s: float | None = None,
    tail_start_s: float = 60.0,
    tol: float = 0.01,
    t_max: float = 2000.0,
    max_tail_s: float | None = None,
) -> NonlinearBound:
    """The least settle-in-band time IPOPT finds on the nonlinear ``plant`` (module docstring).

    The linearised model's LP bound (:func:`~adpilot.experiments.bound.min_time_settle_in_band`,
    same grid, band, limits and tail rule) is computed first: it gives the grid, the starting tail
    and the start, and is returned as ``linearised_s``.

    The tail is the nonlinear hull's own: with ``tail_s`` None (default) the NLP is solved with the
    linearised LP's converged tail, then with twice that tail, and so on, until doubling the tail
    changes the bound by less than :data:`TAIL_CONVERGENCE` (0.5 %); the longer tail's solution is
    returned (a longer tail can only lower the bound) with ``info["tail_converged"]``. The
    linearised model's tail alone is too short for a nonlinear hull, which turns back slower (on
    ``kvlcc2-mmg`` +90° it gave a bound 1.2 % long). A number ``tail_s`` [s] fixes the tail of
    both the LP and the NLP. ``max_tail_s`` (default: the LP's horizon limit) caps the doubling;
    reaching it unconverged is said in ``info``.
    """
    from .bound import MAX_LP_STEPS, min_time_settle_in_band

    ca = _casadi()
    t0 = time.monotonic()
    lin = plant.linearised
    lp = min_time_settle_in_band(
        lin.A,
        lin.B,
        heading_from_rad,
        heading_to_rad,
        max_angle_rad,
        max_rate_radps,
        band=band,
        grid_s=grid_s,
        tol=tol,
        t_max=t_max,
        tail_s=tail_s,
        tail_start_s=tail_start_s,
    )
    if not math.isfinite(lp.time_s):
        return NonlinearBound(
            math.nan, "linearised LP infeasible", math.nan, grid_s, 0.0, np.zeros(0), np.zeros((1, 4)), math.nan, 0.0
        )
    NT = max(1, math.ceil(lp.time_s / grid_s - 1e-9))
    n_tail = len(lp.rudder) - NT
    if tail_s is not None:
        res = _solve(ca, plant, lp, NT, n_tail, heading_from_rad, heading_to_rad, max_angle_rad, max_rate_radps, band)
        res.info["tail_converged"] = False
        res.info["tails_s"] = [res.tail_s]
        return _with_wall(res, t0)
    cap = max_tail_s if max_tail_s is not None else MAX_LP_STEPS * grid_s
    case = (heading_from_rad, heading_to_rad, max_angle_rad, max_rate_radps, band)
    res = _solve(ca, plant, lp, NT, n_tail, *case)
    tried = [(res.tail_s, res.time_s)]
    converged = False
    while res.ok and 2 * n_tail * lp.h <= cap + 1e-9:
        n_tail *= 2
        longer = _solve(
            ca, plant, lp, NT, n_tail, heading_from_rad, heading_to_rad, max_angle_rad, max_rate_radps, band
        )
        tried.append((longer.tail_s, longer.time_s))
        if not longer.ok:
            break  # the shorter tail's solution stands (a feasible rudder sequence), unconverged
        change = abs(res.time_s - longer.time_s) / res.time_s
        res = longer if longer.time_s <= res.time_s else res
        if change < TAIL_CONVERGENCE:
            converged = True
            break
    res.info["tail_converged"] = converged
    res.info["tails_s"] = [t for t, _ in tried]
    res.info["times_s"] = [x for _, x in tried]
    return _with_wall(res, t0)


def _with_wall(res: NonlinearBound, t0: float) -> NonlinearBound:
    from dataclasses import replace

    return replace(res, wall_s=time.monotonic() - t0)


def _solve(
    ca, plant, lp, NT: int, n_tail: int, heading_from_rad, heading_to_rad, max_angle_rad, max_rate_radps, band
) -> NonlinearBound:
    """One NLP: NT intervals of T/NT, ``n_tail`` tail intervals of the LP's step, started from the LP's rudder."""
    h_lp = lp.h
    N = NT + n_tail
    v_trim, d_trim = plant.trim
    x0 = plant.initial_state(heading_from_rad)[:4]
    target = heading_to_rad
    tol_band = band * abs(heading_to_rad - heading_from_rad)
    c = np.asarray(plant.coef, dtype=float)

    # the NLP's states are scaled to O(1): z = x / S, S = [U0, U0/L, 1, U0]
    U0, L = plant.particulars.speed_mps, plant.particulars.length_m
    S = np.array([U0, U0 / L, 1.0, U0])
    xs = ca.SX.sym("x", 4)
    ds = ca.SX.sym("d")
    hs = ca.SX.sym("h")

    def f(x, d):
        ud, vd, rd = symbolic_rates(plant.kind, c, x[3], x[0], x[1], d)
        return ca.vertcat(vd, rd, x[1], ud)

    k1 = f(xs, ds)
    k2 = f(xs + 0.5 * hs * k1, ds)
    k3 = f(xs + 0.5 * hs * k2, ds)
    k4 = f(xs + hs * k3, ds)
    Sdm = ca.DM(S)
    zs = ca.SX.sym("z", 4)
    step_x = ca.Function("step", [xs, ds, hs], [xs + hs / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)])
    F = ca.Function("F", [zs, ds, hs], [step_x(zs * Sdm, ds, hs) / Sdm])
    Fm = F.map(N)

    opti = ca.Opti()
    T = opti.variable()
    Z = opti.variable(4, N + 1)
    X = Z * ca.repmat(Sdm, 1, N + 1)
    D = opti.variable(1, N)
    H = ca.horzcat(ca.repmat(T / NT, 1, NT), ca.DM.ones(1, n_tail) * h_lp)
    opti.subject_to(Z[:, 0] == x0 / S)
    opti.subject_to(Z[:, 1:] == Fm(Z[:, :N], D, H))
    opti.subject_to(opti.bounded(-max_angle_rad, D, max_angle_rad))
    steps = D - ca.horzcat(ca.DM([[d_trim]]), D[:, : N - 1])
    if math.isfinite(max_rate_radps):
        opti.subject_to(opti.bounded(-max_rate_radps * H, steps, max_rate_radps * H))
    opti.subject_to(opti.bounded(target - tol_band, X[2, NT:], target + tol_band))
    opti.subject_to(Z[0, N] == v_trim / S[0])
    opti.subject_to(Z[1, N] == 0.0)
    opti.subject_to(D[0, N - 1] == d_trim)
    opti.subject_to(opti.bounded(0.1 * lp.time_s, T, 5.0 * lp.time_s))
    opti.minimize(T + 1e-6 * ca.sumsqr(steps) / max(max_angle_rad, 1e-9) ** 2)
    d_lp = np.clip(np.asarray(lp.rudder, float), -max_angle_rad, max_angle_rad)
    n_lp_tail = len(d_lp) - NT
    if n_tail > n_lp_tail:  # a longer tail than the LP's: the rudder rests at its trim there
        d_lp = np.concatenate([d_lp, np.full(n_tail - n_lp_tail, d_trim)])
    d_lp = d_lp[:N]
    # starts, in turn, until IPOPT converges: the LP's rudder on its own time; the same stretched
    # by 1.25 (a nonlinear hull turns slower than its linearisation); the stretched one with a
    # quasi-Newton Hessian (more robust at the kinks of the MMG rudder and wake at β = 0)
    attempts = ((1.0, "exact"), (1.25, "exact"), (1.25, "limited-memory"))
    status = "not run"
    best: tuple | None = None
    for i, (stretch, hessian) in enumerate(attempts):
        if i == 2 and best is not None:
            break  # the quasi-Newton start only when both exact-Hessian starts failed
        T0 = lp.time_s * stretch
        t_lp = np.concatenate([[0.0], np.cumsum(np.concatenate([np.full(NT, lp.time_s / NT), np.full(n_tail, h_lp)]))])
        h_init = np.concatenate([np.full(NT, T0 / NT), np.full(n_tail, h_lp)])
        t_new = np.concatenate([[0.0], np.cumsum(h_init)])[:-1]
        d_init = np.interp(t_new / stretch, t_lp[:-1], d_lp)
        opti.set_initial(T, T0)
        opti.set_initial(D, d_init.reshape(1, -1))
        opti.set_initial(Z, (_simulate(plant, x0, d_init, h_init, 1) / S).T)
        opts = {"print_level": 0, "sb": "yes", "max_iter": 3000, "tol": 1e-8, "hessian_approximation": hessian}
        opti.solver("ipopt", {"print_time": False}, opts)
        try:
            sol = opti.solve()
        except RuntimeError:
            status = f"IPOPT: {opti.stats().get('return_status', 'failed')}"
            continue
        cand = (float(sol.value(T)), np.asarray(sol.value(D), float).reshape(-1), np.asarray(sol.value(Z), float).T * S)
        if best is None or cand[0] < best[0]:
            best = (*cand, stretch, hessian, int(opti.stats().get("iter_count", -1)))
    if best is None:
        return NonlinearBound(
            math.nan, status, lp.time_s, h_lp, n_tail * h_lp, np.zeros(0), np.zeros((1, 4)), math.nan, 0.0, {}
        )  # fmt: skip
    status = "ok"
    T_opt, d_opt, X_opt, stretch, hessian, iters = best
    h_opt = np.concatenate([np.full(NT, T_opt / NT), np.full(n_tail, h_lp)])
    resim = _simulate(plant, x0, d_opt, h_opt, 8)
    excess = float(np.max(np.abs(resim[NT:, 2] - target)) - tol_band)
    info = {
        "iterations": iters,
        "intervals": N,
        "start": f"LP rudder × {stretch:g}, {hessian} Hessian",
    }
    if excess > 0.01 * tol_band:
        status = "re-simulated heading leaves the band"
    return NonlinearBound(
        T_opt if status == "ok" else math.nan,
        status,
        lp.time_s,
        float(T_opt / NT),
        n_tail * h_lp,
        d_opt,
        X_opt,
        math.degrees(max(excess, 0.0)),
        0.0,
        info,
    )
