"""``adpilot limit``: the course-keeping limit J* of a hull in a sea state, and its frontier over λ."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..errors import ConfigError

__all__ = ["cmd_limit", "register"]


def cmd_limit(args: argparse.Namespace) -> int:
    """``adpilot limit``: J* (the LQG optimum of the steering criterion) and its frontier."""
    from ..experiments.keeping_limit import frontier, keeping_limit
    from ..io import write_csv, write_json
    from ..plant.sea import SEA_PRESETS
    from .common import _ship_plant

    if args.sea not in SEA_PRESETS or SEA_PRESETS[args.sea].is_calm:
        waves = [k for k, v in SEA_PRESETS.items() if not v.is_calm]
        raise ConfigError("--sea", args.sea, f"must be a sea state with waves or wind: one of {waves}")
    from ..plant.sensors import SENSORS

    if args.sensors not in SENSORS:
        raise ConfigError("--sensors", args.sensors, f"must be one of {list(SENSORS)}")
    if not (math.isfinite(args.period_s) and 0.01 <= args.period_s <= 10.0):
        raise ConfigError("--period-s", args.period_s, "must be in [0.01, 10] s (the sampling of the instruments)")
    plant = _ship_plant(args.particulars)
    sea = SEA_PRESETS[args.sea]
    k = keeping_limit(plant, sea, lam=args.lam, sensors=args.sensors, period_s=args.period_s, check=True)
    deg2 = math.degrees(1.0) ** 2
    name = args.particulars or "paper"
    lin = " (its linearisation's: on a nonlinear hull no bound)" if k["linearised"] else ""
    print(
        f"{name} in {args.sea}, λ = {args.lam:g}, {args.sensors} instruments sampled every {args.period_s:g} s{lin}: "
        f"J* = {k['J'] * deg2:.4g} deg² (spectral check {k['J_spectral'] * deg2:.4g}), heading RMS "
        f"{math.sqrt(k['heading_var']) * math.degrees(1):.3g}°, rudder {math.degrees(k['rudder_mean']):+.3g}° mean "
        f"± {math.sqrt(k['rudder_var']) * math.degrees(1):.3g}°, rate RMS "
        f"{math.sqrt(k['rudder_rate_var']) * math.degrees(1):.3g} °/s"
    )
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "limit.json", {"format_version": 1, "ship": name, "sea": args.sea, **k})
        rows = frontier(plant, sea, sensors=args.sensors, period_s=args.period_s)
        cols = list(rows[0])
        write_csv(out / "frontier.csv", cols, ([r[c] for c in cols] for r in rows))
        print(f"wrote {out / 'limit.json'}, frontier.csv")
    return 0


def _lam(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(x) and x > 0.0):
        raise argparse.ArgumentTypeError(f"{text!r}: λ must be a finite number > 0")
    return x


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``limit`` sub-command to ``sub``."""
    s = sub.add_parser("limit", help="the course-keeping limit J* of a hull in a sea (LQG), and its frontier over λ")
    s.add_argument("--particulars", metavar="SHIP", help="a fleet or nonlinear hull's name, or a ship file")
    s.add_argument("--sea", default="ss5", help="sea state (default ss5)")
    s.add_argument("--lambda", dest="lam", type=_lam, default=0.1, help="the criterion's rudder weight (default 0.1)")
    s.add_argument("--sensors", default="marine", help="instruments: ideal | marine (default marine)")
    s.add_argument("--period-s", type=float, default=0.05, help="sampling period [s] (default 0.05)")
    s.add_argument("--out", help="write limit.json and the frontier (frontier.csv) here")
    s.set_defaults(func=cmd_limit)
