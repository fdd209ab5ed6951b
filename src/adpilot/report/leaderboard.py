"""The benchmark's leaderboard: tables, CSV and heatmap from the stored runs and the bounds (no simulation).

Per run (one seed of one controller on one cell):

- ``settling ÷ bound``: the sum over the cell's legs of the ±2 % settling time, divided by the sum of
  the legs' time-optimal settle bounds (∞ if a leg never settles, or the run failed or diverged);
- ``overshoot``: the largest overshoot of any leg, in % of its step, against the set-point;
- ``IAE`` [rad·s] and ``rudder travel`` [deg]: summed over the legs.

Per cell: the median over seeds of each (and the share of seeds that settled). Per controller: the
geometric mean over cells of the median ratio (a cell that never settles counts as if it settled at
the end of its window: Σ windows ÷ Σ bounds), the worst cell, and the share of cells whose median run
settles with a median overshoot ≤ 5 %; the same per size class of hull (small < 24 m, medium, large
≥ 200 m).

Runs that did not end normally are counted, never hidden in a ratio: ``failed`` (the run raised),
``diverged`` (it left the physical range or its learning diverged: the run's events say when and
why) and ``controller failures`` (runs in which the controller could not act in at least one control
period and the rudder went to midships). A cell whose median run failed or diverged is shown as
``failed`` / ``diverged``, not as a slow ∞.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..io import atomic_write_text, write_csv
from .figures import plot_heatmap

__all__ = ["LEADERBOARD_COLUMNS", "cell_rows", "controller_lines", "write_leaderboard"]

#: Overshoot limit of a "good" cell [%].
OVERSHOOT_LIMIT_PCT = 5.0

LEADERBOARD_COLUMNS = (
    "controller",
    "cell",
    "ship",
    "manoeuvre",
    "bound_s",
    "seeds",
    "settling_ratio_median",
    "settling_ratio_p10",
    "settling_ratio_p90",
    "overshoot_pct_median",
    "iae_rad_s_median",
    "rudder_travel_deg_median",
    "settled_share",
    "settled",
    "runs_failed",
    "runs_diverged",
    "runs_controller_failure",
    "size_class",
)


def _run_metrics(run: dict[str, Any], bound_sum: float) -> dict[str, float]:
    legs = run.get("legs") or []
    if run.get("status") != "ok" or not legs:
        return {"ratio": math.inf, "overshoot": math.nan, "iae": math.nan, "travel": math.nan}
    st = [leg["settling_time_s"] for leg in legs]
    ratio = sum(st) / bound_sum if all(math.isfinite(x) for x in st) else math.inf
    return {
        "ratio": ratio,
        "overshoot": max(leg["overshoot_cmd_pct"] for leg in legs),
        "iae": sum(leg["iae_rad_s"] for leg in legs),
        "travel": sum(leg["rudder_travel_deg"] for leg in legs),
    }


def _median(x: list[float]) -> float:
    v = np.array([a for a in x if not math.isnan(a)], dtype=float)
    return float(np.median(v)) if v.size else math.nan


def _pct(x: list[float], q: float) -> float:
    """Percentile that keeps ∞ (an unsettled seed) as ∞ instead of producing NaN."""
    v = np.array([a for a in x if not math.isnan(a)], dtype=float)
    if not v.size:
        return math.nan
    p = float(np.percentile(np.where(np.isinf(v), 1e300, v), q))
    return math.inf if p >= 1e299 else p


def _outcome(n_failed: int, n_diverged: int, n: int) -> str:
    """``failed`` / ``diverged`` when most of a cell's runs did not end normally, else ``""``."""
    if 2 * n_failed > n:
        return "failed"
    return "diverged" if 2 * (n_failed + n_diverged) > n else ""


