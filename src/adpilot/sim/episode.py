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
from ..errors import ConfigError
from ..plant.actuator import RudderLimits, actuator_step
from ..plant.disturbance import WhiteNoise
from ..plant.integrate import rk4_step
from .plant import INTEGRATORS, Plant, check_run_size, discretise, setpoint_schedule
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


def prepare(
    plant: Plant,
    scenario: Scenario,
    disturbance: WhiteNoise,
    dt: float,
    control_period_s: float,
    integrator: str,
    rng_noise: np.random.Generator,
) -> Prepared:
    """Validate the run's size and draw its noise (the same for both engines)."""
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
    if integrator == "zoh":
        Phi, Gd, Gw = discretise(plant, dt)
        xi = w @ Gw.T  # the noise's contribution to each step, computed at once
    else:
        Phi, Gd, xi = np.eye(3), np.zeros(3), np.zeros((n, 3))
    return Prepared(n, m, dt, ref, w, Phi, Gd, np.ascontiguousarray(xi))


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
    """

    def __init__(
        self,
        plant: Plant,
        scenario: Scenario,
        rudder: RudderLimits,
        disturbance: WhiteNoise,
        dt: float,
        control_period_s: float,
        integrator: str,
        rng_noise: np.random.Generator,
    ) -> None:
        pre = prepare(plant, scenario, disturbance, dt, control_period_s, integrator, rng_noise)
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
        # a change of the ship at step kc (scenario.change): the changed plant's coefficients and noise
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

    @property
    def done(self) -> bool:
        """True once every step has been integrated."""
        return self.k >= self.n

    @property
    def t(self) -> float:
        """Time of the current step [s]."""
        return self.k * self.dt

    def state_finite(self) -> bool:
        """False if the plant state has become non-finite."""
        k = self.k
        return math.isfinite(self.v[k]) and math.isfinite(self.r[k]) and math.isfinite(self.psi[k])

    def observation(self) -> Observation:
        """What a controller sees now: e = wrap(rin − ψ), ė = −r (a piecewise-constant set-point)."""
        k = self.k
        psi, r, rk = self.psi[k], self.r[k], self._ref[k]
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
        if self.extra is not None:
            self._advance_nonlinear(command, stop)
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
) -> SimResult:
    """A :class:`SimResult` from the recorded arrays (the utility of eq 28 is computed here, once)."""
    n_run = states.shape[0] - 1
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
