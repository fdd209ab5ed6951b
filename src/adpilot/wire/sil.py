"""The simulated ship as an NMEA 0183 instrument bus (``adpilot sil``): software in the loop.

:class:`SilShip` is the ship: any hull, rudder and sea of the project (one
:class:`~adpilot.sim.spec.RunSpec`), stepped by the reference :class:`~adpilot.sim.episode.Episode`
one integration step ``dt`` at a time, with a dead-reckoned position. It writes the sentences of
its instruments at their own periods of ship time (:class:`SilConfig`), reads the heading to steer
from APB/HSC and, with ``rudder_source = "external"``, its rudder order from ROR. With
``rudder_source = "internal"`` the spec's controller steers, exactly as in the simulator.

:func:`run_sil` is the loop that ties ship time to the wall clock on a
:class:`~adpilot.wire.bus.Bus`:

- ``speed`` N: ship time runs N× the wall's (``inf``: as fast as it can). The plant is integrated
  up to the step of "now" whenever a line arrives, so an order that arrives ``l`` wall seconds
  after the heading it answers takes effect ``N·l`` seconds of ship time later, rounded down to
  the step ``dt`` (the sampling effect of real time, docs/wire.md).
- ``lockstep``: at every sensor instant the ship waits (at most ``lockstep_timeout_s``) for the
  rudder order that answers it, and applies it from that instant: the simulator's convention of a
  controller that takes no time. The loop then differs from ``adpilot simulate`` only by the
  resolution of the sentences (:attr:`SilConfig.heading_decimals`).

Every valid sentence a client sends is relayed to the other clients (an instrument bus: a chart
plotter's APB reaches the autopilot, the autopilot's ROR reaches Signal K), unless ``relay`` is off.
"""

from __future__ import annotations

import heapq
import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control.base import Observation, utility_eq28, wrap_angle
from ..errors import ConfigError, check_in_range
from ..plant.sea import SeaState
from ..sim.episode import Episode, build_result
from ..sim.plant import leg_target, range_code, spawn_generators, state_limits, stop_event
from ..sim.scenarios import MAX_DURATION_S, Scenario
from . import nmea

__all__ = ["SENTENCES", "SilConfig", "SilShip", "run_sil"]

#: The sentences the simulated instruments can write: heading (HDT, HDG, HDM), rate of turn (ROT)
#: and rudder angle (RSA) every sensor period; RMC, VTG, VHW every position period.
SENTENCES = ("HDT", "HDG", "HDM", "ROT", "RSA", "RMC", "VTG", "VHW")
FAST = ("HDT", "HDG", "HDM", "ROT", "RSA")
#: Metres per degree of latitude (flat-earth dead reckoning from the start position).
M_PER_DEG = 111_120.0


