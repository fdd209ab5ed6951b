"""``adpilot trials``: free-running trials (35° turning circle, 10/10 and 20/20 zig-zags) on any hull."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import ConfigError
from .common import _path, _rudder_override_flags

__all__ = ["cmd_trials", "register"]


def cmd_trials(args: argparse.Namespace) -> int:
    """``adpilot trials``: run, check against IMO MSC.137(76), write figure, CSV, JSON and a table."""
    from ..experiments.trials import run_trials
    from ..plant.actuator import RUDDER_PRESETS, rudder_for_ship
    from ..report.trials_report import trials_markdown, write_trials
    from .common import _rudder_flags, _ship_plant

    names = [x.strip() for x in args.ships.split(",")]
    if not names or any(not x for x in names):
        raise ConfigError("--ships", args.ships, "must be a comma-separated list of ship names or ship files")
    if args.rudder is not None and args.rudder not in RUDDER_PRESETS:
        raise ConfigError("--rudder", args.rudder, f"unknown preset; allowed: {sorted(RUDDER_PRESETS)}")
    plants = [(Path(n).stem if n.endswith(".toml") else n, _ship_plant(n)) for n in dict.fromkeys(names)]
    results = []
    for name, plant in plants:
        p = plant.particulars
        rudder = _rudder_flags(args, RUDDER_PRESETS[args.rudder or rudder_for_ship(p.length_m, p.speed_mps, name)])
        print(f"trials: {name} ({getattr(plant, 'kind', 'linear')}), rudder {rudder.name} ...", flush=True)
        results.append(run_trials(plant, rudder, args.dt, name=name))
    paths = write_trials(results, args.out)
    print(trials_markdown(results), end="")
    print(f"wrote {paths['png']}, {paths['svg'].name}, {paths['csv'].name}, {paths['json'].name}, {paths['md'].name}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``trials`` sub-command to ``sub``."""
    s = sub.add_parser("trials", help="free-running trials (turning circle, zig-zags) checked against IMO MSC.137(76)")
    s.add_argument(
        "--ships",
        default="kvlcc2,kvlcc2-mmg",
        help="comma-separated hulls: fleet names, nonlinear hulls (kvlcc2-mmg, mariner-nl) or ship files "
        "(default: kvlcc2,kvlcc2-mmg — the linear and the MMG model of one tanker)",
    )
    s.add_argument(
        "--rudder", help="rudder preset for every hull (default: each hull's class rule; a scale model its ship's)"
    )
    _rudder_override_flags(s)
    s.add_argument("--dt", type=float, default=None, help="integration step [s] (default: (L/U)/400)")
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    s.set_defaults(func=cmd_trials, flags={})