def cell_rows(plan, stored: list[dict[str, Any]], bounds: dict[str, float], cells) -> list[dict[str, Any]]:
    """One row per (controller, cell) with the medians of :data:`LEADERBOARD_COLUMNS`."""
    by_cell = {c.name: c for c in cells}
    runs: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in stored:
        p = r["params"]
        runs.setdefault((p["controller"], f"{p['ship']}/{p['manoeuvre']}"), []).append(r)
    rows = []
    for point in plan.points:
        p = point.params
        cell = by_cell[f"{p['ship']}/{p['manoeuvre']}"]
        bsum = sum(bounds[f"{cell.ship}:{s:g}"] for s in cell.bound_steps_deg())
        mine = runs.get((p["controller"], cell.name), [])
        ms = [_run_metrics(r, bsum) for r in mine]
        ratios = [m["ratio"] for m in ms]
        med = _median(ratios)
        n_failed = sum(r.get("status") == "failed" for r in mine)
        n_div = sum(r.get("status") == "diverged" for r in mine)
        n_cf = sum(any(str(e).startswith("controller-failure") for e in r.get("events", [])) for r in mine)
        hull = getattr(cell, "hull", None)
        rows.append(
            {
                "controller": p["controller"],
                "cell": cell.name,
                "ship": cell.ship,
                "manoeuvre": cell.manoeuvre,
                "bound_s": bsum,
                "seeds": len(ms),
                "settling_ratio_median": med,
                "settling_ratio_p10": _pct(ratios, 10),
                "settling_ratio_p90": _pct(ratios, 90),
                "overshoot_pct_median": _median([m["overshoot"] for m in ms]),
                "iae_rad_s_median": _median([m["iae"] for m in ms]),
                "rudder_travel_deg_median": _median([m["travel"] for m in ms]),
                "settled_share": (sum(math.isfinite(x) for x in ratios) / len(ratios)) if ratios else math.nan,
                "settled": bool(ms) and math.isfinite(med),
                "runs_failed": n_failed,
                "runs_diverged": n_div,
                "runs_controller_failure": n_cf,
                "size_class": hull.size_class if hull is not None else "",
                "_outcome": _outcome(n_failed, n_div, len(mine)),
                "_cap": sum(cell.windows_s()) / bsum,
            }
        )
    return rows


def controller_lines(rows: list[dict[str, Any]], size_class: str | None = None) -> list[dict[str, Any]]:
    """Per controller: geometric mean of the cell ratios, worst cell, share of good cells (see module docstring).

    ``size_class`` keeps only the cells of hulls of that class.
    """
    out = []
    if size_class is not None:
        rows = [r for r in rows if r.get("size_class") == size_class]
    for name in dict.fromkeys(r["controller"] for r in rows):
        mine = [r for r in rows if r["controller"] == name]
        capped = [min(r["settling_ratio_median"], r["_cap"]) for r in mine]
        worst = max(mine, key=lambda r: r["settling_ratio_median"])
        good = [r for r in mine if r["settled"] and r["overshoot_pct_median"] <= OVERSHOOT_LIMIT_PCT]
        out.append(
            {
                "controller": name,
                "geomean_ratio": float(np.exp(np.mean(np.log(capped)))),
                "worst_ratio": worst["settling_ratio_median"],
                "worst_cell": worst["cell"],
                "good_share": len(good) / len(mine),
                "cells": len(mine),
                "unsettled_cells": sum(not r["settled"] for r in mine),
                "runs": sum(r["seeds"] for r in mine),
                "runs_failed": sum(r.get("runs_failed", 0) for r in mine),
                "runs_diverged": sum(r.get("runs_diverged", 0) for r in mine),
                "runs_controller_failure": sum(r.get("runs_controller_failure", 0) for r in mine),
            }
        )
    return sorted(out, key=lambda d: d["geomean_ratio"])


def _csv(v: Any) -> Any:
    """A ratio of ∞ (never settled) is written as ``inf`` (NaN, no data, stays empty)."""
    return "inf" if isinstance(v, float) and math.isinf(v) else v


def _fmt_ratio(x: float) -> str:
    return "∞" if math.isinf(x) else ("–" if math.isnan(x) else f"{x:.2f}")


def _mark(r: dict[str, Any]) -> str:
    if r.get("_outcome"):
        return {"failed": "F", "diverged": "D"}[r["_outcome"]]
    if not r["settled"]:
        return "∞"
    return "×" if r["overshoot_pct_median"] > OVERSHOOT_LIMIT_PCT else ""


