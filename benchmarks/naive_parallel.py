"""The baseline of the benchmarks: a naive per-step NumPy port of the parallel method, learning on.

What a user would write from the paper with NumPy, one integration step at a time: the plant as
``x = Φ @ x + Γ δ + ξ``, the actor and critic as matrix products with ``np.tanh``, the TD critic and
the actor updates of eqs (7)–(16) (working variant: forward TD, actor minimising Q), the adaptive
RBF of eqs (19)–(23), the "lesser" selection rule and the eq-28 utility. It starts from the
controller's weights after its warm start (so it needs no Adam of its own) and must agree with
adpilot's engines (checked by the benchmark before timing it).
"""

from __future__ import annotations

import math

import numpy as np


def _sig(z):
    return np.tanh(0.5 * z)


def naive_parallel_episode(ctrl, scenario, ship, rudder, dt, w):
    """Run ``ctrl`` (a ParallelController after reset) through ``scenario``; returns the states (n+1, 3)."""
    from adpilot.plant.actuator import actuator_step
    from adpilot.plant.integrate import zoh_discretise

    act = ctrl.actor
    agent = act.agent
    cfg = agent.cfg
    rbf = ctrl.adaptive
    d = rbf.design
    Wc = [agent.critic["W0"].copy(), agent.critic["W1"].copy()]
    bc = [agent.critic["b0"].copy(), agent.critic["b1"].copy()]
    Wa = [agent.actor["W0"].copy(), agent.actor["W1"].copy()]
    Wr = rbf.W.copy()
    es, eds = act.cfg.input_scale
    scale = act.rudder_scale
    sign = ctrl.context.rudder_sign
    tc = ctrl.context.control_period_s
    m = round(tc / dt)
    Phi, G = zoh_discretise(ship.A, np.column_stack([ship.B, np.eye(3)]), dt)
    n = round(scenario.duration_s / dt)
    steps = [round(t / dt) for t, _ in scenario.setpoints]
    x = np.array([0.0, 0.0, scenario.initial_heading_rad])
    out = np.empty((n + 1, 3))
    out[0] = x
    delta = 0.0
    cmd = 0.0
    prev = None
    t_agent = 0.0

    def actor(s):
        h = _sig(Wa[0] @ s)
        return _sig(Wa[1] @ h)[0], h

    def critic(s, u):
        z = np.concatenate([s, [u]])
        h = _sig(Wc[0] @ z + bc[0])
        return (Wc[1] @ h + bc[1])[0], z, h

    for k in range(n):
        if k % m == 0:
            ref = scenario.setpoints[max(i for i, s0 in enumerate(steps) if s0 <= k)][1]
            e = math.atan2(math.sin(ref - x[2]), math.cos(ref - x[2]))
            ed = -x[1]
            s = np.array([e / es, ed / eds])
            if prev is not None:
                s_prev, e_prev, ed_prev = prev
                util = (4 * e + 4 * ed) ** 2
                t_agent += tc
                lc, la = cfg.critic_lr.at(t_agent), cfg.actor_lr.at(t_agent)
                u_now, _ = actor(s)
                q_now, _, _ = critic(s, u_now)
                target = util + cfg.alpha * q_now
                q, z, h = critic(s_prev, delta / (sign * scale))
                ec = q - target
                dh = ec * Wc[1][0] * 0.5 * (1 - h * h)
                Wc[1] = Wc[1] - lc * ec * h[None, :]
                bc[1] = bc[1] - lc * ec
                Wc[0] = Wc[0] - lc * np.outer(dh, z)
                bc[0] = bc[0] - lc * dh
                u, ha = actor(s)
                _, z, h = critic(s, u)
                dq_du = ((Wc[1][0] * 0.5 * (1 - h * h)) @ Wc[0])[-1]
                g_out = dq_du * 0.5 * (1 - u * u)
                g_h = g_out * Wa[1][0] * 0.5 * (1 - ha * ha)
                Wa[1] = Wa[1] - la * g_out * ha[None, :]
                Wa[0] = Wa[0] - la * np.outer(g_h, s)
                # adaptive RBF, eq (23) over the period that ended
                hr = np.exp(
                    -np.sum((d.centres - np.array([e_prev / d.e_scale, ed_prev / d.edot_scale])) ** 2, 1)
                    / (2 * d.width**2)
                )
                dr = (-(Wr @ hr) + d.k1 * e_prev + d.k2 * ed_prev) / d.g
                if not (d.freeze_when_saturated and abs(dr) > d.u_max):
                    Wr = Wr + tc * (-d.phi * (e_prev * d.pb0 + ed_prev * d.pb1) * hr - d.sigma * d.phi * Wr)
            ua = sign * scale * actor(s)[0]
            hr = np.exp(-np.sum((d.centres - np.array([e / d.e_scale, ed / d.edot_scale])) ** 2, 1) / (2 * d.width**2))
            ur = (-(Wr @ hr) + d.k1 * e + d.k2 * ed) / d.g
            cmd = ua if abs(ua) <= abs(ur) else ur
            prev = (s, e, ed)
        delta = (
            cmd if rudder.unlimited else actuator_step(delta, cmd, dt, rudder.max_angle_rad, rudder.max_rate_radps, 0.0)
        )
        x = Phi @ x + G[:, 0] * delta + G[:, 1:] @ w[k]
        out[k + 1] = x
    return out
