"""The compiled engine: the reference loop in numba over packed arrays.

One kernel, :func:`run_kernel`, runs a whole episode: plant (ZOH or RK4), actuator, the
pre-drawn disturbance and every controller family (PID, ADHDP in both the working and the literal
form, adaptive RBF, parallel), learning included, with the same order of operations as
:func:`adpilot.sim.reference.simulate`. The scalar pieces are *the same functions* as the readable
code, compiled: :func:`~adpilot.control.pid.pid_step`, :func:`~adpilot.plant.actuator.actuator_step`,
:func:`~adpilot.control.base.wrap_angle`, :func:`~adpilot.control.base.utility_eq28`,
:func:`~adpilot.control.adhdp.schedule_at` and
:func:`~adpilot.control.parallel.select_rudder_code`. The network passes are loop versions of
:mod:`adpilot.control.networks` (a test pins them to it); the exploration noise is drawn inside the
kernel from the controller's own ``numpy.random.Generator`` (numba draws the same stream as NumPy,
and advances the same state), so a compiled episode leaves the controller object exactly where a
reference episode leaves it.

:func:`pack` turns a controller object into the kernel's arrays and integer codes; :func:`unpack`
writes the learned state back into the object. Kernels are compiled with ``cache=True`` (the first
call in a fresh environment compiles, later processes load the cache), ``nogil=True`` (threads run
episodes in parallel) and ``error_model="numpy"`` (NaN instead of exceptions, as in the reference).

Why one module of ~950 lines: the kernel, the loop versions of the network passes it inlines, and
:func:`pack` / :func:`unpack` share one layout of the packed arrays (the indices of ``pp``, ``ap``,
``ai``, ``ast``); split across modules, a change of that layout would have to be made in step in
several files, and numba's cache would key the pieces separately.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from ..control.adhdp import schedule_at
from ..control.base import utility_eq28, wrap_angle
from ..control.heading_filter import (
    NOTCH_ZETA,
    biquad_step,
    notch_coefficients,
    notch_frequency,
    observer_step,
    schedule_index,
)
from ..control.parallel import SELECTION_RULES, select_rudder_code
from ..control.pid import pid_step
from ..control.pid_nomoto import scheduled_pd_gains
from ..control.wave_estimator import EST_OMEGA, EST_VAR, estimator_step
from ..plant.actuator import actuator_step
from ..plant.sea import sea_rates, wave_yaw_step
from ..plant.sensors import measured
from ..plant.ship.abkowitz import abkowitz_rates
from ..plant.ship.mmg import mmg_rates
from ..plant.ship.nonlinear import kinematics
from .plant import leg_target, range_code


def _drop_stale_cache() -> None:
    """Delete this module's numba cache when a module whose functions it compiles has changed.

    numba keys the cache of a kernel on the file that defines it (this one) alone: an edit to, say,
    :func:`~adpilot.plant.ship.mmg.mmg_rates` would otherwise leave the old compiled code in use
    (and the engines apart). The sources of the compiled functions are hashed into a stamp next to
    the cache; a different hash removes the cache files, which numba then rebuilds.
    """
    import hashlib
    import importlib
    from pathlib import Path

    here = Path(__file__).resolve()
    deps = (
        "adpilot.control.adhdp",
        "adpilot.control.base",
        "adpilot.control.heading_filter",
        "adpilot.control.parallel",
        "adpilot.control.pid",
        "adpilot.control.pid_nomoto",
        "adpilot.control.wave_estimator",
        "adpilot.plant.actuator",
        "adpilot.plant.sea",
        "adpilot.plant.sensors",
        "adpilot.plant.ship.abkowitz",
        "adpilot.plant.ship.mmg",
        "adpilot.plant.ship.nonlinear",
        "adpilot.sim.plant",
    )
    h = hashlib.sha256()
    try:
        for name in deps:
            h.update(Path(importlib.import_module(name).__file__).read_bytes())
        cache = here.parent / "__pycache__"
        stamp = cache / f"{here.stem}.deps"
        if stamp.is_file() and stamp.read_text() == h.hexdigest():
            return
        for f in cache.glob(f"{here.stem}.*.nb[ic]"):
            f.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        stamp.write_text(h.hexdigest())
    except OSError:  # a read-only install: numba then falls back to compiling in memory
        pass


_drop_stale_cache()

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

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")

_pid_step = _jit(pid_step)
_sched_gains = _jit(scheduled_pd_gains)
_actuator_step = _jit(actuator_step)
_wrap = _jit(wrap_angle)
_utility = _jit(utility_eq28)
_sched = _jit(schedule_at)
_select = _jit(select_rudder_code)
_leg_target = _jit(leg_target)
_range_code = _jit(range_code)
_mmg_rates = _jit(mmg_rates)
_abk_rates = _jit(abkowitz_rates)
_kinematics = _jit(kinematics)
_sea_rates = _jit(sea_rates)
_wave_step = _jit(wave_yaw_step)
_biquad = _jit(biquad_step)
_notch_coef = _jit(notch_coefficients)
_notch_freq = _jit(notch_frequency)
_obs_step = _jit(observer_step)
_est_step = _jit(estimator_step)
_measured = _jit(measured)
_sched_index = _jit(schedule_index)

#: controller family → kernel code
FAMILIES = {"pid": 0, "adhdp": 1, "rbf": 2, "parallel": 3}

# indices into the ADHDP float parameters (ap), integer parameters (ai) and state (ast)
_AP = (
    "alpha clr_i clr_f clr_tc alr_i alr_f alr_tc exp_i exp_f exp_tc c_thr a_thr clip max_norm "
    "q_limit w_limit period e_scale edot_scale rudder_scale"
).split()
_AI = "critic_td actor_q c_cycles a_cycles c_bias a_bias".split()
# ast: 0 time, 1 diverged, 2 q_prev, 3 q_prev valid, 4 reason code, 5 Q at divergence, 6 time at divergence


# ---------------------------------------------------------------------------------------------
# networks (loop versions of adpilot.control.networks.mlp_forward / mlp_backward)
# ---------------------------------------------------------------------------------------------


@_jit
def _fwd(W, b, sizes, bias, out_bipolar, x, acts):
    nl = sizes.shape[0] - 1
    for j in range(sizes[0]):
        acts[0, j] = x[j]
    for i in range(nl):
        nin = sizes[i]
        nout = sizes[i + 1]
        act = i < nl - 1 or out_bipolar
        for o in range(nout):
            z = 0.0
            for j in range(nin):
                z += acts[i, j] * W[i, o, j]
            if bias:
                z = z + b[i, o]
            acts[i + 1, o] = math.tanh(0.5 * z) if act else z
    return acts[nl, 0]


@_jit
def _bwd(W, sizes, bias, out_bipolar, acts, dy, gW, gb, delta, tmp, need_grads):
    nl = sizes.shape[0] - 1
    for o in range(sizes[nl]):
        delta[o] = dy
    for i in range(nl - 1, -1, -1):
        nin = sizes[i]
        nout = sizes[i + 1]
        if i < nl - 1 or out_bipolar:
            for o in range(nout):
                a = acts[i + 1, o]
                delta[o] = delta[o] * 0.5 * (1.0 - a * a)
        if need_grads:
            for o in range(nout):
                for j in range(nin):
                    gW[i, o, j] = delta[o] * acts[i, j]
                if bias:
                    gb[i, o] = delta[o]
        for j in range(nin):
            s = 0.0
            for o in range(nout):
                s += delta[o] * W[i, o, j]
            tmp[j] = s
        for j in range(nin):
            delta[j] = tmp[j]


@_jit
def _clip_apply(W, b, sizes, bias, gW, gb, lr, clip, max_norm):
    nl = sizes.shape[0] - 1
    scale = 1.0
    if clip > 0.0:
        tot = 0.0
        for i in range(nl):
            for o in range(sizes[i + 1]):
                for j in range(sizes[i]):
                    tot += gW[i, o, j] * gW[i, o, j]
                if bias:
                    tot += gb[i, o] * gb[i, o]
        norm = math.sqrt(tot)
        if norm > clip:
            scale = clip / norm
    for i in range(nl):
        for o in range(sizes[i + 1]):
            for j in range(sizes[i]):
                g = gW[i, o, j] * scale if scale != 1.0 else gW[i, o, j]
                W[i, o, j] = W[i, o, j] - lr * g
            if bias:
                g = gb[i, o] * scale if scale != 1.0 else gb[i, o]
                b[i, o] = b[i, o] - lr * g
    if max_norm > 0.0:
        for i in range(nl):
            s = 0.0
            for o in range(sizes[i + 1]):
                for j in range(sizes[i]):
                    s += W[i, o, j] * W[i, o, j]
            n = math.sqrt(s)
            if n > max_norm:
                f = max_norm / n
                for o in range(sizes[i + 1]):
                    for j in range(sizes[i]):
                        W[i, o, j] = W[i, o, j] * f
            if bias:
                s = 0.0
                for o in range(sizes[i + 1]):
                    s += b[i, o] * b[i, o]
                n = math.sqrt(s)
                if n > max_norm:
                    f = max_norm / n
                    for o in range(sizes[i + 1]):
                        b[i, o] = b[i, o] * f


@_jit
def _bounded(W, b, sizes, bias, limit):
    nl = sizes.shape[0] - 1
    for i in range(nl):
        for o in range(sizes[i + 1]):
            for j in range(sizes[i]):
                w = W[i, o, j]
                if not (abs(w) <= limit):
                    return False
            if bias and not (abs(b[i, o]) <= limit):
                return False
    return True


# ---------------------------------------------------------------------------------------------
# ADHDP (adpilot.control.adhdp.ADHDPAgent.learn / act)
# ---------------------------------------------------------------------------------------------


@_jit
def _q(Wc, bc, sc, cbias, x0, x1, u, inp, acts):
    inp[0] = x0
    inp[1] = x1
    inp[2] = u
    return _fwd(Wc, bc, sc, cbias, False, inp, acts)


@_jit
def _policy(Wa, ba, sa, abias, x0, x1, inp, acts):
    inp[0] = x0
    inp[1] = x1
    return _fwd(Wa, ba, sa, abias, True, inp, acts)


@_jit
def _adhdp_learn(ap, ai, ast, Wc, bc, sc, Wa, ba, sa, w, xp0, xp1, up, util, x0, x1, out):
    # w: work buffers (inp, acts_c, acts_a, gWc, gbc, gWa, gba, delta, tmp, Wc0, bc0, Wa0, ba0)
    inp, acts_c, acts_a, gWc, gbc, gWa, gba, delta, tmp, Wc0, bc0, Wa0, ba0 = w
    cbias = ai[4] != 0
    abias = ai[5] != 0
    ast[0] += ap[16]
    nan = math.nan
    if ast[1] != 0.0:
        out[0] = nan
        out[1] = nan
        out[2] = nan
        out[3] = nan
        out[4] = nan
        out[5] = 1.0
        return
    t = ast[0]
    lc = _sched(ap[1], ap[2], ap[3], t)
    la = _sched(ap[4], ap[5], ap[6], t)
    u_now = _policy(Wa, ba, sa, abias, x0, x1, inp, acts_a)
    Wc0[:] = Wc
    bc0[:] = bc
    Wa0[:] = Wa
    ba0[:] = ba
    alpha = ap[0]
    # critic (eqs 7–8 as printed, or forward TD)
    if ai[0] != 0:
        q_now = _q(Wc, bc, sc, cbias, x0, x1, u_now, inp, acts_c)
        target = util + alpha * q_now
        c0, c1, cu, scale = xp0, xp1, up, 1.0
    else:
        if ast[3] != 0.0:
            q_prev = ast[2]
        else:
            q_prev = _q(Wc, bc, sc, cbias, xp0, xp1, up, inp, acts_c)
        target = q_prev - util
        c0, c1, cu, scale = x0, x1, u_now, alpha
    e_c = 0.0
    for _ in range(ai[2]):
        q = _q(Wc, bc, sc, cbias, c0, c1, cu, inp, acts_c)
        e_c = scale * q - target
        if abs(e_c) < ap[10]:
            break
        _bwd(Wc, sc, cbias, False, acts_c, e_c * scale, gWc, gbc, delta, tmp, True)
        _clip_apply(Wc, bc, sc, cbias, gWc, gbc, lc, ap[12], ap[13])
    # actor (eqs 14–15, or argmin Q)
    e_a = 0.0
    for _ in range(ai[3]):
        u = _policy(Wa, ba, sa, abias, x0, x1, inp, acts_a)
        q = _q(Wc, bc, sc, cbias, x0, x1, u, inp, acts_c)
        _bwd(Wc, sc, cbias, False, acts_c, 1.0, gWc, gbc, delta, tmp, False)
        dq_du = delta[2]
        if ai[1] == 0:
            e_a = 0.5 * q * q
            dl_du = q * dq_du
        else:
            e_a = q
            dl_du = dq_du
        if e_a < ap[11]:
            break
        _bwd(Wa, sa, abias, True, acts_a, dl_du, gWa, gba, delta, tmp, True)
        _clip_apply(Wa, ba, sa, abias, gWa, gba, la, ap[12], ap[13])
    q_after = _q(Wc, bc, sc, cbias, x0, x1, _policy(Wa, ba, sa, abias, x0, x1, inp, acts_a), inp, acts_c)
    ast[2] = q_after
    ast[3] = 1.0
    out[0] = q_after
    out[1] = e_c
    out[2] = e_a
    out[3] = lc
    out[4] = la
    out[5] = 0.0
    code = 0
    if not (math.isfinite(q_after) and abs(q_after) <= ap[14]):
        code = 2 if math.isfinite(q_after) else 1
    elif not (_bounded(Wc, bc, sc, cbias, ap[15]) and _bounded(Wa, ba, sa, abias, ap[15])):
        code = 3
    if code != 0:
        Wc[:] = Wc0
        bc[:] = bc0
        Wa[:] = Wa0
        ba[:] = ba0
        ast[1] = 1.0
        ast[4] = code
        ast[5] = q_after
        ast[6] = ast[0]
        out[5] = 1.0


@_jit
def _adhdp_act(ap, ast, Wa, ba, sa, abias, rng, x0, x1, inp, acts):
    u = _policy(Wa, ba, sa, abias, x0, x1, inp, acts)
    std = _sched(ap[7], ap[8], ap[9], ast[0])
    if std > 0.0 and ast[1] == 0.0:
        u = min(max(u + std * rng.standard_normal(), -0.999), 0.999)
    return u


# ---------------------------------------------------------------------------------------------
# adaptive RBF (adpilot.control.rbf_adaptive)
# ---------------------------------------------------------------------------------------------


@_jit
def _rbf_h(rp, cen, e, ed, h):
    x0 = e / rp[8]
    x1 = ed / rp[9]
    wd = rp[7]
    den = 2.0 * (wd * wd)
    for j in range(cen.shape[0]):
        d0 = cen[j, 0] - x0
        d1 = cen[j, 1] - x1
        h[j] = math.exp(-(d0 * d0 + d1 * d1) / den)


@_jit
def _rbf_command(rp, Wr, h, e, ed):
    f = 0.0
    for j in range(Wr.shape[0]):
        f += Wr[j] * h[j]
    return (-f + rp[0] * e + rp[1] * ed) / rp[2]


@_jit
def _rbf_learn(rp, cen, Wr, h, e, ed, tc):
    _rbf_h(rp, cen, e, ed, h)
    delta = _rbf_command(rp, Wr, h, e, ed)
    if rp[11] != 0.0 and abs(delta) > rp[10]:
        return
    s = e * rp[5] + ed * rp[6]
    a = -rp[3] * s
    b = rp[4] * rp[3]
    for j in range(Wr.shape[0]):
        Wr[j] = Wr[j] + tc * (a * h[j] - b * Wr[j])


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


@_jit
def _f(A, B, w, x, u, out):
    for i in range(3):
        out[i] = (A[i, 0] * x[0] + A[i, 1] * x[1] + A[i, 2] * x[2]) + B[i] * u + w[i]


@_jit
def _rk4(A, B, w, x, u, dt, _scratch):
    # adpilot.plant.integrate.rk4_step on ẋ = A x + B u + w
    k1 = np.empty(3)
    k2 = np.empty(3)
    k3 = np.empty(3)
    k4 = np.empty(3)
    y = np.empty(3)
    _f(A, B, w, x, u, k1)
    for i in range(3):
        y[i] = x[i] + 0.5 * dt * k1[i]
    _f(A, B, w, y, u, k2)
    for i in range(3):
        y[i] = x[i] + 0.5 * dt * k2[i]
    _f(A, B, w, y, u, k3)
    for i in range(3):
        y[i] = x[i] + dt * k3[i]
    _f(A, B, w, y, u, k4)
    for i in range(3):
        x[i] = x[i] + (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@_jit
def _nl_f(pk, c, w, x, u, out):
    # adpilot.plant.ship.nonlinear.NonlinearShip.derivatives: the same rate and kinematics functions
    if pk == 1:
        ud, vd, rd = _mmg_rates(c, x[3], x[0], x[1], u)
    else:
        ud, vd, rd = _abk_rates(c, x[3], x[0], x[1], u)
    pd, xd, yd = _kinematics(x[3], x[0], x[1], x[2])
    out[0] = vd + w[0]
    out[1] = rd + w[1]
    out[2] = pd + w[2]
    out[3] = ud + w[3]
    out[4] = xd + w[4]
    out[5] = yd + w[5]


@_jit
def _nl_rk4(pk, c, w, x, u, dt, s):
    # adpilot.plant.integrate.rk4_step on a nonlinear plant's 6 states (s: a (5, 6) scratch array)
    k1 = s[0]
    k2 = s[1]
    k3 = s[2]
    k4 = s[3]
    y = s[4]
    _nl_f(pk, c, w, x, u, k1)
    for i in range(6):
        y[i] = x[i] + 0.5 * dt * k1[i]
    _nl_f(pk, c, w, y, u, k2)
    for i in range(6):
        y[i] = x[i] + 0.5 * dt * k2[i]
    _nl_f(pk, c, w, y, u, k3)
    for i in range(6):
        y[i] = x[i] + dt * k3[i]
    _nl_f(pk, c, w, y, u, k4)
    for i in range(6):
        x[i] = x[i] + (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


# ---------------------------------------------------------------------------------------------
# warm start (adpilot.control.adhdp.ADHDPAgent.warm_start: full-batch Adam on the actor)
# ---------------------------------------------------------------------------------------------


_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e00


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _expm1_neg(x):
    # expm1(x) for x in [−40, 0] in plain arithmetic (no library call, so loops over it vectorise):
    # x = k ln2 + r, |r| ≤ ln2/2; expm1(r) by its Taylor series to r¹³ (error < 2e-16); 2^k by
    # squaring selects; expm1(x) = 2^k (1 + expm1(r)) − 1 (no cancellation when k ≠ 0).
    kf = math.floor(x * _INV_LN2 + 0.5)
    r = (x - kf * _LN2_HI) - kf * _LN2_LO
    p = r * (
        1.0
        + r
        * (
            1.0 / 2
            + r
            * (
                1.0 / 6
                + r
                * (
                    1.0 / 24
                    + r
                    * (
                        1.0 / 120
                        + r
                        * (
                            1.0 / 720
                            + r
                            * (
                                1.0 / 5040
                                + r
                                * (
                                    1.0 / 40320
                                    + r
                                    * (
                                        1.0 / 362880
                                        + r
                                        * (
                                            1.0 / 3628800
                                            + r * (1.0 / 39916800 + r * (1.0 / 479001600 + r * (1.0 / 6227020800)))
                                        )
                                    )
                                )
                            )
                        )
                    )
                )
            )
        )
    )
    b = int(-kf)
    f = 1.0
    f *= 0.5 if b & 1 else 1.0
    f *= 0.25 if b & 2 else 1.0
    f *= 0.0625 if b & 4 else 1.0
    f *= 0.00390625 if b & 8 else 1.0
    f *= 1.52587890625e-05 if b & 16 else 1.0
    f *= 2.3283064365386963e-10 if b & 32 else 1.0
    return p if b == 0 else f * (1.0 + p) - 1.0


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _tanh_arith(y):
    # tanh(y) = −expm1(−2|y|)/(2 + expm1(−2|y|)), signed; |y| ≥ 19 gives ±1 (as tanh does in double)
    a = min(abs(y), 19.5)
    em = _expm1_neg(-2.0 * a)
    t = -em / (2.0 + em)
    return t if y >= 0.0 else -t


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _dot4(x, y, n):
    """Σ x[s]·y[s] over s < n in four interleaved partial sums, added in a fixed order.

    The order of the additions is fixed by the code, not by the CPU's vector width (no fastmath
    reassociation), so the sum is bit-identical on any x86 CPU; the four independent chains still
    let the compiler use the vector units.
    """
    a0 = a1 = a2 = a3 = 0.0
    m = n - n % 4
    for s in range(0, m, 4):
        a0 += x[s] * y[s]
        a1 += x[s + 1] * y[s + 1]
        a2 += x[s + 2] * y[s + 2]
        a3 += x[s + 3] * y[s + 3]
    for s in range(m, n):
        a0 += x[s] * y[s]
    return (a0 + a1) + (a2 + a3)


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _sum4(x, n):
    """Σ x[s] over s < n, in the fixed order of :func:`_dot4`."""
    a0 = a1 = a2 = a3 = 0.0
    m = n - n % 4
    for s in range(0, m, 4):
        a0 += x[s]
        a1 += x[s + 1]
        a2 += x[s + 2]
        a3 += x[s + 3]
    for s in range(m, n):
        a0 += x[s]
    return (a0 + a1) + (a2 + a3)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def warm_start_kernel(W, b, sizes, bias, xs, targets, iterations, lr):
    """Fit the packed bipolar MLP (W, b) to ``targets`` on ``xs`` in place; return the final RMS error.

    Samples are the innermost loop (unit-major arrays) and tanh is :func:`_tanh_arith`, so the
    passes vectorise; the sums over samples are :func:`_dot4` / :func:`_sum4`, whose order is fixed
    (no fastmath), so the fit is bit-identical whatever the CPU's vector width. Agrees with the
    readable NumPy fit to ~1e-12.
    """
    nl = sizes.shape[0] - 1
    n = xs.shape[0]
    hmax = W.shape[1]
    acts = np.zeros((nl + 1, hmax, n))
    delta = np.zeros((hmax, n))
    nd = np.zeros((hmax, n))
    gW = np.zeros_like(W)
    gb = np.zeros_like(b)
    mW = np.zeros_like(W)
    vW = np.zeros_like(W)
    mb = np.zeros_like(b)
    vb = np.zeros_like(b)
    b1 = 0.9
    b2 = 0.999
    eps = 1e-8
    rms = math.nan
    nout = sizes[nl]
    for j in range(sizes[0]):
        for s in range(n):
            acts[0, j, s] = xs[s, j]
    for it in range(1, iterations + 1):
        for i in range(nl):
            for o in range(sizes[i + 1]):
                z = acts[i + 1, o]
                bo = b[i, o] if bias else 0.0
                for s in range(n):
                    z[s] = bo
                for j in range(sizes[i]):
                    w = W[i, o, j]
                    a = acts[i, j]
                    for s in range(n):
                        z[s] += w * a[s]
                for s in range(n):
                    z[s] = _tanh_arith(0.5 * z[s])
        sq = 0.0
        for o in range(nout):
            for s in range(n):
                delta[o, s] = acts[nl, o, s] - targets[s, o]
            sq += _dot4(delta[o], delta[o], n)
        rms = math.sqrt(sq / n)
        for i in range(nl - 1, -1, -1):
            nin = sizes[i]
            no = sizes[i + 1]
            for o in range(no):
                a = acts[i + 1, o]
                for s in range(n):
                    delta[o, s] = delta[o, s] * 0.5 * (1.0 - a[s] * a[s])
            for o in range(no):
                for j in range(nin):
                    gW[i, o, j] = _dot4(delta[o], acts[i, j], n)
                if bias:
                    gb[i, o] = _sum4(delta[o], n)
            if i > 0:
                for j in range(nin):
                    for s in range(n):
                        nd[j, s] = 0.0
                    for o in range(no):
                        w = W[i, o, j]
                        for s in range(n):
                            nd[j, s] += delta[o, s] * w
                for j in range(nin):
                    for s in range(n):
                        delta[j, s] = nd[j, s]
        c1 = 1 - b1**it
        c2 = 1 - b2**it
        for i in range(nl):
            for o in range(sizes[i + 1]):
                for j in range(sizes[i]):
                    g = gW[i, o, j] / n
                    mW[i, o, j] = b1 * mW[i, o, j] + (1 - b1) * g
                    vW[i, o, j] = b2 * vW[i, o, j] + (1 - b2) * g * g
                    mh = mW[i, o, j] / c1
                    vh = vW[i, o, j] / c2
                    W[i, o, j] = W[i, o, j] - lr * mh / (math.sqrt(vh) + eps)
                if bias:
                    g = gb[i, o] / n
                    mb[i, o] = b1 * mb[i, o] + (1 - b1) * g
                    vb[i, o] = b2 * vb[i, o] + (1 - b2) * g * g
                    mh = mb[i, o] / c1
                    vh = vb[i, o] / c2
                    b[i, o] = b[i, o] - lr * mh / (math.sqrt(vh) + eps)
    return rms


def warm_start_fit(actor: dict[str, np.ndarray], xs: np.ndarray, targets: np.ndarray, iterations: int, lr: float):
    """Compiled counterpart of the Adam fit in ``ADHDPAgent.warm_start``: returns (new params, rms)."""
    W, b, sizes, bias = _pack_net(actor)
    rms = warm_start_kernel(
        W,
        b,
        sizes,
        bias,
        np.ascontiguousarray(xs, dtype=float),
        np.ascontiguousarray(targets, dtype=float),
        int(iterations),
        float(lr),
    )
    return _unpack_net(W, b, sizes, bias), float(rms)


# ---------------------------------------------------------------------------------------------
# packing controller objects into arrays, and back
# ---------------------------------------------------------------------------------------------


def supports(controller: Any) -> bool:
    """True if the kernel implements this controller's family."""
    if getattr(controller, "family", None) not in FAMILIES:
        return False
    parts = [controller, getattr(controller, "actor", None)]  # the parallel controller's ADHDP actor
    return all(getattr(p, "kernel", True) for p in parts if p is not None)


