"""The compiled engine: the reference loop in numba over packed arrays.

One kernel, :func:`run_kernel`, runs a whole episode: plant (ZOH or RK4), actuator, the
pre-drawn disturbance and every controller family (PID, ADHDP in both the working and the literal
form, adaptive RBF, parallel), learning included, with the same order of operations as
:func:`adpilot.sim.reference.simulate`; :func:`advance_segment` advances the plant, actuator and
sea alone between a Python controller's actions. The scalar pieces are *the same functions* as the
readable code, compiled: :func:`~adpilot.control.pid.pid_step`,
:func:`~adpilot.plant.actuator.actuator_step`, :func:`~adpilot.control.base.wrap_angle`,
:func:`~adpilot.control.base.utility_eq28`, :func:`~adpilot.control.adhdp.schedule_at` and
:func:`~adpilot.control.parallel.select_rudder_code`. The exploration noise is drawn inside the
kernel from the controller's own ``numpy.random.Generator`` (numba draws the same stream as NumPy,
and advances the same state), so a compiled episode leaves the controller object exactly where a
reference episode leaves it.

The engine is five modules, one idea each, all behind this one's names:

- :mod:`.kernel_base`: the jit settings, the cache (dropped when any compiled source changes), the
  readable code's scalar functions compiled, the packed arrays' layout;
- :mod:`.kernel_nets`: the network passes (loop versions of :mod:`adpilot.control.networks`, a test
  pins them to it) and the compiled warm start;
- :mod:`.kernel_learners`: ADHDP's critic/actor step and the RBF law;
- :mod:`.kernel_plant`: the integrators of the linear and nonlinear hulls;
- :mod:`.kernel_pack`: :func:`pack` / :func:`unpack` between controller objects and the arrays;
- this module: the episode loop and the segment advance.

Kernels are compiled with ``cache=True`` (the first call in a fresh environment compiles, later
processes load the cache), ``nogil=True`` (threads run episodes in parallel) and
``error_model="numpy"`` (NaN instead of exceptions, as in the reference).
"""

from __future__ import annotations

import math

import numpy as np

from ..control.heading_filter import NOTCH_ZETA
from ..control.wave_estimator import EST_OMEGA, EST_VAR
from .kernel_base import (
    FAMILIES,
    _actuator_step,
    _biquad,
    _est_step,
    _jit,
    _leg_target,
    _measured,
    _notch_coef,
    _notch_freq,
    _obs_step,
    _pid_step,
    _range_code,
    _sched_gains,
    _sched_index,
    _sea_rates,
    _select,
    _utility,
    _wave_step,
    _wrap,
)
from .kernel_learners import _adhdp_act, _adhdp_learn, _rbf_command, _rbf_h, _rbf_learn
from .kernel_nets import warm_start_fit, warm_start_kernel
from .kernel_pack import pack, supports, unpack
from .kernel_plant import _nl_rk4, _rk4

__all__ = [
    "FAMILIES",
    "advance_segment",
    "pack",
    "run_kernel",
    "supports",
    "unpack",
    "warm_start_fit",
    "warm_start_kernel",
]


# ---------------------------------------------------------------------------------------------
# the episode
# ---------------------------------------------------------------------------------------------


