"""The ``adpilot`` command line. ``main(argv) -> int`` so that tests call it directly.

Bad arguments and bad files print one line (``adpilot: error: …``) to stderr and return 2,
without a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from . import __version__
from .errors import ConfigError, RunAbortedError, check_in_range, short_repr

__all__ = ["main"]


class _UsageError(Exception):
    pass


#: Values that start with "-" but are numbers, not options: -1, -.5, -1e3, -inf, -nan, -1,5 (a pair).
_NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d|inf\b|infinity\b|nan\b)", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *a, **kw) -> None:
        super().__init__(*a, **kw)
        # argparse treats "-inf" or "-1,5" as an option unless it looks like a negative number
        self._negative_number_matcher = _NEGATIVE_VALUE

    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(short_text(" ".join(message.split())))


def short_text(text: str, limit: int = 300) -> str:
    """One line of at most ``limit`` characters (long echoes are cut in the middle)."""
    text = " ".join(text.split())
    if len(text) > limit:
        keep = (limit - 5) // 2
        text = f"{text[:keep]} ... {text[-keep:]}"
    return text


def _nonneg_int(s: str) -> int:
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid integer {short_repr(s)}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {short_repr(v)}")
    if v > 2**63 - 1:
        raise argparse.ArgumentTypeError(f"must be <= 2**63 - 1, got {short_repr(v)}")
    return v


def _path(s: str) -> str:
    if s.strip() == "":
        raise argparse.ArgumentTypeError("must be a non-empty path, got ''")
    if "\x00" in s:
        raise argparse.ArgumentTypeError("must not contain a NUL character")
    return s


def _name(s: str) -> str:
    if s.strip() == "":
        raise argparse.ArgumentTypeError("must not be empty")
    return s


def _pos_int(s: str) -> int:
    v = _nonneg_int(s)
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def _count(hi: int):
    """An integer in [1, hi] (a documented size limit)."""

    def conv(s: str) -> int:
        v = _pos_int(s)
        if v > hi:
            raise argparse.ArgumentTypeError(f"must be <= {hi}, got {short_repr(v)}")
        return v

    conv.__name__ = "integer"
    return conv


def _ship(path: str | None):
    from .ship import ShipModel, load_particulars

    return ShipModel(load_particulars(path)) if path is not None else ShipModel()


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
    if model.stable:
        print(
            f"steady yaw rate: {model.steady_yaw_rate_per_deg:.5g} (deg/s) per deg of rudder; "
            f"linear turning radius at 35°: {model.turning_radius_m(math.radians(35)):.4g} m"
        )
    else:
        print("no steady turn: the hull is directionally unstable (T1 < 0), K is the gain of an unstable pole")
    print(f"sign convention: {s['sign_convention']}")
    return 0


def _deg_limit(name: str, v: float, hi: float) -> float:
    """A rudder limit typed in degrees: in (0, hi], or inf for none."""
    if math.isinf(v) and v > 0:
        return math.inf
    return math.radians(check_in_range(name, v, 0.0, hi, lo_open=True))


#: Flag-level limits (documented in docs/files.md).
MAX_RUDDER_ANGLE_DEG = 90.0
MAX_RUDDER_RATE_DEGPS = 1000.0
MAX_SERVO_TAU_S = 100.0


def _rudder_flags(args: argparse.Namespace, base):
    """The rudder of ``--rudder`` with the ``--max-angle-deg`` / ``--max-rate-degps`` / ``--servo-tau-s`` overrides."""
    from .actuator import RudderLimits

    if all(getattr(args, k, None) is None for k in ("max_angle_deg", "max_rate_degps", "servo_tau_s")):
        return base
    return RudderLimits(
        max_angle_rad=base.max_angle_rad
        if args.max_angle_deg is None
        else _deg_limit("--max-angle-deg", args.max_angle_deg, MAX_RUDDER_ANGLE_DEG),
        max_rate_radps=base.max_rate_radps
        if args.max_rate_degps is None
        else _deg_limit("--max-rate-degps", args.max_rate_degps, MAX_RUDDER_RATE_DEGPS),
        servo_time_constant_s=base.servo_time_constant_s
        if args.servo_tau_s is None
        else check_in_range("--servo-tau-s", args.servo_tau_s, 0.0, MAX_SERVO_TAU_S),
        name=f"{base.name}+custom",
    )


def _spec_from_args(args: argparse.Namespace):
    """The RunSpec of ``adpilot simulate``: from ``--config`` (a run's config.toml), or from the flags."""
    from .io import load_toml
    from .sim import RunSpec

    overrides = {}
    if args.config is not None:
        given = [f for f, v in (("--controller", args.controller), ("--scenario", args.scenario)) if v is not None]
        given += [f for f, v in (("--rudder", args.rudder), ("--particulars", args.particulars)) if v is not None]
        if given:
            raise ConfigError(given[0], getattr(args, given[0][2:]), "cannot be combined with --config (edit the file)")
        data = load_toml(args.config, "--config")
        if args.seed is not None:
            overrides["seed"] = args.seed
        args.flags.pop("seed", None)
        return RunSpec.from_dict(data, overrides)
    missing = [f for f, v in (("--controller", args.controller), ("--scenario", args.scenario)) if v is None]
    if args.rudder is None:
        missing.append("--rudder")
    if missing:
        raise _UsageError(f"the following arguments are required: {', '.join(missing)} (or --config FILE)")
    if args.control_period is not None:
        args.flags["controller.control_period_s"] = "--control-period"
        overrides["controller.control_period_s"] = args.control_period
    if args.controller.endswith(".npz") and args.control_period is not None:
        raise ConfigError(
            "--control-period", args.control_period, "a saved controller keeps the period it was trained with"
        )
    rudder = _rudder_flags(args, _rudder(args.rudder))
    data = {
        "controller": args.controller,
        "scenario": args.scenario,
        "rudder": rudder.to_dict(),
        "ship": args.particulars if args.particulars is not None else "paper",
        "disturbance": args.disturbance,
        "seed": 0 if args.seed is None else args.seed,
        "simulation": {"dt_s": args.dt},
    }
    return RunSpec.from_dict(data, overrides)


def cmd_simulate(args: argparse.Namespace) -> int:
    """``adpilot simulate``: one run, its files."""
    from .report.runs import write_run
    from .sim import run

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


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``adpilot reproduce``: the paper, reproduced into a folder."""
    from .reproduce import reproduce

    _check_dask(args.dask)
    summary = reproduce(
        args.out,
        seeds=args.seeds,
        quick=args.quick,
        quiet=args.quiet,
        workers=args.jobs,
        extra_controllers=tuple(args.controller or ()),
        engine=args.engine,
        dask=args.dask,
    )
    print(
        f"reproduced with {summary['seeds']} seeds in {summary['elapsed_s']:.1f} s into {args.out}: "
        + ", ".join(summary["files"])
    )
    return 0


def cmd_benchmark(args: argparse.Namespace) -> int:
    """``adpilot benchmark``: ships × manoeuvres × controllers into a folder, and the leaderboard."""
    from .benchmark import benchmark, parse_controllers

    _check_dask(args.dask)
    summary = benchmark(
        args.out,
        controllers=parse_controllers(args.controllers),
        quick=args.quick,
        seeds=args.seeds,
        workers=args.workers,
        dask=args.dask,
        engine=args.engine,
        quiet=args.quiet,
    )
    print(
        f"benchmark: {summary['cells']} cells × {len(summary['controllers'])} controllers × {summary['seeds']} seeds "
        f"({summary['ran']} runs now) in {summary['elapsed_s']:.1f} s into {args.out}: " + ", ".join(summary["files"])
    )
    return 0


def _floats(text: str, field: str, n: int) -> tuple[float, ...]:
    try:
        vals = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise ConfigError(field, text, f"must be {n} comma-separated numbers") from None
    if len(vals) != n:
        raise ConfigError(field, text, f"must be {n} comma-separated numbers")
    return vals


def _curriculum(args: argparse.Namespace):
    from .ship.fleet import FLEET
    from .train import Curriculum

    ships = tuple(FLEET) if args.ships in (None, "all") else tuple(x.strip() for x in args.ships.split(","))
    lo, hi = _floats(args.step_range_deg, "--step-range-deg", 2)
    return Curriculum(
        ships=ships, step_range_deg=(lo, hi), legs=args.legs, leg_s=args.leg_s, log_uniform=not args.uniform_steps
    )


def cmd_train(args: argparse.Namespace) -> int:
    """``adpilot train``: pre-train a learning controller and save it."""
    from .disturbance import disturbance_preset
    from .scenarios import get_scenario
    from .train import train_controller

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


def cmd_learning(args: argparse.Namespace) -> int:
    """``adpilot learning``: learning curves of ADHDP (and SAC) from random weights, or the ablation."""
    from .learning import ablation, learning_curves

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


def cmd_adapt(args: argparse.Namespace) -> int:
    """``adpilot adapt``: the online-adaptation scenarios (the ship changes mid-run)."""
    from .learning import adaptation, adaptation_summary
    from .sim import RunSpec

    ctrls: dict[str, str] = {}
    for item in args.controllers.split(","):
        label, _, spec = item.strip().partition("=")
        if not label or not spec:
            raise ConfigError("--controllers", args.controllers, "must be LABEL=SPEC pairs separated by commas")
        RunSpec.create(spec, rudder="fast")  # a clear error here
        ctrls[label] = spec
    rows = adaptation(args.out, ctrls, seeds=args.seeds, quiet=args.quiet, engine=args.engine)
    for r in adaptation_summary(rows):
        print(
            f"{r['scenario']:14s} {r['controller']:16s} settling÷bound after {r['ratio_after_median']:.3f}, "
            f"IAE {r['iae_after_median_rad_s']:.2f} rad·s, settled {100 * r['settled_share']:.0f} %"
        )
    return 0


def _executor_flags(s: argparse.ArgumentParser) -> None:
    """--workers, --dask and --engine of the commands that run many runs."""
    s.add_argument(
        "--workers",
        type=_count(256),
        default=os.cpu_count() or 1,
        help="worker processes (default: all cores); results do not depend on it",
    )
    s.add_argument("--dask", metavar="local|ADDRESS", help="run on Dask: 'local' (a LocalCluster) or tcp://HOST:PORT")
    _engine_flag(s)


def _check_dask(value: str | None) -> None:
    """``--dask``: 'local', a scheduler address, or absent."""
    if value is not None and not (value == "local" or re.match(r"^(tcp|tls|inproc|ws|wss)://\S+$", value)):
        raise ConfigError("--dask", value, "must be 'local' or a scheduler address such as tcp://host:8786")


def cmd_sweep(args: argparse.Namespace) -> int:
    """``adpilot sweep``: a grid of runs × seeds into ``DIR/runs.sqlite``, then a summary."""
    from .sweep import load_sweep, run_sweep, summarise

    _check_dask(args.dask)
    plan = load_sweep(args.file)
    s = run_sweep(plan, args.out, engine=args.engine, workers=args.workers, dask=args.dask, quiet=args.quiet)
    files = summarise(plan, args.out)
    st = ", ".join(f"{v} {k}" for k, v in sorted(s["status"].items())) or "none new"
    print(
        f"swept {plan.name}: {s['runs']} runs ({s['cached']} already stored, {s['ran']} run: {st}) in "
        f"{s['elapsed_s']:.1f} s; wrote {Path(args.out) / 'runs.sqlite'}, " + ", ".join(files)
    )
    return 0


def _limits(args: argparse.Namespace):
    from .actuator import RudderLimits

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
    from .bound import time_optimal_bounds
    from .report.bound_report import write_bound
    from .scenarios import HEADING_RANGE_DEG

    check_in_range("--from-deg", args.from_deg, *HEADING_RANGE_DEG)
    check_in_range("--to-deg", args.to_deg, *HEADING_RANGE_DEG)
    check_in_range("--band", args.band, 0.0, 1.0, lo_open=True, hi_open=True)
    check_in_range("--grid-s", args.grid_s, 0.01, 10.0)
    if args.tail_s is not None:
        check_in_range("--tail-s", args.tail_s, 0.0, 1000.0, lo_open=True)
    if args.from_deg == args.to_deg:
        raise ConfigError("--to-deg", args.to_deg, "must differ from --from-deg")
    ship = _ship(args.particulars)
    lim = _limits(args)
    if not math.isfinite(lim.max_angle_rad):
        raise ConfigError("--rudder", lim.name, "a bound needs a finite angle limit (fast, solas or --max-angle-deg)")
    res = time_optimal_bounds(
        ship.A,
        ship.B,
        math.radians(args.from_deg),
        math.radians(args.to_deg),
        lim.max_angle_rad,
        lim.max_rate_radps,
        band=args.band,
        grid_s=args.grid_s,
        tail_s=args.tail_s,
    )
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
        "ship": ship.particulars.to_dict(),
    }
    s = write_bound(res, args.out, meta)
    for k, v in s["times_s"].items():
        print(f"{k}: {v:.2f} s" if math.isfinite(v) else f"{k}: not reachable within the LP horizon")
    sib = res["settle-in-band"]
    print(
        f"settle-in-band tail: {sib.tail_s:g} s"
        + (" (doubling it changes the bound by less than a grid step)" if sib.tail_converged else " (fixed)")
    )
    print(
        f"wrote {Path(args.out) / 'summary.json'}, first-reach.csv, reach-and-stop.csv, settle-in-band.csv, bound.png"
    )
    return 0


def _pair(s: str) -> tuple[float, float]:
    try:
        a, b = (float(x) for x in s.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LOW,HIGH, got {short_repr(s)}") from None
    return a, b


def _targets(spec: str) -> dict[str, float]:
    from .metrics import LEG_METRIC_NAMES
    from .paper import PAPER_TABLE2

    if spec == "paper-pid":
        return dict(PAPER_TABLE2["pid"])
    from .io import load_toml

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
    from .control.pid import PIDController
    from .control.registry import make_controller
    from .disturbance import disturbance_preset
    from .report.tune_report import write_tune
    from .scenarios import get_scenario
    from .tune import tune_pid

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
    from .sim import run
    from .tune import pid_spec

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


def _engine_flag(s: argparse.ArgumentParser) -> None:
    s.add_argument(
        "--engine",
        choices=["compiled", "python"],
        default="compiled",
        help="compiled (numba, default) or python (the readable reference loop); results agree to 1e-9",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (sub-commands register themselves here)."""
    p = _Parser(prog="adpilot", description="Learning-based heading control of surface vessels.")
    p.add_argument("--version", action="version", version=f"adpilot {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)
    sub.required = True

    s = sub.add_parser("ship", help="print the ship model (A, B, eigenvalues, Nomoto)")
    s.add_argument(
        "--particulars", type=_path, metavar="FILE", help="TOML file with a [ship] table (default: paper Table 1)"
    )
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=cmd_ship, flags={})

    s = sub.add_parser("simulate", help="simulate one closed-loop run and write its files")
    s.add_argument("--config", type=_path, metavar="FILE", help="a run's config.toml: rebuild and rerun that run")
    s.add_argument("--controller", type=_name, help="preset name or preset/saved-controller file")
    s.add_argument("--scenario", type=_name, help="scenario name or TOML file")
    s.add_argument("--rudder", choices=["unlimited", "fast", "solas"])
    s.add_argument("--seed", type=_nonneg_int, default=None, help="seed (default 0, or the --config file's)")
    s.add_argument("--particulars", type=_path, metavar="FILE")
    s.add_argument("--disturbance", default="default", help="disturbance preset: default | none")
    s.add_argument("--dt", type=float, default=0.01, help="integration step [s] (default 0.01)")
    s.add_argument("--control-period", type=float, help="control period [s], a multiple of --dt (default: preset)")
    s.add_argument("--max-angle-deg", type=float, help="override the rudder's angle limit [deg]")
    s.add_argument("--max-rate-degps", type=float, help="override the rudder's rate limit [deg/s]")
    s.add_argument("--servo-tau-s", type=float, help="first-order servo lag of the rudder [s]")
    s.add_argument("--settling-band", type=float, default=0.02, help="settling band fraction (default 0.02)")
    _engine_flag(s)
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    s.set_defaults(func=cmd_simulate, flags={"simulation.dt_s": "--dt", "seed": "--seed"})

    s = sub.add_parser("reproduce", help="reproduce the paper's experiments into a folder")
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    s.add_argument("--seeds", type=_count(1000), default=20, help="number of seeds (default 20, at most 1000)")
    s.add_argument("--quick", action="store_true", help="short smoke version (3 seeds)")
    s.add_argument("--quiet", action="store_true", help="no progress lines")
    s.add_argument(
        "--jobs",
        type=_count(256),
        default=min(2, os.cpu_count() or 1),
        help="worker processes (default: up to 2); results do not depend on it",
    )
    s.add_argument(
        "--controller",
        action="append",
        type=_path,
        metavar="FILE",
        help="also run a saved controller (.npz from adpilot train), in the mode of its rudder",
    )
    s.add_argument("--dask", metavar="local|ADDRESS", help="run on Dask: 'local' (a LocalCluster) or tcp://HOST:PORT")
    _engine_flag(s)
    s.set_defaults(func=cmd_reproduce, flags={})

    s = sub.add_parser("benchmark", help="ships × manoeuvres × controllers against the time-optimal bound")
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    s.add_argument(
        "--controllers",
        metavar="A,B,...",
        help="comma-separated presets, preset files, saved controllers, sb3:MODEL.zip or callable:MODULE:FUNCTION "
        "(default: pid-tuned,pid-cell,mpc,mpc-adaptive,parallel,adhdp)",
    )
    s.add_argument("--quick", action="store_true", help="2 ships × 3 manoeuvres × 2 seeds (the CI smoke run)")
    s.add_argument("--seeds", type=_count(1000), default=None, help="seeds per cell (default 5; quick: 2)")
    _executor_flags(s)
    s.add_argument("--quiet", action="store_true", help="no progress lines")
    s.set_defaults(func=cmd_benchmark, flags={})

    s = sub.add_parser("sweep", help="run a grid of runs × seeds (process pool or Dask) into DIR/runs.sqlite")
    s.add_argument("file", type=_path, metavar="FILE.toml", help="sweep file: [sweep] seeds, [base], [grid]")
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    _executor_flags(s)
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_sweep, flags={})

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
    s.add_argument("--rudder", required=True, choices=["unlimited", "fast", "solas"])
    s.add_argument("--episodes", type=_count(100_000), default=10)
    s.add_argument("--seed", type=_nonneg_int, default=0)
    s.add_argument("--particulars", type=_path, metavar="FILE")
    s.add_argument("--disturbance", default="default")
    s.add_argument("--resume", action="store_true", help="continue an interrupted training run in --out")
    s.add_argument("--quiet", action="store_true")
    _engine_flag(s)
    s.add_argument("--out", type=_path, required=True, metavar="FILE.npz")
    s.set_defaults(func=cmd_train, flags={"out": "--out", "seed": "--seed"})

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

    s = sub.add_parser("adapt", help="online adaptation: the ship changes mid-run (speed, rudder, centre of gravity)")
    s.add_argument("--out", type=_path, required=True, metavar="DIR")
    s.add_argument(
        "--controllers",
        required=True,
        help="LABEL=SPEC pairs, e.g. on=trained.npz,pid=pid-tuned (a saved controller, a preset or a file)",
    )
    s.add_argument("--seeds", type=_count(100), default=5)
    s.add_argument("--quiet", action="store_true")
    _engine_flag(s)
    s.set_defaults(func=cmd_adapt, flags={"out": "--out"})

    s = sub.add_parser("bound", help="time-optimal bounds (LP): first reach, reach and stop, settle in band")
    s.add_argument("--particulars", type=_path, metavar="FILE")
    s.add_argument("--rudder", choices=["fast", "solas"], help="rudder preset (default fast)")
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

    s = sub.add_parser("tune", help="tune PID gains (differential evolution) and write a preset")
    s.add_argument("--scenario", type=_name, required=True)
    s.add_argument("--rudder", required=True, choices=["unlimited", "fast", "solas"])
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

    for hook in _EXTRA_COMMANDS:
        hook(sub)
    return p