def write_leaderboard(out: Path, plan, stored: list[dict[str, Any]], bounds: dict[str, float], cells) -> list[str]:
    """Write leaderboard.md/.csv, controllers.csv, heatmap.png and heatmap.csv into ``out``; return the names."""
    rows = cell_rows(plan, stored, bounds, cells)
    lines = controller_lines(rows)
    write_csv(out / "leaderboard.csv", LEADERBOARD_COLUMNS, ([_csv(r[c]) for c in LEADERBOARD_COLUMNS] for r in rows))
    cols = (
        "controller",
        "size_class",
        "geomean_ratio",
        "worst_ratio",
        "worst_cell",
        "good_share",
        "cells",
        "unsettled_cells",
        "runs",
        "runs_failed",
        "runs_diverged",
        "runs_controller_failure",
    )
    classes = [k for k in ("small", "medium", "large") if any(r.get("size_class") == k for r in rows)]
    per_class = {k: controller_lines(rows, k) for k in classes}
    write_csv(
        out / "controllers.csv",
        cols,
        [[_csv({**d, "size_class": "all"}[c]) for c in cols] for d in lines]
        + [[_csv({**d, "size_class": k}[c]) for c in cols] for k in classes for d in per_class[k]],
    )
    names = [d["controller"] for d in lines]
    cell_names = [c.name for c in cells]
    by = {(r["controller"], r["cell"]): r for r in rows}
    n_seeds = len(plan.seeds)
    hulls = list({c.ship: getattr(c, "hull", None) for c in cells}.values())
    md = [
        "# Benchmark leaderboard",
        "",
        f"{len({c.ship for c in cells})} ships × {len({c.manoeuvre for c in cells})} manoeuvres = {len(cells)} cells, "
        f"{n_seeds} seeds each, disturbance: "
        + ", ".join(sorted({getattr(c.hull, "disturbance", "default") for c in cells if getattr(c, "hull", None)}))
        + " (default: the paper's white noise; none: calm water). "
        "Settling ÷ bound: ±2 % settling time over the time-optimal settle bound (sums over legs); "
        "definitions in docs/benchmark.md.",
        "",
        "## Ships",
        "",
        "| ship | size class | L [m] | U [m/s] | L/U [s] | rudder | times |",
        "|---|---|---|---|---|---|---|",
    ]
    for h in hulls:
        if h is None:
            continue
        p = h.dims
        times = f"ship's own (×{h.factor:.3g}: dt {0.05 * h.factor:.3g} s)" if h.factor != 1.0 else "as given"
        md.append(
            f"| {h.name} | {h.size_class} | {p.length_m:g} | {p.speed_mps:.3g} | {p.length_m / p.speed_mps:.3g} "
            f"| `{h.rudder}` | {times} |"
        )
    head = (
        "| controller | geometric mean of settling ÷ bound | worst cell | cells settled with overshoot ≤ 5 % "
        "| runs failed / diverged / with controller failures |"
    )

    def table(ls: list[dict[str, Any]]) -> list[str]:
        t = [head, "|---|---|---|---|---|"]
        for d in ls:
            t.append(
                f"| `{d['controller']}` | {d['geomean_ratio']:.3f} "
                f"| {_fmt_ratio(d['worst_ratio'])} ({d['worst_cell']}) "
                f"| {100 * d['good_share']:.0f} % ({round(d['good_share'] * d['cells'])}/{d['cells']}) "
                f"| {d['runs_failed']} / {d['runs_diverged']} / {d['runs_controller_failure']} of {d['runs']} |"
            )
        return t

    md += ["", "## Per controller", "", *table(lines)]
    if len(classes) > 1:
        for k in classes:
            md += ["", f"## Per controller, {k} hulls", "", *table(per_class[k])]
    md += [
        "",
        "## Per cell",
        "",
        "Median over seeds of settling ÷ bound; × median overshoot above 5 %; ∞ the median run never settles; "
        "failed / diverged: most runs of the cell failed or diverged.",
        "",
        "| cell | bound [s] | " + " | ".join(f"`{n}`" for n in names) + " |",
        "|---|---|" + "---|" * len(names),
    ]
    for cn in cell_names:
        any_row = by[(names[0], cn)]
        cells_txt = []
        for n in names:
            r = by[(n, cn)]
            m = _mark(r)
            if r.get("_outcome"):
                cells_txt.append(r["_outcome"])
            else:
                cells_txt.append(_fmt_ratio(r["settling_ratio_median"]) + (f" {m}" if m == "×" else ""))
        md.append(f"| {cn} | {any_row['bound_s']:.1f} | " + " | ".join(cells_txt) + " |")
    atomic_write_text(out / "leaderboard.md", "\n".join(md) + "\n")
    # heatmap: controllers (best first) × cells grouped by ship
    vals = np.array([[by[(n, cn)]["settling_ratio_median"] for cn in cell_names] for n in names])
    marks = [[_mark(by[(n, cn)]) for cn in cell_names] for n in names]
    groups = []
    for ship in dict.fromkeys(c.ship for c in cells):
        idx = [i for i, c in enumerate(cells) if c.ship == ship]
        groups.append((ship, idx[0], idx[-1]))
    plot_heatmap(
        vals,
        names,
        [c.manoeuvre for c in cells],
        marks,
        out / "heatmap.png",
        title="settling time ÷ time-optimal bound (median over seeds; × overshoot > 5 %, ∞ never settles, "
        "D diverged, F failed)",
        colorbar_label="settling ÷ bound",
        groups=groups,
    )
    write_csv(
        out / "heatmap.csv",
        ("controller", "cell", "settling_ratio_median", "overshoot_pct_median", "mark"),
        (
            [n, cn, by[(n, cn)]["settling_ratio_median"], by[(n, cn)]["overshoot_pct_median"], _mark(by[(n, cn)])]
            for n in names
            for cn in cell_names
        ),
    )
    return ["leaderboard.md", "leaderboard.csv", "controllers.csv", "heatmap.png", "heatmap.csv"]
