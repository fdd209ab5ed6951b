"""Files of ``adpilot tune``: the preset (TOML), the result (JSON), history and response (CSV + PNG)."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..io import atomic_write_text, dumps_toml, write_csv, write_json
from .figures import _STYLE, save_figure

__all__ = ["write_tune"]


def write_tune(result, start_run, tuned_run, out: str | Path, meta: dict[str, Any], control_period_s: float) -> None:
    """Write controller.toml, tune.json, history.csv/png and response.csv/png into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    preset = {"type": "pid", **asdict(result.config), "control_period_s": control_period_s}
    header = (
        "# adpilot PID preset written by `adpilot tune`\n"
        f"# objective {meta['objective']}, scenario {meta['scenario']}, rudder {meta['rudder']}, "
        f"cost {result.cost:.6g} ({'feasible' if result.feasible else 'CONSTRAINTS VIOLATED'})\n"
    )
    atomic_write_text(out / "controller.toml", header + dumps_toml({"controller": preset}))
    summary = dict(meta)
    summary.update(
        {
            "format_version": 1,
            "tuned": asdict(result.config),
            "cost": result.cost,
            "feasible": result.feasible,
            "start": asdict(result.start_config),
            "start_cost": result.start_cost,
            "evaluations": result.evaluations,
            "per_seed_legs": result.per_seed,
            "history": result.history,
        }
    )
    write_json(out / "tune.json", summary)
    h = result.history
    write_csv(
        out / "history.csv",
        ("generation", "cost", "kp", "ki", "kd", "evaluations"),
        ((r["generation"], r["cost"], r["kp"], r["ki"], r["kd"], r["evaluations"]) for r in h),
    )
    with plt.rc_context(_STYLE):
        fig, ax = plt.subplots(figsize=(6.0, 3.8))
        if h:
            ax.plot([r["generation"] for r in h], [r["cost"] for r in h], "o-", ms=3)
        ax.set_xlabel("generation")
        ax.set_ylabel(f"best cost ({meta['objective']})")
        ax.set_yscale("log" if h and min(r["cost"] for r in h) > 0 else "linear")
        ax.set_title("adpilot tune: differential evolution")
        save_figure(fig, out / "history.png")
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.0, 5.2), sharex=True)
        a1.plot(tuned_run.t, np.degrees(tuned_run.reference), "k--", lw=1.0, label="set-point")
        for lab, r in (("start", start_run), ("tuned", tuned_run)):
            a1.plot(r.t, np.degrees(r.heading), lw=1.5, label=lab)
            a2.plot(r.t, np.degrees(r.rudder), lw=1.2, label=lab)
        a1.set_ylabel("heading ψ [deg]")
        a1.legend(frameon=False)
        a1.set_title(f"{meta['scenario']}, rudder {meta['rudder']}: start vs tuned PID (seed 0)")
        a2.set_ylabel("applied rudder δ [deg]")
        a2.set_xlabel("time t [s]")
        save_figure(fig, out / "response.png")
    n = min(start_run.t.size, tuned_run.t.size)
    write_csv(
        out / "response.csv",
        ("t_s", "reference_deg", "start_heading_deg", "tuned_heading_deg", "start_rudder_deg", "tuned_rudder_deg"),
        zip(
            tuned_run.t[:n],
            np.degrees(tuned_run.reference[:n]),
            np.degrees(start_run.heading[:n]),
            np.degrees(tuned_run.heading[:n]),
            np.degrees(start_run.rudder[:n]),
            np.degrees(tuned_run.rudder[:n]),
            strict=True,
        ),
    )
