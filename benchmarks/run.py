"""Benchmarks: one table, each row our time against a baseline measured in the same run, and the ratio.

Run with ``make bench`` (or ``python benchmarks/run.py [--fast]``). Nothing here is a unit test: the
numbers depend on the machine (and on what else runs on it); the ratios are what to compare.

Rows (targets from issue 8, reported, not asserted):

1. one S2 (narrow-river) episode, the parallel method learning every 0.01 s: the compiled engine vs
   the naive per-step NumPy port of ``benchmarks/naive_parallel.py`` (target ≥ 250×); with and
   without the controller's reset (the warm start's Adam fit runs in every reset);
2. the same episode on the reference engine (the readable loop);
3. 1000 seeds × S2 with the default ``parallel``, batched on both cores (target ≤ 2 s), against the
   reference engine (timed on 20 seeds, scaled to 1000);
4. ``reproduce`` with 20 seeds, both modes (target ≤ 30 s), against the reference engine on 3 seeds
   (scaled to 20); the time-optimal bounds (LP, cached in bounds.json) are timed apart;
5. the first episode in a fresh process, numba cache cold and warm (target ≤ 1.5 s warm), against a
   fresh process on the reference engine;
6. peak memory (max RSS) of the 1000-seed batch against a process that only imports adpilot;
7. sweep throughput with 2 Dask workers against 1 (target ≥ 1.8×);
8. (issue 9) one MPC QP solve with the project's interior-point solver against its NumPy-form
   iteration (the solver before its allocation-free loops; target ≥ 2×), OSQP and Clarabel on
   the same QPs (captured from a 10° turn; each solver given the problem as it needs it), and
   ``adpilot benchmark --quick`` end to end (target ≤ 60 s; the full benchmark's ≤ 10 min is measured
   by ``make benchmark``, see the README);
9. (issue 17) one episode on the MMG tanker (``kvlcc2-mmg``): the compiled engine against the
   reference engine (target ≥ 100×), each checked to agree to 1e-9 first.
10. (issue 20) ``adpilot sil`` as fast as it can on the paper hull: ten minutes of ship time against
    ten minutes of real time (target ≥ 100× real time), and against the same run on the reference
    engine; ``adpilot autopilot``'s latency from a heading sentence in to the rudder order out
    (measured by the client, over loopback TCP, so both crossings count), p99 against a bare echo
    over the same loopback (target p99 ≤ 5 ms), quiet and under a 10 kHz flood of junk sentences.
11. (issue 19) training throughput in transitions (control periods) per second: the batched trainer
    of the ``learned`` policy (32 policies × 64 random hulls stepped together) against the
    reference-engine ADHDP trainer and against SB3 SAC on ``adpilot/RandomHulls-v0`` (the same
    task; if installed), and the shipped policy's whole training (``adpilot train-policy`` with its
    defaults; target ≤ 15 min; ``--fast``: 3 generations, extrapolated).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from adpilot.sim import RunSpec, run, run_batch  # noqa: E402
from adpilot.sim.engine import simulate_compiled  # noqa: E402
from adpilot.sim.plant import spawn_generators  # noqa: E402
from naive_parallel import naive_parallel_episode  # noqa: E402

ROWS: list[tuple[str, str, str, float, str, str]] = []


def row(name: str, ours_s: float, base_s: float, baseline: str, target: str = "", met: bool | None = None) -> None:
    ratio = base_s / ours_s
    ROWS.append(
        (name, _t(ours_s), f"{_t(base_s)} ({baseline})", ratio, target, "" if met is None else ("yes" if met else "NO"))
    )
    print(f"  {name}: {_t(ours_s)} vs {_t(base_s)} → {ratio:,.1f}×", file=sys.stderr, flush=True)


def _t(s: float) -> str:
    return f"{s * 1e3:.1f} ms" if s < 1 else f"{s:.2f} s"


def best_of(f, n: int = 3) -> float:
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def _py(code: str, env: dict | None = None) -> tuple[float, dict]:
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ, **(env or {})})
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(p.stderr)
    return dt, json.loads(p.stdout.strip().splitlines()[-1]) if p.stdout.strip() else {}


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
    """(issue 17) One MMG episode: the benchmark's cell ``kvlcc2-mmg/river-stbd`` (0 → 90 → 0 → 90° in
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
    """(issue 18) Runs in a sea state: ten minutes of course keeping in ``ss5`` with the wave observer,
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


def bench_reproduce(seeds: int) -> None:
    from adpilot.experiments.reproduce import reproduce

    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        reproduce(Path(d) / "c", seeds=seeds, quiet=True, workers=2)
        t_all = time.perf_counter() - t0
        t0 = time.perf_counter()
        reproduce(Path(d) / "c", seeds=seeds, quiet=True, workers=2)  # everything stored: tables and figures
        t_report = time.perf_counter() - t0
        bounds = Path(d) / "c" / "bounds.json"
        os.replace(bounds, Path(d) / "bounds.json")
        t0 = time.perf_counter()
        reproduce(Path(d) / "c", seeds=seeds, quiet=True, workers=2)
        t_bounds = time.perf_counter() - t0 - t_report
        t0 = time.perf_counter()
        reproduce(Path(d) / "p", seeds=3, quiet=True, workers=2, engine="python")
        t_py = (time.perf_counter() - t0 - t_bounds) * seeds / 3 + t_bounds
    row(
        f"reproduce, {seeds} seeds, both modes, 2 workers (bounds {t_bounds:.1f} s of it)",
        t_all,
        t_py,
        "reference engine, 3 seeds scaled",
        "≤ 30 s",
        t_all <= 30.0,
    )
    row("  reproduce again (all stored: tables + figures only)", t_report, t_all, "first reproduce")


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


def bench_dask(n_runs: int) -> None:
    try:
        import distributed  # noqa: F401
    except ImportError:
        print("  (dask not installed: sweep row skipped)", file=sys.stderr)
        return
    from adpilot.experiments.sweep import plan_from_mapping, run_sweep

    plan = plan_from_mapping(
        {"sweep": {"seeds": n_runs}, "base": {"controller": "parallel", "scenario": "narrow-river"}, "grid": {}}
    )
    rates = {}
    for w in (1, 2):
        stamps: list[float] = []

        def stamp(_: int, stamps: list[float] = stamps) -> None:
            stamps.append(time.perf_counter())

        with tempfile.TemporaryDirectory() as d:
            run_sweep(plan, d, workers=w, dask="local", quiet=True, on_stored=stamp)
        k = len(stamps) // 5  # throughput once the cluster runs (the first results include worker start-up)
        rates[w] = (stamps[-1] - stamps[k]) / (len(stamps) - 1 - k)
    row(
        f"sweep throughput, 2 Dask workers ({1 / rates[2]:.0f} runs/s)",
        rates[2],
        rates[1],
        "1 Dask worker",
        "≥ 1.8×",
        rates[1] / rates[2] >= 1.8,
    )


def bench_mpc() -> None:
    import adpilot.control.qp as qpmod

    captured = []
    orig = qpmod.solve_qp

    def capture(*a, **k):
        captured.append((a, k))
        return orig(*a, **k)

    qpmod.solve_qp = capture
    try:
        scen = {"name": "t", "duration_s": 60.0, "setpoint": [{"t_s": 0.0, "heading_deg": 10.0}]}
        run(RunSpec.create("mpc", scenario=scen, rudder="fast", dt_s=0.05, seed=0), "python")
    finally:
        qpmod.solve_qp = orig
    probs = captured[::4]

    def ours():
        for a, k in probs:
            orig(*a, **k)

    t_ours = best_of(ours) / len(probs)

    def numpy_form():  # the solver before the allocation-free loops: the NumPy iteration, compiled
        for a, k in probs:
            orig(*a, **{**k, "method": "numpy"})

    if qpmod.COMPILED:
        t_np = best_of(numpy_form) / len(probs)
        row("one MPC QP solve (33 moves), interior point", t_ours, t_np, "the NumPy-form iteration", "≥ 2×",
            t_np / t_ours >= 2.0)  # fmt: skip
    from scipy import sparse

    def stacked(a):
        H, q, G, h, lb, ub, clo, chi = a
        n = len(q)
        D = (np.eye(n) - np.eye(n, k=-1))[: len(clo)]
        return H, q, np.vstack([G, np.eye(n), -np.eye(n), D, -D]), np.concatenate([h, ub, -lb, chi, -clo])

    try:
        import osqp

        def run_osqp():
            for a, _ in probs:
                H, q, A, b = stacked(a)
                s = osqp.OSQP()
                s.setup(
                    P=sparse.csc_matrix(np.triu(H)),
                    q=q,
                    A=sparse.csc_matrix(A),
                    l=np.full(len(b), -np.inf),
                    u=b,
                    verbose=False,
                    eps_abs=1e-6,
                    eps_rel=1e-6,
                    max_iter=4000,
                )
                s.solve()

        row("one MPC QP solve (33 moves), interior point", t_ours, best_of(run_osqp, 1) / len(probs), "OSQP, cold")
    except ImportError:
        print("  (osqp not installed: row skipped)", file=sys.stderr)
    try:
        import clarabel

        def run_clarabel():
            st = clarabel.DefaultSettings()
            st.verbose = False
            for a, _ in probs:
                H, q, A, b = stacked(a)
                clarabel.DefaultSolver(
                    sparse.csc_matrix(np.triu(H)), q, sparse.csc_matrix(A), b, [clarabel.NonnegativeConeT(len(b))], st
                ).solve()

        row("one MPC QP solve (33 moves), interior point", t_ours, best_of(run_clarabel, 1) / len(probs), "Clarabel")
    except ImportError:
        print("  (clarabel not installed: row skipped)", file=sys.stderr)


def bench_benchmark_quick() -> float:
    times = {}
    for engine in ("compiled", "python"):
        with tempfile.TemporaryDirectory() as d:
            cmd = [sys.executable, "-m", "adpilot", "benchmark", "--out", d, "--quick", "--quiet", "--workers", "2"]
            t0 = time.perf_counter()
            subprocess.run([*cmd, "--engine", engine], check=True, capture_output=True)
            times[engine] = time.perf_counter() - t0
    row(
        "`adpilot benchmark --quick` (3 ships × 3 manoeuvres × 7 controllers × 2 seeds: 126 runs)",
        times["compiled"],
        times["python"],
        "--engine python",
        "≤ 60 s",
        times["compiled"] <= 60,
    )
    return times["compiled"]


def bench_benchmark_full(quick_s: float) -> None:
    """The full benchmark from scratch (15 ships × 8 manoeuvres and the sea axis, 7 controllers, 5 seeds)."""
    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-m", "adpilot", "benchmark", "--out", d, "--quiet", "--workers", "2"]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        full = time.perf_counter() - t0
    name = "`adpilot benchmark` from scratch (140 cells incl. the sea axis, 51 bounds, 45 tunes)"
    row(name, full, quick_s, "the quick one", "≤ 10 min", full <= 600)


def _latencies(port: int, n: int, flood_hz: float) -> list[float]:
    """Client-side HDT → ROR round trips [s] to an autopilot on ``port`` (``flood_hz`` junk lines/s beside)."""
    import math
    import socket
    import threading

    from adpilot.wire import nmea

    src = socket.create_connection(("127.0.0.1", port))
    src.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    stop = threading.Event()
    flooder = None
    if flood_hz:
        junk = socket.create_connection(("127.0.0.1", port))
        good = nmea.sentence("II", "XDR", ["C", "19.5", "C", "ENV"])
        line = (good[:-2] + f"{int(good[-2:], 16) ^ 0x55:02X}\r\n").encode()

        def flood() -> None:
            t0, i = time.monotonic(), 0
            while not stop.is_set():
                i += 10
                junk.sendall(line * 10)
                lag = t0 + i / flood_hz - time.monotonic()
                if lag > 0:
                    time.sleep(lag)

        flooder = threading.Thread(target=flood, daemon=True)
        flooder.start()
    out = []
    buf = b""
    hdt = (nmea.hdt("HE", math.radians(40.0)) + "\r\n").encode()
    for _ in range(n):
        t0 = time.perf_counter()
        src.sendall(hdt)
        while b"ROR" not in buf:
            buf += src.recv(4096)
        out.append(time.perf_counter() - t0)
        buf = b""
        time.sleep(0.005)
    stop.set()
    if flooder is not None:
        flooder.join(2)
    src.close()
    return out


def _echo_latencies(n: int) -> list[float]:
    """The same round trip to a bare Python echo over loopback TCP (the transport's own share)."""
    import socket
    import threading

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)

    def echo() -> None:
        c, _ = srv.accept()
        c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        while data := c.recv(4096):
            c.sendall(data)

    threading.Thread(target=echo, daemon=True).start()
    s = socket.create_connection(srv.getsockname())
    s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        s.sendall(b"$HEHDT,40.00,T*1C\r\n")
        s.recv(4096)
        out.append(time.perf_counter() - t0)
        time.sleep(0.005)
    s.close()
    return out


