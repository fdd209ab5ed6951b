"""``adpilot benchmark``: ships × manoeuvres × controllers against the time-optimal bound."""

from __future__ import annotations

import argparse

from ..errors import ConfigError
from .common import (
    _check_dask,
    _count,
    _executor_flags,
    _path,
)

__all__ = ["cmd_benchmark", "register"]


def cmd_benchmark(args: argparse.Namespace) -> int:
    """``adpilot benchmark``: ships × manoeuvres × controllers into a folder, and the leaderboard."""
    from ..experiments.benchmark import benchmark, parse_controllers, parse_ships

    _check_dask(args.dask)
    custom = args.ships is not None or args.rudder is not None
    ships = parse_ships(args.ships, args.rudder, args.disturbance) if custom else None
    if ships is not None and args.quick:
        raise ConfigError("--quick", "--ships", "the quick benchmark has its own ships; give --ships or --quick")
    seas = _parse_seas(args.seas)
    summary = benchmark(
        args.out,
        seas=seas,
        controllers=parse_controllers(args.controllers),
        ships=ships,
        disturbance=args.disturbance,
        quick=args.quick,
        seeds=args.seeds,
        workers=args.workers,
        dask=args.dask,
        engine=args.engine,
        quiet=args.quiet,
    )
    print(
        f"benchmark: {summary['cells']} cells × {len(summary['controllers'])} controllers × {summary['seeds']} seeds "
        f"({summary['ran']} runs now) in {summary['elapsed_s']:.1f} s into {args.out}: " + ", ".join(summary["files"])
    )
    return 0


def _parse_seas(text: str | None) -> tuple[str, ...] | None:
    """``--seas calm,ss3,ss5`` (default: the sea axis of the benchmark; ``none``: no sea cells)."""
    from ..experiments.cells import DISTURBANCES

    if text is None:
        return None
    if text.strip() == "none":
        return ()
    items = [t.strip() for t in text.split(",")]
    allowed = [d for d in DISTURBANCES if d not in ("default", "none")]
    for t in items:
        if t not in allowed:
            raise ConfigError("--seas", text, f"must be 'none' or a comma-separated list of {allowed}")
    return tuple(dict.fromkeys(items))


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``benchmark`` sub-command to ``sub``."""
    s = sub.add_parser("benchmark", help="ships × manoeuvres × controllers against the time-optimal bound")
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    s.add_argument(
        "--controllers",
        metavar="A,B,...",
        help="comma-separated presets, preset files, saved controllers, sb3:MODEL.zip or callable:MODULE:FUNCTION "
        "(default: pid-tuned,pid-cell,pid-nomoto,mpc,mpc-adaptive,learned,parallel,adhdp)",
    )
    s.add_argument(
        "--ships",
        metavar="A,B,FILE.toml",
        help="fleet names or particulars files (default: the whole fleet); a file's hull runs in its own time "
        "with the rudder of its class",
    )
    s.add_argument(
        "--rudder",
        choices=["fast", "solas", "small-craft"],
        help="one rudder for every ship (default: each ship's own: fast for the original nine, else by class)",
    )
    s.add_argument(
        "--disturbance",
        default="default",
        metavar="default|none",
        help="the fleet cells' noise: the paper's white noise (default) or none (calm water); the sea axis has its own",
    )
    s.add_argument(
        "--seas",
        metavar="calm,ss3,ss5|none",
        help="the sea axis's sea states, on the hulls of the sea fleet among the ships (default calm,ss3,ss5; "
        "none: no sea cells)",
    )
    s.add_argument("--quick", action="store_true", help="3 ships × 3 manoeuvres × 2 seeds (the CI smoke run)")
    s.add_argument("--seeds", type=_count(1000), default=None, help="seeds per cell (default 5; quick: 2)")
    _executor_flags(s)
    s.add_argument("--quiet", action="store_true", help="no progress lines")
    s.set_defaults(func=cmd_benchmark, flags={})
