"""Benchmarks: each prints our time, a baseline measured in the same run, and the ratio.

Run with ``make bench`` (or ``python benchmarks/run.py``). Nothing here is a unit test: the
numbers depend on the machine; the ratios are what to compare across changes.

1. ``simulate`` (scalar ZOH loop) vs a straightforward NumPy loop (``x = Φ @ x + Γ δ`` per step)
   with the same PID and rudder — steps per second.
2. The actor warm start, batched (ours) vs one sample at a time through the same pure functions.
3. A time-optimal bound (LP + bisection) vs a single LP of the same size (the bisection's cost).
"""

from __future__ import annotations

import math
import time

import numpy as np

from adpilot.actuator import actuator_step, rudder_preset
from adpilot.control import make_controller
from adpilot.control.base import Observation, wrap_angle
from adpilot.control.networks import mlp_backward, mlp_forward, mlp_init
from adpilot.disturbance import DISTURBANCE_PRESETS
from adpilot.integrate import zoh_discretise
from adpilot.scenarios import SCENARIOS
from adpilot.ship import ShipModel
from adpilot.simulate import simulate


def best_of(f, n=3):
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def naive_simulate(ship, ctrl, scenario, rudder, dt):
    """The obvious implementation: NumPy matrices every step, the same controller and actuator."""
    Phi, G = zoh_discretise(ship.A, ship.B, dt)
    n = round(scenario.duration_s / dt)
    x = np.zeros(3)
    d = 0.0
    ref = scenario.setpoints[0][1]
    m = round(ctrl.context.control_period_s / dt)
    ctrl.reset(np.random.default_rng(0))
    cmd = 0.0
    out = np.empty((n + 1, 3))
    out[0] = x
    for k in range(n):
        if k % m == 0:
            e = wrap_angle(ref - x[2])
            cmd = ctrl.act(Observation(k * dt, x[2], x[1], x[0], ref, 0.0, e, -x[1]))
        d = actuator_step(d, cmd, dt, rudder.max_angle_rad, rudder.max_rate_radps, 0.0)
        x = Phi @ x + G * d
        out[k + 1] = x
    return out


def bench_simulate():
    ship, fast = ShipModel(), rudder_preset("fast")
    sc = SCENARIOS["turn-90-long"]
    dt = 0.01
    steps = round(sc.duration_s / dt)
    ours = best_of(
        lambda: simulate(
            make_controller("pid-fast", rudder=fast), sc, rudder=fast, disturbance=DISTURBANCE_PRESETS["none"], dt=dt
        )
    )
    base = best_of(lambda: naive_simulate(ship, make_controller("pid-fast", rudder=fast), sc, fast, dt))
    a = simulate(
        make_controller("pid-fast", rudder=fast), sc, rudder=fast, disturbance=DISTURBANCE_PRESETS["none"], dt=dt
    ).states
    b = naive_simulate(ship, make_controller("pid-fast", rudder=fast), sc, fast, dt)
    assert np.allclose(a, b, atol=1e-9), "the two implementations disagree"
    print(
        f"simulate: {steps / ours:,.0f} steps/s; naive NumPy loop {steps / base:,.0f} steps/s; "
        f"speed-up x{base / ours:.2f}"
    )


def bench_warm_start():
    rng = np.random.default_rng(0)
    p = mlp_init(rng, (2, 6, 1), bias=False, init_range=0.3)
    X = rng.uniform(-1, 1, (256, 2))
    Y = np.clip(X @ np.array([0.8, 0.5]), -0.9, 0.9)[:, None]

    def batched():
        u, acts = mlp_forward(p, X, "bipolar")
        mlp_backward(p, acts, u - Y, "bipolar")

    def one_by_one():
        for x, y in zip(X, Y, strict=True):
            u, acts = mlp_forward(p, x, "bipolar")
            mlp_backward(p, acts, u - y, "bipolar")

    ours = best_of(lambda: [batched() for _ in range(50)])
    base = best_of(lambda: [one_by_one() for _ in range(50)])
    print(
        f"warm-start gradient (256 samples): batched {ours / 50 * 1e3:.3f} ms; one by one "
        f"{base / 50 * 1e3:.3f} ms; speed-up x{base / ours:.1f}"
    )


def bench_bound():
    from adpilot.bound import _Problem, min_time_first_reach

    ship = ShipModel()
    a, r = math.radians(35), math.radians(7)
    t_all = best_of(lambda: min_time_first_reach(ship.A, ship.B, 0.0, math.radians(90), a, r), n=1)
    p = _Problem(ship.A, ship.B, np.zeros(3), math.radians(90), a, r, 0.25)
    t_one = best_of(lambda: p.solve(203, 0.25, "first-reach"), n=3)
    print(
        f"bound (first reach, fast rudder): {t_all:.2f} s; one LP of the final size {t_one:.3f} s; "
        f"bisection costs x{t_all / t_one:.1f} one LP"
    )


if __name__ == "__main__":
    bench_simulate()
    bench_warm_start()
    bench_bound()
