"""``adpilot simulate``: one closed-loop run and its files."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import check_in_range
from .common import (
    _engine_flag,
    _name,
    _nonneg_int,
    _path,
    _spec_from_args,
)

__all__ = ["cmd_simulate", "register"]


def cmd_simulate(args: argparse.Namespace) -> int:
    """``adpilot simulate``: one run, its files."""
    from ..report.runs import write_run
    from ..sim import run

    check_in_range("--settling-band", args.settling_band, 0.0, 1.0, lo_open=True, hi_open=True)
    spec = _spec_from_args(args)
    res = run(spec, args.engine)
    mode = "paper" if spec.rudder.unlimited else "realistic"
    meta = write_run(res, args.out, mode=mode, settling_band=args.settling_band)
    for leg in meta["legs"]:
        print(
            f"leg {leg['leg']} → {leg['setpoint_deg']:.1f}°: max {leg['max_response_deg']:.4f}°, "
            f"overshoot {leg['overshoot_pct']:.2f} %, delay {leg['delay_time_s']:.4f} s, "
            f"rise {leg['rise_time_s']:.4f} s, "
            f"peak {leg['peak_time_s']:.4f} s, settling {leg['settling_time_s']:.4f} s"
        )
    for ev in res.events:
        print(f"event: {ev}")
    print(f"wrote {Path(args.out) / 'metrics.json'}, trace.csv, config.toml, figure.png ({res.engine} engine)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` sub-command to ``sub``."""
    s = sub.add_parser("simulate", help="simulate one closed-loop run and write its files")
    s.add_argument("--config", type=_path, metavar="FILE", help="a run's config.toml: rebuild and rerun that run")
    s.add_argument("--controller", type=_name, help="preset name or preset/saved-controller file")
    s.add_argument("--scenario", type=_name, help="scenario name or TOML file")
    s.add_argument("--rudder", choices=["unlimited", "fast", "solas", "small-craft"])
    s.add_argument("--seed", type=_nonneg_int, default=None, help="seed (default 0, or the --config file's)")
    s.add_argument("--particulars", type=_path, metavar="FILE|NAME", help="particulars file, or a fleet ship's name")
    s.add_argument("--disturbance", default="default", help="disturbance preset: default | none")
    s.add_argument("--dt", type=float, default=0.01, help="integration step [s] (default 0.01)")
    s.add_argument(
        "--time-scale",
        default="as-given",
        metavar="as-given|ship",
        help="ship: dt and the controller's times rescaled to the ship's own time (L/U)/20 s (docs/model.md)",
    )
    s.add_argument("--control-period", type=float, help="control period [s], a multiple of --dt (default: preset)")
    s.add_argument("--max-angle-deg", type=float, help="override the rudder's angle limit [deg]")
    s.add_argument("--max-rate-degps", type=float, help="override the rudder's rate limit [deg/s]")
    s.add_argument("--servo-tau-s", type=float, help="first-order servo lag of the rudder [s]")
    s.add_argument("--settling-band", type=float, default=0.02, help="settling band fraction (default 0.02)")
    _engine_flag(s)
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    s.set_defaults(func=cmd_simulate, flags={"simulation.dt_s": "--dt", "seed": "--seed"})
