"""``adpilot reproduce``: the paper's experiments (a predefined sweep) run into a store, then reported.

The cells of :mod:`adpilot.experiments.paper` × seeds (:func:`paper_plan`, a predefined sweep with traces kept at
0.1 s for the cells the figures draw) run through :func:`adpilot.experiments.sweep.run_sweep` into
``OUT/runs.sqlite`` (resumable: an interrupted reproduction continues where it stopped, a finished
one is re-reported without simulating); the tables, the claims and the figures are then functions of
the stored results (:mod:`adpilot.report.reproduce`, :mod:`adpilot.report.claims`), which never
import the simulator.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from ..errors import RunAbortedError
from ..io import atomic_write_text, json_clean, write_csv
from ..sim.spec import RunSpec
from .paper import FIGURES, MODE_RUDDER, MODE_SCENARIOS, Cell, compute_bounds, default_cells, extra_mode
from .store import RunStore
from .sweep import SweepPlan, SweepPoint

__all__ = ["load_results", "paper_plan", "reproduce"]


#: Traces kept for the figures are sampled every FIGURE_DT_S [s].
FIGURE_DT_S = 0.1


def _drawn(cell: Cell) -> bool:
    return any(cell.scenario == scen.get(cell.mode) and cell.label in labels for scen, labels, _ in FIGURES.values())


def paper_plan(seeds: int, cells: list[Cell]):
    """The reproduction as a predefined sweep: one grid point per cell, ``seeds`` seeds each."""
    points = []
    for i, c in enumerate(cells):
        spec = RunSpec.create(c.spec, scenario=c.scenario, rudder=c.rudder, disturbance="default", dt_s=c.dt)
        stride = round(FIGURE_DT_S / c.dt) if _drawn(c) else 0
        params = {"mode": c.mode, "scenario": c.scenario, "controller": c.label}
        points.append(SweepPoint(i, params, spec, trace_stride=stride))
    return SweepPlan("reproduce", tuple(range(seeds)), tuple(points), ("mode", "scenario", "controller"))


def load_results(plan, out: Path) -> tuple[dict[tuple, list[dict]], list[str]]:
    """The stored runs of ``plan`` by (mode, scenario, label), seeds in order; and the keys of damaged ones.

    Each run is a dict with ``legs``, ``events``, ``status`` and, for the cells the figures draw, the
    trace arrays ``t``, ``heading``, ``reference``, ``rudder``, ``rudder_cmd``.
    """
    keys = {spec.key(): (p, spec.seed) for p, spec in plan.runs()}
    damaged: list[str] = []
    by_cell: dict[tuple, dict[int, dict]] = {}
    with RunStore(out / "runs.sqlite", create=False) as store:
        for r in store.runs(keys):
            p, seed = keys[r["run_key"]]
            if r["status"] == "failed" or not r["legs"]:
                damaged.append(r["run_key"])
                continue
            if p.trace_stride:
                try:
                    tr = store.trace(r["run_key"])
                except ValueError:
                    tr = None
                if tr is None:
                    damaged.append(r["run_key"])
                    continue
                r.update(tr)
            by_cell.setdefault((p.params["mode"], p.params["scenario"], p.params["controller"]), {})[seed] = r
    runs = {}
    for p in plan.points:
        cell = (p.params["mode"], p.params["scenario"], p.params["controller"])
        got = by_cell.get(cell, {})
        runs[cell] = [got[s] for s in plan.seeds if s in got]
    return runs, damaged


def reproduce(
    out: str | Path,
    *,
    seeds: int = 20,
    quick: bool = False,
    quiet: bool = False,
    cells: list[Cell] | None = None,
    workers: int = 1,
    extra_controllers: tuple[str, ...] = (),
    engine: str = "compiled",
    dask: str | None = None,
) -> dict[str, Any]:
    """Run the reproduction into ``out``; return a summary (files written, timings)."""
    from ..report.claims import claims_markdown
    from ..report.reproduce import TABLE_COLUMNS, bound_markdown, bound_rows, table_markdown, table_rows, write_figures
    from .sweep import run_sweep

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    n = 3 if quick else seeds
    t0 = time.monotonic()
    for spec in extra_controllers:  # fail here, with a clear message, not in a worker
        mode, _ = extra_mode(spec)
        RunSpec.create(spec, rudder=MODE_RUDDER[mode])
    cells = cells if cells is not None else default_cells(tuple(extra_controllers))
    plan = paper_plan(n, cells)
    for attempt in range(2):
        run_sweep(plan, out, engine=engine, workers=workers, dask=dask, quiet=quiet)
        runs, damaged = load_results(plan, out)
        if not damaged:
            break
        if attempt == 1:
            raise RunAbortedError(f"{len(damaged)} stored run(s) could not be read back after they were written")
        if not quiet:
            print(f"{len(damaged)} damaged stored run(s) will be recomputed", file=sys.stderr, flush=True)
        with RunStore(out / "runs.sqlite") as store:
            store.delete(damaged)
    bounds = compute_bounds(out, MODE_SCENARIOS["realistic"], MODE_RUDDER["realistic"], quiet=quiet)
    rows = table_rows(runs, n) + bound_rows(runs, bounds, n)
    write_csv(out / "table2.csv", TABLE_COLUMNS, ([r[c] for c in TABLE_COLUMNS] for r in rows))
    atomic_write_text(out / "table2.md", table_markdown(rows) + "\n" + bound_markdown(rows))
    atomic_write_text(out / "report.md", claims_markdown(rows, runs, n))
    files = [
        "runs.sqlite",
        "table2.csv",
        "table2.md",
        "report.md",
        "bounds.json",
        *write_figures(runs, out, n, bounds=bounds),
    ]
    elapsed = time.monotonic() - t0
    summary = {"seeds": n, "quick": quick, "elapsed_s": elapsed, "engine": engine, "files": files}
    atomic_write_text(out / "summary.json", json.dumps(json_clean(summary), indent=2) + "\n")
    return summary
