"""``adpilot train-policy``: train the ``learned`` policy on random hulls (docs/learning.md)."""

from __future__ import annotations

import argparse
import sys

from ..errors import ConfigError
from .common import _count, _nonneg_int, _path

__all__ = ["cmd_train_policy", "register"]


def _float(s: str) -> float:
    try:
        return float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid number {s!r}") from None


def _pair(text: str, field: str) -> tuple[float, float]:
    from .train import _floats  # the CLI's one parser of comma-separated numbers

    lo, hi = _floats(text, field, 2)
    return lo, hi


def cmd_train_policy(args: argparse.Namespace) -> int:
    """``adpilot train-policy``: the cross-entropy policy search (:mod:`adpilot.experiments.policy_search`)."""
    from dataclasses import replace
    from pathlib import Path

    from ..experiments.policy_search import SearchConfig, train_policy
    from ..sim.batched import HullDistribution, load_distribution

    if not args.out.endswith(".json"):
        raise ConfigError("--out", args.out, "must end in .json (the policy file)")
    dist = load_distribution(args.distribution) if args.distribution else HullDistribution()
    if args.length_range_m:
        dist = replace(dist, length_m=_pair(args.length_range_m, "--length-range-m"))
    if args.step_range_deg:
        dist = replace(dist, step_deg=_pair(args.step_range_deg, "--step-range-deg"))
    cfg = SearchConfig(
        generations=args.generations,
        population=args.population,
        elite=args.elite if args.elite is not None else max(1, args.population // 4),
        episodes=args.episodes,
        validation_episodes=args.validation_episodes,
        eval_every=args.eval_every,
        legs=args.legs,
        leg_ship_times=args.leg_ship_times,
        seed=args.seed,
    )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    say = None if args.quiet else (lambda s: print(s, file=sys.stderr, flush=True))
    state = train_policy(args.out, cfg, dist, resume=args.resume, progress=say)
    print(
        f"train-policy: {state['generation']} generations, {state['transitions']:,} transitions in "
        f"{state['wall_s']:.1f} s; best validation score {state['best_validation']:.4f} "
        f"(generation {state['best_generation'] + 1}) -> {args.out}"
    )
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``train-policy`` sub-command to ``sub``."""
    s = sub.add_parser("train-policy", help="train the learned policy (any hull) by policy search on random hulls")
    s.add_argument("--out", type=_path, required=True, metavar="POLICY.json")
    s.add_argument("--generations", type=_count(100_000), default=30, help="default 30 (the shipped policy)")
    s.add_argument("--population", type=_count(4096), default=32, help="candidates per generation (default 32)")
    s.add_argument("--elite", type=_count(4096), default=None, help="how many lead the update (default population/4)")
    s.add_argument("--episodes", type=_count(100_000), default=128, help="random hulls per generation (default 128)")
    s.add_argument("--validation-episodes", type=_count(100_000), default=128)
    s.add_argument("--eval-every", type=_count(100_000), default=5)
    s.add_argument("--legs", type=_count(20), default=2, help="course changes per episode (default 2)")
    s.add_argument("--leg-ship-times", type=_float, default=10.0, help="each course change's window ÷ L/U (default 10)")
    s.add_argument(
        "--distribution",
        type=_path,
        metavar="FILE.toml|FILE.json",
        help="the training distribution ([distribution] name = [low, high]; docs/learning.md)",
    )
    s.add_argument("--length-range-m", metavar="LOW,HIGH", help="hull lengths drawn (overrides the distribution's)")
    s.add_argument("--step-range-deg", metavar="LOW,HIGH", help="course changes drawn (overrides the distribution's)")
    s.add_argument("--seed", type=_nonneg_int, default=0)
    s.add_argument("--resume", action="store_true", help="continue from POLICY.search.json (bit for bit)")
    s.add_argument("--quiet", action="store_true", help="no progress lines")
    s.set_defaults(func=cmd_train_policy)