def bench_wire(n: int) -> None:
    """(issue 20) The sil as fast as it can, and the autopilot's heading-to-order latency."""
    from adpilot.wire.loopback import start, wait_port

    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "adpilot", "sil", "--speed", "max", "--duration", "600", "--heading-deg", "30",
             "--nmea", "tcp-listen://127.0.0.1:0", "--out", d, "--quiet"],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        wall = time.perf_counter() - t0
        meta = json.loads((Path(d) / "sil.json").read_text())
    loop_s = meta["wall_s"]
    row("`adpilot sil` as fast as it can, paper hull, `pid-nomoto`, 600 s of ship time (the loop)", loop_s, 600.0,
        "real time", "≥ 100× real time", 600.0 / loop_s >= 100)  # fmt: skip
    row("  the same, the whole command (start-up, writing the results)", wall, 600.0, "real time")
    sc = {"name": "s30", "duration_s": 600.0, "setpoint": [{"t_s": 0.0, "heading_deg": 30.0}]}
    spec = RunSpec.from_dict({"controller": "pid-nomoto", "scenario": sc, "rudder": "fast", "disturbance": "none",
                              "simulation": {"time_scale": "ship"}})  # fmt: skip
    t_ref = best_of(lambda: run(spec, "python"), 2)
    row("  the sil's loop against the same run on the reference engine", loop_s, t_ref, "reference engine")
    proc = start(["autopilot", "--nmea", "tcp-listen://127.0.0.1:0", "--engage", "--heading-deg", "10",
                  "--clock", "heading", "--quiet"])  # fmt: skip
    try:
        port = wait_port(proc)
        _latencies(port, 50, 0)  # warm-up
        echo = np.array(_echo_latencies(n))
        for flood in (0, 10_000):
            lat = np.array(_latencies(port, n, flood))
            p99, e99 = float(np.percentile(lat, 99)), float(np.percentile(echo, 99))
            what = "quiet machine" if not flood else "quiet machine, a 10 kHz junk flood on another link"
            row(f"`adpilot autopilot` HDT in → ROR out, p99 of {n} (p50 {np.median(lat) * 1e3:.2f} ms), {what}", p99,
                e99, "bare echo over loopback, p99", "p99 ≤ 5 ms", p99 <= 5e-3)  # fmt: skip
        # the same with two CPU-bound processes per core beside it (load ≈ 2 per core: a busy machine,
        # the figure a user on a loaded computer sees; the echo is measured under the same load)
        n_burn = 2 * (os.cpu_count() or 1)
        burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n_burn)]
        try:
            time.sleep(0.5)
            echo_l = np.array(_echo_latencies(n))
            lat = np.array(_latencies(port, n, 0))
        finally:
            for b in burners:
                b.kill()
                b.wait()
        p99, e99 = float(np.percentile(lat, 99)), float(np.percentile(echo_l, 99))
        row(f"  the same beside {n_burn} CPU-bound processes on {os.cpu_count()} cores (p50 "
            f"{np.median(lat) * 1e3:.2f} ms)", p99, e99, "bare echo under the same load, p99",
            "p99 ≤ 5 ms", p99 <= 5e-3)  # fmt: skip
    finally:
        proc.terminate()
        proc.wait(30)