@_jit
def run_kernel(
    fam,
    sign,
    tc,
    n,
    m,
    dt,
    zoh,
    phi,
    gd,
    xi,
    A,
    B,
    pk,
    pc,
    x0,
    wn,
    psi0,
    ref,
    unlimited,
    amax,
    rmax,
    tau,
    pp,
    pst,
    ap,
    ai,
    ast,
    Wc,
    bc,
    sc,
    Wa,
    ba,
    sa,
    rng,
    rp,
    cen,
    Wr,
    sel,
    X,
    cmd_out,
    app_out,
    diag,
    psi_lim,
    r_lim,
    info,
    sea_on,
    sp,
    sig,
    gw,
    wave0,
    hf,
    wy_out,
    obs_refs,
    obs_mats,
    est_par,
    est,
    est_dec,
    sched,
    sens_on,
    sens,
    sres,
):
    """One episode. Fills X (n+1, 3 or 6), cmd_out, app_out (n+1), diag and info; returns (n_run, stop, n_learn, div_k).

    ``pk`` is the plant code (0: linear, ẋ = A x + B δ + w; 1: MMG; 2: the Mariner's polynomial
    model, both with the packed constants ``pc`` and the state [v, r, ψ, u, x, y] from ``x0``).

    ``sea_on``: a sea (:mod:`adpilot.plant.sea`) with packed constants ``sp``, per-step signals ``sig``,
    the ZOH noise matrix ``gw`` and the wave filter's initial [x1, x2, ψ_w, ψ̇_w] ``wave0``; the wave
    yaw goes to ``wy_out``; ``hf`` = 1 puts the notch of :mod:`adpilot.control.heading_filter` between
    the compass and the controller, ``hf`` = 2 the observer (one packed filter per set-point value:
    ``obs_refs``, ``obs_mats``): the clairvoyant filters. ``hf`` = 3 (notch) or 4 (observer): the
    honest ones (:func:`adpilot.control.heading_filter.honest_filter_step`), the estimator's settings
    ``est_par`` and state ``est`` updated every ``est_dec`` control periods, the observer's
    schedule ``sched``. ``sens_on``: the instruments' noise ``sens`` (per control instant) and the
    compass resolution ``sres`` (:mod:`adpilot.plant.sensors`).

    ``stop`` is 1 for a non-finite state (0: ran to the end); ``info`` gets [the leg's target at the
    stop, failed control periods, first failed step, control periods, the first range code
    (:data:`adpilot.sim.plant.STOP_REASONS`; 0: none) and its step, heading, yaw rate and target].
    """
    hmax = max(sc.max(), sa.max(), 3)
    inp = np.zeros(hmax)
    acts_c = np.zeros((sc.shape[0], hmax))
    acts_a = np.zeros((sa.shape[0], hmax))
    work = (
        inp,
        acts_c,
        acts_a,
        np.zeros_like(Wc),
        np.zeros_like(bc),
        np.zeros_like(Wa),
        np.zeros_like(ba),
        np.zeros(hmax),
        np.zeros(hmax),
        np.zeros_like(Wc),
        np.zeros_like(bc),
        np.zeros_like(Wa),
        np.zeros_like(ba),
    )
    h = np.zeros(max(cen.shape[0], 1))
    learning = fam == 1 or fam == 3
    has_rbf = fam == 2 or fam == 3
    abias = ai[5] != 0
    d_on_error = pp[6] != 0.0
    cond_aw = pp[7] != 0.0
    es = ap[17]
    eds = ap[18]
    scale = ap[19]
    v = 0.0
    r = 0.0
    psi = psi0
    xs = np.zeros(6)
    nl_scratch = np.zeros((5, 6))
    if pk != 0:
        for i in range(6):
            xs[i] = x0[i]
            X[0, i] = x0[i]
        v = x0[0]
        r = x0[1]
    X[0, 0] = v
    X[0, 1] = r
    X[0, 2] = psi
    applied = 0.0
    cmd = 0.0
    have_prev = False
    pe = 0.0
    ped = 0.0
    n_run = n
    stop = 0
    n_learn = 0
    div_k = -1
    source = -1
    k = 0
    k1 = np.zeros(3)
    x = np.zeros(3)
    ref_prev = math.nan
    target = 0.0
    n_fail = 0
    k_fail = 0
    n_periods = 0
    info[4] = 0.0
    # the sea: its rates held over a step, the wave filter's state, the heading filter's state
    dsea = np.zeros(6)
    w3 = np.zeros(3)
    w6 = np.zeros(6)
    waves = sea_on and sp[0] != 0.0
    wx1 = wave0[0]
    wx2 = wave0[1]
    wyk = wave0[2]
    wrk = wave0[3]
    wy_out[0] = wyk
    notch = hf == 1 and waves
    observe = hf == 2 and waves
    xh = np.zeros(5)
    fh = np.zeros(4)
    fr = np.zeros(4)
    fc = np.zeros(5)
    f_init = False
    ref_f = math.nan
    fc_w = math.nan
    u0 = sp[30]
    while k < n:
        rk = ref[k]
        if rk != ref_prev:
            target = _leg_target(psi, rk) if math.isfinite(psi) else 0.0
            ref_prev = rk
        code = _range_code(v, r, psi, target, psi_lim, r_lim)
        if code == 1:
            stop = code
            n_run = k
            info[0] = target
            break
        if code != 0 and info[4] == 0.0:  # out of the physical range: flagged once, the run goes on
            info[4] = code
            info[5] = k
            info[6] = psi
            info[7] = r
            info[8] = target
        psim = psi
        rm = r
        if sea_on:
            psim = psi + wyk
            rm = r + wrk
        if sens_on:  # adpilot.plant.sensors: the instruments' noise and resolution
            psim, rm = _measured(psim, rm, sens[k // m, 0], sens[k // m, 1], sres)
        if sea_on:
            if notch:  # adpilot.sim.episode.Episode._measure
                if not f_init:
                    for i in range(4):
                        fh[i] = psim
                        fr[i] = rm
                    f_init = True
                if rk != ref_f:
                    c0, c1, c2, c3, c4 = _notch_coef(_notch_freq(sp[1], sp[30], sp[4], rk), NOTCH_ZETA, tc)
                    fc[0] = c0
                    fc[1] = c1
                    fc[2] = c2
                    fc[3] = c3
                    fc[4] = c4
                    ref_f = rk
                psim = _biquad(fc, fh, psim)
                rm = _biquad(fc, fr, rm)
            elif observe:
                io = 0
                while obs_refs[io] != rk:
                    io += 1
                _obs_step(obs_mats[io], xh, psim, applied, k == 0)
                psim = xh[2]
                rm = xh[3]
        if hf >= 3:  # adpilot.control.heading_filter.honest_filter_step
            if (k // m) % est_dec == 0:
                _est_step(est_par, est, psim)
            west = est[EST_OMEGA]
            if hf == 4:
                _obs_step(sched[_sched_index(west, math.sqrt(est[EST_VAR]))], xh, psim, applied, k == 0)
                psim = xh[2]
                rm = xh[3]
            else:
                if k == 0:
                    for i in range(4):
                        fh[i] = psim
                        fr[i] = rm
                if west != fc_w:
                    c0, c1, c2, c3, c4 = _notch_coef(west, NOTCH_ZETA, tc)
                    fc[0] = c0
                    fc[1] = c1
                    fc[2] = c2
                    fc[3] = c3
                    fc[4] = c4
                    fc_w = west
                psim = _biquad(fc, fh, psim)
                rm = _biquad(fc, fr, rm)
        e = _wrap(rk - psim)
        ed = -rm
        if have_prev:
            if learning:
                util = _utility(e, ed, 4.0, 4.0)
                up = applied / (sign * scale)
                _adhdp_learn(
                    ap,
                    ai,
                    ast,
                    Wc,
                    bc,
                    sc,
                    Wa,
                    ba,
                    sa,
                    work,
                    pe / es,
                    ped / eds,
                    up,
                    util,
                    e / es,
                    ed / eds,
                    diag[n_learn],
                )
                diag[n_learn, 6] = source
                if diag[n_learn, 5] != 0.0 and div_k < 0:
                    div_k = k
                n_learn += 1
            if has_rbf:
                _rbf_learn(rp, cen, Wr, h, pe, ped, tc)
        if fam == 0:
            if pp[8] > 0.0 and rk != pst[2]:  # a new leg: gains for its course change (pid_nomoto)
                pp[0], pp[2] = _sched_gains(abs(e), pp[9], pp[10], pp[11], pp[12], pp[13], pp[14], pp[15])
                pst[2] = rk
            u, pst[0], pst[1] = _pid_step(
                e, ed, pst[0], pst[1], pp[0], pp[1], pp[2], pp[3], tc, d_on_error, pp[5], cond_aw
            )
            cmd = sign * u
        elif fam == 1:
            cmd = sign * scale * _adhdp_act(ap, ast, Wa, ba, sa, abias, rng, e / es, ed / eds, inp, acts_a)
        elif fam == 2:
            _rbf_h(rp, cen, e, ed, h)
            cmd = _rbf_command(rp, Wr, h, e, ed)
        else:
            ua = sign * scale * _adhdp_act(ap, ast, Wa, ba, sa, abias, rng, e / es, ed / eds, inp, acts_a)
            _rbf_h(rp, cen, e, ed, h)
            ur = _rbf_command(rp, Wr, h, e, ed)
            cmd, source = _select(ua, ur, e, sign, sel)
        n_periods += 1
        if not math.isfinite(cmd):  # the safe action: rudder to midships (the reference engine's rule)
            if n_fail == 0:
                k_fail = k
            n_fail += 1
            cmd = 0.0
        have_prev = True
        pe = e
        ped = ed
        end = min(k + m, n)
        # the inner loop: the same code as advance_segment (a test pins the two; a call per period costs 7×)
        for j in range(k, end):
            if unlimited:
                applied = cmd
            else:
                applied = _actuator_step(applied, cmd, dt, amax, rmax, tau)
            cmd_out[j] = cmd
            app_out[j] = applied
            if sea_on:  # adpilot.sim.episode.Episode._advance_sea
                u = xs[3] if pk != 0 else u0
                _sea_rates(sp, psi, u, v, sig[j, 1], sig[j, 2], dsea)
                a0 = dsea[0] + wn[j, 0]
                a1 = dsea[1] + wn[j, 1]
                a2 = wn[j, 2]
                psi_s = psi
                if pk != 0:
                    speed = math.sqrt(u * u + v * v)
                    xs[0] = v
                    xs[1] = r
                    xs[2] = psi
                    w6[0] = a0
                    w6[1] = a1
                    w6[2] = a2
                    w6[3] = dsea[3]
                    w6[4] = dsea[4]
                    w6[5] = dsea[5]
                    _nl_rk4(pk, pc, w6, xs, applied, dt, nl_scratch)
                    v = xs[0]
                    r = xs[1]
                    psi = xs[2]
                    X[j + 1, 3] = xs[3]
                    X[j + 1, 4] = xs[4]
                    X[j + 1, 5] = xs[5]
                elif zoh:
                    speed = u0
                    v, r, psi = (
                        phi[0, 0] * v
                        + phi[0, 1] * r
                        + gd[0] * applied
                        + (gw[0, 0] * a0 + gw[0, 1] * a1 + gw[0, 2] * a2),
                        phi[1, 0] * v
                        + phi[1, 1] * r
                        + gd[1] * applied
                        + (gw[1, 0] * a0 + gw[1, 1] * a1 + gw[1, 2] * a2),
                        phi[2, 0] * v
                        + phi[2, 1] * r
                        + phi[2, 2] * psi
                        + gd[2] * applied
                        + (gw[2, 0] * a0 + gw[2, 1] * a1 + gw[2, 2] * a2),
                    )
                else:
                    speed = u0
                    x[0] = v
                    x[1] = r
                    x[2] = psi
                    w3[0] = a0
                    w3[1] = a1
                    w3[2] = a2
                    _rk4(A, B, w3, x, applied, dt, k1)
                    v = x[0]
                    r = x[1]
                    psi = x[2]
                if waves:
                    wx1, wx2, wyk, wrk = _wave_step(sp, wx1, wx2, sig[j, 0], psi_s, speed, dt)
                wy_out[j + 1] = wyk
            elif zoh:
                v, r, psi = (
                    phi[0, 0] * v + phi[0, 1] * r + gd[0] * applied + xi[j, 0],
                    phi[1, 0] * v + phi[1, 1] * r + gd[1] * applied + xi[j, 1],
                    phi[2, 0] * v + phi[2, 1] * r + phi[2, 2] * psi + gd[2] * applied + xi[j, 2],
                )
            elif pk != 0:
                xs[0] = v
                xs[1] = r
                xs[2] = psi
                w6[0] = wn[j, 0]
                w6[1] = wn[j, 1]
                w6[2] = wn[j, 2]
                _nl_rk4(pk, pc, w6, xs, applied, dt, nl_scratch)
                v = xs[0]
                r = xs[1]
                psi = xs[2]
                X[j + 1, 3] = xs[3]
                X[j + 1, 4] = xs[4]
                X[j + 1, 5] = xs[5]
            else:
                x[0] = v
                x[1] = r
                x[2] = psi
                _rk4(A, B, wn[j], x, applied, dt, k1)
                v = x[0]
                r = x[1]
                psi = x[2]
            X[j + 1, 0] = v
            X[j + 1, 1] = r
            X[j + 1, 2] = psi
        k = end
    if n_run > 0:
        cmd_out[n_run] = cmd_out[n_run - 1]
        app_out[n_run] = app_out[n_run - 1]
    info[1] = n_fail
    info[2] = k_fail
    info[3] = n_periods
    return n_run, stop, n_learn, div_k


@_jit
def advance_segment(
    k, end, cmd, st, xs, x, k1, w3, w6, dsea, nl_scratch, zoh, phi, gd, xi, A, B, pk, pc, wn, unlimited, amax, rmax,
    tau, dt, sea_on, sp, sig, gw, X, cmd_out, app_out, wy_out,
):  # fmt: skip
    """Steps k … end − 1 with the command ``cmd`` held: actuator, sea, plant, wave yaw.

    The inner loop of :func:`run_kernel`; also what the compiled engine steps a Python controller's
    periods with.

    ``st`` = [v, r, ψ, applied rudder, wave x1, wave x2, ψ_w, ψ̇_w] in and out; ``xs`` a nonlinear
    plant's 6 states (in and out); the rest scratch and the run's arrays.
    """
    v = st[0]
    r = st[1]
    psi = st[2]
    applied = st[3]
    wx1 = st[4]
    wx2 = st[5]
    wyk = st[6]
    wrk = st[7]
    waves = sea_on and sp[0] != 0.0
    u0 = sp[30]
    for j in range(k, end):
        if unlimited:
            applied = cmd
        else:
            applied = _actuator_step(applied, cmd, dt, amax, rmax, tau)
        cmd_out[j] = cmd
        app_out[j] = applied
        if sea_on:  # adpilot.sim.episode.Episode._advance_sea
            u = xs[3] if pk != 0 else u0
            _sea_rates(sp, psi, u, v, sig[j, 1], sig[j, 2], dsea)
            a0 = dsea[0] + wn[j, 0]
            a1 = dsea[1] + wn[j, 1]
            a2 = wn[j, 2]
            psi_s = psi
            if pk != 0:
                speed = math.sqrt(u * u + v * v)
                xs[0] = v
                xs[1] = r
                xs[2] = psi
                w6[0] = a0
                w6[1] = a1
                w6[2] = a2
                w6[3] = dsea[3]
                w6[4] = dsea[4]
                w6[5] = dsea[5]
                _nl_rk4(pk, pc, w6, xs, applied, dt, nl_scratch)
                v = xs[0]
                r = xs[1]
                psi = xs[2]
                X[j + 1, 3] = xs[3]
                X[j + 1, 4] = xs[4]
                X[j + 1, 5] = xs[5]
            elif zoh:
                speed = u0
                v, r, psi = (
                    phi[0, 0] * v + phi[0, 1] * r + gd[0] * applied + (gw[0, 0] * a0 + gw[0, 1] * a1 + gw[0, 2] * a2),
                    phi[1, 0] * v + phi[1, 1] * r + gd[1] * applied + (gw[1, 0] * a0 + gw[1, 1] * a1 + gw[1, 2] * a2),
                    phi[2, 0] * v
                    + phi[2, 1] * r
                    + phi[2, 2] * psi
                    + gd[2] * applied
                    + (gw[2, 0] * a0 + gw[2, 1] * a1 + gw[2, 2] * a2),
                )
            else:
                speed = u0
                x[0] = v
                x[1] = r
                x[2] = psi
                w3[0] = a0
                w3[1] = a1
                w3[2] = a2
                _rk4(A, B, w3, x, applied, dt, k1)
                v = x[0]
                r = x[1]
                psi = x[2]
            if waves:
                wx1, wx2, wyk, wrk = _wave_step(sp, wx1, wx2, sig[j, 0], psi_s, speed, dt)
            wy_out[j + 1] = wyk
        elif zoh:
            v, r, psi = (
                phi[0, 0] * v + phi[0, 1] * r + gd[0] * applied + xi[j, 0],
                phi[1, 0] * v + phi[1, 1] * r + gd[1] * applied + xi[j, 1],
                phi[2, 0] * v + phi[2, 1] * r + phi[2, 2] * psi + gd[2] * applied + xi[j, 2],
            )
        elif pk != 0:
            xs[0] = v
            xs[1] = r
            xs[2] = psi
            w6[0] = wn[j, 0]
            w6[1] = wn[j, 1]
            w6[2] = wn[j, 2]
            _nl_rk4(pk, pc, w6, xs, applied, dt, nl_scratch)
            v = xs[0]
            r = xs[1]
            psi = xs[2]
            X[j + 1, 3] = xs[3]
            X[j + 1, 4] = xs[4]
            X[j + 1, 5] = xs[5]
        else:
            x[0] = v
            x[1] = r
            x[2] = psi
            _rk4(A, B, wn[j], x, applied, dt, k1)
            v = x[0]
            r = x[1]
            psi = x[2]
        X[j + 1, 0] = v
        X[j + 1, 1] = r
        X[j + 1, 2] = psi
    st[0] = v
    st[1] = r
    st[2] = psi
    st[3] = applied
    st[4] = wx1
    st[5] = wx2
    st[6] = wyk
    st[7] = wrk
