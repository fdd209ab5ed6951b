"""``adpilot ship``: print the ship model (A, B, eigenvalues, Nomoto, time scales)."""

from __future__ import annotations

import argparse
import json
import math

from .common import (
    _path,
    _ship_plant,
)

__all__ = ["cmd_ship", "register"]


def cmd_ship(args: argparse.Namespace) -> int:
    """``adpilot ship``: print the model."""
    from ..plant.actuator import rudder_for_ship
    from ..plant.ship.fleet import size_class
    from ..plant.ship.nonlinear import NonlinearShip
    from ..plant.ship.timescale import time_scales

    plant = _ship_plant(args.particulars)
    nonlinear = isinstance(plant, NonlinearShip)
    model = plant.linearised if nonlinear else plant
    s = model.summary()
    if nonlinear:
        s["nonlinear"] = {k: v for k, v in plant.summary().items() if k != "linearised"}
    ts = time_scales(model)
    s["time_scales"] = ts.to_dict()
    s["size_class"] = size_class(model.particulars.length_m)
    s["rudder_class"] = rudder_for_ship(
        model.particulars.length_m, model.particulars.speed_mps, plant.hull.name if nonlinear else None
    )
    if args.json:
        from ..io import json_clean

        print(json.dumps(json_clean(s)))
        return 0
    n = model.nomoto
    p = model.particulars
    if nonlinear:
        nl = s["nonlinear"]
        how = "given; it sets the approach speed" if nl.get("propeller_given") else "self-propulsion"
        rps = f", propeller {nl['propeller_rps']:.4g} rps ({how})" if nl["propeller_rps"] else ""
        print(
            f"Nonlinear hull {nl['name']!r} ({nl['model']}){rps}; "
            f"straight-course trim v = {nl['trim']['v_mps']:.3g} m/s, "
            f"rudder {nl['trim']['rudder_deg']:.3g}°. Below: its linearisation at the approach speed "
            "(what linear-model controllers are given); `adpilot trials` runs the nonlinear model."
        )
    print(
        f"Ship: L = {p.length_m:g} m, B = {p.beam_m:g} m, T = {p.draught_m:g} m, Cb = {p.block_coefficient:g}, "
        f"∇ = {p.displacement_m3:g} m³, V = {p.speed_mps:g} m/s, A_δ = {p.rudder_area_m2:g} m²"
    )
    print("State x = [v (m/s), r (rad/s), ψ (rad)], input δ (rad): ẋ = A x + B δ")
    for i, row in enumerate(model.A):
        print(f"  A[{i}] = [" + ", ".join(f"{x: .7g}" for x in row) + "]")
    print("  B    = [" + ", ".join(f"{x: .7g}" for x in model.B) + "]")
    ev = model.eigenvalues
    print("eigenvalues: " + ", ".join(f"{z.real:.7g}" + (f"{z.imag:+.7g}j" if z.imag else "") for z in ev))
    print(f"Nomoto: K = {n.K:.5g} 1/s, T1 = {n.T1:.5g} s, T2 = {n.T2:.5g} s, T3 = {n.T3:.5g} s, T = {n.T:.5g} s")
    print(
        f"straight-line stability criterion C' = {model.stability_criterion:.4g}: "
        + ("stable" if model.stable else "UNSTABLE hull (reported, not refused)")
    )
    if model.stable:
        print(
            f"steady yaw rate: {model.steady_yaw_rate_per_deg:.5g} (deg/s) per deg of rudder; "
            f"linear turning radius at 35°: {model.turning_radius_m(math.radians(35)):.4g} m"
        )
    else:
        print("no steady turn: the hull is directionally unstable (T1 < 0), K is the gain of an unstable pole")
    print(f"sign convention: {s['sign_convention']}")
    print(
        f"time scales: L/U = {ts.ship_time_s:.4g} s (×{ts.factor:.4g} the paper's ship), fastest mode "
        f"{ts.fastest_mode_s:.4g} s: dt <= {ts.max_dt_s:.4g} s, control period <= {ts.max_control_period_s:.4g} s; "
        f"{s['size_class']} hull, rudder class {s['rudder_class']!r}"
    )
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``ship`` sub-command to ``sub``."""
    s = sub.add_parser("ship", help="print the ship model (A, B, eigenvalues, Nomoto)")
    s.add_argument(
        "--particulars", type=_path, metavar="FILE", help="TOML file with a [ship] table (default: paper Table 1)"
    )
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=cmd_ship, flags={})
