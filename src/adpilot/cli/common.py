"""What the commands of the ``adpilot`` command line share.

The parser class (one-line errors), argument types, the rudder and run flags, the executor and
engine flags.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import signal

from ..errors import ConfigError, check_in_range, short_repr

__all__: list[str] = []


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


#: Flag-level limits (documented in docs/files.md).
MAX_RUDDER_ANGLE_DEG = 90.0
MAX_RUDDER_RATE_DEGPS = 1000.0
MAX_SERVO_TAU_S = 100.0


def _count(hi: int):
    """An integer in [1, hi] (a documented size limit)."""

    def conv(s: str) -> int:
        v = _pos_int(s)
        if v > hi:
            raise argparse.ArgumentTypeError(f"must be <= {hi}, got {short_repr(v)}")
        return v

    conv.__name__ = "integer"
    return conv


def _ship_plant(path: str | None):
    """The plant of ``--particulars``/``--ship``: a fleet or nonlinear hull's name, or a ship file."""
    from ..plant.ship.nonlinear import plant_by_name

    return plant_by_name(path)


def _ship(path: str | None):
    """The linear model of ``--particulars``: a fleet ship, a nonlinear hull's linearisation, or a file's."""
    from ..plant.ship.nonlinear import control_model

    return control_model(_ship_plant(path))


def _rudder(name: str):
    from ..plant.actuator import rudder_preset

    return rudder_preset(name)


def _deg_limit(name: str, v: float, hi: float) -> float:
    """A rudder limit typed in degrees: in (0, hi], or inf for none."""
    if math.isinf(v) and v > 0:
        return math.inf
    return math.radians(check_in_range(name, v, 0.0, hi, lo_open=True))


def _rudder_override_flags(s: argparse.ArgumentParser) -> None:
    """``--max-angle-deg``, ``--max-rate-degps``, ``--servo-tau-s``: the overrides :func:`_rudder_flags` reads."""
    s.add_argument("--max-angle-deg", type=float, help="override the rudder's angle limit [deg]")
    s.add_argument("--max-rate-degps", type=float, help="override the rudder's rate limit [deg/s]")
    s.add_argument("--servo-tau-s", type=float, help="first-order servo lag of the rudder [s]")


class _StopFlag:
    """SIGINT/SIGTERM set a flag (call it to read it): a long loop ends at its next turn and writes its results."""

    def __init__(self) -> None:
        self.flag = False
        self.signal: int | None = None

    def __call__(self) -> bool:
        return self.flag

    def handler(self, signum, _frame) -> None:
        self.flag, self.signal = True, signum

    @contextlib.contextmanager
    def installed(self):
        old = {s: signal.signal(s, self.handler) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield self
        finally:
            for s, h in old.items():
                signal.signal(s, h)


def _rudder_flags(args: argparse.Namespace, base):
    """The rudder of ``--rudder`` with the ``--max-angle-deg`` / ``--max-rate-degps`` / ``--servo-tau-s`` overrides."""
    from ..plant.actuator import RudderLimits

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


#: The course-keeping mode's flags (control/keeping.py): (flag, argparse dest).
KEEPING_FLAGS = (
    ("--keeping", "keeping_mode"),
    ("--keeping-lambda", "keeping_lambda"),
    ("--weather-deg", "weather_deg"),
)
_KEEPING_KEYS = {"keeping_mode": "mode", "keeping_lambda": "lambda", "weather_deg": "weather_deg"}


def keeping_flags(s: argparse.ArgumentParser) -> None:
    """``--keeping lq|off``, ``--keeping-lambda`` (economy / precision) and ``--weather-deg`` (rudder dead band)."""
    s.add_argument("--keeping", dest="keeping_mode", choices=("lq", "off"),
                   help="course-keeping mode while the set-point is held: lq (the steering criterion's law; "
                   "the default of pid-nomoto, mpc, mpc-adaptive, learned) or off")  # fmt: skip
    s.add_argument("--keeping-lambda", dest="keeping_lambda", type=float, metavar="LAMBDA",
                   help="economy / precision: the rudder's weight λ in J = E[ψ̃²] + λ E[δ²] (default 0.1)")  # fmt: skip
    s.add_argument("--weather-deg", dest="weather_deg", type=float, metavar="DEG",
                   help="weather setting: the rudder dead band [deg] while keeping (default 0)")  # fmt: skip


def _spec_from_args(args: argparse.Namespace):
    """The RunSpec of ``adpilot simulate``: from ``--config`` (a run's config.toml), or from the flags."""
    from ..io import load_toml
    from ..sim import RunSpec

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
    for flag, key in KEEPING_FLAGS:
        value = getattr(args, key, None)
        if value is not None:
            args.flags[f"controller.keeping.{_KEEPING_KEYS[key]}"] = flag
            overrides[f"controller.keeping.{_KEEPING_KEYS[key]}"] = value
    rudder = _rudder_flags(args, _rudder(args.rudder))
    sea_given = [(f, k) for f, k, _ in getattr(args, "sea_flags", ()) if getattr(args, k, None) is not None]
    if sea_given:
        from ..plant.sea import SEA_PRESETS

        if args.disturbance not in SEA_PRESETS:
            f = sea_given[0][0]
            raise ConfigError(
                f,
                getattr(args, sea_given[0][1]),
                f"needs a sea-state --disturbance ({', '.join(SEA_PRESETS)}), not {args.disturbance!r}",
            )
        for f, k in sea_given:
            args.flags[f"disturbance.{k}"] = f
            overrides[f"disturbance.{k}"] = getattr(args, k)
    if getattr(args, "heading_filter", None) is not None:
        args.flags["simulation.heading_filter"] = "--heading-filter"
    if getattr(args, "sensors", None) is not None:
        args.flags["simulation.sensors"] = "--sensors"
    data = {
        "controller": args.controller,
        "scenario": args.scenario,
        "rudder": rudder.to_dict(),
        "ship": args.particulars if args.particulars is not None else "paper",
        "disturbance": args.disturbance,
        "seed": 0 if args.seed is None else args.seed,
        "simulation": {
            "dt_s": args.dt,
            "time_scale": args.time_scale,
            **({"heading_filter": args.heading_filter} if getattr(args, "heading_filter", None) else {}),
            **({"sensors": args.sensors} if getattr(args, "sensors", None) else {}),
        },
    }
    args.flags["simulation.time_scale"] = "--time-scale"
    return RunSpec.from_dict(data, overrides)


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


def _engine_flag(s: argparse.ArgumentParser) -> None:
    s.add_argument(
        "--engine",
        choices=["compiled", "python"],
        default="compiled",
        help="compiled (numba, default) or python (the readable reference loop); results agree to 1e-9",
    )
