"""``adpilot sweep``: a grid of runs × seeds into runs.sqlite."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import (
    _check_dask,
    _executor_flags,
    _path,
)

__all__ = ["cmd_sweep", "register"]


def cmd_sweep(args: argparse.Namespace) -> int:
    """``adpilot sweep``: a grid of runs × seeds into ``DIR/runs.sqlite``, then a summary."""
    from ..experiments.sweep import load_sweep, run_sweep, summarise

    _check_dask(args.dask)
    plan = load_sweep(args.file)
    s = run_sweep(plan, args.out, engine=args.engine, workers=args.workers, dask=args.dask, quiet=args.quiet)
    files = summarise(plan, args.out)
    st = ", ".join(f"{v} {k}" for k, v in sorted(s["status"].items())) or "none new"
    print(
        f"swept {plan.name}: {s['runs']} runs ({s['cached']} already stored, {s['ran']} run: {st}) in "
        f"{s['elapsed_s']:.1f} s; wrote {Path(args.out) / 'runs.sqlite'}, " + ", ".join(files)
    )
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` sub-command to ``sub``."""
    s = sub.add_parser("sweep", help="run a grid of runs × seeds (process pool or Dask) into DIR/runs.sqlite")
    s.add_argument("file", type=_path, metavar="FILE.toml", help="sweep file: [sweep] seeds, [base], [grid]")
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    _executor_flags(s)
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_sweep, flags={})