def bench_training(fast: bool) -> None:
    """(issue 19) Training throughput: the batched trainer against the reference-engine trainer and SB3 SAC."""
    from adpilot.control.learned import START
    from adpilot.experiments.policy_search import SearchConfig, train_policy
    from adpilot.sim.batched import HullDistribution, rollout, sample_batch

    batch = sample_batch(np.random.SeedSequence(7), 64, HullDistribution(), 2, 10.0)
    params = np.tile(np.array(START), (32, 1))
    t0 = time.perf_counter()
    out = rollout(params, batch)
    t_b = time.perf_counter() - t0
    tps = out["transitions"] / t_b
    # the reference-engine trainer (issue 10): ADHDP from random weights on the fleet curriculum,
    # 2 legs × 150 s at 0.5 s = 600 transitions per episode
    eps = 2 if fast else 4
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "adpilot", "train", "--controller", "adhdp-rl", "--rudder", "fast",
                        "--curriculum", "--episodes", str(eps), "--dt", "0.05", "--out", f"{d}/rl.npz", "--quiet"],
                       check=True, capture_output=True, text=True)  # fmt: skip
        t_ref = time.perf_counter() - t0
    ref_tps = eps * 600 / t_ref
    # the rows' times are per million transitions (control periods)
    row(f"training, per 10⁶ transitions: the batched trainer, 32 policies × 64 random hulls ({tps:,.0f}/s)",
        1e6 / tps, 1e6 / ref_tps, f"the reference-engine ADHDP trainer, {ref_tps:,.0f}/s")  # fmt: skip
    try:
        from stable_baselines3 import SAC

        from adpilot.envs.random_hulls import RandomHullsEnv

        env = RandomHullsEnv()  # the same task: random hulls of the training distribution
        model = SAC("MlpPolicy", env, gamma=0.99, train_freq=4, learning_starts=200, seed=0, verbose=0)
        n = 1000 if fast else 3000
        t0 = time.perf_counter()
        model.learn(total_timesteps=n)
        sac_tps = n / (time.perf_counter() - t0)
        row("  the same, against SB3 SAC (train_freq 4) on adpilot/RandomHulls-v0, the same hulls",
            1e6 / tps, 1e6 / sac_tps, f"SB3 SAC, {sac_tps:,.0f}/s")  # fmt: skip
    except ImportError:
        print("  (SB3 SAC not installed: pip install -e '.[sb3]' for its row)", file=sys.stderr)
    gens = 3 if fast else SearchConfig().generations
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        train_policy(f"{d}/p.json", SearchConfig(generations=gens))
        wall = time.perf_counter() - t0
    if fast:
        full = wall / gens * SearchConfig().generations
        row(f"  the shipped policy's whole training, extrapolated from {gens} generations", full, 900.0, "15 min",
            "≤ 15 min", full <= 900)  # fmt: skip
    else:
        row("  the shipped policy's whole training (`adpilot train-policy`, defaults)", wall, 900.0, "15 min",
            "≤ 15 min", wall <= 900)  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fast", action="store_true", help="smaller sizes (a smoke run of the benchmarks)")
    ap.add_argument("--full-benchmark", action="store_true", help="also time the full adpilot benchmark (~9 min)")
    families = ("episode", "mmg", "sea", "wire", "training", "batch", "process", "memory", "dask", "reproduce",
                "mpc", "benchmark")  # fmt: skip
    ap.add_argument("--only", help=f"comma-separated row families to run (default all): {','.join(families)}")
    a = ap.parse_args()
    only = set(families) if a.only is None else {x.strip() for x in a.only.split(",")}
    if not only <= set(families):
        ap.exit(2, f"--only = {a.only!r}: unknown family {sorted(only - set(families))}; allowed: {list(families)}\n")
    print(f"adpilot benchmarks on {os.cpu_count()} core(s); this takes a few minutes", file=sys.stderr)
    runs = {
        "episode": bench_episode,
        "mmg": bench_mmg_episode,
        "sea": bench_sea,
        "wire": lambda: bench_wire(300 if a.fast else 2000),
        "training": lambda: bench_training(a.fast),
        "batch": lambda: bench_batch(100 if a.fast else 1000),
        "process": bench_fresh_process,
        "memory": lambda: bench_memory(100 if a.fast else 1000),
        "dask": lambda: bench_dask(60 if a.fast else 300),
        "reproduce": lambda: bench_reproduce(3 if a.fast else 20),
        "mpc": bench_mpc,
    }
    for name in families[:-1]:
        if name in only:
            runs[name]()
    if "benchmark" in only:
        quick_s = bench_benchmark_quick()
        if a.full_benchmark:
            bench_benchmark_full(quick_s)
    w = max(len(r[0]) for r in ROWS)
    print(f"\n| {'benchmark':{w}s} | ours | baseline | ratio | target | met |")
    print(f"|{'-' * (w + 2)}|---|---|---|---|---|")
    for name, ours, base, ratio, target, met in ROWS:
        print(f"| {name:{w}s} | {ours} | {base} | {ratio:,.1f}× | {target} | {met} |")


if __name__ == "__main__":
    main()
