"""``adpilot reproduce``: the paper's experiments into a folder."""

from __future__ import annotations

import argparse
import os

from .common import (
    _check_dask,
    _count,
    _engine_flag,
    _path,
)

__all__ = ["cmd_reproduce", "register"]


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``adpilot reproduce``: the paper, reproduced into a folder."""
    from ..experiments.reproduce import reproduce

    _check_dask(args.dask)
    summary = reproduce(
        args.out,
        seeds=args.seeds,
        quick=args.quick,
        quiet=args.quiet,
        workers=args.jobs,
        extra_controllers=tuple(args.controller or ()),
        engine=args.engine,
        dask=args.dask,
    )
    print(
        f"reproduced with {summary['seeds']} seeds in {summary['elapsed_s']:.1f} s into {args.out}: "
        + ", ".join(summary["files"])
    )
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` sub-command to ``sub``."""
    s = sub.add_parser("reproduce", help="reproduce the paper's experiments into a folder")
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    s.add_argument("--seeds", type=_count(1000), default=20, help="number of seeds (default 20, at most 1000)")
    s.add_argument("--quick", action="store_true", help="short smoke version (3 seeds)")
    s.add_argument("--quiet", action="store_true", help="no progress lines")
    s.add_argument(
        "--jobs",
        type=_count(256),
        default=min(2, os.cpu_count() or 1),
        help="worker processes (default: up to 2); results do not depend on it",
    )
    s.add_argument(
        "--controller",
        action="append",
        type=_path,
        metavar="FILE",
        help="also run a saved controller (.npz from adpilot train), in the mode of its rudder",
    )
    s.add_argument("--dask", metavar="local|ADDRESS", help="run on Dask: 'local' (a LocalCluster) or tcp://HOST:PORT")
    _engine_flag(s)
    s.set_defaults(func=cmd_reproduce, flags={})
