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

The sea axis (``MANOEUVRE@SEA`` cells) is scored apart, so that the numbers above stay those
of the paper's white noise: per controller and sea state, the geometric mean of settling ÷ bound over
the 90° course changes (the bound is calm water's), and over the ten-minute course-keeping cells the
median of the heading error RMS (compass: hull and wave yaw), the rudder rate RMS, the rudder reversals
per minute and the rudder travel per minute.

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
from ..sim.plant import SEA_VALIDITY, has_event, is_limit_cycle, is_lost
from .figures import plot_heatmap, plot_tradeoff

__all__ = ["LEADERBOARD_COLUMNS", "cell_rows", "controller_lines", "sea_lines", "write_leaderboard"]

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
    "runs_lost",
    "runs_limit_cycle",
    "runs_sea_invalid",
    "runs_below_bound",
    "size_class",
    "sea",
    "heading_rms_deg_median",
    "rudder_rate_rms_degps_median",
    "rudder_reversals_per_min_median",
    "rudder_travel_deg_per_min_median",
    "keep_J_star",
    "keep_J_ratio_median",
    "keep_J_ratio_p90",
    "keep_J_ratio_worst",
    "keep_limit_linearised",
)

#: The course-keeping quantities of a run (medians per cell; :func:`adpilot.metrics.course_keeping`).
KEEPING = ("heading_rms_deg", "rudder_rate_rms_degps", "rudder_reversals_per_min", "rudder_travel_deg_per_min")


def _run_metrics(run: dict[str, Any], bound_sum: float, keeping: bool = False) -> dict[str, float]:
    legs = run.get("legs") or []
    nan = {k: math.nan for k in KEEPING}
    if run.get("status") != "ok" or not legs:
        return {
            "ratio": math.nan if keeping else math.inf,
            "overshoot": math.nan,
            "iae": math.nan,
            "travel": math.nan,
            **nan,
        }
    if keeping:  # one leg: hold the course
        leg = legs[0]
        minutes = (leg["t_end_s"] - leg["t_start_s"]) / 60.0
        return {
            "ratio": math.nan,
            "overshoot": math.nan,
            "iae": leg["iae_rad_s"],
            "travel": leg["rudder_travel_deg"],
            **{k: leg.get(k, math.nan) for k in KEEPING[:3]},
            "rudder_travel_deg_per_min": leg["rudder_travel_deg"] / minutes,
        }
    st = [leg["settling_time_s"] for leg in legs]
    ratio = sum(st) / bound_sum if all(math.isfinite(x) for x in st) else math.inf
    return {
        "ratio": ratio,
        "overshoot": max(leg["overshoot_cmd_pct"] for leg in legs),
        "iae": sum(leg["iae_rad_s"] for leg in legs),
        "travel": sum(leg["rudder_travel_deg"] for leg in legs),
        **nan,
    }


def _first_leg_settling(run: dict[str, Any]) -> float:
    """The first leg's settling time [s] of a stored run (∞ if it did not end normally or never settled)."""
    legs = run.get("legs") or []
    if run.get("status") != "ok" or not legs:
        return math.inf
    v = legs[0]["settling_time_s"]
    return v if v is not None and math.isfinite(v) else math.inf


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


def _steering_ratio(run: dict[str, Any], j_star: float) -> float:
    """A course-keeping run's steering cost ÷ J* (∞ for a run that did not end normally)."""
    legs = run.get("legs") or []
    if run.get("status") != "ok" or not legs:
        return math.inf
    j = legs[0].get("steering_cost", math.nan)
    return j / j_star if j is not None and j_star > 0 else math.nan


