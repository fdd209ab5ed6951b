"""The ``adpilot`` command line. ``main(argv) -> int`` so that tests call it directly.

Bad arguments and bad files print one line (``adpilot: error: …``) to stderr and return 2,
without a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from . import __version__
from .errors import ConfigError

__all__ = ["main"]


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(message.replace("\n", " "))


def _nonneg_int(s: str) -> int:
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid integer {s!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {v}")
    return v


def _pos_int(s: str) -> int:
    v = _nonneg_int(s)
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def _ship(path: str | None):
    from .ship import ShipModel, load_particulars

    return ShipModel(load_particulars(path)) if path else ShipModel()


def _rudder(name: str):
    from .actuator import rudder_preset

    return rudder_preset(name)


def cmd_ship(args: argparse.Namespace) -> int:
    """``adpilot ship``: print the model."""
    model = _ship(args.particulars)
    s = model.summary()
    if args.json:
        from .io import json_clean

        print(json.dumps(json_clean(s)))
        return 0
    n = model.nomoto
    p = model.particulars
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
    print(
        f"steady yaw rate: {model.steady_yaw_rate_per_deg:.5g} (deg/s) per deg of rudder; "
        f"linear turning radius at 35°: {model.turning_radius_m(math.radians(35)):.4g} m"
    )
    print(f"sign convention: {s['sign_convention']}")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    """``adpilot simulate``: one run, its files."""
    from .control.registry import make_controller
    from .disturbance import disturbance_preset
    from .report.runs import write_run
    from .scenarios import get_scenario
    from .simulate import simulate

    ship = _ship(args.particulars)
    rudder = _rudder(args.rudder)
    scenario = get_scenario(args.scenario)
    ctrl = make_controller(args.controller, ship=ship, rudder=rudder)
    dist = disturbance_preset(args.disturbance)
    res = simulate(
        ctrl,
        scenario,
        ship=ship,
        rudder=rudder,
        disturbance=dist,
        dt=args.dt,
        seed=args.seed,
        reset_controller=getattr(ctrl, "reset_on_simulate", True),
    )
    mode = "paper" if rudder.unlimited else "realistic"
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
    print(f"wrote {Path(args.out) / 'metrics.json'}, trace.csv, config.toml, figure.png")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``adpilot reproduce``: the paper, reproduced into a folder."""
    from .report.reproduce import reproduce

    summary = reproduce(
        args.out,
        seeds=args.seeds,
        quick=args.quick,
        quiet=args.quiet,
        workers=args.jobs,
        extra_controllers=tuple(args.controller or ()),
    )
    print(
        f"reproduced with {summary['seeds']} seeds in {summary['elapsed_s']:.1f} s into {args.out}: "
        + ", ".join(summary["files"])
    )
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    """``adpilot train``: pre-train a learning controller and save it."""
    from .disturbance import disturbance_preset
    from .scenarios import get_scenario
    from .train import train_controller

    ship = _ship(args.particulars)
    _, hist = train_controller(
        args.controller,
        get_scenario(args.scenario),
        ship=ship,
        rudder=_rudder(args.rudder),
        episodes=args.episodes,
        seed=args.seed,
        out=args.out,
        resume=args.resume,
        disturbance=disturbance_preset(args.disturbance),
        quiet=args.quiet,
    )
    print(f"trained {args.controller} for {len(hist)} episodes; saved to {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (sub-commands register themselves here)."""
    p = _Parser(prog="adpilot", description="Learning-based heading control of surface vessels.")
    p.add_argument("--version", action="version", version=f"adpilot {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)
    sub.required = True

    s = sub.add_parser("ship", help="print the ship model (A, B, eigenvalues, Nomoto)")
    s.add_argument("--particulars", metavar="FILE", help="TOML file with a [ship] table (default: paper Table 1)")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=cmd_ship)

    s = sub.add_parser("simulate", help="simulate one closed-loop run and write its files")
    s.add_argument("--controller", required=True, help="preset name or preset/saved-controller file")
    s.add_argument("--scenario", required=True, help="scenario name or TOML file")
    s.add_argument("--rudder", required=True, choices=["unlimited", "fast", "solas"])
    s.add_argument("--seed", type=_nonneg_int, default=0)
    s.add_argument("--particulars", metavar="FILE")
    s.add_argument("--disturbance", default="default", help="disturbance preset: default | none")
    s.add_argument("--dt", type=float, default=0.01, help="integration step [s] (default 0.01)")
    s.add_argument("--settling-band", type=float, default=0.02, help="settling band fraction (default 0.02)")
    s.add_argument("--out", required=True, metavar="DIR")
    s.set_defaults(func=cmd_simulate)

    s = sub.add_parser("reproduce", help="reproduce the paper's experiments into a folder")
    s.add_argument("--out", required=True, metavar="DIR")
    s.add_argument("--seeds", type=_pos_int, default=20, help="number of seeds (default 20)")
    s.add_argument("--quick", action="store_true", help="short smoke version (3 seeds)")
    s.add_argument("--quiet", action="store_true", help="no progress lines")
    s.add_argument(
        "--jobs",
        type=_pos_int,
        default=min(2, os.cpu_count() or 1),
        help="worker processes (default: up to 2); results do not depend on it",
    )
    s.add_argument(
        "--controller",
        action="append",
        metavar="FILE",
        help="also run a saved controller (.npz from adpilot train), in the mode of its rudder",
    )
    s.set_defaults(func=cmd_reproduce)

    s = sub.add_parser("train", help="pre-train a learning controller over episodes and save it (.npz)")
    s.add_argument("--controller", required=True, help="learning controller preset (adhdp, parallel, rbf, ...)")
    s.add_argument("--scenario", required=True)
    s.add_argument("--rudder", required=True, choices=["unlimited", "fast", "solas"])
    s.add_argument("--episodes", type=_pos_int, default=10)
    s.add_argument("--seed", type=_nonneg_int, default=0)
    s.add_argument("--particulars", metavar="FILE")
    s.add_argument("--disturbance", default="default")
    s.add_argument("--resume", action="store_true", help="continue an interrupted training run in --out")
    s.add_argument("--quiet", action="store_true")
    s.add_argument("--out", required=True, metavar="FILE.npz")
    s.set_defaults(func=cmd_train)

    for hook in _EXTRA_COMMANDS:
        hook(sub)
    return p


_EXTRA_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = []


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point. Returns the exit status (0 ok, 2 bad input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except _UsageError as exc:
        print(f"adpilot: error: {exc}", file=sys.stderr)
        return 2
    except ConfigError as exc:
        print(f"adpilot: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("adpilot: interrupted (finished runs are kept; run again to resume)", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