def _pack_net(p: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    nl = 0
    while f"W{nl}" in p:
        nl += 1
    sizes = np.array([p["W0"].shape[1]] + [p[f"W{i}"].shape[0] for i in range(nl)], dtype=np.int64)
    hmax = int(sizes.max())
    W = np.zeros((nl, hmax, hmax))
    b = np.zeros((nl, hmax))
    bias = "b0" in p
    for i in range(nl):
        W[i, : sizes[i + 1], : sizes[i]] = p[f"W{i}"]
        if bias:
            b[i, : sizes[i + 1]] = p[f"b{i}"]
    return W, b, sizes, bias


def _unpack_net(W: np.ndarray, b: np.ndarray, sizes: np.ndarray, bias: bool) -> dict[str, np.ndarray]:
    p: dict[str, np.ndarray] = {}
    for i in range(sizes.shape[0] - 1):
        p[f"W{i}"] = W[i, : sizes[i + 1], : sizes[i]].copy()
        if bias:
            p[f"b{i}"] = b[i, : sizes[i + 1]].copy()
    return p


def _empty_net() -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    return np.zeros((1, 1, 1)), np.zeros((1, 1)), np.ones(2, dtype=np.int64), False


_DUMMY_RNG = np.random.default_rng(0)  # the kernel's signature needs a Generator; never drawn from


def pack(controller: Any) -> dict[str, Any]:
    """The kernel's controller arguments for ``controller`` (after its reset / begin_episode)."""
    fam = FAMILIES[controller.family]
    ctx = controller.context
    pp = np.zeros(16)
    pst = np.zeros(3)
    ap = np.zeros(len(_AP))
    ai = np.zeros(len(_AI), dtype=np.int64)
    ast = np.zeros(7)
    Wc, bc, sc, _ = _empty_net()
    Wa, ba, sa, _ = _empty_net()
    rng = _DUMMY_RNG
    rp = np.zeros(12)
    cen = np.zeros((1, 2))
    Wr = np.zeros(1)
    sel = 0
    if fam == 0:
        c = controller.cfg
        kp, kd = controller.gains()
        pp[:8] = (
            kp,
            c.ki,
            kd,
            c.filter_coefficient,
            ctx.control_period_s,
            ctx.max_rudder_rad,
            c.derivative_on == "error",
            c.anti_windup == "conditional",
        )
        sched = controller.schedule()
        if sched is not None:
            pp[8] = 1.0
            pp[9:16] = sched
        pst[:] = (controller._integral, controller._filt, controller._leg_ref)
    adhdp = controller if fam == 1 else (controller.actor if fam == 3 else None)
    rbf = controller if fam == 2 else (controller.adaptive if fam == 3 else None)
    if adhdp is not None:
        agent = adhdp.agent
        c = agent.cfg
        vals = dict(
            alpha=c.alpha,
            clr_i=c.critic_lr.initial,
            clr_f=c.critic_lr.final,
            clr_tc=c.critic_lr.time_constant,
            alr_i=c.actor_lr.initial,
            alr_f=c.actor_lr.final,
            alr_tc=c.actor_lr.time_constant,
            exp_i=c.exploration_std.initial,
            exp_f=c.exploration_std.final,
            exp_tc=c.exploration_std.time_constant,
            c_thr=c.critic_threshold,
            a_thr=c.actor_threshold,
            clip=c.grad_clip,
            max_norm=c.weight_max_norm,
            q_limit=c.q_limit,
            w_limit=c.weight_limit,
            period=agent.period,
            e_scale=adhdp.cfg.input_scale[0],
            edot_scale=adhdp.cfg.input_scale[1],
            rudder_scale=adhdp.rudder_scale,
        )
        ap[:] = [vals[k] for k in _AP]
        ai[:] = (
            c.critic_update == "td",
            c.actor_objective == "q",
            c.critic_cycles,
            c.actor_cycles,
            c.critic_bias,
            c.actor_bias,
        )
        ast[:3] = (agent.time, float(agent.diverged), 0.0)
        if agent._q_prev is not None:
            ast[2], ast[3] = agent._q_prev, 1.0
        Wc, bc, sc, _ = _pack_net(agent.critic)
        Wa, ba, sa, _ = _pack_net(agent.actor)
        if c.exploration_std.initial > 0.0 or c.exploration_std.final > 0.0:
            if agent.rng is None:
                raise RuntimeError("exploration needs a generator: call reset(rng) or begin_episode(rng) first")
            rng = agent.rng
    if rbf is not None:
        d = rbf.design
        rp[:] = (
            d.k1,
            d.k2,
            d.g,
            d.phi,
            d.sigma,
            d.pb0,
            d.pb1,
            d.width,
            d.e_scale,
            d.edot_scale,
            d.u_max,
            d.freeze_when_saturated,
        )
        cen = np.ascontiguousarray(d.centres, dtype=float)
        Wr = np.array(rbf.W, dtype=float)
    if fam == 3:
        sel = SELECTION_RULES.index(controller.selection)
    return dict(
        fam=fam,
        sign=float(ctx.rudder_sign),
        tc=float(ctx.control_period_s),
        pp=pp,
        pst=pst,
        ap=ap,
        ai=ai,
        ast=ast,
        Wc=Wc,
        bc=bc,
        sc=sc,
        Wa=Wa,
        ba=ba,
        sa=sa,
        rng=rng,
        rp=rp,
        cen=cen,
        Wr=Wr,
        sel=sel,
    )


_REASONS = {
    1: "Q is not finite",
    2: "|Q| = {q:.3g} exceeds q_limit {ql:g}",
    3: "a weight is non-finite or exceeds weight_limit {wl:g}",
}


def unpack(controller: Any, packed: dict[str, Any]) -> None:
    """Write the kernel's final controller state back into ``controller``."""
    fam = packed["fam"]
    if fam == 0:
        pst = packed["pst"]
        controller._integral, controller._filt = float(pst[0]), float(pst[1])
        controller._leg_ref = float(pst[2])
        controller.set_gains(float(packed["pp"][0]), float(packed["pp"][2]))
    adhdp = controller if fam == 1 else (controller.actor if fam == 3 else None)
    rbf = controller if fam == 2 else (controller.adaptive if fam == 3 else None)
    if adhdp is not None:
        agent = adhdp.agent
        ast = packed["ast"]
        cb, ab = bool(agent.cfg.critic_bias), bool(agent.cfg.actor_bias)
        agent.critic = _unpack_net(packed["Wc"], packed["bc"], packed["sc"], cb)
        agent.actor = _unpack_net(packed["Wa"], packed["ba"], packed["sa"], ab)
        agent.time = float(ast[0])
        was = agent.diverged
        agent.diverged = bool(ast[1])
        agent._q_prev = float(ast[2]) if ast[3] else None
        if agent.diverged and not was:
            c = agent.cfg
            reason = _REASONS[int(ast[4])].format(q=abs(float(ast[5])), ql=c.q_limit, wl=c.weight_limit)
            agent.diverged_reason = f"diverged at t = {float(ast[6]):g}: {reason}; learning stopped"
    if rbf is not None:
        rbf.W = np.array(packed["Wr"], dtype=float)
    if fam == 3:
        controller.last_source = -1
