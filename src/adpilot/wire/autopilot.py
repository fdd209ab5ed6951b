"""Any adpilot controller as an NMEA 0183 heading autopilot (``adpilot autopilot``).

:class:`Autopilot` is the decision logic, with no sockets and no clock of its own: the program feeds
it every line it reads (:meth:`Autopilot.on_line`) and calls :meth:`Autopilot.tick` between reads;
each returns the sentences to send. :func:`run_autopilot` is the loop around it on a
:class:`~adpilot.wire.bus.Bus`.

What it does, and when:

- **Inputs.** Heading from HDT (or HDG/HDM made true with the variation: ``variation_deg``, else
  HDG's or RMC's own), rate of turn from ROT (status A, fresher than the watchdog; else the rate of
  the last two headings), the rudder's angle from RSA (else the last order), the heading to steer
  from APB (status A) or HSC, or a fixed ``heading_deg``. Engaged without a target, it holds the
  heading it was engaged on.
- **Control instants.** The controller acts on the first heading that arrives once its control
  period has elapsed on the autopilot's clock, so every order is computed from the freshest heading;
  ``learn`` is called before ``act`` as in the simulator. The order is limited to ±``rudder_limit``
  and sent as ROR on the wire's sign (port −).
- **Watchdog.** Engaged and no valid heading for ``watchdog_s`` (wall seconds): an order to midships
  (repeated every control period while it lasts) and one ``ALARM`` line; never an order computed
  from an old heading. The controller resumes on the next heading without learning across the gap.
- **Disengaged** (standby, manual steering): nothing is sent.
- **Wave filter** (``wave_filter``): ``notch`` or ``observer``, the simulator's honest filters: the
  waves' encounter frequency estimated online from the heading (nobody types a wave period), the
  observer built from the controller's own model; or a notch at a given period (``wave_period_s``).
  Either way the rudder does not chase the first-order wave yaw.
- **Log**: one JSON object per decision (order, watchdog, engage, disengage, target), flushed at once.

Clock: ``time_factor`` runs the autopilot's clock N× faster than the wall's, for a simulator
(``adpilot sil --speed N``) running N× faster than real time; on a boat it is 1.
"""

from __future__ import annotations

import json
import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control.base import Controller, Observation, utility_eq28, wrap_angle
from ..control.heading_filter import NOTCH_ZETA, biquad_step, honest_filter, honest_filter_step, notch_coefficients
from ..errors import ConfigError, check_in_range
from . import nmea

__all__ = ["Autopilot", "AutopilotConfig", "run_autopilot"]

#: How the autopilot keeps time (:class:`AutopilotConfig`).
CLOCKS = ("wall", "heading")
#: Orders and counts written once per this many wall seconds in the status line.
STATUS_EVERY_S = 10.0


@dataclass(frozen=True)
class AutopilotConfig:
    """The autopilot's settings (SI; the CLI takes degrees).

    Parameters
    ----------
    talker : str
        Talker ID of the ROR it sends.
    watchdog_s : float
        A heading older than this [wall s] is stale: midships and an alarm.
    rudder_limit_rad : float
        Orders are limited to ±this [rad].
    rudder_sign : float
        The ship's rudder sign (the controller's), for the wire's sign convention.
    heading_rad : float or None
        A fixed heading to steer (None: from APB/HSC, or the heading at engage).
    variation_rad : float or None
        Magnetic variation (east +) for magnetic headings (None: from HDG or RMC when they give it).
    time_factor : float
        The autopilot's clock runs this many times faster than the wall clock (simulators only).
    talkers : frozenset or None
        Accept sentences only from these talkers (None: any).
    engage : bool
        Start engaged.
    wave_period_s : float or None
        The waves' encounter period [s]: a notch there (ζ = 0.5, Tustin prewarped, the simulator's
        ``heading_filter = "notch"``) on the heading and rate the controller sees. None: no filter.
    clock : {"wall", "heading"}
        ``wall``: control instants by the wall clock (× ``time_factor``); ``heading``: every heading
        sentence is one control period (the instrument must write the heading at the controller's
        period: ``adpilot sil`` does by default), for a simulator in lockstep or as fast as it can.
    """

    talker: str = "AP"
    watchdog_s: float = 1.0
    rudder_limit_rad: float = math.radians(35.0)
    rudder_sign: float = -1.0
    heading_rad: float | None = None
    variation_rad: float | None = None
    time_factor: float = 1.0
    talkers: frozenset[str] | None = None
    engage: bool = False
    clock: str = "wall"
    wave_period_s: float | None = None
    wave_filter: str = "none"

    def __post_init__(self) -> None:
        nmea.check_talker(self.talker, "--talker")
        if self.clock not in CLOCKS:
            raise ConfigError("--clock", self.clock, f"must be one of {list(CLOCKS)}")
        check_in_range("--watchdog-s", self.watchdog_s, 0.0, 3600.0, lo_open=True)
        check_in_range("--rudder-limit-deg", math.degrees(self.rudder_limit_rad), 0.0, 90.0, lo_open=True)
        check_in_range("--time-factor", self.time_factor, 0.0, 10_000.0, lo_open=True)
        if self.heading_rad is not None and not math.isfinite(self.heading_rad):
            raise ConfigError("--heading-deg", self.heading_rad, "must be a finite heading in degrees")
        if self.variation_rad is not None:
            check_in_range("--variation-deg", math.degrees(self.variation_rad), -180.0, 180.0)
        if self.wave_period_s is not None:
            check_in_range("--wave-period-s", self.wave_period_s, 0.0, 600.0, lo_open=True)
        if self.wave_filter not in WAVE_FILTERS:
            raise ConfigError("--wave-filter", self.wave_filter, f"must be one of {list(WAVE_FILTERS)}")
        if self.wave_filter != "none" and self.wave_period_s is not None:
            raise ConfigError(
                "--wave-filter",
                self.wave_filter,
                "estimates the wave period itself: give it or --wave-period-s (a fixed notch), not both",
            )


