"""Packing a controller object into the compiled kernel's arrays, and writing its learned state back.

:func:`pack` reads a PID, ADHDP, RBF or parallel controller (after its ``reset`` /
``begin_episode``) into the float parameters, integer codes, networks and state arrays that
:func:`~adpilot.sim.compiled.run_kernel` takes, in the layout :mod:`.kernel_base` names
(``FAMILIES``, ``_AP``, ``_AI``); :func:`unpack` writes the kernel's final state into the same
object, so that a compiled episode leaves it where a reference episode does; :func:`supports` says
whether the kernel implements a controller at all.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..control.parallel import SELECTION_RULES
from .kernel_base import _AI, _AP, FAMILIES
from .kernel_nets import _empty_net, _pack_net, _unpack_net

__all__ = ["pack", "supports", "unpack"]


def supports(controller: Any) -> bool:
    """True if the kernel implements this controller's family."""
    if getattr(controller, "family", None) not in FAMILIES:
        return False
    parts = [controller, getattr(controller, "actor", None)]  # the parallel controller's ADHDP actor
    return all(getattr(p, "kernel", True) for p in parts if p is not None)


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
