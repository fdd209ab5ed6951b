"""One run's plant, actuator, disturbance and set-points, stepped control period by control period.

:class:`Episode` is what the reference engine (:func:`adpilot.sim.reference.simulate`) and the
Gymnasium environment step: the plant integrated with step ``dt`` (exact ZOH, or RK4), the
actuator updated every ``dt``, the controller's command held over each control period, the noise
drawn once per run from the noise generator. :func:`build_result` turns the recorded arrays into a
:class:`~adpilot.sim.result.SimResult` (the compiled engine uses it too).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..control.base import Observation, utility_eq28, wrap_angle, wrap_angles
from ..control.heading_filter import (
    HEADING_FILTERS,
    NOTCH_ZETA,
    biquad_step,
    honest_filter,
    honest_filter_step,
    notch_coefficients,
    notch_frequency,
    observer_matrices,
    observer_step,
)
from ..errors import ConfigError
from ..plant.actuator import RudderLimits, actuator_step
from ..plant.disturbance import WhiteNoise
from ..plant.integrate import rk4_step
from ..plant.sea import (
    SeaInputs,
    SeaState,
    model_validity,
    sea_inputs,
    sea_rates,
    wave_yaw_initial,
    wave_yaw_step,
)
from ..plant.sensors import check_sensors, measured, sensor_noise
from .plant import (
    INTEGRATORS,
    SEA_VALIDITY,
    Plant,
    check_run_size,
    discretise,
    end_event,
    limit_cycle_event,
    setpoint_schedule,
)
from .result import SimResult, frozen_array
from .scenarios import Scenario

__all__ = ["Episode", "Prepared", "build_result", "prepare"]


class Prepared(NamedTuple):
    """The open-loop inputs of a run, computed once: step counts, set-points, noise, discretisation."""

    n: int
    m: int
    dt: float
    reference: np.ndarray
    w: np.ndarray
    phi: np.ndarray
    gd: np.ndarray
    xi: np.ndarray
    #: The sea of the run (None: the white noise alone) and the ZOH noise matrix Γ_ω it is stepped with.
    sea: SeaInputs | None = None
    gw: np.ndarray | None = None


def check_heading_filter(name: object) -> str:
    """``name`` if it is one of :data:`~adpilot.control.heading_filter.HEADING_FILTERS`, else a one-line error."""
    if not isinstance(name, str) or name not in HEADING_FILTERS:
        raise ConfigError("simulation.heading_filter", name, f"must be one of {list(HEADING_FILTERS)}")
    return name


def observer_table(plant: Plant, sp: np.ndarray, reference: np.ndarray, tc: float) -> tuple[np.ndarray, np.ndarray]:
    """(set-points, packed observers): the wave observer of each leg (:func:`observer_matrices`), both engines.

    The hull model is the first-order Nomoto model of the controller's linear model (a nonlinear
    hull's linearisation); the wave model is the sea's at the leg's set-point and the nominal speed.
    """
    model = plant.linearised if getattr(plant, "kind", "linear") != "linear" else plant
    nom = model.nomoto
    refs = np.array(list(dict.fromkeys(reference.tolist())), dtype=float)
    mats = np.empty((refs.size, 35))
    for i, rk in enumerate(refs):
        beta = sp[4] - rk
        att = min(1.0, sp[5] / sp[6])
        sigma = sp[3] * abs(math.sin(beta)) * att
        we = notch_frequency(sp[1], sp[30], sp[4], rk)
        mats[i] = observer_matrices(nom.K, nom.T, we, sp[2], sigma, tc)
    return refs, mats


def prepare(
    plant: Plant,
    scenario: Scenario,
    disturbance: WhiteNoise | SeaState,
    dt: float,
    control_period_s: float,
    integrator: str,
    rng_noise: np.random.Generator,
) -> Prepared:
    """Validate the run's size and draw its noise and sea (the same for both engines)."""
    if integrator not in INTEGRATORS:
        raise ConfigError("simulation.integrator", integrator, f"must be one of {list(INTEGRATORS)}")
    n = check_run_size(scenario, dt, control_period_s)
    nonlinear = getattr(plant, "kind", "linear") != "linear"
    if nonlinear and integrator == "zoh":
        raise ConfigError("simulation.integrator", "zoh", "a nonlinear hull needs 'rk4' (the default for one)")
    if hasattr(plant, "particulars"):
        from ..plant.ship.timescale import check_sampling

        check_sampling(plant.linearised if nonlinear else plant, dt, control_period_s)
    dt = float(dt)
    m = round(control_period_s / dt)
    ref = setpoint_schedule(scenario, dt, n)
    w = disturbance.sample(rng_noise, n, dt)
    Gw = None
    if integrator == "zoh":
        Phi, Gd, Gw = discretise(plant, dt)
        xi = w @ Gw.T  # the noise's contribution to each step, computed at once
    else:
        Phi, Gd, xi = np.eye(3), np.zeros(3), np.zeros((n, 3))
    sea = None
    if isinstance(disturbance, SeaState) and not disturbance.is_calm:
        sea = sea_inputs(disturbance, plant, n, dt, rng_noise)
    return Prepared(n, m, dt, ref, w, Phi, Gd, np.ascontiguousarray(xi), sea, Gw)