_EXTRA_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = []


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point. Returns the exit status (0 ok, 2 bad input)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = None
    try:
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except _UsageError as exc:
        print(f"adpilot: error: {exc}", file=sys.stderr)
        return 2
    except ConfigError as exc:
        flags = getattr(args, "flags", None) or {}
        if exc.field in flags:
            exc = ConfigError(flags[exc.field], exc.value, exc.allowed)
        print(f"adpilot: error: {short_text(str(exc))}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. --out names a file, or a folder that cannot be written
        where = f" {short_text(str(exc.filename))}" if getattr(exc, "filename", None) else ""
        print(f"adpilot: error: cannot read or write{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("adpilot: interrupted (finished runs are kept; run again to resume)", file=sys.stderr)
        return 130
    except RunAbortedError as exc:
        print(f"adpilot: error: {short_text(str(exc))}", file=sys.stderr)
        return 1
    except MemoryError:
        print("adpilot: error: out of memory (finished runs are kept; try a smaller run)", file=sys.stderr)
        return 1
    except Exception as exc:  # never a traceback: one line, and how to get the details
        if os.environ.get("ADPILOT_DEBUG"):
            raise
        print(
            f"adpilot: internal error: {type(exc).__name__}: {short_text(str(exc), 200)} "
            "(please report it; ADPILOT_DEBUG=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
