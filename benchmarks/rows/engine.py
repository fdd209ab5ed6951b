"""The engine's rows: one episode (compiled, reference, naive), the MMG hull, the sea, the batch of 1000
seeds, a fresh process, peak memory."""

from __future__ import annotations

import sys
import tempfile
import time

import numpy as np

from adpilot.sim import RunSpec, run, run_batch
from adpilot.sim.engine import simulate_compiled
from adpilot.sim.plant import spawn_generators
from naive_parallel import naive_parallel_episode

from .common import ROWS, _py, best_of, row


def bench_episode() -> None:
    spec = RunSpec.create("parallel", scenario="narrow-river", **{"controller.control_period_s": 0.01})
    run(spec)  # compile / load the cache
    plant = spec.plant()
    # the naive port, from the same weights and noise
    ctrl = spec.build_controller()
    rng_noise, rng_ctrl = spawn_generators(spec.seed, 2)
    ctrl.reset(rng_ctrl)
    n = round(spec.scenario.duration_s / spec.dt_s)
    w = spec.disturbance.sample(rng_noise, n, spec.dt_s)
    ref = run(spec, "compiled")
    states = naive_parallel_episode(ctrl, spec.scenario, plant, spec.rudder, spec.dt_s, w)
    # learning every 0.01 s amplifies one-ulp differences (NumPy's tanh and BLAS sums against the C
    # library's and ordered sums) after ~6 s; before that the port and adpilot must agree
    k5 = round(5.0 / spec.dt_s)
    err = float(np.max(np.abs(states[:k5, 2] - ref.heading[:k5])))
    assert err < 1e-8, f"the naive port disagrees with adpilot ({err:.3g} rad in the first 5 s)"
    t_naive = best_of(lambda: naive_parallel_episode(ctrl, spec.scenario, plant, spec.rudder, spec.dt_s, w), 2)
    t_full = best_of(lambda: run(spec, "compiled"), 5)
    c2 = spec.build_controller()
    c2.reset(np.random.default_rng(0))
    c2.reset_on_simulate = False

    def kernel_only():
        simulate_compiled(c2, spec.scenario, ship=plant, rudder=spec.rudder, dt=spec.dt_s, reset_controller=False)

    t_kernel = best_of(kernel_only, 5)
    t_ref = best_of(lambda: run(spec, "python"), 2)
    row(
        "S2 episode, parallel learning every 0.01 s (with reset + warm start)",
        t_full,
        t_naive,
        "naive NumPy port",
        "≥ 250×",
        t_naive / t_full >= 250,
    )
    row(
        "  the same, episode only (no reset)",
        t_kernel,
        t_naive,
        "naive NumPy port",
        "≥ 250×",
        t_naive / t_kernel >= 250,
    )
    row("  the same on the reference engine", t_full, t_ref, "reference engine")
    print(
        f"  ({n / t_kernel:,.0f} steps/s compiled, {n / t_naive:,.0f} naive; "
        f"max |Δψ| over the first 5 s {err:.1e} rad)",
        file=sys.stderr,
    )


def bench_mmg_episode() -> None:
    """One MMG episode: the benchmark's cell ``kvlcc2-mmg/river-stbd`` (0 → 90 → 0 → 90° in
    the tanker's time, 1200 s at 0.1 s) with ``pid-nomoto`` and the learning ``parallel``: the compiled
    engine against the reference engine (target ≥ 100×)."""
    from adpilot.experiments.cells import BenchCell

    for preset in ("pid-nomoto", "parallel"):
        spec = BenchCell("kvlcc2-mmg", "river-stbd").spec(preset, seed=0)
        a = run(spec, "compiled")  # compile / load the cache
        b = run(spec, "python")
        err = float(np.max(np.abs(a.states - b.states)))
        assert err <= 1e-9 * float(np.max(np.abs(b.states))), f"the engines disagree on the MMG hull ({err:.3g})"
        t_c = best_of(lambda s=spec: run(s, "compiled"), 5)
        t_p = best_of(lambda s=spec: run(s, "python"), 2)
        n = a.t.size - 1
        row(f"MMG episode (kvlcc2-mmg/river-stbd, {n} RK4 steps), `{preset}`", t_c, t_p, "reference engine",
            "≥ 100×", t_p / t_c >= 100)  # fmt: skip
        print(f"  ({n / t_c:,.0f} steps/s compiled, {n / t_p:,.0f} reference)", file=sys.stderr)
        if preset == "parallel":  # the episode alone: the reset's warm start (an Adam fit) excluded on both
            plant = spec.plant()
            kw = dict(ship=plant, rudder=spec.rudder, disturbance=spec.disturbance, dt=spec.dt_s,
                      integrator=spec.integrator, reset_controller=False)  # fmt: skip
            c1, c2 = spec.build_controller(), spec.build_controller()
            c1.reset(np.random.default_rng(0))
            c2.reset(np.random.default_rng(0))
            t_c2 = best_of(lambda c=c1, s=spec, k=kw: simulate_compiled(c, s.scenario, **k), 5)
            from adpilot.sim.reference import simulate as simulate_ref

            t_p2 = best_of(lambda c=c2, s=spec, k=kw: simulate_ref(c, s.scenario, **k), 2)
            row("  the same, episode only (no reset)", t_c2, t_p2, "reference engine", "≥ 100×", t_p2 / t_c2 >= 100)