class Episode:
    """The open-loop part of one run (see module docstring).

    Parameters
    ----------
    plant : Plant
        The ship.
    scenario : Scenario
        Set-points and duration.
    rudder : RudderLimits
        The actuator.
    disturbance : WhiteNoise
        The eq (27) noise, drawn for the whole run from ``rng_noise``.
    dt : float
        Integration step [s].
    control_period_s : float
        Time between commands [s], a multiple of ``dt``.
    integrator : {"zoh", "rk4"}
    rng_noise : numpy.random.Generator
    heading_filter : str
        The filter between the compass and the controller (:mod:`adpilot.control.heading_filter`).
    filter_model : (float, float) or None
        The controller's first-order Nomoto model (K [1/s], T [s]) for the honest ``"observer"``
        (:meth:`adpilot.control.base.Controller.filter_model`); None: the kinematic filter.
    sensors : str
        The instruments (:mod:`adpilot.plant.sensors`); their noise is drawn from ``rng_sensor``.
    """

    def __init__(
        self,
        plant: Plant,
        scenario: Scenario,
        rudder: RudderLimits,
        disturbance: WhiteNoise | SeaState,
        dt: float,
        control_period_s: float,
        integrator: str,
        rng_noise: np.random.Generator,
        heading_filter: str = "none",
        filter_model: tuple[float, float] | None = None,
        sensors: str = "ideal",
        rng_sensor: np.random.Generator | None = None,
    ) -> None:
        pre = prepare(plant, scenario, disturbance, dt, control_period_s, integrator, rng_noise)
        self.heading_filter = check_heading_filter(heading_filter)
        self.n, self.m, self.dt, self.reference, self.w = pre.n, pre.m, pre.dt, pre.reference, pre.w
        self.plant, self.scenario, self.rudder, self.integrator = plant, scenario, rudder, integrator
        if integrator == "zoh":
            self._phi = pre.phi.tolist()
            self._gd = pre.gd.tolist()
            self._xi = (pre.xi[:, 0].tolist(), pre.xi[:, 1].tolist(), pre.xi[:, 2].tolist())
        self.v = [0.0] * (self.n + 1)
        self.r = [0.0] * (self.n + 1)
        self.psi = [0.0] * (self.n + 1)
        self.psi[0] = scenario.initial_heading_rad
        #: A nonlinear plant's further states [u, x, y] (None for the linear plant).
        self.extra: list[list[float]] | None = None
        if getattr(plant, "kind", "linear") != "linear":
            x0 = plant.initial_state(scenario.initial_heading_rad)
            self.v[0], self.r[0] = float(x0[0]), float(x0[1])
            self.extra = [[0.0] * (self.n + 1) for _ in range(3)]
            for i in range(3):
                self.extra[i][0] = float(x0[3 + i])
        self.cmd = [0.0] * (self.n + 1)
        self.applied_rudder = [0.0] * (self.n + 1)
        self.k = 0
        self.applied = 0.0
        self._ref = self.reference.tolist()
        #: The sea (None: white noise alone); the wave yaw [rad] and its rate [rad/s] at each step.
        self.sea = pre.sea
        self.wave_yaw: list[float] | None = None
        if self.sea is not None:
            self.wave_yaw = [0.0] * (self.n + 1)
            self._wave_rate = [0.0] * (self.n + 1)
            self._wx = [0.0, 0.0]
            if self.sea.sp[0] != 0.0:
                speed = float(self.sea.sp[30])
                if self.extra is not None:
                    speed = math.hypot(self.extra[0][0], self.v[0])
                x1, x2, self.wave_yaw[0], self._wave_rate[0] = wave_yaw_initial(
                    self.sea.sp, self.psi[0], speed, *self.sea.x0
                )
                self._wx = [x1, x2]
            self._sig = (self.sea.sig[:, 0].tolist(), self.sea.sig[:, 1].tolist(), self.sea.sig[:, 2].tolist())
            self._gw = pre.gw.tolist() if pre.gw is not None else None
        # what the controller sees: the measured (and filtered) heading and rate, updated once per period
        self._tc = float(control_period_s)
        self._filt: tuple | None = None
        self._ref_f = math.nan
        self._obs: tuple | None = None
        if self.heading_filter == "observer-clairvoyant" and self.sea is not None and self.sea.sp[0] != 0.0:
            refs, mats = observer_table(plant, self.sea.sp, self.reference, self._tc)
            self._obs = ({float(r): mats[i].tolist() for i, r in enumerate(refs)}, [0.0] * 5)
        #: The honest filters (``notch``, ``observer``): the sea estimated from the compass, the
        #: observer from the controller's model; [estimator settings, its state, samples per
        #: estimate, the observer's schedule, the filter's state].
        self._honest: tuple | None = None
        #: The instruments' noise per control instant and the compass's resolution (None: ideal).
        self._sens: tuple | None = None
        if sensors != "ideal":
            noise, res = sensor_noise(sensors, self.n // self.m + 2, rng_sensor)
            self._sens = (noise.tolist(), res)
        else:
            check_sensors(sensors)
        if self.heading_filter in ("notch", "observer"):
            self._honest = honest_filter(self.heading_filter, self._tc, filter_model)
        self._meas = (
            self.psi[0],
            self.r[0],
        )  # a change of the ship at step kc (scenario.change): the changed plant's coefficients and noise
        self._kc = self.n + 1
        self._changed: tuple | None = None
        if scenario.change is not None:
            from ..plant.ship.model import ShipModel

            if self.extra is not None:
                raise ConfigError("scenario.change", scenario.change.t_s, "a nonlinear hull cannot change mid-run")
            plant2 = ShipModel(scenario.change.apply(plant.particulars))
            self._kc = round(scenario.change.t_s / self.dt)
            phi2, gd2, gw2 = discretise(plant2, self.dt) if integrator == "zoh" else (np.eye(3), np.zeros(3), None)
            xi2 = (self.w @ gw2.T) if gw2 is not None else np.zeros((self.n, 3))
            self._changed = (
                plant2,
                phi2.tolist(),
                gd2.tolist(),
                (xi2[:, 0].tolist(), xi2[:, 1].tolist(), xi2[:, 2].tolist()),
            )
            if self.sea is not None:
                raise ConfigError(
                    "scenario.change", scenario.change.t_s, "a ship that changes mid-run has no sea state"
                )
        self._measure()

    @property
    def done(self) -> bool:
        """True once every step has been integrated."""
        return self.k >= self.n

    @property
    def t(self) -> float:
        """Time of the current step [s]."""
        return self.k * self.dt

    def _measure(self) -> None:
        """The heading and rate the controller sees at step k: the compass (with the wave yaw), filtered.

        Called once per control instant (both engines filter in the same order).
        """
        k = self.k
        psi, r = self.psi[k], self.r[k]
        if self.wave_yaw is not None:
            psi = psi + self.wave_yaw[k]
            r = r + self._wave_rate[k]
        if self._sens is not None:
            noise, res = self._sens
            nk = noise[k // self.m]
            psi, r = measured(psi, r, nk[0], nk[1], res)
        if self._honest is not None:
            psi, r = honest_filter_step(self._honest, k // self.m, self._tc, psi, r, self.applied, k == 0)
        elif self.heading_filter == "notch-clairvoyant" and self.sea is not None and self.sea.sp[0] != 0.0:
            rk = self._ref[k]
            if self._filt is None:
                self._filt = ([psi, psi, psi, psi], [r, r, r, r], None)
            if rk != self._ref_f:  # a new leg: the notch at its encounter frequency
                sp = self.sea.sp
                wn = notch_frequency(sp[1], sp[30], sp[4], rk)
                self._filt = (self._filt[0], self._filt[1], notch_coefficients(wn, NOTCH_ZETA, self._tc))
                self._ref_f = rk
            sh, sr, c = self._filt
            psi = biquad_step(c, sh, psi)
            r = biquad_step(c, sr, r)
        elif self._obs is not None:
            mats, xh = self._obs
            observer_step(mats[self._ref[k]], xh, psi, self.applied, k == 0)
            psi, r = xh[2], xh[3]
        self._meas = (psi, r)

    def observation(self) -> Observation:
        """What a controller sees now: e = wrap(rin − ψ_m), ė = −r_m (a piecewise-constant set-point).

        ψ_m, r_m: the measured heading and rate (the hull's, plus the sea's wave yaw, through the
        heading filter); in calm water without a filter, the hull's own.
        """
        k = self.k
        psi, r = self._meas
        rk = self._ref[k]
        return Observation(k * self.dt, psi, r, self.v[k], rk, 0.0, wrap_angle(rk - psi), -r)

    def advance(self, command: float) -> None:
        """Hold ``command`` [rad] for one control period (or until the end of the run)."""
        rud = self.rudder
        unlimited = rud.unlimited
        amax, rmax, tau = rud.max_angle_rad, rud.max_rate_radps, rud.servo_time_constant_s
        dt = self.dt
        applied = self.applied
        k = self.k
        stop = min(k + self.m, self.n)
        v, r, psi = self.v[k], self.r[k], self.psi[k]
        zoh = self.integrator == "zoh"
        plant = self.plant
        if self._changed is not None and k >= self._kc:
            plant = self._changed[0]
        if zoh:
            phi, gd, xi = (self._phi, self._gd, self._xi) if plant is self.plant else self._changed[1:]
            (p00, p01, _), (p10, p11, _), (p20, p21, p22) = phi
            g0, g1, g2 = gd
            xi0, xi1, xi2 = xi
        if self.sea is not None:
            self._advance_sea(command, stop)
            self._measure()
            return
        if self.extra is not None:
            self._advance_nonlinear(command, stop)
            self._measure()
            return
        for j in range(k, stop):
            if j == self._kc and self._changed is not None and plant is self.plant:
                plant = self._changed[0]
                if zoh:
                    (p00, p01, _), (p10, p11, _), (p20, p21, p22) = self._changed[1]
                    g0, g1, g2 = self._changed[2]
                    xi0, xi1, xi2 = self._changed[3]
            applied = command if unlimited else actuator_step(applied, command, dt, amax, rmax, tau)
            self.cmd[j] = command
            self.applied_rudder[j] = applied
            if zoh:
                v, r, psi = (
                    p00 * v + p01 * r + g0 * applied + xi0[j],
                    p10 * v + p11 * r + g1 * applied + xi1[j],
                    p20 * v + p21 * r + p22 * psi + g2 * applied + xi2[j],
                )
            else:
                wj = self.w[j]
                x = rk4_step(
                    lambda xx, uu, _w=wj, _p=plant: _p.derivatives(xx, uu, _w), np.array([v, r, psi]), applied, dt
                )
                v, r, psi = float(x[0]), float(x[1]), float(x[2])
            self.v[j + 1], self.r[j + 1], self.psi[j + 1] = v, r, psi
        self.applied = applied
        self.k = stop
        self._measure()

    def _advance_sea(self, command: float, stop: int) -> None:
        """:meth:`advance` in a sea: the sea's loads and current held over each step, the wave yaw stepped."""
        rud = self.rudder
        amax, rmax, tau = rud.max_angle_rad, rud.max_rate_radps, rud.servo_time_constant_s
        dt, applied, k, plant = self.dt, self.applied, self.k, self.plant
        sp = self.sea.sp  # type: ignore[union-attr]
        wnoise, wind, drift = self._sig
        wy, wr = self.wave_yaw, self._wave_rate
        x1, x2 = self._wx
        waves = sp[0] != 0.0
        d = np.zeros(6)
        nl = self.extra is not None
        if nl:
            ue, xe, ye = self.extra  # type: ignore[misc]
            x = np.array([self.v[k], self.r[k], self.psi[k], ue[k], xe[k], ye[k]])
        else:
            x = np.array([self.v[k], self.r[k], self.psi[k]])
            u0 = float(sp[30])
            if self.integrator == "zoh":
                (p00, p01, _), (p10, p11, _), (p20, p21, p22) = self._phi
                g0, g1, g2 = self._gd
                gw = self._gw
        for j in range(k, stop):
            applied = command if rud.unlimited else actuator_step(applied, command, dt, amax, rmax, tau)
            self.cmd[j] = command
            self.applied_rudder[j] = applied
            psi = float(x[2])
            u = float(x[3]) if nl else u0
            v = float(x[0])
            sea_rates(sp, psi, u, v, wind[j], drift[j], d)
            wj = self.w[j]
            a0, a1, a2 = d[0] + wj[0], d[1] + wj[1], wj[2]
            if nl:
                dd = np.array([a0, a1, a2, d[3], d[4], d[5]])
                x = rk4_step(lambda xx, uu, _w=dd: plant.derivatives(xx, uu, _w), x, applied, dt)
                ue[j + 1], xe[j + 1], ye[j + 1] = float(x[3]), float(x[4]), float(x[5])
                speed = math.sqrt(u * u + v * v)
            elif self.integrator == "zoh":
                r = float(x[1])
                x = np.array(
                    [
                        p00 * v + p01 * r + g0 * applied + (gw[0][0] * a0 + gw[0][1] * a1 + gw[0][2] * a2),
                        p10 * v + p11 * r + g1 * applied + (gw[1][0] * a0 + gw[1][1] * a1 + gw[1][2] * a2),
                        p20 * v + p21 * r + p22 * psi + g2 * applied + (gw[2][0] * a0 + gw[2][1] * a1 + gw[2][2] * a2),
                    ]
                )
                speed = u0
            else:
                dd = np.array([a0, a1, a2])
                x = rk4_step(lambda xx, uu, _w=dd: plant.derivatives(xx, uu, _w), x, applied, dt)
                speed = u0
            if waves:
                x1, x2, wy[j + 1], wr[j + 1] = wave_yaw_step(sp, x1, x2, wnoise[j], psi, speed, dt)
            self.v[j + 1], self.r[j + 1], self.psi[j + 1] = float(x[0]), float(x[1]), float(x[2])
        self._wx = [x1, x2]
        self.applied = applied
        self.k = stop

    def _advance_nonlinear(self, command: float, stop: int) -> None:
        """:meth:`advance` on a nonlinear plant: RK4 of its 6 states ``[v, r, ψ, u, x, y]``."""
        rud = self.rudder
        amax, rmax, tau = rud.max_angle_rad, rud.max_rate_radps, rud.servo_time_constant_s
        dt, applied, k, plant = self.dt, self.applied, self.k, self.plant
        ue, xe, ye = self.extra  # type: ignore[misc]
        x = np.array([self.v[k], self.r[k], self.psi[k], ue[k], xe[k], ye[k]])
        for j in range(k, stop):
            applied = command if rud.unlimited else actuator_step(applied, command, dt, amax, rmax, tau)
            self.cmd[j] = command
            self.applied_rudder[j] = applied
            wj = self.w[j]
            x = rk4_step(lambda xx, uu, _w=wj: plant.derivatives(xx, uu, _w), x, applied, dt)
            self.v[j + 1], self.r[j + 1], self.psi[j + 1] = float(x[0]), float(x[1]), float(x[2])
            ue[j + 1], xe[j + 1], ye[j + 1] = float(x[3]), float(x[4]), float(x[5])
        self.applied = applied
        self.k = stop

    def arrays(self, n_run: int) -> tuple[np.ndarray, ...]:
        """(states, reference, rudder_cmd, rudder) of the first ``n_run`` steps (last sample repeated).

        States are [v, r, ψ] (linear plant) or [v, r, ψ, u, x, y] (nonlinear plant).
        """
        cols = [self.v[: n_run + 1], self.r[: n_run + 1], self.psi[: n_run + 1]]
        if self.extra is not None:
            cols += [e[: n_run + 1] for e in self.extra]
        X = np.column_stack(cols)
        cmd = np.array(self.cmd[: n_run + 1])
        app = np.array(self.applied_rudder[: n_run + 1])
        if n_run > 0:
            cmd[n_run], app[n_run] = cmd[n_run - 1], app[n_run - 1]
        return X, self.reference[: n_run + 1], cmd, app


def build_result(
    states: np.ndarray,
    reference: np.ndarray,
    rudder_cmd: np.ndarray,
    rudder: np.ndarray,
    dt: float,
    scenario: Scenario,
    seed: int,
    config: dict[str, Any],
    diagnostics: dict[str, np.ndarray],
    events: list[str],
    engine: str,
    hull: tuple[float, float] | None = None,
    rudder_limit_rad: float = math.inf,
    sea: Any = None,
) -> SimResult:
    """A :class:`SimResult` from the recorded arrays (the utility of eq 28 is computed here, once).

    ``hull`` = (length [m], speed [m/s]) checks the run's end (:func:`~adpilot.sim.plant.end_event`):
    a run that ends lost gets its "diverged … lost" event here, the same for every engine. With a
    finite ``rudder_limit_rad`` a hard-over limit cycle of the applied rudder gets its "limit-cycle"
    event (:func:`~adpilot.sim.plant.limit_cycle_event`). With a ``sea`` (a :class:`SeaState`) and
    ``hull``, a hull × sea outside the sea model's range gets a "sea-model-validity" warning
    (:func:`~adpilot.plant.sea.model_validity`): the run is kept and counted, not trusted.
    """
    n_run = states.shape[0] - 1
    if hull is not None and not any(e.startswith(("diverged", "non-finite")) for e in events):
        lost = end_event(states, reference, scenario.legs, dt, *hull)
        if lost is not None:
            events = [*events, lost]
    cycle = limit_cycle_event(np.asarray(rudder, dtype=float), np.asarray(reference, dtype=float), dt, rudder_limit_rad)
    if cycle is not None:
        events = [*events, cycle]
    if isinstance(sea, SeaState) and hull is not None:
        broken = model_validity(sea, hull[0], hull[1], np.unique(np.asarray(reference, dtype=float)))
        if broken:
            events = [*events, f"{SEA_VALIDITY}: {'; '.join(broken)}: the first-order wave-yaw model does not apply"]
    with np.errstate(over="ignore", invalid="ignore"):  # a blown-up state gives inf/NaN, reported by its event
        err = wrap_angles(reference - states[:, 2])
        util = utility_eq28(err, -states[:, 1])
    cfg = dict(config)
    cfg["run"] = {**cfg.get("run", {}), "steps_run": n_run, "engine": engine}
    return SimResult(
        t=frozen_array(np.arange(n_run + 1) * dt),
        states=frozen_array(states),
        reference=frozen_array(reference),
        rudder_cmd=frozen_array(rudder_cmd),
        rudder=frozen_array(rudder),
        utility=frozen_array(util),
        legs=tuple(scenario.legs),
        seed=int(seed),
        config=cfg,
        diagnostics={k: frozen_array(v) for k, v in diagnostics.items()},
        events=tuple(events),
        engine=engine,
    )
