"""Benchmarks: one table, each row our time against a baseline measured in the same run, and the ratio.

Run with ``make bench`` (or ``python benchmarks/run.py [--fast]``). Nothing here is a unit test: the
numbers depend on the machine (and on what else runs on it); the ratios are what to compare.

Rows (the targets are reported, not asserted):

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
8. one MPC QP solve with the project's interior-point solver against its NumPy-form
   iteration (the solver before its allocation-free loops; target ≥ 2×), OSQP and Clarabel on
   the same QPs (captured from a 10° turn; each solver given the problem as it needs it), and
   ``adpilot benchmark --quick`` end to end (target ≤ 60 s; the full benchmark's ≤ 10 min is measured
   by ``make benchmark``, see the README);
9. one episode on the MMG tanker (``kvlcc2-mmg``): the compiled engine against the
   reference engine (target ≥ 100×), each checked to agree to 1e-9 first.
10. ``adpilot sil`` as fast as it can on the paper hull: ten minutes of ship time against
    ten minutes of real time (target ≥ 100× real time), and against the same run on the reference
    engine; ``adpilot autopilot``'s latency from a heading sentence in to the rudder order out
    (measured by the client, over loopback TCP, so both crossings count), p99 against a bare echo
    over the same loopback (target p99 ≤ 5 ms), quiet and under a 10 kHz flood of junk sentences.
11. training throughput in transitions (control periods) per second: the batched trainer
    of the ``learned`` policy (32 policies × 64 random hulls stepped together) against the
    reference-engine ADHDP trainer and against SB3 SAC on ``adpilot/RandomHulls-v0`` (the same
    task; if installed), and the shipped policy's whole training (``adpilot train-policy`` with its
    defaults; target ≤ 15 min; ``--fast``: 3 generations, extrapolated).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from rows.common import ROWS  # noqa: E402
from rows.engine import (  # noqa: E402
    bench_batch,
    bench_episode,
    bench_fresh_process,
    bench_memory,
    bench_mmg_episode,
    bench_sea,
)
from rows.experiments import bench_benchmark_full, bench_benchmark_quick, bench_dask, bench_reproduce  # noqa: E402
from rows.mpc import bench_mpc  # noqa: E402
from rows.training import bench_training  # noqa: E402
from rows.wire import bench_wire  # noqa: E402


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
