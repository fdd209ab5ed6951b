"""The experiments' rows: ``reproduce``, the Dask sweep, ``adpilot benchmark`` quick and full."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .common import row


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
