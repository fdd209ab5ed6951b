"""Sweeps: the cartesian product of parameter lists × seeds, run on a pool or Dask, stored in SQLite.

A sweep file (TOML)::

    [sweep]
    seeds = 20                      # or a list of integers
    name = "speed-study"            # optional
    settling_band = 0.02            # optional: the metrics' settling band
    traces = false                  # optional: also store each run's trace (for figures)
    [base]                          # any RunSpec field; tables merge onto the defaults
    controller = "parallel"
    scenario = "narrow-river"
    rudder = "unlimited"
    [grid]                          # the cartesian product of these lists (dotted RunSpec keys)
    "ship.speed_mps" = [4.5, 9.0, 13.5]
    "controller.adaptive.phi" = [5e-6, 1e-5]

:func:`load_sweep` validates the whole file and every grid point up front (a bad key or value is a
one-line error naming it). :func:`run_sweep` runs what is not yet in ``DIR/runs.sqlite`` (so
rerunning after a kill resumes, and no run is stored twice) serially, on a local process pool, or
on Dask; the parent process alone writes to the store, one transaction per run. A run that fails
or diverges is stored with its reason and never stops the sweep. :func:`summarise` writes
``summary.csv`` (median, p10, p90 per grid point, leg and metric) and one figure per swept
parameter.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..errors import ConfigError, RunAbortedError, short_repr
from ..io import json_clean
from ..metrics import LEG_METRIC_NAMES, leg_metrics
from ..sim.plant import MAX_SEED, SEA_VALIDITY, has_event, is_limit_cycle, is_lost
from ..sim.spec import SPEC_KEYS, RunSpec, apply_overrides
from .store import RunStore, trace_to_bytes

__all__ = ["MAX_SWEEP_RUNS", "SweepPlan", "SweepPoint", "execute_runs", "load_sweep", "run_sweep", "summarise"]

#: Most runs (grid points × seeds) one sweep may have.
MAX_SWEEP_RUNS = 1_000_000
_SWEEP_KEYS = ("seeds", "name", "settling_band", "traces")
_MERGED = ("ship", "rudder", "disturbance", "simulation")


@dataclass(frozen=True)
class SweepPoint:
    """One grid point: its index, the swept values (dotted key → value) and its spec (seed 0).

    ``trace_stride`` > 0 stores each run's trace, every ``trace_stride``-th sample (0: metrics only);
    ``seeds`` replaces the plan's seeds for this point (None: the plan's).
    """

    index: int
    params: dict[str, Any]
    spec: RunSpec
    trace_stride: int = 0
    seeds: tuple[int, ...] | None = None


@dataclass(frozen=True)
class SweepPlan:
    """A validated sweep: grid points × seeds."""

    name: str
    seeds: tuple[int, ...]
    points: tuple[SweepPoint, ...]
    grid_keys: tuple[str, ...]
    settling_band: float = 0.02
    traces: bool = False

    @property
    def n_runs(self) -> int:
        """Σ over the grid points of their seeds."""
        return sum(len(p.seeds if p.seeds is not None else self.seeds) for p in self.points)

    def runs(self) -> Iterator[tuple[SweepPoint, RunSpec]]:
        """Every (point, spec with its seed), point-major."""
        for p in self.points:
            for s in p.seeds if p.seeds is not None else self.seeds:
                yield p, p.spec.with_seed(s)


def _flatten(prefix: str, table: Any, out: dict[str, Any]) -> None:
    if isinstance(table, dict):
        for k, v in table.items():
            _flatten(f"{prefix}.{k}", v, out)
    else:
        out[prefix] = table


def _base_mapping(base: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """(base mapping, overrides): tables of ship/rudder/disturbance/simulation merge onto the defaults."""
    if not isinstance(base, dict):
        raise ConfigError("base", short_repr(base), "must be a table of run fields")
    data: dict[str, Any] = {}
    overrides: dict[str, Any] = {}
    for k, v in base.items():
        if k not in SPEC_KEYS:
            raise ConfigError(f"base.{k}", short_repr(v), f"unknown run field; allowed: {list(SPEC_KEYS)}")
        if k in _MERGED and isinstance(v, dict):
            _flatten(k, v, overrides)
        elif k == "controller" and isinstance(v, dict) and "type" not in v and "saved" not in v:
            raise ConfigError(
                "base.controller", short_repr(v), "a controller table needs a type (or give a preset name)"
            )
        else:
            data[k] = v
    return data, overrides


def _seeds(v: Any) -> tuple[int, ...]:
    if isinstance(v, bool):
        raise ConfigError("sweep.seeds", v, "must be a number of seeds or a list of seeds")
    if isinstance(v, int):
        if not 1 <= v <= 100_000:
            raise ConfigError("sweep.seeds", v, "must be in [1, 100000] (or a list of seeds)")
        return tuple(range(v))
    if isinstance(v, list) and v:
        for i, s in enumerate(v):
            if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= MAX_SEED:
                raise ConfigError(f"sweep.seeds[{i}]", short_repr(s), "must be an integer in [0, 2**63 - 1]")
        if len(set(v)) != len(v):
            raise ConfigError("sweep.seeds", short_repr(v), "must not repeat a seed")
        return tuple(int(s) for s in v)
    raise ConfigError("sweep.seeds", short_repr(v), "must be a number of seeds in [1, 100000] or a non-empty list")


def plan_from_mapping(data: Any, where: str = "sweep file") -> SweepPlan:
    """Validate a sweep mapping (see module docstring) and every grid point."""
    if not isinstance(data, dict):
        raise ConfigError(where, short_repr(data), "must be a table with [sweep], [base] and [grid]")
    for k in data:
        if k not in ("sweep", "base", "grid"):
            raise ConfigError(k, short_repr(data[k]), "unknown table; allowed: [sweep], [base], [grid]")
    sw = data.get("sweep", {})
    if not isinstance(sw, dict):
        raise ConfigError("sweep", short_repr(sw), "must be a table")
    for k in sw:
        if k not in _SWEEP_KEYS:
            raise ConfigError(f"sweep.{k}", short_repr(sw[k]), f"unknown key; allowed: {list(_SWEEP_KEYS)}")
    if "seeds" not in sw:
        raise ConfigError("sweep.seeds", None, "missing: how many seeds (or which) each grid point runs")
    seeds = _seeds(sw["seeds"])
    name = sw.get("name", "sweep")
    if not isinstance(name, str) or not name.strip() or len(name) > 200:
        raise ConfigError("sweep.name", short_repr(name), "must be a non-empty string of at most 200 characters")
    band = sw.get("settling_band", 0.02)
    if isinstance(band, bool) or not isinstance(band, (int, float)) or not 0 < band < 1:
        raise ConfigError("sweep.settling_band", short_repr(band), "must be a number in (0, 1)")
    traces = sw.get("traces", False)
    if not isinstance(traces, bool):
        raise ConfigError("sweep.traces", short_repr(traces), "must be true or false")
    if "base" not in data:
        raise ConfigError("base", None, "missing: the [base] table with at least a controller")
    base, base_over = _base_mapping(data["base"])
    grid = data.get("grid", {})
    if not isinstance(grid, dict):
        raise ConfigError("grid", short_repr(grid), "must be a table of dotted keys = lists of values")
    keys = tuple(grid)
    for k, v in grid.items():
        if isinstance(v, dict):
            raise ConfigError(
                f"grid.{k}", short_repr(v), 'write the key dotted and quoted, e.g. "ship.speed_mps" = [...]'
            )
        if not isinstance(v, list) or not v:
            raise ConfigError(f"grid.{k}", short_repr(v), "must be a non-empty list of values")
        if k.split(".")[0] not in SPEC_KEYS:
            raise ConfigError(
                f"grid.{k}", short_repr(v), f"unknown run field {k.split('.')[0]!r}; allowed: {list(SPEC_KEYS)}"
            )
        if k == "seed" or k.startswith("seed."):
            raise ConfigError(f"grid.{k}", short_repr(v), "seeds are set by [sweep] seeds, not swept")
    n_points = math.prod(len(grid[k]) for k in keys) if keys else 1
    if n_points * len(seeds) > MAX_SWEEP_RUNS:
        raise ConfigError("grid", f"{n_points} points × {len(seeds)} seeds", f"at most {MAX_SWEEP_RUNS} runs per sweep")
    if "controller" not in base:
        if "controller" not in grid:
            raise ConfigError("base.controller", None, "missing: the sweep needs a controller in [base] or [grid]")
        base["controller"] = grid["controller"][0]  # each point sets its own
    resolved = apply_overrides(base, base_over)
    points = []
    for i, combo in enumerate(itertools.product(*(grid[k] for k in keys))):
        params = dict(zip(keys, combo, strict=True))
        try:
            spec = RunSpec.from_dict(resolved, params)
        except ConfigError as exc:
            at = ", ".join(f"{k} = {short_repr(v, 40)}" for k, v in params.items())
            raise ConfigError(
                exc.field, exc.value, f"{exc.allowed} (grid point {i}: {at})" if at else exc.allowed
            ) from None
        points.append(SweepPoint(i, params, spec.with_seed(0), 1 if traces else 0))
    return SweepPlan(name.strip(), seeds, tuple(points), keys, float(band), traces)


def load_sweep(path: str | Path) -> SweepPlan:
    """Read and validate a sweep file."""
    from ..io import load_toml

    return plan_from_mapping(load_toml(path, "sweep file"), "sweep file")


# ---------------------------------------------------------------------------------------------
# executing runs (in any process)
# ---------------------------------------------------------------------------------------------


def _one(item: tuple[str, int, str, RunSpec, int], engine: str, band: float) -> tuple[dict, list, Any]:
    from ..sim import run

    key, point, params_json, spec, stride = item
    t0 = time.perf_counter()
    row = {
        "run_key": key,
        "point": point,
        "params_json": params_json,
        "seed": spec.seed,
        "version": __version__,
        "spec_json": json.dumps(json_clean(spec.to_dict(), True), sort_keys=True),
        "engine": engine,
    }
    try:
        res = run(spec, engine)
        legs = leg_metrics(res, settling_band=band)
    except Exception as exc:  # recorded, never raised: one bad run does not stop a sweep
        row.update(status="failed", reason=f"{type(exc).__name__}: {exc}"[:500], wall_s=time.perf_counter() - t0)
        row["events"] = []
        return row, [], None
    bad = [e for e in res.events if e.startswith(("diverged", "non-finite"))]
    row.update(
        status="diverged" if bad else "ok",
        reason="; ".join(bad),
        wall_s=time.perf_counter() - t0,
        engine=res.engine,
        events=list(res.events),
    )
    legs = [{k: v for k, v in leg.items() if k != "reasons"} for leg in legs]
    return row, legs, (trace_to_bytes(res, stride) if stride > 0 else None)


def execute_runs(items: Sequence[tuple[str, int, str, RunSpec, int]], engine: str, band: float) -> list:
    """Run a chunk of sweep items; picklable, so pool and Dask workers call it."""
    return [_one(it, engine, band) for it in items]


def _chunks(items: list, n_workers: int) -> list[list]:
    size = max(1, min(16, len(items) // max(1, 8 * n_workers)))
    return [items[i : i + size] for i in range(0, len(items), size)]


def _watch_parent(parent_pid: int) -> None:
    """Pool-worker initialiser: exit as soon as the parent process is gone (never an orphan)."""
    import threading

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(0.5)

    threading.Thread(target=watch, name="adpilot-parent-watch", daemon=True).start()


def _serial(chunks, fn, sink) -> None:
    for c in chunks:
        sink(fn(c))


def _pool(chunks, fn, sink, workers: int) -> None:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    with ProcessPoolExecutor(
        max_workers=workers, mp_context=mp.get_context("spawn"), initializer=_watch_parent, initargs=(os.getpid(),)
    ) as ex:
        futs = [ex.submit(fn, c) for c in chunks]
        try:
            for f in as_completed(futs):
                sink(f.result())
        except BrokenProcessPool:
            raise RunAbortedError(
                "a worker process died (killed or out of memory); finished runs are kept: run again to resume"
            ) from None
        except BaseException:
            for f in futs:
                f.cancel()
            raise


def _dask(chunks, fn, sink, address: str, workers: int) -> None:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ConfigError("--dask", address, "needs the dask extra: pip install 'adpilot[dask]'") from None
    cluster = None
    if address == "local":
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=50
        )
        client = Client(cluster)
    else:
        try:
            client = Client(address, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError("--dask", address, f"cannot reach a Dask scheduler there ({exc})") from None
    try:
        futs = client.map(fn, chunks, pure=False)
        for f in as_completed(futs):
            sink(f.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_sweep(
    plan: SweepPlan,
    out: str | Path,
    *,
    engine: str = "compiled",
    workers: int | None = None,
    dask: str | None = None,
    quiet: bool = False,
    on_stored: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Run every run of ``plan`` missing from ``out/runs.sqlite``; return counts and timings.

    ``dask`` = ``"local"`` starts a ``distributed.LocalCluster`` of ``workers`` processes, or a
    scheduler address (``tcp://host:port``); otherwise ``workers`` > 1 is a local process pool and
    1 runs serially. Results do not depend on the executor.
    """
    from functools import partial

    from ..sim.engine import check_engine

    check_engine(engine)
    workers = workers if workers is not None else (os.cpu_count() or 1)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    with RunStore(out / "runs.sqlite") as store:
        store.set_meta("name", plan.name)
        done = store.done_keys()
        items = []
        for p, spec in plan.runs():
            key = spec.key()
            if key not in done:
                params_json = json.dumps(json_clean(p.params, True), sort_keys=True)
                items.append((key, p.index, params_json, spec, p.trace_stride))
        n_cached = plan.n_runs - len(items)
        stored = 0
        status: dict[str, int] = {}
        bar = None
        if not quiet:
            from tqdm import tqdm

            where = f"dask {dask}" if dask else (f"{workers} process(es)" if workers > 1 else "serial")
            print(
                f"{plan.name}: {plan.n_runs} runs ({len(plan.points)} points × {len(plan.seeds)} seeds"
                + (", fewer on some" if any(p.seeds is not None for p in plan.points) else "")
                + "): "
                f"{n_cached} stored, {len(items)} to run ({where}, {engine} engine)",
                file=sys.stderr,
                flush=True,
            )
            bar = tqdm(total=len(items), unit="run", file=sys.stderr, dynamic_ncols=True, mininterval=0.5)

        def sink(results: list) -> None:
            nonlocal stored
            for row, legs, trace in results:
                if store.add(row, legs, trace):
                    stored += 1
                    status[row["status"]] = status.get(row["status"], 0) + 1
                    if on_stored is not None:
                        on_stored(stored)
                if bar is not None:
                    bar.update(1)

        fn = partial(execute_runs, engine=engine, band=plan.settling_band)
        try:
            if items:
                if dask:
                    _dask(_chunks(items, workers), fn, sink, dask, workers)
                elif workers > 1 and len(items) > 1:
                    _pool(_chunks(items, workers), fn, sink, workers)
                else:
                    _serial(_chunks(items, 1), fn, sink)
        finally:
            if bar is not None:
                bar.close()
        total = store.count()
    return {
        "runs": plan.n_runs,
        "cached": n_cached,
        "ran": stored,
        "status": status,
        "stored_total": total,
        "elapsed_s": time.monotonic() - t0,
    }