@dataclass(frozen=True)
class SilConfig:
    """What the simulated instruments write and how (ship-time seconds; SI and radians).

    Parameters
    ----------
    talker : str
        Talker ID of every sentence the ship writes.
    sensor_period_s : float or None
        Period of the heading, rate and rudder sentences [s of ship time]; None: the controller's
        control period.
    position_period_s : float
        Period of RMC, VTG and VHW [s].
    sentences : tuple of str
        Which of :data:`SENTENCES` to write.
    heading_decimals : int
        Decimals of the heading in degrees (a real compass writes 1; the default 2 keeps the
        quantisation below the loop's other effects).
    heading_noise_rad, rate_noise_radps : float
        Standard deviation of white sensor noise on the written heading and rate.
    latency_s : float
        The instruments' delay [s of ship time] between the state and its sentence.
    drop : float
        Probability that a sentence is not written (a lossy bus), in [0, 1).
    variation_rad : float
        Magnetic variation (east +) of HDG, HDM, RMC, VTG, VHW.
    start_lat_deg, start_lon_deg : float
        The position at t = 0.
    rudder_source : {"internal", "external"}
        Who steers: the spec's controller, or ROR sentences from a client.
    relay : bool
        Relay each client's valid sentences to the other clients.
    """

    talker: str = "II"
    sensor_period_s: float | None = None
    position_period_s: float = 1.0
    sentences: tuple[str, ...] = ("HDT", "ROT", "RSA", "RMC", "VTG", "VHW")
    heading_decimals: int = 2
    heading_noise_rad: float = 0.0
    rate_noise_radps: float = 0.0
    latency_s: float = 0.0
    drop: float = 0.0
    variation_rad: float = 0.0
    start_lat_deg: float = 59.9
    start_lon_deg: float = 10.7
    rudder_source: str = "internal"
    relay: bool = True

    def __post_init__(self) -> None:
        nmea.check_talker(self.talker, "--talker")
        if self.sensor_period_s is not None:
            check_in_range("--sensor-period", self.sensor_period_s, 0.0, 60.0, lo_open=True)
        check_in_range("--position-period", self.position_period_s, 0.0, 3600.0, lo_open=True)
        bad = [s for s in self.sentences if s not in SENTENCES]
        if bad or not self.sentences:
            raise ConfigError("--sentences", ",".join(self.sentences), f"must be a comma list of {list(SENTENCES)}")
        if not isinstance(self.heading_decimals, int) or not 0 <= self.heading_decimals <= 4:
            raise ConfigError("--heading-decimals", self.heading_decimals, "must be an integer in 0..4")
        check_in_range("--heading-noise-deg", math.degrees(self.heading_noise_rad), 0.0, 30.0)
        check_in_range("--rate-noise-degps", math.degrees(self.rate_noise_radps), 0.0, 30.0)
        check_in_range("--latency-s", self.latency_s, 0.0, 60.0)
        check_in_range("--drop", self.drop, 0.0, 1.0, hi_open=True)
        check_in_range("--variation-deg", math.degrees(self.variation_rad), -180.0, 180.0)
        check_in_range("--start-lat", self.start_lat_deg, -85.0, 85.0)
        check_in_range("--start-lon", self.start_lon_deg, -180.0, 180.0)
        if self.rudder_source not in ("internal", "external"):
            raise ConfigError("--rudder-from", self.rudder_source, "must be internal or external")


def _nearest(psi: float, h: float) -> float:
    """The heading ``h`` [rad] on the unwrapped axis nearest ``psi``: ``h`` itself if it already is (no rounding)."""
    return h if abs(h - psi) <= math.pi else leg_target(psi, h)


