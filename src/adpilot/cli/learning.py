"""``adpilot learning``: learning curves and the ablation."""

from __future__ import annotations

import argparse
import os

from .common import (
    _count,
    _engine_flag,
    _name,
    _path,
)

__all__ = ["cmd_learning", "register"]


def cmd_learning(args: argparse.Namespace) -> int:
    """``adpilot learning``: learning curves of ADHDP (and SAC) from random weights, or the ablation."""
    from ..experiments.learning import ablation, learning_curves

    if args.ablation:
        variants = tuple(v.strip() for v in args.variants.split(";")) if args.variants else None
        rows = ablation(
            args.out,
            seeds=args.seeds,
            episodes=args.episodes,
            eval_every=args.eval_every,
            variants=variants,
            workers=args.workers,
            quiet=args.quiet,
            engine=args.engine,
        )
        print(f"ablation: {len(rows)} trained controllers into {args.out} (ablation.md, ablation.csv)")
        return 0
    s = learning_curves(
        args.out,
        seeds=args.seeds,
        episodes=args.episodes,
        eval_every=args.eval_every,
        controller=args.controller,
        sac=not args.no_sac,
        workers=args.workers,
        quiet=args.quiet,
        engine=args.engine,
    )
    print(f"learning curves: {s['rows']} checkpoints in {s['adhdp_s'] + s['sac_s']:.1f} s into {args.out}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``learning`` sub-command to ``sub``."""
    s = sub.add_parser("learning", help="learning curves from random weights: ADHDP and SAC over training seeds")
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    s.add_argument("--controller", type=_name, default="adhdp-rl")
    s.add_argument("--seeds", type=_count(100), default=5)
    s.add_argument("--episodes", type=_count(100_000), default=100)
    s.add_argument("--eval-every", type=_count(100_000), default=20)
    s.add_argument("--no-sac", action="store_true", help="ADHDP only (SAC needs the optional extra sb3)")
    s.add_argument("--ablation", action="store_true", help="train the ablation variants instead (docs/learning.md)")
    s.add_argument("--variants", help="ablation variants to run, separated by ';' (default: all)")
    s.add_argument("--workers", type=_count(256), default=os.cpu_count() or 1)
    s.add_argument("--quiet", action="store_true")
    _engine_flag(s)
    s.set_defaults(func=cmd_learning, flags={"out": "--out"})
