"""``adpilot sil``: the simulated ship as an NMEA 0183 instrument bus (docs/wire.md)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..errors import ConfigError
from .common import _name, _nonneg_int, _path, _rudder_override_flags, _StopFlag, keeping_flags
from .simulate import SEA_FLAGS

__all__ = ["cmd_sil", "nmea_flag", "open_endpoints", "register", "ship_flags", "spec_of", "speed_value"]


def ship_flags(s: argparse.ArgumentParser, sea: bool) -> None:
    """The flags of the ship and controller (those of ``adpilot simulate``, without a scenario)."""
    s.add_argument(
        "--controller", type=_name, default="pid-nomoto", help="preset name or saved controller (default pid-nomoto)"
    )
    s.add_argument(
        "--particulars", type=_path, metavar="FILE|NAME", help="particulars file or fleet ship (default paper)"
    )
    s.add_argument("--rudder", choices=["unlimited", "fast", "solas", "small-craft"], default="fast")
    s.add_argument("--seed", type=_nonneg_int, default=0, help="seed of the noise, sea and controller (default 0)")
    if sea:
        s.add_argument("--disturbance", default="none", help="none (default) | default | calm | ss3 | ss4 | ss5 | ss6")
        for flag, key, what in SEA_FLAGS:
            s.add_argument(flag, type=float, dest=key, help=f"{what} (a sea-state --disturbance's, overridden)")
    s.add_argument("--dt", type=float, default=0.01, help="integration step [s] before --time-scale (default 0.01)")
    s.add_argument(
        "--time-scale",
        default="ship",
        metavar="as-given|ship",
        help="ship (default): dt and the controller's times in the ship's own time (docs/model.md)",
    )
    s.add_argument("--control-period", type=float, help="control period [s] (default: the preset's)")
    keeping_flags(s)
    _rudder_override_flags(s)


def nmea_flag(s: argparse.ArgumentParser, default: str) -> None:
    """``--nmea URL`` (repeatable), the endpoints of :func:`adpilot.wire.bus.parse_endpoint`."""
    s.add_argument(
        "--nmea",
        action="append",
        metavar="URL",
        help=f"endpoint, repeatable ({default}): tcp-listen://HOST:PORT, tcp://HOST:PORT, udp-listen://, udp://, "
        "serial:///dev/X?baud=4800",
    )


def open_endpoints(bus, endpoints, who: str) -> None:
    """Open every endpoint on ``bus`` (a one-line ``--nmea`` error if one cannot be); print each listener's address."""
    for ep in endpoints:
        try:
            where = bus.open(ep)
        except OSError as exc:
            raise ConfigError("--nmea", str(ep), f"cannot open it: {exc.strerror or exc}") from None
        if "listen" in ep.scheme:  # (port 0 picks a free port: this line says which)
            print(f"{who}: listening on {ep.scheme}://{where[0]}:{where[1]}", flush=True)
        else:
            print(f"{who}: {'writing to' if ep.scheme == 'udp' else 'connecting to'} {ep}", flush=True)


def spec_of(args: argparse.Namespace):
    """The RunSpec of these flags (the scenario is a placeholder: the wire sets the targets)."""
    from .common import _spec_from_args

    args.config = None
    args.scenario = "turn-90"
    if not hasattr(args, "disturbance"):
        args.disturbance = "none"
    args.flags = {"simulation.dt_s": "--dt", "seed": "--seed", "disturbance": "--disturbance"}
    return _spec_from_args(args)


#: The sil's default run [s] of ship time.
SIL_DURATION_S = 3600.0


def default_duration(dt_s: float) -> float:
    """The default ``--duration`` [s]: :data:`SIL_DURATION_S`, or the most steps a run may have at ``dt_s``.

    A small hull's own step is short (usv-6 in its time: 1.2 ms), so an hour is 3e6 steps, over the
    simulator's cap (:data:`~adpilot.sim.plant.MAX_STEPS`): the default then ends at the cap.
    """
    from ..sim.plant import MAX_STEPS

    return min(SIL_DURATION_S, float(math.floor((MAX_STEPS - 1) * dt_s)))