# ---------------------------------------------------------------------------------------------
# summary
# ---------------------------------------------------------------------------------------------

SUMMARY_COLUMNS = (
    "point", "leg", "metric", "median", "p10", "p90", "n_valid", "n_runs", "n_failed", "n_diverged", "n_lost",
    "n_limit_cycle", "n_sea_invalid",
)  # fmt: skip


def _stats(values: Sequence[float]) -> tuple[float, float, float, int]:
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan, math.nan, 0
    return float(np.median(v)), float(np.percentile(v, 10)), float(np.percentile(v, 90)), int(v.size)


def summary_rows(plan: SweepPlan, stored: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (grid point, leg, metric): median, p10, p90 over the point's seeds."""
    want = {spec.key(): p.index for p, spec in plan.runs()}
    by_point: dict[int, list[dict[str, Any]]] = {}
    for r in stored:
        if r["run_key"] in want:
            by_point.setdefault(want[r["run_key"]], []).append(r)
    rows = []
    for p in plan.points:
        runs = by_point.get(p.index, [])
        n_legs = max((len(r["legs"]) for r in runs), default=0)
        n_failed = sum(r["status"] == "failed" for r in runs)
        n_div = sum(r["status"] == "diverged" for r in runs)
        n_lost = sum(is_lost(r) for r in runs)
        n_cycle = sum(is_limit_cycle(r) for r in runs)
        n_invalid = sum(has_event(r, SEA_VALIDITY) for r in runs)
        for leg in range(n_legs):
            for m in LEG_METRIC_NAMES:
                vals = [r["legs"][leg][m] for r in runs if len(r["legs"]) > leg]
                med, p10, p90, nv = _stats(vals)
                row = {k: json_clean(v, True) for k, v in p.params.items()}
                row.update(
                    point=p.index,
                    leg=leg,
                    metric=m,
                    median=med,
                    p10=p10,
                    p90=p90,
                    n_valid=nv,
                    n_runs=len(runs),
                    n_failed=n_failed,
                    n_diverged=n_div,
                    n_lost=n_lost,
                    n_limit_cycle=n_cycle,
                    n_sea_invalid=n_invalid,
                )
                rows.append(row)
    return rows


def _cell(v: Any) -> Any:
    return json.dumps(v) if isinstance(v, (dict, list)) else v


def summarise(plan: SweepPlan, out: str | Path) -> list[str]:
    """Write ``summary.csv`` and a figure (PNG + CSV) per swept parameter; return the file names."""
    from ..io import write_csv
    from ..report.figures import SweepCurve, plot_sweep

    out = Path(out)
    with RunStore(out / "runs.sqlite", create=False) as store:
        rows = summary_rows(plan, store.runs())
    header = [*plan.grid_keys, *SUMMARY_COLUMNS]
    write_csv(out / "summary.csv", header, ([_cell(r.get(h, "")) for h in header] for r in rows))
    files = ["summary.csv"]
    for key in plan.grid_keys:
        others = [k for k in plan.grid_keys if k != key]
        curves: list[SweepCurve] = []
        groups: dict[tuple, list[dict]] = {}
        for r in rows:
            groups.setdefault((r["metric"], r["leg"], *(json.dumps(r[k], sort_keys=True) for k in others)), []).append(
                r
            )
        for (metric, leg, *rest), rs in groups.items():
            label = f"leg {leg}" + "".join(f", {k} = {json.loads(v)}" for k, v in zip(others, rest, strict=True))
            curves.append(
                SweepCurve(
                    metric=metric,
                    label=label,
                    x=[r[key] for r in rs],
                    median=np.array([r["median"] for r in rs]),
                    p10=np.array([r["p10"] for r in rs]),
                    p90=np.array([r["p90"] for r in rs]),
                )
            )
        stem = "sweep_" + "".join(c if c.isalnum() or c in "-_" else "_" for c in key)
        plot_sweep(curves, key, out / f"{stem}.png", f"{plan.name}: metrics against {key} (median, p10–p90)")
        cols = [key, *others, "leg", "metric", "median", "p10", "p90", "n_valid"]
        write_csv(out / f"{stem}.csv", cols, ([_cell(r.get(c, "")) for c in cols] for r in rows))
        files += [f"{stem}.png", f"{stem}.csv"]
    return files
