"""The compiled plant integrators: RK4 of the linear hull and of the nonlinear ones.

:func:`adpilot.plant.integrate.rk4_step` as loops over fixed-size arrays for the episode loop; the
nonlinear right-hand side calls the same compiled :func:`~adpilot.plant.ship.mmg.mmg_rates`,
:func:`~adpilot.plant.ship.abkowitz.abkowitz_rates` and
:func:`~adpilot.plant.ship.nonlinear.kinematics` as the readable code.
"""

from __future__ import annotations

import numpy as np

from .kernel_base import _abk_rates, _jit, _kinematics, _mmg_rates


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
