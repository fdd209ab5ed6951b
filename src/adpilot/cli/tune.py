"""``adpilot tune``: PID tuning by differential evolution."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..errors import ConfigError, short_repr
from .common import (
    _count,
    _name,
    _nonneg_int,
    _path,
    _rudder,
    _ship,
)

__all__ = ["cmd_tune", "register"]


def _pair(s: str) -> tuple[float, float]:
    try:
        a, b = (float(x) for x in s.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LOW,HIGH, got {short_repr(s)}") from None
    return a, b


def _targets(spec: str) -> dict[str, float]:
    from ..experiments.paper import PAPER_TABLE2
    from ..metrics import LEG_METRIC_NAMES

    if spec == "paper-pid":
        return dict(PAPER_TABLE2["pid"])
    from ..io import load_toml

    data = load_toml(spec, "--fit-targets")
    t = data.get("targets")
    if not isinstance(t, dict) or not t:
        raise ConfigError("targets", t, "the file needs a non-empty [targets] table of metric = value")
    for k, v in t.items():
        if k not in LEG_METRIC_NAMES:
            raise ConfigError(f"targets.{k}", v, f"unknown metric; allowed: {list(LEG_METRIC_NAMES)}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v == 0:
            raise ConfigError(f"targets.{k}", v, "must be a finite non-zero number")
    return {k: float(v) for k, v in t.items()}


def cmd_tune(args: argparse.Namespace) -> int:
    """``adpilot tune``: tune PID gains by differential evolution."""
    from ..control.pid import PIDController
    from ..control.registry import make_controller
    from ..experiments.tune import tune_pid
    from ..plant.sea import disturbance_preset
    from ..report.tune_report import write_tune
    from ..sim.scenarios import get_scenario

    ship = _ship(args.particulars)
    rudder = _rudder(args.rudder)
    scenario = get_scenario(args.scenario)
    start = None
    if args.start:
        c = make_controller(args.start, ship=ship, rudder=rudder)
        if not isinstance(c, PIDController):
            raise ConfigError("--start", args.start, "must be a PID preset or PID preset file")
        start = c.cfg
    targets = _targets(args.fit_targets) if args.fit_targets else None
    objective = "targets" if targets else args.objective
    if objective == "targets" and args.objective not in ("settling", "targets"):
        raise ConfigError("--objective", args.objective, "cannot be combined with --fit-targets")
    res = tune_pid(
        scenario,
        ship=ship,
        rudder=rudder,
        objective=objective,
        max_overshoot_pct=args.max_overshoot_pct,
        max_rudder_travel_deg=args.max_rudder_travel_deg,
        n_seeds=args.seeds,
        seed=args.seed,
        maxiter=args.maxiter,
        popsize=args.popsize,
        start=start,
        kp_bounds=args.kp_bounds,
        ki_bounds=args.ki_bounds,
        kd_bounds=args.kd_bounds,
        derivative_on=args.derivative_on,
        filter_coefficient=args.filter_coefficient,
        anti_windup=args.anti_windup,
        control_period_s=args.control_period,
        dt=args.dt,
        disturbance=disturbance_preset(args.disturbance),
        targets=targets,
        name=args.name,
        weights={"iae": args.w_iae, "effort": args.w_effort},
        quiet=args.quiet,
    )
    from ..experiments.tune import pid_spec
    from ..sim import run

    runs = [
        run(
            pid_spec(
                cfg,
                scenario,
                ship=ship,
                rudder=rudder,
                control_period_s=args.control_period,
                dt=args.dt,
                disturbance=disturbance_preset(args.disturbance),
            )
        )
        for cfg in (res.start_config, res.config)
    ]
    meta = {
        "objective": objective,
        "scenario": scenario.name,
        "rudder": rudder.name,
        "seeds": args.seeds,
        "seed": args.seed,
        "max_overshoot_pct": args.max_overshoot_pct,
        "max_rudder_travel_deg": args.max_rudder_travel_deg,
        "targets": targets or {},
    }
    write_tune(res, runs[0], runs[1], args.out, meta, args.control_period)
    c = res.config
    print(
        f"tuned {c.name}: kp = {c.kp:.6g}, ki = {c.ki:.6g}, kd = {c.kd:.6g}; cost {res.cost:.5g} "
        f"(start {res.start_cost:.5g}); constraints {'met' if res.feasible else 'VIOLATED'} on every seed"
        if res.feasible
        else f"tuned {c.name}: kp = {c.kp:.6g}, ki = {c.ki:.6g}, kd = {c.kd:.6g}; no candidate met the constraints"
    )
    print(
        f"wrote {Path(args.out) / 'controller.toml'} (use it with --controller), tune.json, history.csv/png, "
        "response.csv/png"
    )
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``tune`` sub-command to ``sub``."""
    s = sub.add_parser("tune", help="tune PID gains (differential evolution) and write a preset")
    s.add_argument("--scenario", type=_name, required=True)
    s.add_argument("--rudder", required=True, choices=["unlimited", "fast", "solas", "small-craft"])
    s.add_argument("--particulars", type=_path, metavar="FILE")
    s.add_argument("--objective", default="settling", choices=["itae", "iae", "settling", "weighted"])
    s.add_argument(
        "--fit-targets",
        type=_path,
        metavar="paper-pid|FILE",
        help="fit gains to target metrics instead (the paper's PID column, or a TOML [targets] table)",
    )
    s.add_argument("--max-overshoot-pct", type=float, default=math.inf)
    s.add_argument("--max-rudder-travel-deg", type=float, default=math.inf, help="rudder-effort budget per run")
    s.add_argument("--w-iae", type=float, default=1.0, help="weight of IAE in the weighted objective")
    s.add_argument(
        "--w-effort", type=float, default=0.0, help="weight of rudder travel [deg] in the weighted objective"
    )
    s.add_argument("--seeds", type=_count(100), default=3, help="disturbance seeds per evaluation (worst case)")
    s.add_argument("--seed", type=_nonneg_int, default=0, help="optimiser seed")
    s.add_argument("--maxiter", type=_count(10_000), default=30)
    s.add_argument("--popsize", type=_count(1000), default=10)
    s.add_argument("--start", type=_name, metavar="PRESET", help="starting PID (preset name or file), e.g. pid-fast")
    s.add_argument("--kp-bounds", type=_pair, default=(0.05, 50.0), metavar="LO,HI")
    s.add_argument("--ki-bounds", type=_pair, default=(0.0, 0.05), metavar="LO,HI")
    s.add_argument("--kd-bounds", type=_pair, default=(0.5, 500.0), metavar="LO,HI")
    s.add_argument("--derivative-on", default="measurement", choices=["measurement", "error"])
    s.add_argument("--filter-coefficient", type=float, default=math.inf)
    s.add_argument("--anti-windup", default="conditional", choices=["conditional", "none"])
    s.add_argument("--control-period", type=float, default=0.05, help="[s]")
    s.add_argument("--dt", type=float, default=0.05, help="integration step [s]")
    s.add_argument("--disturbance", default="default")
    s.add_argument("--name", type=_name, default="pid-tuned")
    s.add_argument("--quiet", action="store_true")
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    s.set_defaults(
        func=cmd_tune,
        flags={
            "kp_bounds": "--kp-bounds",
            "ki_bounds": "--ki-bounds",
            "kd_bounds": "--kd-bounds",
            "max_overshoot_pct": "--max-overshoot-pct",
            "max_rudder_travel_deg": "--max-rudder-travel-deg",
            "simulation.dt_s": "--dt",
            "controller.control_period_s": "--control-period",
            "controller.filter_coefficient": "--filter-coefficient",
            "controller.derivative_on": "--derivative-on",
            "controller.anti_windup": "--anti-windup",
            "weights.iae": "--w-iae",
            "weights.effort": "--w-effort",
            "settling_band": "--settling-band",
            "n_seeds": "--seeds",
        },
    )