def bench_sea() -> None:
    """Runs in a sea state: ten minutes of course keeping in ``ss5`` with the wave observer,
    compiled against the reference engine; and a Python controller (MPC) whose periods the kernel's
    inner loop steps, against the same run on the reference engine (the MMG tanker, where the Python
    RK4 is half of an MPC run)."""
    from adpilot.experiments.cells import BenchCell, bench_ship, sea_cells

    cells = {c.name: c for c in sea_cells(ships=[bench_ship("paper"), bench_ship("kvlcc2-mmg")])}
    for name, preset in (("paper/keep@ss5", "pid-tuned"), ("kvlcc2-mmg/keep@ss5", "parallel")):
        spec = cells[name].spec(preset, seed=0)
        a = run(spec, "compiled")
        b = run(spec, "python")
        assert np.max(np.abs(a.states - b.states)) <= 1e-9 * float(np.max(np.abs(b.states))), "engines disagree"
        t_c = best_of(lambda s=spec: run(s, "compiled"), 5)
        t_p = best_of(lambda s=spec: run(s, "python"), 2)
        row(f"course keeping in ss5 ({name}, {a.t.size - 1} steps, observer), `{preset}`", t_c, t_p,
            "reference engine")  # fmt: skip
    for name in ("kvlcc2-mmg/river-stbd", "paper/river-stbd"):
        ship, man = name.split("/")
        spec = BenchCell(ship, man, bench_ship(ship)).spec("mpc", seed=0)
        t_c = best_of(lambda s=spec: run(s, "compiled"), 3)
        t_p = best_of(lambda s=spec: run(s, "python"), 2)
        row(f"`mpc` on {name}, its plant stepped by the kernel", t_c, t_p, "reference engine")


def bench_batch(n_runs: int) -> None:
    from adpilot.metrics import leg_metrics

    base = RunSpec.create("parallel", scenario="narrow-river")
    specs = [base.with_seed(s) for s in range(n_runs)]
    run_batch(specs[:4], threads=2)
    t0 = time.perf_counter()
    run_batch(specs, threads=2, map_result=leg_metrics)  # keep the metrics, as a study does
    t = time.perf_counter() - t0
    k = 20
    t0 = time.perf_counter()
    for s in specs[:k]:
        run(s, "python")
    t_ref = (time.perf_counter() - t0) * n_runs / k
    row(
        f"{n_runs} seeds × S2, default parallel, 2 threads (metrics kept)",
        t,
        t_ref,
        f"reference engine, {k} runs × {n_runs // k}",
        "≤ 2 s" if n_runs == 1000 else "",
        t <= 2.0 if n_runs == 1000 else None,
    )


def bench_fresh_process() -> None:
    code = (
        "import time, json; t0 = time.perf_counter()\n"
        "from adpilot.sim import RunSpec, run\n"
        "run(RunSpec.create('parallel', scenario='narrow-river'), '{engine}')\n"
        "print(json.dumps({{'t': time.perf_counter() - t0}}))"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = {"NUMBA_CACHE_DIR": cache}
        cold, _ = _py(code.format(engine="compiled"), env)
        warm, _ = _py(code.format(engine="compiled"), env)
    ref, _ = _py(code.format(engine="python"))
    row("first S2 episode in a fresh process, numba cache cold", cold, ref, "fresh process, reference engine")
    row(
        "first S2 episode in a fresh process, numba cache warm",
        warm,
        ref,
        "fresh process, reference engine",
        "≤ 1.5 s",
        warm <= 1.5,
    )


def bench_memory(n_runs: int) -> None:
    code = (
        "import json, re\n"
        "from adpilot.sim import RunSpec, run_batch\n"
        "from adpilot.metrics import leg_metrics\n"
        "{body}\n"
        "hwm = re.search(r'VmHWM:\\s+(\\d+)', open('/proc/self/status').read()).group(1)\n"
        "print(json.dumps({{'rss': int(hwm)}}))"
    )
    body = (
        "b = RunSpec.create('parallel', scenario='narrow-river'); "
        f"r = run_batch([b.with_seed(s) for s in range({n_runs})], threads=2, map_result=leg_metrics)"
    )
    _, a = _py(code.format(body=body))
    _, b = _py(code.format(body="pass"))
    ROWS.append(
        (
            f"peak memory (VmHWM), {n_runs} × S2, metrics kept",
            f"{a['rss'] / 1024:.0f} MB",
            f"{b['rss'] / 1024:.0f} MB (import only)",
            a["rss"] / b["rss"],
            "",
            "",
        )
    )
    print(f"  memory: {a['rss'] / 1024:.0f} MB vs {b['rss'] / 1024:.0f} MB", file=sys.stderr)
