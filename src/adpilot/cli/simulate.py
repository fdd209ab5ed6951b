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
    _rudder_override_flags,
    _spec_from_args,
    keeping_flags,
)

__all__ = ["SEA_FLAGS", "cmd_simulate", "register"]

#: The sea-state flags: (flag, disturbance key, help).
SEA_FLAGS = (
    ("--hs", "hs_m", "significant wave height [m]"),
    ("--tp", "tp_s", "peak period [s]"),
    ("--wave-from", "wave_from_deg", "where the waves come from [deg, compass]"),
    ("--wind-speed", "wind_speed_mps", "mean wind speed at 10 m [m/s]"),
    ("--wind-from", "wind_from_deg", "where the wind comes from [deg, compass]"),
    ("--current-speed", "current_speed_mps", "current [m/s]"),
    ("--current-to", "current_to_deg", "where the current sets towards [deg, compass]"),
)


def cmd_simulate(args: argparse.Namespace) -> int:
    """``adpilot simulate``: one run, its files."""
    from ..report.runs import write_run
    from ..sim import run

    check_in_range("--settling-band", args.settling_band, 0.0, 1.0, lo_open=True, hi_open=True)
    spec = _spec_from_args(args)
    res = run(spec, args.engine)
    mode = "paper" if spec.rudder.unlimited else "realistic"
    meta = write_run(res, args.out, mode=mode, settling_band=args.settling_band)
    if meta["clairvoyant"]:
        print(f"CLAIRVOYANT: the {meta['heading_filter']} filter is built from the true hull and sea (docs/sea.md)")
    for leg in meta["legs"]:
        if leg.get("initial_deg") is not None and abs(leg["setpoint_deg"] - leg["initial_deg"]) < 1e-9:
            print(  # course keeping: no step to settle
                f"leg {leg['leg']} keeps {leg['setpoint_deg']:.1f}°: heading RMS {leg['heading_rms_deg']:.4f}° "
                f"(mean {leg['heading_mean_error_deg']:.4f}°, wave yaw RMS {leg['wave_yaw_rms_deg']:.4f}°), rudder RMS "
                f"{leg['rudder_rms_deg']:.3f}°, rate RMS {leg['rudder_rate_rms_degps']:.3f} °/s, "
                f"{leg['rudder_reversals_per_min']:.1f} reversals/min, travel {leg['rudder_travel_deg']:.1f}°"
            )
            continue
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
    s.add_argument(
        "--disturbance",
        default="default",
        help="disturbance preset: default | none (the paper's white noise) | calm | ss3 | ss4 | ss5 | ss6 (sea states)",
    )
    for flag, key, what in SEA_FLAGS:
        s.add_argument(flag, type=float, dest=key, help=f"{what} (a sea-state --disturbance's, overridden)")
    s.add_argument(
        "--heading-filter",
        default="none",
        metavar="none|notch|observer|notch-clairvoyant|observer-clairvoyant",
        help="wave filter between the compass and the controller, the sea estimated from the compass and the "
        "observer built from the controller's model; *-clairvoyant: from the true hull and sea, for studies "
        "(docs/sea.md; default none)",
    )
    s.add_argument(
        "--sensors",
        default=None,
        metavar="ideal|marine",
        help="the compass and rate gyro: ideal (default) or marine (0.1°, 0.1° resolution, 0.05 °/s; docs/sea.md)",
    )
    s.add_argument("--dt", type=float, default=0.01, help="integration step [s] (default 0.01)")
    s.add_argument(
        "--time-scale",
        default="as-given",
        metavar="as-given|ship",
        help="ship: dt and the controller's times rescaled to the ship's own time (L/U)/20 s (docs/model.md)",
    )
    s.add_argument("--control-period", type=float, help="control period [s], a multiple of --dt (default: preset)")
    keeping_flags(s)
    _rudder_override_flags(s)
    s.add_argument("--settling-band", type=float, default=0.02, help="settling band fraction (default 0.02)")
    _engine_flag(s)
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    s.set_defaults(func=cmd_simulate, flags={"simulation.dt_s": "--dt", "seed": "--seed"}, sea_flags=SEA_FLAGS)
    s.set_defaults(flags={"simulation.dt_s": "--dt", "seed": "--seed", "disturbance": "--disturbance"})
