"""Files of ``adpilot bound``: JSON summary, optimal trajectories (CSV), a figure (PNG)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..io import write_csv, write_json
from ..sim.result import BoundResult
from .figures import _STYLE, save_figure

__all__ = ["write_bound"]


def write_bound(results: dict[str, BoundResult], out: str | Path, meta: dict[str, Any]) -> dict[str, Any]:
    """Write summary.json, <kind>.csv and bound.png into ``out``; return the summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = dict(meta)
    summary["format_version"] = 1
    summary["times_s"] = {k: r.time_s for k, r in results.items()}
    summary["grid_step_s"] = {k: r.h for k, r in results.items()}
    for kind, r in results.items():
        n = r.rudder.size
        rud = np.append(r.rudder, r.rudder[-1] if n else 0.0)
        rows = zip(
            r.t, np.degrees(r.states[:, 2]), np.degrees(rud), np.degrees(r.states[:, 1]), r.states[:, 0], strict=True
        )
        write_csv(
            out / f"{kind}.csv",
            ("t_s", "heading_deg", "rudder_deg", "yaw_rate_degps", "sway_mps"),
            (tuple(float(v) for v in row) for row in rows),
        )
    write_json(out / "summary.json", summary)
    with plt.rc_context(_STYLE):
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.0, 5.5), sharex=True)
        a1.axhline(meta["to_deg"], color="k", ls="--", lw=1.0, label="target")
        for kind, r in results.items():
            if r.rudder.size == 0:
                continue
            label = f"{kind}: {r.time_s:.2f} s"
            (ln,) = a1.plot(r.t, np.degrees(r.states[:, 2]), lw=1.5, label=label)
            a2.step(r.t[:-1], np.degrees(r.rudder), where="post", lw=1.2, color=ln.get_color(), label=kind)
        a1.set_ylabel("heading ψ [deg]")
        rate = meta["max_rate_degps"]
        a1.set_title(
            f"Time-optimal bounds, {meta['from_deg']:g}° → {meta['to_deg']:g}°, "
            f"|δ| ≤ {meta['max_angle_deg']:g}°, |δ̇| ≤ " + ("∞" if not math.isfinite(rate) else f"{rate:g} °/s")
        )
        a1.legend(frameon=False, fontsize=8)
        a2.set_ylabel("rudder δ [deg]")
        a2.set_xlabel("time t [s]")
        save_figure(fig, out / "bound.png")
    return summary