class SilShip:
    """One simulated ship on the wire (module docstring).

    Parameters
    ----------
    spec : RunSpec
        Ship, rudder, sea, step, integrator, seed and (for ``rudder_source = "internal"``) controller.
        The spec's scenario is not used.
    config : SilConfig
    duration_s : float
        Ship time the run lasts [s].
    initial_heading_rad : float
    target_rad : float or None
        The first heading to steer (None: the initial heading).
    """

    def __init__(
        self,
        spec,
        config: SilConfig,
        duration_s: float = 3600.0,
        initial_heading_rad: float = 0.0,
        target_rad: float | None = None,
    ) -> None:
        check_in_range("--duration", duration_s, 0.0, MAX_DURATION_S, lo_open=True)
        check_in_range("--initial-heading-deg", math.degrees(initial_heading_rad), -360.0, 360.0)
        self.spec, self.cfg = spec, config
        self.plant = spec.plant()
        model = spec.control_model()
        self.rudder_sign = float(model.rudder_sign)
        rng_noise, rng_ctrl, self.rng_sensor = spawn_generators(spec.seed, 3)
        self.controller = spec.build_controller()
        self.period = float(self.controller.context.control_period_s)
        self.dt = float(spec.dt_s)
        scenario = Scenario("sil", ((0.0, initial_heading_rad),), float(duration_s), initial_heading_rad)
        self.ep = Episode(
            self.plant, scenario, spec.rudder, spec.disturbance, self.dt, self.dt, spec.integrator, rng_noise
        )
        self.n = self.ep.n
        if config.rudder_source == "internal":
            if spec.is_saved_controller:
                self.controller.begin_episode(rng_ctrl)
            else:
                self.controller.reset(rng_ctrl)
        sp = config.sensor_period_s if config.sensor_period_s is not None else self.period
        self.m_sensor = max(1, round(sp / self.dt))
        self.m_pos = max(1, round(config.position_period_s / self.dt))
        self.m_ctrl = max(1, round(self.period / self.dt))
        self.order = 0.0  # the rudder order [rad, project sign] held now
        t0 = initial_heading_rad if target_rad is None else _nearest(initial_heading_rad, target_rad)
        self.targets: list[tuple[int, float]] = [(0, t0)]
        self.counters: Counter = Counter()
        self.events: list[str] = []
        self.prev_obs: Observation | None = None
        self.x_n = self.y_e = 0.0  # dead-reckoned track [m] (linear hull); a nonlinear hull has its own
        sea = spec.disturbance if isinstance(spec.disturbance, SeaState) else None
        if sea is not None and sea.current_speed_mps > 0.0:
            a = math.radians(sea.current_to_deg)
            self.current = (sea.current_speed_mps * math.cos(a), sea.current_speed_mps * math.sin(a))
        else:
            self.current = (0.0, 0.0)
        self.speed_nominal = float(model.particulars.speed_mps)
        self._hull = (float(model.particulars.length_m), float(model.particulars.speed_mps))
        self.psi_lim, self.r_lim = state_limits(model.particulars.length_m, model.particulars.speed_mps)
        self._flagged = False
        self.stopped = False
        self._n_fail, self._fail = 0, ""
        self.orders_received = 0

    # -- time -------------------------------------------------------------------------------------------
    @property
    def k(self) -> int:
        """The current step."""
        return self.ep.k

    @property
    def t(self) -> float:
        """Ship time now [s]."""
        return self.ep.k * self.dt

    @property
    def done(self) -> bool:
        """True at the end of the run (or once the state is no longer finite)."""
        return self.stopped or self.ep.done

    def next_event(self) -> int:
        """The next step at which something is written or decided (a sensor, position or control instant)."""
        k = self.ep.k
        nxt = [k - k % m + m for m in (self.m_sensor, self.m_pos)]
        if self.cfg.rudder_source == "internal":
            nxt.append(k - k % self.m_ctrl + self.m_ctrl)
        return min(min(nxt), self.n)

    def step_to(self, k_to: int) -> None:
        """Integrate with the order held now up to step ``k_to`` (at most the run's end)."""
        ep = self.ep
        k_to = min(k_to, self.n)
        nl = ep.extra is not None
        cn, ce = self.current
        while ep.k < k_to and not self.stopped:
            k = ep.k
            ep.advance(self.order)
            if not nl:
                psi, v = ep.psi[k], ep.v[k]
                u = self.speed_nominal
                c, s = math.cos(psi), math.sin(psi)
                self.x_n += (u * c - v * s + cn) * self.dt
                self.y_e += (u * s + v * c + ce) * self.dt

    # -- state ------------------------------------------------------------------------------------------
    def compass(self) -> tuple[float, float]:
        """(heading, rate) on the compass now: the hull's plus the sea's first-order wave yaw [rad, rad/s]."""
        ep, k = self.ep, self.ep.k
        psi, r = ep.psi[k], ep.r[k]
        if ep.wave_yaw is not None:
            psi += ep.wave_yaw[k]
            r += ep._wave_rate[k]
        return psi, r

    def position(self) -> tuple[float, float, float, float]:
        """(lat [deg], lon [deg], speed over ground [m/s], course over ground [rad])."""
        ep, k = self.ep, self.ep.k
        psi, v = ep.psi[k], ep.v[k]
        if ep.extra is not None:
            xn, ye, u = ep.extra[1][k], ep.extra[2][k], ep.extra[0][k]
            cn, ce = 0.0, 0.0
        else:
            xn, ye, u = self.x_n, self.y_e, self.speed_nominal
            cn, ce = self.current
        c, s = math.cos(psi), math.sin(psi)
        vn, ve = u * c - v * s + cn, u * s + v * c + ce
        lat = self.cfg.start_lat_deg + xn / M_PER_DEG
        lon = self.cfg.start_lon_deg + ye / (M_PER_DEG * math.cos(math.radians(self.cfg.start_lat_deg)))
        return lat, lon, math.hypot(vn, ve), math.atan2(ve, vn)

    @property
    def target(self) -> float:
        """The heading to steer now [rad, on the unwrapped axis of the leg]."""
        return self.targets[-1][1]

    def check_range(self) -> bool:
        """Record leaving the physical range (once) and stop on a non-finite state; False if stopped."""
        ep, k = self.ep, self.ep.k
        code = range_code(ep.v[k], ep.r[k], ep.psi[k], self.target, self.psi_lim, self.r_lim)
        if code == 1:
            self.events.append(stop_event(code, self.t, ep.psi[k], self.target, ep.r[k], self.r_lim))
            self.stopped = True
            return False
        if code and not self._flagged:
            self.events.append(stop_event(code, self.t, ep.psi[k], self.target, ep.r[k], self.r_lim))
            self._flagged = True
        return True

    # -- the instruments ----------------------------------------------------------------------------------
    def sentences_now(self) -> list[str]:
        """The sentences due at the current step (sensor and position instants), noise and drops applied."""
        k = self.ep.k
        cfg = self.cfg
        tk = cfg.talker
        out: list[str] = []
        rng = self.rng_sensor
        if k % self.m_sensor == 0:
            psi, r = self.compass()
            if cfg.heading_noise_rad:
                psi += cfg.heading_noise_rad * rng.standard_normal()
            if cfg.rate_noise_radps:
                r += cfg.rate_noise_radps * rng.standard_normal()
            for s in cfg.sentences:
                if s == "HDT":
                    out.append(nmea.hdt(tk, psi, cfg.heading_decimals))
                elif s == "HDG":
                    out.append(nmea.hdg(tk, psi, cfg.variation_rad, cfg.heading_decimals))
                elif s == "HDM":
                    out.append(nmea.hdm(tk, psi, cfg.variation_rad, cfg.heading_decimals))
                elif s == "ROT":
                    out.append(nmea.rot(tk, r))
                elif s == "RSA":
                    out.append(nmea.rsa(tk, nmea.to_wire_rudder(self.ep.applied, self.rudder_sign)))
        if k % self.m_pos == 0:
            lat, lon, sog, cog = self.position()
            psi, _ = self.compass()
            for s in cfg.sentences:
                if s == "RMC":
                    out.append(nmea.rmc(tk, 43200.0 + self.t, lat, lon, sog, cog, cfg.variation_rad))
                elif s == "VTG":
                    out.append(nmea.vtg(tk, cog, sog, cfg.variation_rad))
                elif s == "VHW":
                    out.append(nmea.vhw(tk, psi, self.speed_nominal, cfg.variation_rad))
        if cfg.drop:
            keep = [s for s in out if rng.random() >= cfg.drop]
            self.counters["sentences-dropped"] += len(out) - len(keep)
            out = keep
        self.counters["sentences-written"] += len(out)
        return out

    def is_sensor_instant(self) -> bool:
        """True if the heading was written at this step."""
        return self.ep.k % self.m_sensor == 0

    # -- the internal controller ----------------------------------------------------------------------------
    def act_internal(self) -> None:
        """At a control instant: the spec's controller learns and acts (as in the simulator)."""
        if self.cfg.rudder_source != "internal" or self.ep.k % self.m_ctrl:
            return
        ep, k = self.ep, self.ep.k
        psi, r = self.compass()
        ref = self.target
        obs = Observation(k * self.dt, psi, r, ep.v[k], ref, 0.0, wrap_angle(ref - psi), -r)
        c = self.controller
        try:
            if self.prev_obs is not None:
                c.learn(self.prev_obs, ep.applied, utility_eq28(obs.error, obs.error_rate), obs)
            cmd = float(c.act(obs))
            failure = c.take_failure()
        except Exception as exc:  # recorded as a controller failure; the ship goes on with midships
            cmd, failure = 0.0, f"controller raised {type(exc).__name__}: {str(exc)[:120]}: rudder to midships"
        if not math.isfinite(cmd):
            failure, cmd = "non-finite rudder command: rudder to midships", 0.0
        if failure is not None:
            if not self._n_fail:
                self._fail = f"controller-failure at t = {self.t:.3f} s: {failure}"
            self._n_fail += 1
        self.prev_obs = obs
        self.order = cmd

    # -- what clients send -------------------------------------------------------------------------------
    def on_message(self, msg: nmea.Message) -> str:
        """Take a client's parsed sentence; returns what it was ("order", "target" or "other")."""
        if isinstance(msg, nmea.RudderOrder):
            if self.cfg.rudder_source != "external":
                self.counters["orders-ignored"] += 1
                return "other"
            if not msg.valid:
                self.counters["orders-invalid"] += 1
                return "other"
            self.order = nmea.from_wire_rudder(msg.order_rad, self.rudder_sign)
            self.orders_received += 1
            return "order"
        if isinstance(msg, nmea.HeadingToSteer):
            if not msg.valid:
                self.counters["targets-invalid"] += 1
                return "other"
            h = msg.heading_rad if msg.true else msg.heading_rad + self.cfg.variation_rad
            psi = self.ep.psi[self.ep.k]
            new = _nearest(psi, h)
            if abs(wrap_angle(new - self.target)) > 1e-9:
                k = self.ep.k
                if self.targets[-1][0] == k:
                    self.targets[-1] = (k, new)
                else:
                    self.targets.append((k, new))
                self.counters["targets"] += 1
            return "target"
        return "other"

    # -- the record ------------------------------------------------------------------------------------------
    def trace_rows(self, k0: int, k1: int) -> list[tuple[float, ...]]:
        """Rows ``k0 .. k1 − 1`` of the trace (the columns of ``trace.csv``: degrees at this edge)."""
        ep, d = self.ep, math.degrees
        out = []
        ti = 0
        for k in range(k0, k1):
            while ti + 1 < len(self.targets) and self.targets[ti + 1][0] <= k:
                ti += 1
            out.append(
                (k * self.dt, d(ep.psi[k]), d(self.targets[ti][1]), d(ep.cmd[k]), d(ep.applied_rudder[k]),
                 d(ep.r[k]), ep.v[k])
            )  # fmt: skip
        return out

    def result(self, extra_config: dict[str, Any] | None = None):
        """The run so far as a :class:`~adpilot.sim.result.SimResult` (engine ``sil``; legs from the targets)."""
        ep = self.ep
        n_run = max(1, ep.k)
        if ep.k == 0:  # nothing integrated yet: one step, so that the record is well formed
            ep.advance(self.order)
        X, _, cmd, app = ep.arrays(n_run)
        ref = np.empty(n_run + 1)
        setpoints = []
        for i, (k, h) in enumerate(self.targets):
            end = self.targets[i + 1][0] if i + 1 < len(self.targets) else n_run + 1
            ref[k:end] = h
            if k < n_run:
                setpoints.append((k * self.dt, float(h)))
        events = list(self.events)
        try:
            scenario = Scenario("sil", tuple(setpoints), n_run * self.dt, float(ep.scenario.initial_heading_rad))
        except ConfigError:  # turned beyond a scenario's ±360°: the record keeps the targets mod 360°
            wrapped = tuple((t, wrap_angle(h)) for t, h in setpoints)
            scenario = Scenario("sil", wrapped, n_run * self.dt, float(ep.scenario.initial_heading_rad))
            events.append("targets beyond ±360° of the start are recorded mod 360° (their legs' metrics are not)")
        cfg = self.spec.to_dict()
        cfg["scenario"] = scenario.to_dict()
        if self.cfg.rudder_source == "external":
            cfg["controller"] = {"name": "external (ROR)"}
        cfg["sil"] = {**(extra_config or {}), "counters": dict(sorted(self.counters.items()))}
        diag = {}
        if ep.wave_yaw is not None:
            diag["wave_yaw"] = np.asarray(ep.wave_yaw[: n_run + 1])
        if self._n_fail:
            events.insert(0, f"{self._fail} (in {self._n_fail} control periods)")
        return build_result(
            X, ref, cmd, app, self.dt, scenario, self.spec.seed, cfg, diag, events, "sil", hull=self._hull,
            rudder_limit_rad=float(self.spec.rudder.max_angle_rad), sea=self.spec.disturbance,
        )  # fmt: skip


