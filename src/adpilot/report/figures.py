"""Figures: functions that take results (or precomputed bands) and draw; they compute nothing.

Matplotlib is used with the non-interactive Agg backend. Degrees only here, at the edge.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ..io import atomic_write_bytes

__all__ = ["Band", "SweepCurve", "plot_bands", "plot_heatmap", "plot_run", "plot_sweep", "save_figure"]

_STYLE = {
    "figure.dpi": 100,
    "savefig.dpi": 200,
    "font.size": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
}


def save_figure(fig: plt.Figure, path: str | Path) -> None:
    """Save atomically (PNG or SVG by suffix) and close."""
    import io

    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=path.suffix.lstrip(".") or "png", bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def plot_run(result, path: str | Path, title: str | None = None) -> None:
    """Heading and set-point (top), commanded and applied rudder (bottom) of one run."""
    with plt.rc_context(_STYLE):
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.0, 5.2), sharex=True)
        t = result.t
        ax1.plot(t, np.degrees(result.reference), "k--", lw=1.0, label="set-point")
        ax1.plot(t, np.degrees(result.heading), lw=1.5, label="heading")
        ax1.set_ylabel("heading ψ [deg]")
        ax1.legend(loc="best", frameon=False)
        ax2.plot(t, np.degrees(result.rudder_cmd), lw=0.8, alpha=0.7, label="commanded")
        ax2.plot(t, np.degrees(result.rudder), lw=1.3, label="applied")
        ax2.set_ylabel("rudder δ [deg]")
        ax2.set_xlabel("time t [s]")
        ax2.legend(loc="best", frameon=False)
        if title:
            ax1.set_title(title)
        save_figure(fig, path)


@dataclass(frozen=True)
class Band:
    """A median curve with a p10–p90 band over seeds (degrees, for plotting)."""

    label: str
    t: np.ndarray
    median: np.ndarray
    p10: np.ndarray
    p90: np.ndarray


def plot_bands(
    heading: Sequence[Band],
    rudder: Sequence[Band],
    reference_t: np.ndarray,
    reference_deg: np.ndarray,
    path: str | Path,
    title: str,
    n_seeds: int,
    extra: Sequence[tuple[str, np.ndarray, np.ndarray]] = (),
) -> None:
    """The paper's layout: heading responses vs the set-point (top), rudder traces (bottom).

    ``extra`` holds further heading curves (label, t, heading_deg), e.g. a time-optimal bound.
    """
    with plt.rc_context(_STYLE):
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True, height_ratios=[3, 2])
        ax1.plot(reference_t, reference_deg, "k--", lw=1.0, label="set-point")
        starts = [float(b.median[0]) for b in heading]
        lo = min(float(np.min(reference_deg)), *starts) - 20.0
        hi = max(float(np.max(reference_deg)), *starts) + 45.0
        for b in heading:
            off = bool(np.any((b.median < lo) | (b.median > hi)))
            label = f"{b.label} (median{', leaves the plot' if off else ''})"
            (line,) = ax1.plot(b.t, b.median, lw=1.6, label=label)
            ax1.fill_between(b.t, b.p10, b.p90, color=line.get_color(), alpha=0.2, lw=0)
        for label, t, y in extra:
            ax1.plot(t, y, color="0.35", ls=":", lw=1.6, label=label)
        ax1.set_ylim(lo, hi)
        ax1.set_ylabel("heading ψ [deg]")
        ax1.set_title(f"{title}\n(median over {n_seeds} seeds, band p10–p90)")
        ax1.legend(loc="best", frameon=False, fontsize=8)
        for b in rudder:
            (line,) = ax2.plot(b.t, b.median, lw=1.2, label=b.label)
            ax2.fill_between(b.t, b.p10, b.p90, color=line.get_color(), alpha=0.2, lw=0)
        peak = max((float(np.max(np.abs(b.median))) for b in rudder), default=0.0)
        if peak > 1000.0:  # paper mode: derivative kicks of 10⁵ degrees; keep small angles readable
            ax2.set_yscale("symlog", linthresh=10.0)
            ax2.set_ylabel("applied rudder δ [deg] (symlog)")
        else:
            ax2.set_ylabel("applied rudder δ [deg]")
        ax2.set_xlabel("time t [s]")
        ax2.legend(loc="best", frameon=False, fontsize=8)
        save_figure(fig, path)


@dataclass(frozen=True)
class SweepCurve:
    """One metric against one swept parameter: median and p10–p90 at each value (for plotting)."""

    metric: str
    label: str
    x: Sequence
    median: np.ndarray
    p10: np.ndarray
    p90: np.ndarray


def plot_sweep(curves: Sequence[SweepCurve], parameter: str, path: str | Path, title: str) -> None:
    """A grid of panels, one per metric, each with a median line and a p10–p90 band per curve.

    Numeric parameter values go on a numeric axis (logarithmic when they span more than 50×); other
    values (names, tables) on a categorical one, in the order given.
    """
    metrics = list(dict.fromkeys(c.metric for c in curves))
    if not metrics:
        return
    xs = [x for c in curves for x in c.x]
    numeric = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs)
    cats = list(dict.fromkeys(str(x) for x in xs))
    ncol = min(4, len(metrics))
    nrow = -(-len(metrics) // ncol)
    with plt.rc_context(_STYLE):
        fig, axes = plt.subplots(nrow, ncol, figsize=(3.4 * ncol, 2.6 * nrow), squeeze=False)
        for ax, m in zip(axes.ravel(), metrics, strict=False):
            for c in (c for c in curves if c.metric == m):
                if numeric:
                    x = np.array(c.x, dtype=float)
                    order = np.argsort(x)
                else:
                    x = np.array([cats.index(str(v)) for v in c.x], dtype=float)
                    order = np.argsort(x)
                (line,) = ax.plot(x[order], c.median[order], marker="o", ms=3, lw=1.3, label=c.label)
                ax.fill_between(x[order], c.p10[order], c.p90[order], color=line.get_color(), alpha=0.2, lw=0)
            if numeric and min(xs) > 0 and max(xs) / min(xs) > 50:
                ax.set_xscale("log")
            if not numeric:
                ax.set_xticks(range(len(cats)), cats, rotation=30, ha="right", fontsize=7)
            ax.set_title(m, fontsize=9)
            ax.set_xlabel(parameter, fontsize=8)
        for ax in axes.ravel()[len(metrics) :]:
            ax.set_visible(False)
        handles, labels = axes.ravel()[0].get_legend_handles_labels()
        if len(labels) <= 12:
            fig.legend(handles, labels, loc="lower center", ncol=min(4, len(labels)), frameon=False, fontsize=8)
        fig.suptitle(title)
        fig.tight_layout(rect=(0, 0.06 if len(labels) <= 12 else 0, 1, 0.97))
        save_figure(fig, path)


def plot_heatmap(
    values: np.ndarray,
    rows: Sequence[str],
    cols: Sequence[str],
    marks: Sequence[Sequence[str]],
    path: str | Path,
    *,
    title: str,
    colorbar_label: str,
    vmax: float = 4.0,
    groups: Sequence[tuple[str, int, int]] = (),
) -> None:
    """A controllers × cells heatmap of ratios ≥ 1 (log colour scale up to ``vmax``; NaN/inf drawn at ``vmax``).

    ``marks[i][j]`` is drawn in cell (i, j) (e.g. "×" for an overshoot above the limit, "∞" for never
    settled); ``groups`` are (label, first column, last column) spans labelled above the map.
    """
    from matplotlib.colors import LogNorm

    v = np.array(values, dtype=float)
    v = np.where(np.isfinite(v), np.clip(v, 1.0, vmax), vmax)
    with plt.rc_context({**_STYLE, "axes.grid": False}):
        w = max(6.0, 0.22 * len(cols) + 2.5)
        h = max(2.5, 0.42 * len(rows) + 1.8)
        fig, ax = plt.subplots(figsize=(w, h))
        im = ax.imshow(v, aspect="auto", cmap="viridis_r", norm=LogNorm(vmin=1.0, vmax=vmax))
        ax.set_yticks(range(len(rows)), rows)
        ax.set_xticks(range(len(cols)), cols, rotation=90, fontsize=7)
        numbers = len(cols) <= 30
        for i in range(len(rows)):
            for j in range(len(cols)):
                raw = float(values[i][j])
                txt = (
                    marks[i][j]
                    if not numbers
                    else (f"{raw:.2f}" if np.isfinite(raw) else "") + (f" {marks[i][j]}" if marks[i][j] else "")
                )
                if txt.strip():
                    dark = v[i, j] > vmax**0.5
                    ax.text(j, i, txt.strip(), ha="center", va="center", fontsize=7, color="white" if dark else "black")
        top = ax.secondary_xaxis("top")
        top.set_xticks([(a + b) / 2.0 for _, a, b in groups], [g for g, _, _ in groups], fontsize=8)
        top.tick_params(length=0)
        for _, a, _ in groups:
            if a > 0:
                ax.axvline(a - 0.5, color="white", lw=1.5)
        cb = fig.colorbar(im, ax=ax, fraction=0.025, pad=0.01)
        ticks = [t for t in (1.0, 1.1, 1.25, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0) if t <= vmax]
        cb.set_ticks(ticks, labels=[f"{t:g}" for t in ticks])
        cb.minorticks_off()
        cb.set_label(colorbar_label)
        ax.set_title(title, fontsize=9, pad=22)
        save_figure(fig, path)


def plot_learning_curves(summary: Sequence[dict], path: str | Path) -> None:
    """Leaderboard score against training episodes: median and p10–p90 band per algorithm (log y).

    ``summary`` rows carry ``algo``, ``episode``, ``score_median``, ``score_p10``, ``score_p90`` and
    ``seeds`` (from :func:`adpilot.experiments.learning.curve_summary`); nothing is computed here.
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for algo in dict.fromkeys(r["algo"] for r in summary):
        rows = sorted((r for r in summary if r["algo"] == algo), key=lambda r: r["episode"])
        ep = [r["episode"] for r in rows]
        med = [r["score_median"] for r in rows]
        line = ax.plot(ep, med, marker="o", label=f"{algo} (median of {rows[0]['seeds']} seeds)")[0]
        ax.fill_between(
            ep, [r["score_p10"] for r in rows], [r["score_p90"] for r in rows], color=line.get_color(), alpha=0.2
        )
    ax.axhline(1.0, color="k", lw=0.8, ls=":", label="time-optimal bound")
    ax.set_yscale("log")
    from matplotlib.ticker import FormatStrFormatter

    ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
    ax.yaxis.set_minor_formatter(FormatStrFormatter("%g"))
    ax.set_xlabel("training episodes (300 s each)")
    ax.set_ylabel("score: geomean settling ÷ bound")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, path)


