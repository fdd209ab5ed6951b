"""Tables and figure data of the reproduction, as functions of stored results.

Nothing here simulates: :func:`adpilot.experiments.reproduce.reproduce` runs the paper's experiments into a
store and passes the stored runs (per (mode, scenario, controller): a list over seeds of dicts with
``legs``, ``events`` and, for the figures' cells, trace arrays) to these functions.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..io import write_csv
from ..metrics import LEG_METRIC_NAMES
from ..published import FIGURES, PAPER_COLUMN, PAPER_TABLE2, TABLE2_METRICS
from ..sim.scenarios import SCENARIOS
from .figures import Band, plot_bands

__all__ = [
    "PAPER_TABLE2",
    "TABLE_COLUMNS",
    "bound_markdown",
    "bound_rows",
    "table_markdown",
    "table_rows",
    "write_figures",
]


def bound_rows(runs: dict[tuple, list[dict]], bounds: dict[str, list[dict]], n_seeds: int) -> list[dict[str, Any]]:
    """table2.csv rows of the bound itself, and every controller's settling time as a ratio to it."""
    rows = []
    for sc, legs in bounds.items():
        for leg, b in enumerate(legs):
            for metric, v in (
                ("rise_time_s", b["first_reach_s"]),
                ("settling_time_s", b["settle_in_band_s"]),
                ("reach_and_stop_s", b["reach_and_stop_s"]),
            ):
                rows.append(
                    dict(
                        mode="realistic",
                        scenario=sc,
                        leg=leg,
                        controller="bound",
                        metric=metric,
                        paper_value="",
                        median=v,
                        p10=v,
                        p90=v,
                        n_seeds=1,
                        n_valid=1,
                    )
                )
    for (mode, sc, label), lst in runs.items():
        if mode != "realistic" or sc not in bounds:
            continue
        for leg, b in enumerate(bounds[sc]):
            vals = [r["legs"][leg]["settling_time_s"] / b["settle_in_band_s"] for r in lst]
            med, p10, p90, nv = _stats(vals)
            rows.append(
                dict(
                    mode=mode,
                    scenario=sc,
                    leg=leg,
                    controller=label,
                    metric="settling_ratio_to_bound",
                    paper_value="",
                    median=med,
                    p10=p10,
                    p90=p90,
                    n_seeds=n_seeds,
                    n_valid=nv,
                )
            )
    return rows


def bound_markdown(rows: list[dict[str, Any]]) -> str:
    """table2.md section: settling time as a multiple of the time-optimal bound (realistic mode)."""
    ratio = [r for r in rows if r["metric"] == "settling_ratio_to_bound"]
    bnd = {
        (r["scenario"], r["leg"]): r["median"]
        for r in rows
        if r["controller"] == "bound" and r["metric"] == "settling_time_s"
    }
    if not ratio:
        return ""
    lines = [
        "## Realistic mode: settling time / time-optimal bound",
        "",
        "The bound is the least time from which the heading can stay in the ±2 % band while the ship is "
        "brought to rest, with the same rudder limits (`adpilot bound`, LP on a 0.25 s grid). A ratio of 1 "
        "is the physical limit; no controller can go below it.",
        "",
    ]
    keys = list(dict.fromkeys((r["scenario"], r["leg"]) for r in ratio))
    ctrls = list(dict.fromkeys(r["controller"] for r in ratio))
    lines.append(
        "| controller |"
        + "".join(f" {sc} leg {leg} (bound {_f(bnd.get((sc, leg), math.nan), 1)} s) |" for sc, leg in keys)
    )
    lines.append("|---" * (1 + len(keys)) + "|")
    for c in ctrls:
        cells = []
        for k in keys:
            r = next((x for x in ratio if x["controller"] == c and (x["scenario"], x["leg"]) == k), None)
            if r is None:
                cells.append("")
                continue
            cell = f"{_f(r['median'], 2)} [{_f(r['p10'], 2)}, {_f(r['p90'], 2)}]"
            if r["n_valid"] < r["n_seeds"]:
                cell += f" ({r['n_valid']}/{r['n_seeds']})"
            cells.append(cell)
        lines.append(f"| {c} |" + "".join(f" {x} |" for x in cells))
    return "\n".join(lines) + "\n"


