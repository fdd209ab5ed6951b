"""``adpilot autopilot``: any adpilot controller as an NMEA 0183 heading autopilot (docs/wire.md)."""

from __future__ import annotations

import argparse
import json
import math
import os
import select
import signal
import sys

from ..errors import ConfigError
from .common import _path, _StopFlag
from .sil import nmea_flag, open_endpoints, ship_flags, spec_of

__all__ = ["cmd_autopilot", "register"]


def _talkers(text: str | None) -> frozenset[str] | None:
    from ..wire.nmea import check_talker

    if text is None:
        return None
    items = [t.strip().upper() for t in text.split(",") if t.strip()]
    if not items:
        raise ConfigError("--accept-talkers", text, "must be a comma list of talker IDs such as HE,II,GP")
    return frozenset(check_talker(t, "--accept-talkers") for t in items)


class _Commands:
    """Operator lines from standard input, read without blocking (EOF: no more commands)."""

    def __init__(self, enabled: bool) -> None:
        self.fd = sys.stdin.fileno() if enabled else None
        self.buf = b""

    def __call__(self) -> list[str]:
        if self.fd is None:
            return []
        try:
            ready, _, _ = select.select([self.fd], [], [], 0)
        except (OSError, ValueError):
            self.fd = None
            return []
        if not ready:
            return []
        data = os.read(self.fd, 4096)
        if not data:
            self.fd = None
            return []
        self.buf += data
        *lines, self.buf = self.buf.split(b"\n")
        return [ln.decode("utf-8", "replace") for ln in lines[:16]]


def cmd_autopilot(args: argparse.Namespace) -> int:
    """``adpilot autopilot``: connect, steer, log; stop on SIGINT/SIGTERM or after ``--duration``."""
    from ..sim.plant import spawn_generators
    from ..wire.autopilot import Autopilot, AutopilotConfig, run_autopilot, status_line
    from ..wire.bus import Bus, parse_endpoint

    if not args.nmea:
        raise ConfigError("--nmea", None, "give at least one endpoint, e.g. --nmea tcp://127.0.0.1:10110")
    endpoints = [parse_endpoint(e, "--nmea") for e in args.nmea]
    if args.duration is not None and not (0 < args.duration <= 1e7):
        raise ConfigError("--duration", args.duration, "must be > 0 wall seconds")
    spec = spec_of(args)
    rud = spec.rudder
    limit = args.rudder_limit_deg
    if limit is None:
        limit = math.degrees(rud.max_angle_rad) if math.isfinite(rud.max_angle_rad) else 35.0
    model = spec.control_model()
    cfg = AutopilotConfig(
        talker=args.talker,
        watchdog_s=args.watchdog_s,
        rudder_limit_rad=math.radians(limit) if math.isfinite(limit) else math.inf,
        rudder_sign=float(model.rudder_sign),
        heading_rad=None if args.heading_deg is None else math.radians(args.heading_deg),
        variation_rad=None if args.variation_deg is None else math.radians(args.variation_deg),
        time_factor=args.time_factor,
        talkers=_talkers(args.accept_talkers),
        engage=False,
        clock=args.clock,
        wave_period_s=args.wave_period_s,
        wave_filter=args.wave_filter,
    )
    _, rng_ctrl, _ = spawn_generators(spec.seed, 3)
    controller = spec.build_controller()
    if spec.is_saved_controller:
        controller.begin_episode(rng_ctrl)
    else:
        controller.reset(rng_ctrl)
    log_file = open(args.log, "w", buffering=1, encoding="utf-8") if args.log else None
    quiet = args.quiet

    def log(rec: dict) -> None:
        if log_file is not None:
            log_file.write(json.dumps(rec, separators=(",", ":")) + "\n")

    def alarm(text: str) -> None:
        print(f"autopilot: {text}", file=sys.stderr, flush=True)

    ap = Autopilot(controller, cfg, log=log, alarm=alarm, rng=rng_ctrl)
    bus = Bus(reconnect_s=args.reconnect_s)
    stop = _StopFlag()

    def engage_signal(signum, _frame) -> None:
        import time

        (ap.engage if signum == signal.SIGUSR1 else ap.disengage)(time.monotonic())

    old = {s: signal.signal(s, engage_signal) for s in (signal.SIGUSR1, signal.SIGUSR2)}
    try:
        open_endpoints(bus, endpoints, "autopilot")
        print(
            f"autopilot: {controller.config().get('name', 'controller')} every {ap.period:g} s, rudder limit "
            f"±{limit:g}°, watchdog {cfg.watchdog_s:g} s, {'engaged' if args.engage else 'standby'} "
            "(SIGUSR1 engages, SIGUSR2 disengages; Ctrl-C stops)",
            flush=True,
        )
        import time

        if args.engage:
            ap.engage(time.monotonic())
        with stop.installed():
            run_autopilot(
                ap,
                bus,
                duration_s=args.duration,
                stop=stop,
                commands=_Commands(args.commands == "stdin"),
                status=None if quiet else (lambda line: print(line, file=sys.stderr, flush=True)),
            )
        ap.disengage(time.monotonic(), "stopped")
        print(status_line(ap, bus), flush=True)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        bus.close()
        if log_file is not None:
            log_file.close()
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``autopilot`` sub-command to ``sub``."""
    s = sub.add_parser("autopilot", help="run a controller as an NMEA 0183 heading autopilot")
    ship_flags(s, sea=False)
    nmea_flag(s, "at least one")
    s.add_argument("--engage", action="store_true", help="start engaged (default: standby until engaged)")
    s.add_argument("--heading-deg", type=float, help="a fixed heading to steer (default: APB/HSC, else hold)")
    s.add_argument("--watchdog-s", type=float, default=1.0, help="stale heading → midships after this [s] (default 1)")
    s.add_argument("--rudder-limit-deg", type=float, help="limit of the orders [deg] (default: the rudder's)")
    s.add_argument("--variation-deg", type=float, help="magnetic variation, east + [deg] (default: from HDG/RMC)")
    s.add_argument(
        "--wave-period-s",
        type=float,
        help="the waves' encounter period [s]: a fixed notch there on heading and rate (default: no filter)",
    )
    s.add_argument(
        "--wave-filter",
        default="observer",
        metavar="none|notch|observer",
        help="a wave filter that estimates the encounter frequency from the heading itself: a notch there, or "
        "the observer built from the controller's model (docs/sea.md; default observer)",
    )
    s.add_argument("--talker", default="AP", help="talker ID of the rudder orders (default AP)")
    s.add_argument("--accept-talkers", metavar="LIST", help="accept only these talkers, e.g. HE,II,GP")
    s.add_argument("--time-factor", type=float, default=1.0, help="clock N× the wall's, for `adpilot sil --speed N`")
    s.add_argument(
        "--clock",
        default="wall",
        metavar="wall|heading",
        help="wall (default); heading: each heading sentence is one control period (simulators in lockstep)",
    )
    s.add_argument("--reconnect-s", type=float, default=1.0, help="retry a lost TCP connection every [s]")
    s.add_argument("--commands", default="none", choices=["none", "stdin"], help="read operator lines from stdin")
    s.add_argument("--log", type=_path, metavar="FILE", help="JSON lines: one per decision")
    s.add_argument("--duration", type=float, help="stop after this many wall seconds (default: run until stopped)")
    s.add_argument("--quiet", action="store_true", help="no status lines")
    s.set_defaults(func=cmd_autopilot)