#: ``--wave-filter`` values: no filter, or the simulator's honest notch / observer.
WAVE_FILTERS = ("none", "notch", "observer")


class Autopilot:
    """The decision logic of one autopilot (module docstring).

    Parameters
    ----------
    controller : Controller
        Reset by the caller; acts every ``controller.context.control_period_s`` of the autopilot clock.
    config : AutopilotConfig
    log : callable, optional
        Called with one dict per decision.
    alarm : callable, optional
        Called with the text of each alarm line.
    rng : numpy.random.Generator, optional
        Given to the controller's ``begin_episode`` at each engage.
    """

    def __init__(
        self,
        controller: Controller,
        config: AutopilotConfig,
        log: Callable[[dict[str, Any]], None] | None = None,
        alarm: Callable[[str], None] | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        from ..control.keeping import for_filter

        # a course-keeping mode engages behind the wave filter (the simulator's rule)
        controller = for_filter(controller, config.wave_filter)
        self.controller = controller
        self.rng = rng
        self.cfg = config
        self.period = float(controller.context.control_period_s)
        self._log = log or (lambda d: None)
        self._alarm = alarm or (lambda s: None)
        self.counters: Counter = Counter()
        self.engaged = False
        self.target: float | None = config.heading_rad
        self.target_source = "command line" if config.heading_rad is not None else ""
        self.variation = config.variation_rad
        self._wall0: float | None = None
        self.heading: float | None = None
        self.heading_wall = -math.inf
        self._prev_heading: tuple[float, float] | None = None
        self.rate: float | None = None
        self.rate_wall = -math.inf
        self.rudder: float | None = None
        self.rudder_wall = -math.inf
        self.last_order = 0.0
        self.next_due = -math.inf
        self.prev_obs: Observation | None = None
        self.alarmed = False
        self._engaged_wall = -math.inf
        self._last_midships = -math.inf
        self.orders = 0
        self.beats = 0
        #: The mean interval between headings [autopilot-clock s] (an EMA).
        self.heading_interval = math.inf
        #: The wave notch (coefficients, heading and rate states) and the unwrapped heading it filters.
        self.notch: tuple | None = None
        self._unwrapped: float | None = None
        #: The honest wave filter (--wave-filter): the sea estimated from the heading, the observer from
        #: the controller's model (heading_filter.honest_filter); its control instants, and a restart flag.
        self.wave: tuple | None = None
        self._wave_k = 0
        self._wave_first = True
        if config.wave_filter != "none":
            model = getattr(controller, "filter_model", lambda: None)()
            self.wave = honest_filter(config.wave_filter, self.period, model)
        if config.wave_period_s is not None:
            wn = 2.0 * math.pi / config.wave_period_s
            if wn * self.period >= 0.9 * math.pi:
                raise ConfigError(
                    "--wave-period-s",
                    config.wave_period_s,
                    f"must be longer than {2.0 * self.period / 0.9:.3g} s: above the control period's Nyquist "
                    "frequency a notch cannot be placed",
                )
            self.notch = (notch_coefficients(wn, NOTCH_ZETA, self.period), [0.0] * 4, [0.0] * 4)
        if config.engage:
            self.engage(time.monotonic())

    # -- clock ------------------------------------------------------------------------------------------
    def clock(self, wall: float) -> float:
        """The autopilot's time [s] at wall time ``wall`` (``time_factor`` × the wall's, from the first call)."""
        if self._wall0 is None:
            self._wall0 = wall
        return (wall - self._wall0) * self.cfg.time_factor

    def _record(self, wall: float, why: str, **fields: Any) -> None:
        rec = {"t": round(self.clock(wall), 6), "why": why, "engaged": self.engaged, **fields}
        self._log(rec)

    # -- operator ---------------------------------------------------------------------------------------
    def engage(self, wall: float) -> None:
        """Engage: control from the next heading on (the watchdog counts from now)."""
        if self.engaged:
            return
        self.engaged = True
        self._engaged_wall = wall
        self.next_due = -math.inf
        self.prev_obs = None
        self.controller.begin_episode(self.rng)
        self._record(wall, "engage", target_deg=None if self.target is None else math.degrees(self.target))

    def disengage(self, wall: float, why: str = "operator") -> None:
        """Standby: manual steering; nothing more is sent."""
        if not self.engaged:
            return
        self.engaged = False
        self.alarmed = False
        self._record(wall, "disengage", reason=why)

    def set_target(self, heading_rad: float, source: str, wall: float) -> None:
        """A new heading to steer [rad] (logged when it changes)."""
        h = heading_rad % (2.0 * math.pi)
        if self.target is not None and abs(wrap_angle(h - self.target)) < 1e-9 and source == self.target_source:
            return
        self.target, self.target_source = h, source
        self.counters["targets"] += 1
        self._record(wall, "target", target_deg=math.degrees(h), source=source)

    # -- input ------------------------------------------------------------------------------------------
    def on_line(self, line: bytes | str, wall: float) -> list[str]:
        """Read one line; returns the sentences to send (an order if this heading is a control instant)."""
        try:
            msg = nmea.parse(line, self.cfg.talkers)
        except nmea.SentenceError as exc:
            self.counters[exc.reason] += 1
            return []
        self.counters["accepted"] += 1
        if isinstance(msg, nmea.Heading):
            h = msg.heading_rad
            if not msg.true:
                var = self.cfg.variation_rad
                if var is None:
                    var = msg.variation_rad if msg.variation_rad is not None else self.variation
                if var is None:
                    self.counters["magnetic-without-variation"] += 1
                    return []
                if msg.variation_rad is not None:
                    self.variation = msg.variation_rad
                h = h + msg.deviation_rad + var
            return self._on_heading(h % (2.0 * math.pi), wall)
        if isinstance(msg, nmea.RateOfTurn):
            if msg.valid:
                self.rate, self.rate_wall = msg.rate_radps, wall
            return []
        if isinstance(msg, nmea.RudderAngle):
            if msg.starboard_valid:
                self.rudder = nmea.from_wire_rudder(msg.starboard_rad, self.cfg.rudder_sign)
                self.rudder_wall = wall
            return []
        if isinstance(msg, nmea.HeadingToSteer):
            if not msg.valid:
                self.counters["target-invalid"] += 1
                return []
            h = msg.heading_rad
            if not msg.true:
                var = self.cfg.variation_rad if self.cfg.variation_rad is not None else self.variation
                if var is None:
                    self.counters["magnetic-without-variation"] += 1
                    return []
                h += var
            if self.cfg.heading_rad is None:
                self.set_target(h, msg.kind, wall)
            return []
        if isinstance(msg, nmea.CourseOverGround) and msg.variation_rad is not None and self.cfg.variation_rad is None:
            self.variation = msg.variation_rad
        return []

    def _on_heading(self, h: float, wall: float) -> list[str]:
        beat = self.cfg.clock == "heading"
        if self._prev_heading is not None and (beat or wall > self._prev_heading[1]):
            dt_clock = self.period if beat else (wall - self._prev_heading[1]) * self.cfg.time_factor
            diff_rate = wrap_angle(h - self._prev_heading[0]) / dt_clock
        else:
            diff_rate = None
        if self._prev_heading is not None and wall > self._prev_heading[1]:
            gap = (wall - self._prev_heading[1]) * self.cfg.time_factor
            self.heading_interval = (
                gap if math.isinf(self.heading_interval) else 0.8 * self.heading_interval + 0.2 * gap
            )
        self._prev_heading = (h, wall)
        self.heading, self.heading_wall = h, wall
        out: list[str] = []
        if self.alarmed:
            self.alarmed = False
            self._record(wall, "heading-restored")
            self.prev_obs = None
            self._unwrapped = None
            self.next_due = -math.inf
        if not self.engaged:
            return out
        if self.target is None:  # engaged with no target: hold the heading it was engaged on
            self.set_target(h, "heading at engage", wall)
        if beat:
            now = self.beats * self.period
            self.beats += 1
        else:
            # the first heading within half a heading interval (at most half a period) of the instant due
            now = self.clock(wall)
            tol = 0.5 * min(self.period, self.heading_interval)
            if now < self.next_due - tol:
                return out
            if now - self.next_due > tol:  # the first instant, or late: a new grid from now
                self.next_due = now + self.period
            else:
                self.next_due += self.period
        fresh_rate = self.rate is not None and wall - self.rate_wall <= self.cfg.watchdog_s
        r = self.rate if fresh_rate else (diff_rate if diff_rate is not None else 0.0)
        rate_source = "ROT" if fresh_rate else ("heading" if diff_rate is not None else "none")
        fresh_rudder = self.rudder is not None and wall - self.rudder_wall <= self.cfg.watchdog_s
        applied = self.rudder if fresh_rudder else self.last_order
        tgt = self.target  # type: ignore[assignment]
        h, r = self._filtered(h, r, applied)
        obs = Observation(now, h, r, 0.0, tgt, 0.0, wrap_angle(tgt - h), -r)
        ctrl = self.controller
        try:
            if self.prev_obs is not None:
                ctrl.learn(self.prev_obs, applied, utility_eq28(obs.error, obs.error_rate), obs)
            cmd = float(ctrl.act(obs))
            failure = ctrl.take_failure()
        except Exception as exc:  # a controller that cannot act: midships, recorded, the autopilot goes on
            cmd, failure = 0.0, f"controller raised {type(exc).__name__}: {str(exc)[:120]}: rudder to midships"
            if self.counters["controller-exceptions"] == 0:
                self._alarm(f"ALARM: {failure}")
            self.counters["controller-exceptions"] += 1
        if not math.isfinite(cmd):
            failure, cmd = "non-finite rudder command: rudder to midships", 0.0
        if failure is not None:
            self.counters["controller-failures"] += 1
        self.prev_obs = obs
        lim = self.cfg.rudder_limit_rad
        limited = min(max(cmd, -lim), lim)
        self.last_order = limited
        wire = nmea.to_wire_rudder(limited, self.cfg.rudder_sign)
        out.append(nmea.ror(self.cfg.talker, wire))
        self.orders += 1
        self._record(
            wall,
            "order",
            heading_deg=math.degrees(h),
            rate_degps=math.degrees(r),
            rate_from=rate_source,
            target_deg=math.degrees(tgt),
            error_deg=math.degrees(obs.error),
            command_deg=math.degrees(cmd),
            order_deg=math.degrees(limited),
            wire_deg=round(math.degrees(wire), 2),
            rudder_deg=None if not fresh_rudder else math.degrees(applied),
            **({"failure": failure} if failure else {}),
            **({"limited": True} if limited != cmd else {}),
        )
        return out

    def _filtered(self, h: float, r: float, applied: float = 0.0) -> tuple[float, float]:
        """The heading and rate through the wave filter (unchanged without one), at a control instant."""
        if self.wave is not None:
            if self._unwrapped is None:
                self._unwrapped = h
                self._wave_first = True
            else:
                self._unwrapped += wrap_angle(h - self._unwrapped)
            hf, rf = honest_filter_step(
                self.wave, self._wave_k, self.period, self._unwrapped, r, applied, self._wave_first
            )
            self._wave_k += 1
            self._wave_first = False
            return hf % (2.0 * math.pi), rf
        if self.notch is None:
            return h, r
        c, sh, sr = self.notch
        if self._unwrapped is None:  # start (or restart after a gap) at rest on this heading
            self._unwrapped = h
            sh[:] = [h] * 4
            sr[:] = [r] * 4
        else:
            self._unwrapped += wrap_angle(h - self._unwrapped)
        return biquad_step(c, sh, self._unwrapped) % (2.0 * math.pi), biquad_step(c, sr, r)

    def tick(self, wall: float) -> list[str]:
        """The watchdog: engaged and no heading for ``watchdog_s`` → midships (every period) and an alarm."""
        if not self.engaged:
            return []
        last = max(self.heading_wall, self._engaged_wall)
        if wall - last <= self.cfg.watchdog_s:
            return []
        out: list[str] = []
        if not self.alarmed:
            self.alarmed = True
            self.counters["watchdog"] += 1
            age = wall - self.heading_wall
            text = (
                f"ALARM: no valid heading for {age:.2f} s (watchdog {self.cfg.watchdog_s:g} s): rudder to midships"
                if math.isfinite(age)
                else f"ALARM: no heading since engaged {wall - self._engaged_wall:.2f} s ago: rudder to midships"
            )
            self._alarm(text)
            self._record(wall, "watchdog", alarm=text, order_deg=0.0)
            self._last_midships = -math.inf
        if wall - self._last_midships >= self.period / self.cfg.time_factor:
            self._last_midships = wall
            self.last_order = 0.0
            self.prev_obs = None
            out.append(nmea.ror(self.cfg.talker, 0.0))
            self.counters["midships-orders"] += 1
        return out

    def next_wakeup(self, wall: float) -> float:
        """Seconds until :meth:`tick` has something to do (the watchdog's expiry, or its next repeat)."""
        if not self.engaged:
            return 0.5
        if self.alarmed:
            return max(0.0, self._last_midships + self.period / self.cfg.time_factor - wall)
        last = max(self.heading_wall, self._engaged_wall)
        return max(0.0, last + self.cfg.watchdog_s - wall) + 1e-4


def run_autopilot(
    ap: Autopilot,
    bus,
    *,
    duration_s: float | None = None,
    stop: Callable[[], bool] | None = None,
    commands: Callable[[], list[str]] | None = None,
    status: Callable[[str], None] | None = None,
) -> None:
    """Read, decide and send until ``duration_s`` wall seconds have passed or ``stop()`` is true.

    ``commands()`` returns operator lines ("engage", "standby", "heading 45", "+10", "-10").
    """
    wall0 = time.monotonic()
    next_status = wall0 + STATUS_EVERY_S
    while True:
        now = time.monotonic()
        if duration_s is not None and now - wall0 >= duration_s:
            break
        if stop is not None and stop():
            break
        timeout = min(ap.next_wakeup(now), 0.25)
        if duration_s is not None:
            timeout = min(timeout, max(0.0, wall0 + duration_s - now))
        for _link, line in bus.poll(timeout):
            now = time.monotonic()
            for s in ap.on_line(line, now):
                bus.send(s)
        now = time.monotonic()
        for s in ap.tick(now):
            bus.send(s)
        if commands is not None:
            for c in commands():
                operator_command(ap, c, now)
        bus.flush()
        if status is not None and bus.log:
            for note in bus.take_notes():
                status(f"autopilot: {note}")
        if status is not None and now >= next_status:
            next_status = now + STATUS_EVERY_S
            status(status_line(ap, bus))


def operator_command(ap: Autopilot, text: str, wall: float) -> str:
    """Apply one operator line; returns what was done (or why not)."""
    words = text.strip().lower().split()
    if not words:
        return ""
    w = words[0]
    if w in ("engage", "auto"):
        ap.engage(wall)
        return "engaged"
    if w in ("disengage", "standby", "manual"):
        ap.disengage(wall)
        return "disengaged"
    try:
        if w == "heading" and len(words) == 2:
            ap.set_target(math.radians(float(words[1])), "operator", wall)
            return f"heading {float(words[1]) % 360:.1f}"
        if w[0] in "+-" and len(words) == 1 and ap.target is not None:
            ap.set_target(ap.target + math.radians(float(w)), "operator", wall)
            return f"heading {math.degrees(ap.target) % 360:.1f}"
    except ValueError:
        pass
    ap.counters["bad-command"] += 1
    return f"unknown command {text.strip()[:40]!r} (engage, standby, heading DEG, +DEG, -DEG)"


def status_line(ap: Autopilot, bus) -> str:
    """One line of the autopilot's state and counts."""
    h = "—" if ap.heading is None else f"{math.degrees(ap.heading):.1f}°"
    t = "—" if ap.target is None else f"{math.degrees(ap.target):.1f}°"
    drops = {k: v for k, v in (ap.counters + bus.counters).items() if k in nmea.REJECT_REASONS or k == "dropped-out"}
    return (
        f"autopilot {'ENGAGED' if ap.engaged else 'standby'}{' ALARM' if ap.alarmed else ''}: heading {h}, "
        f"target {t}, order {math.degrees(nmea.to_wire_rudder(ap.last_order, ap.cfg.rudder_sign)):+.1f}° "
        f"(starboard +, as on the wire), {ap.orders} orders, links {bus.connected}, "
        f"dropped {json.dumps(drops, sort_keys=True)}"
    )