def plot_tradeoff(points: Sequence[dict], path: str | Path, title: str) -> None:
    """Course keeping: heading RMS against rudder rate RMS, a marker per controller and sea state.

    ``points`` rows carry ``controller``, ``sea``, ``rudder_rate_rms_degps`` and ``heading_rms_deg``
    (medians, computed by the leaderboard); nothing is computed here. The lower left is better on both
    counts: the classic trade-off of autopilot design.
    """
    markers = ["o", "s", "^", "D", "v", "P", "X"]
    seas = list(dict.fromkeys(p["sea"] for p in points))
    with plt.rc_context(_STYLE):
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        colors: dict[str, Any] = {}
        for p in points:
            c = p["controller"]
            x, y = p["rudder_rate_rms_degps"], p["heading_rms_deg"]
            if not (np.isfinite(x) and np.isfinite(y)):
                continue
            kw = {"color": colors[c]} if c in colors else {}
            h = ax.scatter(x, y, marker=markers[seas.index(p["sea"]) % len(markers)], s=36, **kw)
            colors.setdefault(c, h.get_facecolor()[0])
        from matplotlib.lines import Line2D

        handles = [Line2D([], [], ls="", marker="o", color=col, label=c) for c, col in colors.items()]
        handles += [
            Line2D([], [], ls="", marker=markers[i % len(markers)], color="0.4", label=s) for i, s in enumerate(seas)
        ]
        ax.legend(handles=handles, fontsize=7, ncol=2)
        ax.set_xlabel("rudder rate RMS [°/s]")
        ax.set_ylabel("heading error RMS [°] (compass: hull + wave yaw)")
        ax.set_title(title, fontsize=9)
        save_figure(fig, path)