def cell_rows(
    plan, stored: list[dict[str, Any]], bounds: dict[str, float], cells, limits: dict[str, Any] | None = None
) -> list[dict[str, Any]]:
    """One row per (controller, cell) with the medians of :data:`LEADERBOARD_COLUMNS`.

    ``limits``: J* of the course-keeping cells (:func:`adpilot.experiments.keeping_limit.cell_limits`),
    by cell name; each run's steering cost is divided by it (``keep_J_ratio_*``; ∞ for a run that
    failed, diverged or was lost).
    """
    limits = limits or {}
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
        keeping = getattr(cell, "keeping", False)
        ms = [_run_metrics(r, bsum, keeping) for r in mine]
        ratios = [m["ratio"] for m in ms]
        med = _median(ratios)
        hrms = _median([m["heading_rms_deg"] for m in ms])
        n_failed = sum(r.get("status") == "failed" for r in mine)
        n_div = sum(r.get("status") == "diverged" for r in mine)
        n_cf = sum(has_event(r, "controller-failure") for r in mine)
        n_lost = sum(is_lost(r) for r in mine)
        n_cycle = sum(is_limit_cycle(r) for r in mine)
        n_invalid = sum(has_event(r, SEA_VALIDITY) for r in mine)
        hull = getattr(cell, "hull", None)
        lim = limits.get(cell.name) if keeping else None
        jr = [_steering_ratio(r, lim["J"]) for r in mine] if lim is not None else []
        # a run that settles faster than its cell's bound means a wrong bound: counted, and a test
        # holds it at 0. Faster by more than the bound's grid step per leg (the sampled problem's
        # resolution): the sum over the legs against the cell's summed bound, and the first leg
        # against its own (it starts where the bound starts, at rest on the initial course; a river's
        # later legs start where the previous one ended, which the from-rest leg bound does not
        # cover: docs/benchmark.md). Not on a sea cell: its course change is divided by the calm
        # bound, which is no bound there.
        n_below = 0
        if not keeping and not getattr(cell, "sea", None):
            b0 = bounds[f"{cell.ship}:{cell.bound_steps_deg()[0]:g}"]
            res = cell.bound_resolution_s()
            res0 = res / len(cell.bound_steps_deg())
            n_below = sum(
                _first_leg_settling(r) < b0 - res0 or (math.isfinite(m["ratio"]) and m["ratio"] * bsum < bsum - res)
                for r, m in zip(mine, ms, strict=True)
            )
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
                "settled_share": (
                    (sum(math.isfinite(m["heading_rms_deg"] if keeping else m["ratio"]) for m in ms) / len(ms))
                    if ms
                    else math.nan
                ),
                "settled": bool(ms) and math.isfinite(hrms if keeping else med),
                "runs_failed": n_failed,
                "runs_diverged": n_div,
                "runs_controller_failure": n_cf,
                "runs_lost": n_lost,
                "runs_limit_cycle": n_cycle,
                "runs_sea_invalid": n_invalid,
                "runs_below_bound": n_below,
                "size_class": hull.size_class if hull is not None else "",
                "sea": getattr(cell, "sea", None) or "",
                "heading_rms_deg_median": hrms,
                **{f"{k}_median": _median([m[k] for m in ms]) for k in KEEPING[1:]},
                "keep_J_star": lim["J"] if lim is not None else math.nan,
                "keep_J_ratio_median": _median(jr),
                "keep_J_ratio_p90": _pct(jr, 90) if jr else math.nan,
                "keep_J_ratio_worst": max(jr) if jr else math.nan,
                "keep_limit_linearised": bool(lim["linearised"]) if lim is not None else "",
                "_keep_J_ratios": jr,
                "_keeping": keeping,
                "_outcome": _outcome(n_failed, n_div, len(mine)),
                "_cap": sum(cell.windows_s()) / bsum if bsum > 0 else math.nan,
            }
        )
    return rows


def controller_lines(rows: list[dict[str, Any]], size_class: str | None = None) -> list[dict[str, Any]]:
    """Per controller: geometric mean of the cell ratios, worst cell, share of good cells (see module docstring).

    ``size_class`` keeps only the cells of hulls of that class.
    """
    out = []
    rows = [r for r in rows if not r.get("sea")]  # the sea axis is scored apart (sea_lines)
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
                "runs_lost": sum(r.get("runs_lost", 0) for r in mine),
                "runs_limit_cycle": sum(r.get("runs_limit_cycle", 0) for r in mine),
                "runs_below_bound": sum(r.get("runs_below_bound", 0) for r in mine),
            }
        )
    return sorted(out, key=lambda d: d["geomean_ratio"])