def _stats(values: list[float]) -> tuple[float, float, float, int]:
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan, math.nan, 0
    return float(np.median(v)), float(np.percentile(v, 10)), float(np.percentile(v, 90)), int(v.size)


def table_rows(runs: dict[tuple, list[dict]], n_seeds: int) -> list[dict[str, Any]]:
    """Rows of table2.csv: one per (mode, scenario, leg, controller, metric)."""
    rows = []
    for (mode, scenario, label), lst in runs.items():
        n_legs = len(lst[0]["legs"])
        col = PAPER_COLUMN.get(label)
        for leg in range(n_legs):
            for metric in LEG_METRIC_NAMES:
                med, p10, p90, nv = _stats([r["legs"][leg][metric] for r in lst])
                paper = ""
                if mode == "paper" and scenario == "turn-90" and leg == 0 and col in PAPER_TABLE2:
                    paper = PAPER_TABLE2[col].get(metric, "")
                rows.append(
                    dict(
                        mode=mode,
                        scenario=scenario,
                        leg=leg,
                        controller=label,
                        metric=metric,
                        paper_value=paper,
                        median=med,
                        p10=p10,
                        p90=p90,
                        n_seeds=n_seeds,
                        n_valid=nv,
                    )
                )
    return rows


TABLE_COLUMNS = (
    "mode",
    "scenario",
    "leg",
    "controller",
    "metric",
    "paper_value",
    "median",
    "p10",
    "p90",
    "n_seeds",
    "n_valid",
)


def _f(x: Any, nd: int = 3) -> str:
    if x == "" or x is None:
        return ""
    if isinstance(x, float) and math.isnan(x):
        return "—"
    return f"{x:.{nd}f}"


def table_markdown(rows: list[dict[str, Any]]) -> str:
    """table2.md: the paper's Table 2 metrics side by side with ours, per mode/scenario/leg."""
    lines = [
        "# Table 2, reproduced",
        "",
        "Median [p10, p90] over seeds; `n_valid/n_seeds` where some runs gave no value (NaN: never "
        "reached / never settled). Paper values only exist for S1 (`turn-90`) in paper mode.",
        "",
    ]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        if r["metric"] in TABLE2_METRICS:
            groups.setdefault((r["mode"], r["scenario"], r["leg"]), []).append(r)
    for (mode, sc, leg), rs in groups.items():
        ctrls = list(dict.fromkeys(r["controller"] for r in rs))
        lines.append(f"## {mode} mode, {sc}, leg {leg}")
        lines.append("")
        head = "| metric |" + "".join(f" {c} |" for c in ctrls)
        has_paper = any(r["paper_value"] != "" for r in rs)
        if has_paper:
            head += " paper PID | paper adaptive ADHDP |"
        lines.append(head)
        lines.append("|---" * (1 + len(ctrls) + (2 if has_paper else 0)) + "|")
        for m in TABLE2_METRICS:
            cells = []
            for c in ctrls:
                r = next((x for x in rs if x["controller"] == c and x["metric"] == m), None)
                if r is None:
                    cells.append("")
                    continue
                cell = f"{_f(r['median'])} [{_f(r['p10'])}, {_f(r['p90'])}]"
                if r["n_valid"] < r["n_seeds"]:
                    cell += f" ({r['n_valid']}/{r['n_seeds']})"
                cells.append(cell)
            line = f"| {m} |" + "".join(f" {c} |" for c in cells)
            if has_paper:
                line += f" {_f(PAPER_TABLE2['pid'][m], 4)} | {_f(PAPER_TABLE2['parallel'][m], 4)} |"
            lines.append(line)
        lines.append("")
    return "\n".join(lines)


