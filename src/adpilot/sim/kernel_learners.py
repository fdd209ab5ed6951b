"""The compiled learners: ADHDP's critic and actor step (eqs 2-16, 28) and the adaptive RBF law (eqs 17-23).

Loop versions of :class:`~adpilot.control.adhdp.ADHDPAgent`'s ``learn`` / ``act`` and of
:class:`~adpilot.control.rbf.RBFAdaptive`'s command and update, over the packed arrays
(:mod:`.kernel_base` holds their layout), with the same order of operations; the episode loop
(:func:`~adpilot.sim.compiled.run_kernel`) calls them, and the engine-equivalence tests pin them to
the readable classes.
"""

from __future__ import annotations

import math

from .kernel_base import _jit, _sched
from .kernel_nets import _bounded, _bwd, _clip_apply, _fwd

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