def sea_lines(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per controller and sea state: course changes (geomean settling ÷ bound) and course keeping (medians).

    The course-keeping numbers are medians over the hulls of the cells' medians over seeds.
    """
    out = []
    sea_rows = [r for r in rows if r.get("sea")]
    for name in dict.fromkeys(r["controller"] for r in sea_rows):
        for sea in dict.fromkeys(r["sea"] for r in sea_rows):
            mine = [r for r in sea_rows if r["controller"] == name and r["sea"] == sea]
            change = [r for r in mine if not r["_keeping"]]
            keep = [r for r in mine if r["_keeping"]]
            capped = [min(r["settling_ratio_median"], r["_cap"]) for r in change]
            line = {
                "controller": name,
                "sea": sea,
                "change_cells": len(change),
                "change_geomean_ratio": float(np.exp(np.mean(np.log(capped)))) if capped else math.nan,
                "change_unsettled_cells": sum(not r["settled"] for r in change),
                "keep_cells": len(keep),
                "runs": sum(r["seeds"] for r in mine),
                "runs_failed": sum(r.get("runs_failed", 0) for r in mine),
                "runs_diverged": sum(r.get("runs_diverged", 0) for r in mine),
                "runs_controller_failure": sum(r.get("runs_controller_failure", 0) for r in mine),
                "runs_lost": sum(r.get("runs_lost", 0) for r in mine),
                "runs_limit_cycle": sum(r.get("runs_limit_cycle", 0) for r in mine),
                "runs_sea_invalid": sum(r.get("runs_sea_invalid", 0) for r in mine),
            }
            for k in KEEPING:
                line[k] = _median([r[f"{k}_median"] for r in keep])
            jr = [x for r in keep for x in r.get("_keep_J_ratios", [])]
            line["keep_J_ratio_median"] = _median(jr)
            line["keep_J_ratio_p90"] = _pct(jr, 90) if jr else math.nan
            line["keep_J_ratio_worst"] = max(jr) if jr else math.nan
            out.append(line)
    return out


def _csv(v: Any) -> Any:
    """A ratio of ∞ (never settled) is written as ``inf`` (NaN, no data, stays empty)."""
    return "inf" if isinstance(v, float) and math.isinf(v) else v


def _fmt_ratio(x: float) -> str:
    return "∞" if math.isinf(x) else ("–" if math.isnan(x) else f"{x:.2f}")


def _fmt_j(x: float) -> str:
    """J ÷ J*: three significant figures (it spans 1 to 10⁴)."""
    return "∞" if math.isinf(x) else ("–" if math.isnan(x) else f"{x:.3g}")


def _mark(r: dict[str, Any]) -> str:
    if r.get("_outcome"):
        return {"failed": "F", "diverged": "D"}[r["_outcome"]]
    if not r["settled"]:
        return "∞"
    return "×" if r["overshoot_pct_median"] > OVERSHOOT_LIMIT_PCT else ""


def write_leaderboard(
    out: Path, plan, stored: list[dict[str, Any]], bounds: dict[str, float], cells, limits: dict[str, Any] | None = None
) -> list[str]:
    """Write leaderboard.md/.csv, controllers.csv, heatmap.png and heatmap.csv into ``out``; return the names."""
    rows = cell_rows(plan, stored, bounds, cells, limits)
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
        "runs_lost",
        "runs_limit_cycle",
        "runs_below_bound",
    )
    classes = [k for k in ("small", "medium", "large") if any(r.get("size_class") == k for r in rows)]
    per_class = {k: controller_lines(rows, k) for k in classes}
    write_csv(
        out / "controllers.csv",
        cols,
        [[_csv({**d, "size_class": "all"}[c]) for c in cols] for d in lines]
        + [[_csv({**d, "size_class": k}[c]) for c in cols] for k in classes for d in per_class[k]],
    )
    names = [d["controller"] for d in lines] or list(dict.fromkeys(r["controller"] for r in rows))
    sea_cells = [c for c in cells if getattr(c, "sea", None)]
    cells = [c for c in cells if not getattr(c, "sea", None)]
    cell_names = [c.name for c in cells]
    by = {(r["controller"], r["cell"]): r for r in rows}
    n_seeds = len(plan.seeds)
    sea_seeds = sorted({len(p.seeds) for p in plan.points if getattr(p, "seeds", None) is not None})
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
        "| runs failed / diverged (lost) / with controller failures / limit-cycling / below the bound |"
    )

    def table(ls: list[dict[str, Any]]) -> list[str]:
        t = [head, "|---|---|---|---|---|"]
        for d in ls:
            t.append(
                f"| `{d['controller']}` | {d['geomean_ratio']:.3f} "
                f"| {_fmt_ratio(d['worst_ratio'])} ({d['worst_cell']}) "
                f"| {100 * d['good_share']:.0f} % ({round(d['good_share'] * d['cells'])}/{d['cells']}) "
                f"| {d['runs_failed']} / {d['runs_diverged']} ({d['runs_lost']}) / {d['runs_controller_failure']} "
                f"/ {d['runs_limit_cycle']} / {d['runs_below_bound']} of {d['runs']} |"
            )
        return t

    md += ["", "## Per controller", "", *table(lines)] if lines else []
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
    files = []
    if sea_cells:
        md += _sea_markdown(out, rows, names, sea_cells, by, sea_seeds[0] if sea_seeds else n_seeds)
        files += ["seas.csv", "heatmap-sea.png", "heatmap-sea.csv", "tradeoff.png", "tradeoff.svg", "tradeoff.csv"]
    atomic_write_text(out / "leaderboard.md", "\n".join(md) + "\n")
    if not cells:
        return ["leaderboard.md", "leaderboard.csv", "controllers.csv", *files]
    # heatmap: controllers (best first) × cells grouped by ship
    vals = np.array([[by[(n, cn)]["settling_ratio_median"] for cn in cell_names] for n in names])
    marks = [[_mark(by[(n, cn)]) for cn in cell_names] for n in names]
    plot_heatmap(
        vals,
        names,
        [c.manoeuvre for c in cells],
        marks,
        out / "heatmap.png",
        title="settling time ÷ time-optimal bound (median over seeds; × overshoot > 5 %, ∞ never settles, "
        "D diverged, F failed)",
        colorbar_label="settling ÷ bound",
        groups=_ship_groups(cells),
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
    return ["leaderboard.md", "leaderboard.csv", "controllers.csv", "heatmap.png", "heatmap.csv", *files]


def _ship_groups(cells) -> list[tuple[str, int, int]]:
    """The heatmap's column groups: (ship, first column, last column) of each ship's cells."""
    groups = []
    for ship in dict.fromkeys(c.ship for c in cells):
        idx = [i for i, c in enumerate(cells) if c.ship == ship]
        groups.append((ship, idx[0], idx[-1]))
    return groups


def _fmt(x: float, digits: int = 2) -> str:
    return "–" if not math.isfinite(x) else f"{x:.{digits}f}"


def _sea_markdown(out: Path, rows, names: list[str], sea_cells, by, n_seeds: int) -> list[str]:
    """The sea axis: its tables (markdown, seas.csv), its heatmap and the course-keeping trade-off figure."""
    lines = sea_lines(rows)
    cols = (
        "controller",
        "sea",
        "change_geomean_ratio",
        "change_unsettled_cells",
        "change_cells",
        *KEEPING,
        "keep_J_ratio_median",
        "keep_J_ratio_p90",
        "keep_J_ratio_worst",
        "keep_cells",
        "runs",
        "runs_failed",
        "runs_diverged",
        "runs_controller_failure",
        "runs_lost",
        "runs_limit_cycle",
        "runs_sea_invalid",
    )
    write_csv(out / "seas.csv", cols, ([_csv(d[c]) for c in cols] for d in lines))
    seas = list(dict.fromkeys(c.sea for c in sea_cells))
    ships = list(dict.fromkeys(c.ship for c in sea_cells))
    md = [
        "",
        "## In a seaway",
        "",
        f"{len(ships)} hulls ({', '.join(ships)}) × sea states {', '.join(seas)} (docs/sea.md) × two manoeuvres, "
        f"{n_seeds} seeds each: "
        "the 90° course change (settling ÷ the calm-water bound, ±2 % of the hull's low-frequency heading) and ten "
        "minutes of course keeping (the compass heading's error RMS, and the rudder's work). In waves every "
        "controller sees the heading through the wave observer: built from the controller's own model (a "
        "kinematic one for a controller without a model) and a sea estimated from the compass, never the "
        "true hull or sea (docs/sea.md). The instruments are the marine ones (docs/sea.md). Keeping is also "
        "scored by the steering criterion J = E[ψ̃²] + 0.1 E[δ²] after the first minute, divided by the "
        "course-keeping limit J* of the hull in that sea (the LQG optimum, docs/sea.md; on a nonlinear hull its "
        "linearisation's, which is no bound): the median, p90 and worst over every run (∞: a run that failed).",
        "",
        "| controller | sea | 90° change: settling ÷ bound (geomean) | keeping: J ÷ J* median / p90 / worst "
        "| heading RMS [°] | rudder rate RMS [°/s] | reversals / min | travel [°/min] "
        "| runs failed / diverged (lost) / with controller failures / limit-cycling / outside the sea model |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for sea in seas:
        for d in sorted((d for d in lines if d["sea"] == sea), key=lambda d: d["heading_rms_deg"]):
            unsettled = f" ({d['change_unsettled_cells']} ∞)" if d["change_unsettled_cells"] else ""
            md.append(
                f"| `{d['controller']}` | {sea} | {_fmt(d['change_geomean_ratio'], 3)}{unsettled} "
                f"| {_fmt_j(d['keep_J_ratio_median'])} / {_fmt_j(d['keep_J_ratio_p90'])} "
                f"/ {_fmt_j(d['keep_J_ratio_worst'])} "
                f"| {_fmt(d['heading_rms_deg'], 3)} | {_fmt(d['rudder_rate_rms_degps'])} "
                f"| {_fmt(d['rudder_reversals_per_min'], 1)} | {_fmt(d['rudder_travel_deg_per_min'], 0)} "
                f"| {d['runs_failed']} / {d['runs_diverged']} ({d['runs_lost']}) / {d['runs_controller_failure']} "
                f"/ {d['runs_limit_cycle']} / {d['runs_sea_invalid']} of {d['runs']} |"
            )
    md += [
        "",
        "Per cell (median over seeds): course change, settling ÷ bound; course keeping, heading RMS [°] / rudder "
        "rate RMS [°/s].",
        "",
        "| cell | " + " | ".join(f"`{n}`" for n in names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for c in sea_cells:
        txt = []
        for n in names:
            r = by[(n, c.name)]
            if r.get("_outcome"):
                txt.append(r["_outcome"])
            elif c.keeping:
                txt.append(f"{_fmt(r['heading_rms_deg_median'])} / {_fmt(r['rudder_rate_rms_degps_median'])}")
            else:
                txt.append(_fmt_ratio(r["settling_ratio_median"]))
        md.append(f"| {c.name} | " + " | ".join(txt) + " |")
    # heatmap of the sea cells: settling ÷ bound, and heading RMS ÷ the cell's best controller
    vals = np.full((len(names), len(sea_cells)), math.nan)
    marks = [["" for _ in sea_cells] for _ in names]
    for j, c in enumerate(sea_cells):
        best = min((by[(n, c.name)]["heading_rms_deg_median"] for n in names), default=math.nan)
        for i, n in enumerate(names):
            r = by[(n, c.name)]
            if c.keeping:
                h = r["heading_rms_deg_median"]
                vals[i, j] = h / best if math.isfinite(h) and best > 0 else math.inf
            else:
                vals[i, j] = r["settling_ratio_median"]
            marks[i][j] = {"failed": "F", "diverged": "D"}.get(r.get("_outcome", ""), "")
            if not marks[i][j] and not math.isfinite(vals[i, j]):
                marks[i][j] = "∞"
    plot_heatmap(
        vals,
        names,
        [c.manoeuvre for c in sea_cells],
        marks,
        out / "heatmap-sea.png",
        title="in a seaway: 90° change, settling ÷ calm bound; keeping, heading RMS ÷ the cell's best "
        "(median over seeds; ∞ never settles, D diverged, F failed)",
        colorbar_label="ratio",
        groups=_ship_groups(sea_cells),
    )
    write_csv(
        out / "heatmap-sea.csv",
        ("controller", "cell", "value", "heading_rms_deg_median", "rudder_rate_rms_degps_median", "mark"),
        (
            [
                n,
                c.name,
                _csv(float(vals[i, j])),
                by[(n, c.name)]["heading_rms_deg_median"],
                by[(n, c.name)]["rudder_rate_rms_degps_median"],
                marks[i][j],
            ]
            for i, n in enumerate(names)
            for j, c in enumerate(sea_cells)
        ),
    )
    pts = [d for d in lines if d["keep_cells"]]
    plot_tradeoff(pts, out / "tradeoff.png", "course keeping, ten minutes: median over hulls")
    plot_tradeoff(pts, out / "tradeoff.svg", "course keeping, ten minutes: median over hulls")
    write_csv(
        out / "tradeoff.csv",
        ("controller", "sea", *KEEPING, "keep_cells"),
        ([d["controller"], d["sea"], *(d[k] for k in KEEPING), d["keep_cells"]] for d in pts),
    )
    return md