def _band(label: str, t: np.ndarray, curves: np.ndarray, stride: int) -> Band:
    return Band(
        label=label,
        t=t[::stride],
        median=np.median(curves, axis=0)[::stride],
        p10=np.percentile(curves, 10, axis=0)[::stride],
        p90=np.percentile(curves, 90, axis=0)[::stride],
    )


def _bound_curve(scenario, legs: list[dict], t: np.ndarray) -> np.ndarray:
    """The bound's optimal heading [deg] on ``t``, leg by leg (each from rest at the previous set-point)."""
    out = np.full(t.size, np.nan)
    prev = math.degrees(scenario.initial_heading_rad)
    for (ts, te, target), b in zip(scenario.legs, legs, strict=True):
        sel = (t >= ts - 1e-9) & (t <= te + 1e-9)
        tt = np.asarray(b["t_s"]) + ts
        hh = prev + np.asarray(b["heading_deg"])
        out[sel] = np.interp(t[sel], tt, hh, right=math.degrees(target))
        prev = math.degrees(target)
    return out


def write_figures(
    runs: dict[tuple, list[dict]], out: Path, n_seeds: int, figures=None, bounds: dict[str, list[dict]] | None = None
) -> list[str]:
    """fig*.png (paper mode) and fig*_realistic.png, each with its CSV."""
    written = []
    figures = figures if figures is not None else FIGURES
    for name, (scen, labels, title) in figures.items():
        for mode in ("paper", "realistic"):
            sc = scen[mode]
            present = [lab for lab in labels if (mode, sc, lab) in runs]
            if not present:
                continue
            first = runs[(mode, sc, present[0])][0]
            t = first["t"]
            stride = max(1, round(0.1 / float(t[1] - t[0])))
            hb, rb = [], []
            cols: dict[str, np.ndarray] = {
                "t_s": t[::stride],
                "reference_deg": np.degrees(first["reference"])[::stride],
            }
            for lab in present:
                lst = runs[(mode, sc, lab)]
                n = min(r["t"].size for r in lst)
                H = np.degrees(np.array([r["heading"][:n] for r in lst]))
                R = np.degrees(np.array([r["rudder"][:n] for r in lst]))
                tb = t[:n]
                h, rr = _band(lab, tb, H, stride), _band(lab, tb, R, stride)
                hb.append(h)
                rb.append(rr)
                m = h.t.size
                for suffix, arr in (
                    ("heading_median_deg", h.median),
                    ("heading_p10_deg", h.p10),
                    ("heading_p90_deg", h.p90),
                    ("rudder_median_deg", rr.median),
                    ("rudder_p10_deg", rr.p10),
                    ("rudder_p90_deg", rr.p90),
                ):
                    full = np.full(cols["t_s"].size, np.nan)
                    full[:m] = arr
                    cols[f"{lab}_{suffix}"] = full
            stem = name if mode == "paper" else f"{name}_realistic"
            extra = []
            if bounds and sc in bounds and mode == "realistic" and name != "fig7":
                bh = _bound_curve(SCENARIOS[sc], bounds[sc], cols["t_s"])
                cols["bound_heading_deg"] = bh
                extra.append(("time-optimal bound (settle in ±2 %)", cols["t_s"], bh))
            plot_bands(
                hb,
                rb,
                cols["t_s"],
                cols["reference_deg"],
                out / f"{stem}.png",
                f"{title}\n{mode} mode: {sc}, rudder {'unlimited' if mode == 'paper' else 'fast'}",
                n_seeds,
                extra=extra,
            )
            header = list(cols)
            write_csv(out / f"{stem}.csv", header, zip(*[cols[h] for h in header], strict=True))
            written += [f"{stem}.png", f"{stem}.csv"]
    return written
