"""Write the free-running trials: track and time-history figure (PNG, SVG), the data as CSV, a JSON summary.

The figure takes :class:`~adpilot.experiments.trials.TrialsResult` objects and draws them (one
colour per hull, so a linear hull's trials sit next to a nonlinear one's); it computes nothing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..io import write_csv, write_json

__all__ = ["plot_trials", "trials_markdown", "write_trials"]

_CSV_HEADER = ("ship", "model", "trial", "t_s", "x_m", "y_m", "heading_deg", "rudder_deg", "u_mps", "v_mps", "r_degps")


def plot_trials(results: Sequence, path: str | Path) -> None:
    """Turning-circle tracks in ship lengths (left), 10/10 and 20/20 zig-zag headings and rudder (right)."""
    import matplotlib.pyplot as plt

    from .figures import _STYLE, save_figure

    with plt.rc_context(_STYLE):
        fig = plt.figure(figsize=(11.0, 5.6))
        ax_t = fig.add_subplot(1, 2, 1)
        ax_z10 = fig.add_subplot(2, 2, 2)
        ax_z20 = fig.add_subplot(2, 2, 4, sharex=ax_z10)
        for i, res in enumerate(results):
            col = f"C{i}"
            label = f"{res.ship} ({res.model})"
            L, U = res.length_m, res.speed_mps
            runs = {r.name: r for r in res.runs}
            tc = runs["turning-35"]
            ax_t.plot(tc.states[:, 5] / L, tc.states[:, 4] / L, color=col, lw=1.5, label=label)
            for name, ax in (("zigzag-10", ax_z10), ("zigzag-20", ax_z20)):
                z = runs[name]
                tt = z.t * U / L
                ax.plot(tt, np.degrees(z.states[:, 2]), color=col, lw=1.5, label=f"{label} heading")
                ax.plot(tt, np.degrees(z.rudder) * _sign(z), color=col, lw=0.9, ls="--")
        ax_t.set_xlabel("transfer y / L")
        ax_t.set_ylabel("advance x / L")
        ax_t.set_aspect("equal", adjustable="datalim")
        ax_t.set_title("35° turning circle to starboard")
        ax_t.legend(loc="lower right", fontsize=8)
        for ax, t, a in ((ax_z10, "10°/10° zig-zag", 10.0), (ax_z20, "20°/20° zig-zag", 20.0)):
            ax.set_ylim(-4.0 * a, 4.0 * a)  # a heading that ran away leaves the axes (the table says so)
            ax.set_ylabel("heading, rudder* [deg]")
            ax.set_title(t + " (solid: heading; dashed: rudder, *as a starboard angle)", fontsize=9)
        ax_z20.set_xlabel("time t U / L (ship lengths sailed)")
        fig.tight_layout()
        save_figure(fig, path)


def _sign(run) -> float:
    """+1 if the trial's first rudder was positive (rudder drawn as a starboard angle)."""
    nz = run.rudder[np.abs(run.rudder) > 1e-9]
    return 1.0 if nz.size == 0 or nz[0] > 0 else -1.0


def trials_markdown(results: Sequence) -> str:
    """A table of the trials' measures and IMO verdicts, one column per hull."""
    head = "| | " + " | ".join(f"{r.ship} ({r.model})" for r in results) + " |"
    rows = [head, "|---|" + "---|" * len(results)]
    s = [r.summary() for r in results]
    keys = [
        ("turning-35", "advance_L", "advance / L", "{:.2f}"),
        ("turning-35", "tactical_diameter_L", "tactical diameter / L", "{:.2f}"),
        ("turning-35", "transfer_L", "transfer / L", "{:.2f}"),
        ("turning-35", "steady_diameter_L", "steady turning diameter / L", "{:.2f}"),
        ("turning-35", "steady_speed_ratio", "steady speed / approach speed", "{:.2f}"),
        ("turning-35", "steady_yaw_rate_prime", "steady r' = rL/U", "{:.2f}"),
        ("turning-35", "steady_drift_deg", "steady drift angle [deg]", "{:.1f}"),
        ("zigzag-10", "first_overshoot_deg", "10/10 first overshoot [deg]", "{:.1f}"),
        ("zigzag-10", "second_overshoot_deg", "10/10 second overshoot [deg]", "{:.1f}"),
        ("zigzag-10", "distance_at_execute_L", "distance to 10° heading change / L", "{:.2f}"),
        ("zigzag-20", "first_overshoot_deg", "20/20 first overshoot [deg]", "{:.1f}"),
        ("zigzag-20", "second_overshoot_deg", "20/20 second overshoot [deg]", "{:.1f}"),
    ]
    for trial, key, label, fmt in keys:
        vals = [x["trials"][trial][key] for x in s]
        rows.append(f"| {label} | " + " | ".join("–" if not math.isfinite(v) else fmt.format(v) for v in vals) + " |")
    rows.append(
        "| IMO MSC.137(76) | "
        + " | ".join(
            "all met"
            if x["imo_all_met"]
            else "fails: " + "; ".join(c["criterion"] for c in x["imo_msc137"] if not c["met"])
            for x in s
        )
        + " |"
    )
    return "\n".join(rows) + "\n"


def write_trials(results: Sequence, out: str | Path) -> dict[str, Path]:
    """``trials.png``, ``trials.svg``, ``trials.csv`` (every sample of every trial), ``trials.json``, ``trials.md``."""
    from ..io import atomic_write_text

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for res in results:
        for run in res.runs:
            S = run.states
            for k in range(len(run.t)):
                rows.append(
                    (
                        res.ship,
                        res.model,
                        run.name,
                        f"{run.t[k]:.6g}",
                        f"{S[k, 4]:.8g}",
                        f"{S[k, 5]:.8g}",
                        f"{math.degrees(S[k, 2]):.8g}",
                        f"{math.degrees(run.rudder[k]):.8g}",
                        f"{S[k, 3]:.8g}",
                        f"{S[k, 0]:.8g}",
                        f"{math.degrees(S[k, 1]):.8g}",
                    )
                )
    paths = {k: out / f"trials.{k}" for k in ("csv", "json", "png", "svg", "md")}
    write_csv(paths["csv"], _CSV_HEADER, rows)
    write_json(paths["json"], {"format_version": 1, "ships": [r.summary() for r in results]})
    plot_trials(results, paths["png"])
    plot_trials(results, paths["svg"])
    atomic_write_text(paths["md"], trials_markdown(results))
    return paths
