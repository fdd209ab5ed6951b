"""Write the files of one simulation run (``adpilot simulate``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..control.heading_filter import CLAIRVOYANT_FILTERS
from ..io import atomic_write_text, dumps_toml, write_csv, write_json
from ..metrics import leg_metrics
from .figures import plot_run

__all__ = ["TRACE_COLUMNS", "write_run"]

TRACE_COLUMNS = ("t_s", "heading_deg", "reference_deg", "rudder_cmd_deg", "rudder_deg", "yaw_rate_degps", "sway_mps")
#: The trace's further column in a sea state: the first-order wave yaw on the compass.
WAVE_COLUMN = "wave_yaw_deg"


def trace_columns(result) -> tuple[str, ...]:
    """The trace's columns: :data:`TRACE_COLUMNS`, and :data:`WAVE_COLUMN` for a run in waves."""
    return TRACE_COLUMNS + ((WAVE_COLUMN,) if "wave_yaw" in result.diagnostics else ())


def trace_rows(result) -> np.ndarray:
    """The trace as an array with :func:`trace_columns` (the heading is the hull's, the wave yaw apart)."""
    cols = [
        result.t,
        np.degrees(result.heading),
        np.degrees(result.reference),
        np.degrees(result.rudder_cmd),
        np.degrees(result.rudder),
        np.degrees(result.yaw_rate),
        result.sway,
    ]
    if "wave_yaw" in result.diagnostics:
        cols.append(np.degrees(result.diagnostics["wave_yaw"]))
    return np.column_stack(cols)


def write_run(result, out: str | Path, *, mode: str, settling_band: float = 0.02) -> dict[str, Any]:
    """Write metrics.json, trace.csv, config.toml and figure.png into ``out``; return the metrics."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    legs = leg_metrics(result, settling_band=settling_band)
    meta = {
        "adpilot_version": __version__,
        "format_version": 1,
        "mode": mode,
        "controller": result.config["controller"].get("name"),
        "scenario": result.config["scenario"]["name"],
        "rudder": result.config["rudder"]["name"],
        "seed": result.seed,
        "settling_band": settling_band,
        "heading_filter": result.config.get("simulation", {}).get("heading_filter", "none"),
        "clairvoyant": result.config.get("simulation", {}).get("heading_filter", "none") in CLAIRVOYANT_FILTERS,
        "events": list(result.events),
        "legs": legs,
    }
    write_json(out / "metrics.json", meta)
    rows = trace_rows(result)
    write_csv(out / "trace.csv", trace_columns(result), (tuple(float(x) for x in r) for r in rows))
    cfg = dict(result.config)
    cfg["mode"] = {"name": mode, "settling_band": settling_band}
    atomic_write_text(out / "config.toml", dumps_toml(cfg))
    title = f"{meta['controller']} on {meta['scenario']}, rudder {meta['rudder']} ({mode} mode), seed {result.seed}"
    if meta["clairvoyant"]:
        title += f", CLAIRVOYANT {meta['heading_filter']}"
    plot_run(result, out / "figure.png", title=title)
    return meta


def fmt(x: float, nd: int = 4) -> str:
    """Format a metric for tables ('—' for NaN)."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    return f"{x:.{nd}f}"
