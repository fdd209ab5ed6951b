"""``adpilot train``: pre-train a learning controller and save it."""

from __future__ import annotations

import argparse

from ..errors import ConfigError
from .common import (
    _count,
    _engine_flag,
    _name,
    _nonneg_int,
    _path,
    _rudder,
    _ship,
)

__all__ = ["cmd_train", "register"]


def _floats(text: str, field: str, n: int) -> tuple[float, ...]:
    try:
        vals = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise ConfigError(field, text, f"must be {n} comma-separated numbers") from None
    if len(vals) != n:
        raise ConfigError(field, text, f"must be {n} comma-separated numbers")
    return vals


def _curriculum(args: argparse.Namespace):
    from ..experiments.train import Curriculum
    from ..plant.ship.fleet import ORIGINAL_FLEET

    ships = ORIGINAL_FLEET if args.ships in (None, "all") else tuple(x.strip() for x in args.ships.split(","))
    lo, hi = _floats(args.step_range_deg, "--step-range-deg", 2)
    return Curriculum(
        ships=ships, step_range_deg=(lo, hi), legs=args.legs, leg_s=args.leg_s, log_uniform=not args.uniform_steps
    )


def cmd_train(args: argparse.Namespace) -> int:
    """``adpilot train``: pre-train a learning controller and save it."""
    from ..experiments.train import train_controller
    from ..plant.sea import disturbance_preset
    from ..sim.scenarios import get_scenario

    if (args.scenario is None) == (not args.curriculum):
        raise ConfigError("--scenario", args.scenario, "give --scenario or --curriculum (one of them)")
    if not args.curriculum and (args.ships is not None):
        raise ConfigError("--ships", args.ships, "only with --curriculum")
    ship = _ship(args.particulars)
    curriculum = _curriculum(args) if args.curriculum else None
    _, hist = train_controller(
        args.controller,
        get_scenario(args.scenario) if args.scenario is not None else None,
        ship=ship,
        rudder=_rudder(args.rudder),
        episodes=args.episodes,
        seed=args.seed,
        out=args.out,
        resume=args.resume,
        disturbance=disturbance_preset(args.disturbance),
        quiet=args.quiet,
        engine=args.engine,
        curriculum=curriculum,
        dt=args.dt,
    )
    wall = sum(h.get("wall_s", 0.0) for h in hist if isinstance(h, dict))
    print(f"trained {args.controller} for {len(hist)} episodes ({wall:.1f} s of episodes); saved to {args.out}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``train`` sub-command to ``sub``."""
    s = sub.add_parser("train", help="pre-train a learning controller over episodes and save it (.npz)")
    s.add_argument(
        "--controller", type=_name, required=True, help="learning controller preset (adhdp-rl, adhdp, parallel, ...)"
    )
    s.add_argument("--scenario", type=_name, help="repeat this scenario every episode (or use --curriculum)")
    s.add_argument(
        "--curriculum",
        action="store_true",
        help="random course changes (--step-range-deg, --legs, --leg-s) on random fleet ships (--ships)",
    )
    s.add_argument("--ships", help="fleet ships of the curriculum, comma-separated, or 'all' (default)")
    s.add_argument("--step-range-deg", default="5,180", metavar="LO,HI", help="course changes of the curriculum")
    s.add_argument("--uniform-steps", action="store_true", help="step sizes uniform, not log-uniform, in the range")
    s.add_argument("--legs", type=_count(100), default=2, help="course changes per curriculum episode")
    s.add_argument("--leg-s", type=float, default=150.0, help="length of each curriculum leg [s]")
    s.add_argument("--dt", type=float, help="integration step [s] (default: the run default)")
    s.add_argument("--rudder", required=True, choices=["unlimited", "fast", "solas", "small-craft"])
    s.add_argument("--episodes", type=_count(100_000), default=10)
    s.add_argument("--seed", type=_nonneg_int, default=0)
    s.add_argument("--particulars", type=_path, metavar="FILE")
    s.add_argument("--disturbance", default="default")
    s.add_argument("--resume", action="store_true", help="continue an interrupted training run in --out")
    s.add_argument("--quiet", action="store_true")
    _engine_flag(s)
    s.add_argument("--out", type=_path, required=True, metavar="FILE.npz")
    s.set_defaults(func=cmd_train, flags={"out": "--out", "seed": "--seed"})