def run_sil(
    ship: SilShip,
    bus,
    *,
    speed: float = 1.0,
    lockstep: bool = False,
    lockstep_timeout_s: float = 1.0,
    stop: Callable[[], bool] | None = None,
    status: Callable[[str], None] | None = None,
    status_every_s: float = 10.0,
    wait_clients: int = 0,
    checkpoint: Callable[[], None] | None = None,
    checkpoint_every_s: float = 1.0,
) -> dict[str, Any]:
    """Run ``ship`` on ``bus`` until its end or ``stop()``; returns the loop's own measurements.

    ``wait_clients``: ship time starts once this many clients are connected (an external autopilot).
    ``checkpoint()`` is called every ``checkpoint_every_s`` wall seconds (the CLI appends the trace so far
    to ``trace.partial.csv``, so that a killed sil loses at most that much).

    Returns
    -------
    dict
        ``wall_s``, ``ship_s``, ``real_time_factor``, ``late_orders`` (lockstep: orders that did not
        come within the timeout), and the parse counters.
    """
    if not (speed > 0):
        raise ConfigError("--speed", speed, "must be > 0 (or 'max')")
    external = ship.cfg.rudder_source == "external"
    relay = ship.cfg.relay
    pending: list[tuple[float, int, str]] = []  # instrument latency: (due wall time, seq, sentence)
    seq = 0
    lat_wall = ship.cfg.latency_s / speed if math.isfinite(speed) else 0.0
    late = 0
    counters = ship.counters

    def handle(lines) -> int:
        orders = 0
        for link, line in lines:
            try:
                msg = nmea.parse(line)
            except nmea.SentenceError as exc:
                counters[exc.reason] += 1
                continue
            counters["accepted"] += 1
            if ship.on_message(msg) == "order":
                orders += 1
            if relay:
                bus.send(line.decode("ascii").strip("\r"), exclude=link)
        return orders

    while bus.connected < wait_clients and not (stop is not None and stop()):
        handle(bus.poll(0.1))  # a target sent before the start counts from t = 0
    wall0 = time.monotonic()
    next_status = wall0 + status_every_s

    def wall_of(k: int) -> float:
        """The wall time at which step ``k`` is due (−inf as fast as it can)."""
        return wall0 + k * ship.dt / speed if math.isfinite(speed) else -math.inf

    next_checkpoint = wall0 + checkpoint_every_s

    def flush_pending(now: float) -> None:
        while pending and pending[0][0] <= now:
            bus.send(heapq.heappop(pending)[2])

    while not ship.done:
        if stop is not None and stop():
            break
        # the instant at the current step: write the instruments, let the internal controller act
        if not ship.check_range():
            break
        out = ship.sentences_now()
        if lat_wall > 0.0:
            now = time.monotonic()
            for s in out:
                seq += 1
                heapq.heappush(pending, (now + lat_wall, seq, s))
        else:
            for s in out:
                bus.send(s)
        ship.act_internal()
        if lockstep and external and ship.is_sensor_instant() and bus.connected:
            t_end = time.monotonic() + lockstep_timeout_s
            got = 0
            while not got:
                now = time.monotonic()
                if now >= t_end:
                    late += 1
                    break
                flush_pending(now)
                got = handle(bus.poll(min(t_end - now, 0.05)))
        bus.flush()
        if status is not None and bus.log:
            for note in bus.take_notes():
                status(f"sil: {note}")
        now = time.monotonic()
        if checkpoint is not None and now >= next_checkpoint:
            next_checkpoint = now + checkpoint_every_s
            checkpoint()
        if status is not None and now >= next_status:
            next_status = now + status_every_s
            psi, _ = ship.compass()
            status(
                f"sil t = {ship.t:.1f} s: heading {math.degrees(psi) % 360:.1f}°, target "
                f"{math.degrees(ship.target) % 360:.1f}°, "
                f"rudder {math.degrees(nmea.to_wire_rudder(ship.ep.applied, ship.rudder_sign)):+.1f}° (starboard +), "
                f"{bus.connected} links, {ship.orders_received} orders"
            )
        # integrate toward the next instant, following the wall clock, taking lines as they come
        target_k = ship.next_event()
        while ship.k < target_k and not ship.done:
            now = time.monotonic()
            timeout = max(0.0, wall_of(target_k) - now)
            if pending:
                timeout = min(timeout, max(0.0, pending[0][0] - now))
            lines = bus.poll(min(timeout, 0.2))
            now = time.monotonic()
            k_now = target_k if not math.isfinite(speed) else min(target_k, int((now - wall0) * speed / ship.dt))
            ship.step_to(k_now)
            if lines:
                handle(lines)
            flush_pending(now)
            if stop is not None and stop():
                break
    wall = time.monotonic() - wall0
    counters["late-orders"] += late
    return {
        "wall_s": wall,
        "ship_s": ship.t,
        "real_time_factor": ship.t / wall if wall > 0 else math.inf,
        "late_orders": late,
        "speed": speed if math.isfinite(speed) else "max",
        "lockstep": lockstep,
    }
