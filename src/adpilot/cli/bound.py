"""``adpilot bound``: time-optimal bounds by LP."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..errors import ConfigError, check_in_range
from .common import (
    MAX_RUDDER_ANGLE_DEG,
    MAX_RUDDER_RATE_DEGPS,
    _deg_limit,
    _path,
    _rudder,
)

__all__ = ["cmd_bound", "register"]


def _limits(args: argparse.Namespace):
    from ..plant.actuator import RudderLimits

    if args.max_angle_deg is not None or args.max_rate_degps is not None:
        base = _rudder(args.rudder) if args.rudder else RudderLimits()
        angle = (
            _deg_limit("--max-angle-deg", args.max_angle_deg, MAX_RUDDER_ANGLE_DEG)
            if args.max_angle_deg is not None
            else base.max_angle_rad
        )
        rate = (
            _deg_limit("--max-rate-degps", args.max_rate_degps, MAX_RUDDER_RATE_DEGPS)
            if args.max_rate_degps is not None
            else base.max_rate_radps
        )
        return RudderLimits(angle, rate, name="custom")
    return _rudder(args.rudder or "fast")


def cmd_bound(args: argparse.Namespace) -> int:
    """``adpilot bound``: time-optimal bounds by linear programming."""
    from ..experiments.bound import time_optimal_bounds
    from ..report.bound_report import write_bound
    from ..sim.scenarios import HEADING_RANGE_DEG

    check_in_range("--from-deg", args.from_deg, *HEADING_RANGE_DEG)
    check_in_range("--to-deg", args.to_deg, *HEADING_RANGE_DEG)
    check_in_range("--band", args.band, 0.0, 1.0, lo_open=True, hi_open=True)
    check_in_range("--grid-s", args.grid_s, 0.01, 10.0)
    if args.tail_s is not None:
        check_in_range("--tail-s", args.tail_s, 0.0, 1000.0, lo_open=True)
    if args.from_deg == args.to_deg:
        raise ConfigError("--to-deg", args.to_deg, "must differ from --from-deg")
    from ..plant.ship.nonlinear import NonlinearShip, control_model
    from .common import _ship_plant

    plant = _ship_plant(args.particulars)
    ship = control_model(plant)
    lim = _limits(args)
    if not math.isfinite(lim.max_angle_rad):
        raise ConfigError("--rudder", lim.name, "a bound needs a finite angle limit (fast, solas or --max-angle-deg)")
    case = (math.radians(args.from_deg), math.radians(args.to_deg), lim.max_angle_rad, lim.max_rate_radps)
    res = time_optimal_bounds(ship.A, ship.B, *case, band=args.band, grid_s=args.grid_s, tail_s=args.tail_s)
    meta = {
        "from_deg": args.from_deg,
        "to_deg": args.to_deg,
        "max_angle_deg": math.degrees(lim.max_angle_rad),
        "max_rate_degps": math.degrees(lim.max_rate_radps),
        "band": args.band,
        "grid_s": args.grid_s,
        "tail_s": res["settle-in-band"].tail_s,
        "tail_auto": args.tail_s is None,
        "tail_converged": res["settle-in-band"].tail_converged,
        "ship": plant.hull.to_dict() if isinstance(plant, NonlinearShip) else ship.particulars.to_dict(),
    }
    nonlinear = None
    if isinstance(plant, NonlinearShip):  # the LP is the linearisation's; the nonlinear model's own bound too
        from ..experiments.bound_nonlinear import casadi_available, min_time_settle_in_band_nonlinear

        if casadi_available():
            nb = min_time_settle_in_band_nonlinear(plant, *case, band=args.band, grid_s=args.grid_s, tail_s=args.tail_s)
            nonlinear = {
                "settle_in_band_s": nb.time_s,
                "status": nb.status,
                "linearised_s": nb.linearised_s,
                "tail_s": nb.tail_s,
                "tail_converged": bool(nb.info.get("tail_converged", False)),
            }
        else:
            nonlinear = {
                "settle_in_band_s": math.nan,
                "status": "CasADi is not installed (pip install 'adpilot[nonlinear]')",
            }
        meta["nonlinear"] = nonlinear
    s = write_bound(res, args.out, meta)
    for k, v in s["times_s"].items():
        print(f"{k}: {v:.2f} s" if math.isfinite(v) else f"{k}: not reachable within the LP horizon")
    if nonlinear is not None:
        t = nonlinear["settle_in_band_s"]
        print(
            f"{plant.hull.name} is a nonlinear hull: the bounds above are its linearisation's (LP); "
            + (
                f"settle-in-band on the nonlinear model (IPOPT): {t:.2f} s, tail {nonlinear['tail_s']:g} s"
                + (
                    " (converged: doubling it changes the bound by < 0.5 %)"
                    if nonlinear["tail_converged"]
                    else " (fixed)"
                )
                if math.isfinite(t)
                else f"no nonlinear bound: {nonlinear['status']}"
            )
        )
    sib = res["settle-in-band"]
    print(
        f"settle-in-band tail: {sib.tail_s:g} s"
        + (" (doubling it changes the bound by less than a grid step)" if sib.tail_converged else " (fixed)")
    )
    print(
        f"wrote {Path(args.out) / 'summary.json'}, first-reach.csv, reach-and-stop.csv, settle-in-band.csv, bound.png"
    )
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``bound`` sub-command to ``sub``."""
    s = sub.add_parser("bound", help="time-optimal bounds (LP): first reach, reach and stop, settle in band")
    s.add_argument("--particulars", type=_path, metavar="FILE")
    s.add_argument("--rudder", choices=["fast", "solas", "small-craft"], help="rudder preset (default fast)")
    s.add_argument("--max-angle-deg", type=float, help="explicit angle limit [deg]")
    s.add_argument("--max-rate-degps", type=float, help="explicit rate limit [deg/s] (inf for none)")
    s.add_argument("--from-deg", type=float, default=0.0)
    s.add_argument("--to-deg", type=float, default=90.0)
    s.add_argument("--band", type=float, default=0.02, help="settling band fraction (default 0.02)")
    s.add_argument("--grid-s", type=float, default=0.25, help="zero-order-hold grid step [s] (default 0.25)")
    s.add_argument(
        "--tail-s",
        type=float,
        default=None,
        help="time allowed to come to rest in the band [s] (default: grown from 60 s until it no longer matters)",
    )
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    s.set_defaults(func=cmd_bound, flags={"tail_s": "--tail-s", "t_max": "--grid-s"})
