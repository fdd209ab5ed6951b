"""``adpilot adapt``: the ship changes mid-run."""

from __future__ import annotations

import argparse

from ..errors import ConfigError
from .common import (
    _count,
    _engine_flag,
    _path,
)

__all__ = ["cmd_adapt", "register"]


def cmd_adapt(args: argparse.Namespace) -> int:
    """``adpilot adapt``: the online-adaptation scenarios (the ship changes mid-run)."""
    from ..experiments.learning import adaptation, adaptation_summary
    from ..sim import RunSpec

    ctrls: dict[str, str] = {}
    for item in args.controllers.split(","):
        label, _, spec = item.strip().partition("=")
        if not label or not spec:
            raise ConfigError("--controllers", args.controllers, "must be LABEL=SPEC pairs separated by commas")
        RunSpec.create(spec, rudder="fast")  # a clear error here
        ctrls[label] = spec
    rows = adaptation(args.out, ctrls, seeds=args.seeds, quiet=args.quiet, engine=args.engine)
    for r in adaptation_summary(rows):
        print(
            f"{r['scenario']:14s} {r['controller']:16s} settling÷bound after {r['ratio_after_median']:.3f}, "
            f"IAE {r['iae_after_median_rad_s']:.2f} rad·s, settled {100 * r['settled_share']:.0f} %"
        )
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``adapt`` sub-command to ``sub``."""
    s = sub.add_parser("adapt", help="online adaptation: the ship changes mid-run (speed, rudder, centre of gravity)")
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    s.add_argument(
        "--controllers",
        required=True,
        help="LABEL=SPEC pairs, e.g. on=trained.npz,pid=pid-tuned (a saved controller, a preset or a file)",
    )
    s.add_argument("--seeds", type=_count(100), default=5)
    s.add_argument("--quiet", action="store_true")
    _engine_flag(s)
    s.set_defaults(func=cmd_adapt, flags={"out": "--out"})