def speed_value(text: str) -> float:
    """``--speed``: a real-time factor > 0, or ``max``."""
    if text.strip().lower() in ("max", "inf"):
        return math.inf
    try:
        v = float(text)
    except ValueError:
        raise ConfigError("--speed", text, "must be a real-time factor > 0 (1 = real time) or 'max'") from None
    if not (0.0 < v <= 10_000.0):
        raise ConfigError("--speed", text, "must be a real-time factor in (0, 10000] or 'max'")
    return v


class _PartialTrace:
    """The trace so far, appended to ``trace.partial.csv`` as the run goes (a killed sil keeps it)."""

    def __init__(self, path: Path, ship) -> None:
        from ..report.runs import TRACE_COLUMNS

        self.path, self.ship, self.k = path, ship, 0
        path.write_text(",".join(TRACE_COLUMNS) + "\n")

    def __call__(self) -> None:
        k1 = self.ship.k
        if k1 <= self.k:
            return
        rows = self.ship.trace_rows(self.k, k1)
        with self.path.open("a") as f:
            f.write("".join(",".join(repr(float(x)) for x in r) + "\n" for r in rows))
            f.flush()
        self.k = k1

    def done(self) -> None:
        """The complete trace.csv is written: the partial one goes."""
        self.path.unlink(missing_ok=True)


def sil_config(args: argparse.Namespace):
    """The :class:`~adpilot.wire.sil.SilConfig` of the sil's flags."""
    from ..wire.sil import SilConfig

    return SilConfig(
        talker=args.talker,
        sensor_period_s=args.sensor_period,
        position_period_s=args.position_period,
        sentences=tuple(s.strip().upper() for s in args.sentences.split(",") if s.strip()),
        heading_decimals=args.heading_decimals,
        heading_noise_rad=math.radians(args.heading_noise_deg),
        rate_noise_radps=math.radians(args.rate_noise_degps),
        latency_s=args.latency_s,
        drop=args.drop,
        variation_rad=math.radians(args.variation_deg),
        start_lat_deg=args.start_lat,
        start_lon_deg=args.start_lon,
        rudder_source=args.rudder_from,
        relay=not args.no_relay,
    )


def cmd_sil(args: argparse.Namespace) -> int:
    """``adpilot sil``: serve the simulated ship until its duration ends or a signal stops it."""
    from ..io import write_json
    from ..report.runs import write_run
    from ..wire.bus import Bus, parse_endpoint
    from ..wire.sil import SilShip, run_sil

    speed = speed_value(args.speed)
    endpoints = [parse_endpoint(e, "--nmea") for e in (args.nmea or ["tcp-listen://127.0.0.1:10110"])]
    spec = spec_of(args)
    cfg = sil_config(args)
    target = None if args.heading_deg is None else math.radians(args.heading_deg)
    if target is not None and not math.isfinite(target):
        raise ConfigError("--heading-deg", args.heading_deg, "must be a finite heading in degrees")
    if cfg.latency_s > 0.0 and math.isinf(speed):
        raise ConfigError("--latency-s", cfg.latency_s, "needs a finite --speed (as fast as it can has no wall clock)")
    duration = default_duration(spec.dt_s) if args.duration is None else args.duration
    ship = SilShip(spec, cfg, duration, math.radians(args.initial_heading_deg), target)
    partial = None
    if args.out is not None:
        Path(args.out).mkdir(parents=True, exist_ok=True)
        partial = _PartialTrace(Path(args.out) / "trace.partial.csv", ship)
    bus = Bus()
    stop = _StopFlag()
    try:
        open_endpoints(bus, endpoints, "sil")
        how = "lockstep" if args.lockstep else ("as fast as it can" if math.isinf(speed) else f"{speed:g}× real time")
        print(
            f"sil: {getattr(args, 'particulars', None) or 'paper'}, rudder from {cfg.rudder_source}, "
            f"{how}, {duration:g} s of ship time"
            + (" (the most this hull's step allows; a larger --dt for longer)" if duration < SIL_DURATION_S else "")
            + " (Ctrl-C or SIGTERM ends it and writes the results)",
            flush=True,
        )
        with stop.installed():
            loop = run_sil(
                ship,
                bus,
                speed=speed,
                lockstep=args.lockstep,
                lockstep_timeout_s=args.lockstep_timeout_s,
                stop=stop,
                checkpoint=partial,
                wait_clients=args.wait_clients
                if args.wait_clients is not None
                else int(cfg.rudder_source == "external"),
                status=None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True)),
            )
    finally:
        counts = dict(bus.counters)
        bus.close()
    loop["bus"] = counts
    loop["ship"] = dict(sorted(ship.counters.items()))
    loop["orders_received"] = ship.orders_received
    print(
        f"sil: {loop['ship_s']:.1f} s of ship time in {loop['wall_s']:.2f} s ({loop['real_time_factor']:.1f}× real "
        f"time), {ship.orders_received} rudder orders, {ship.counters.get('sentences-written', 0)} sentences written",
        flush=True,
    )
    if args.out is not None:
        res = ship.result({"speed": loop["speed"], "lockstep": args.lockstep, "rudder_from": cfg.rudder_source})
        mode = "paper" if spec.rudder.unlimited else "realistic"
        write_run(res, args.out, mode=mode, settling_band=args.settling_band)
        write_json(Path(args.out) / "sil.json", {"format_version": 1, **loop})
        if partial is not None:
            partial.done()
        for ev in res.events:
            print(f"event: {ev}", flush=True)
        print(f"sil: wrote {Path(args.out) / 'metrics.json'}, trace.csv, config.toml, figure.png, sil.json", flush=True)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``sil`` sub-command to ``sub``."""
    s = sub.add_parser("sil", help="serve the simulated ship as NMEA 0183 instruments (software in the loop)")
    ship_flags(s, sea=True)
    nmea_flag(s, "default tcp-listen://127.0.0.1:10110")
    s.add_argument(
        "--rudder-from", default="internal", metavar="internal|external", help="who steers (default internal)"
    )
    s.add_argument("--speed", default="1", metavar="N|max", help="ship time per wall second (default 1: real time)")
    s.add_argument("--lockstep", action="store_true", help="wait at each sensor instant for the rudder order")
    s.add_argument("--lockstep-timeout-s", type=float, default=1.0, help="how long to wait for it [wall s]")
    s.add_argument(
        "--wait-clients",
        type=_nonneg_int,
        help="start ship time once this many clients are connected (default 1 with --rudder-from external, else 0)",
    )
    s.add_argument(
        "--duration",
        type=float,
        default=None,
        help=f"ship time to run [s] (default {SIL_DURATION_S:g}, or the most a small hull's step allows)",
    )
    s.add_argument("--initial-heading-deg", type=float, default=0.0)
    s.add_argument("--heading-deg", type=float, help="the first heading to steer (default: the initial heading)")
    s.add_argument("--talker", default="II", help="talker ID of the ship's sentences (default II)")
    s.add_argument("--sentences", default="HDT,ROT,RSA,RMC,VTG,VHW", help="which to write (also HDG, HDM)")
    s.add_argument("--sensor-period", type=float, help="heading/rate/rudder period [s] (default: control period)")
    s.add_argument("--position-period", type=float, default=1.0, help="RMC/VTG/VHW period [s] (default 1)")
    s.add_argument("--heading-decimals", type=int, default=2, help="decimals of the heading [deg] (default 2)")
    s.add_argument("--heading-noise-deg", type=float, default=0.0, help="sensor noise σ on the heading [deg]")
    s.add_argument("--rate-noise-degps", type=float, default=0.0, help="sensor noise σ on the rate [deg/s]")
    s.add_argument("--latency-s", type=float, default=0.0, help="instrument latency [s of ship time]")
    s.add_argument("--drop", type=float, default=0.0, help="probability a sentence is lost, in [0, 1)")
    s.add_argument("--variation-deg", type=float, default=0.0, help="magnetic variation, east + [deg]")
    s.add_argument("--start-lat", type=float, default=59.9, help="start latitude [deg]")
    s.add_argument("--start-lon", type=float, default=10.7, help="start longitude [deg]")
    s.add_argument("--no-relay", action="store_true", help="do not relay client sentences to the other clients")
    s.add_argument("--settling-band", type=float, default=0.02, help="settling band of the metrics (default 0.02)")
    s.add_argument("--out", type=_path, metavar="DIR", help="write metrics.json, trace.csv, figure.png, sil.json here")
    s.add_argument("--quiet", action="store_true", help="no status lines")
    s.set_defaults(func=cmd_sil, sea_flags=SEA_FLAGS)
