"""The simulator: one function, an immutable result.

:func:`simulate` runs a ship, an actuator, a disturbance and a controller through a scenario.
The plant is integrated with step ``dt`` (exact ZOH by default, or RK4); the controller acts every
``control_period_s`` (an integer multiple of ``dt``) and its command is held in between; the
actuator updates the applied rudder every ``dt``. The seed is split with ``SeedSequence`` into
one generator for the noise and one for the controller, so the same seed gives bit-identical
results and no global RNG is touched.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .actuator import RUDDER_PRESETS, RudderLimits, actuator_step
from .control.base import Controller, Observation, utility_eq28, wrap_angle
from .disturbance import DISTURBANCE_PRESETS, WhiteNoise
from .errors import ConfigError, check_finite_positive, check_in_range
from .integrate import rk4_step, zoh_discretise
from .scenarios import Scenario
from .ship.model import ShipModel

__all__ = ["DT_RANGE_S", "MAX_SEED", "MAX_STEPS", "SimResult", "check_run_size", "simulate", "spawn_generators"]

_INTEGRATORS = ("zoh", "rk4")

#: Most integration steps one run may have (≈ 300 MB of memory at the limit; docs/files.md).
MAX_STEPS = 1_000_000
#: Allowed integration steps [s].
DT_RANGE_S = (1e-4, 10.0)
#: Largest seed (seeds are stored as 64-bit integers).
MAX_SEED = 2**63 - 1


def check_run_size(scenario: Scenario, dt: float, control_period_s: float | None = None) -> int:
    """Validate ``dt`` (and the control period) against the scenario; return the number of steps.

    Refuses a ``dt`` outside :data:`DT_RANGE_S`, a run of more than :data:`MAX_STEPS` steps or of
    none, set-points closer together than one step, and a control period that is not a positive
    multiple of ``dt`` or longer than the run, each with a one-line :class:`ConfigError`.
    """
    dt = check_in_range("simulation.dt_s", dt, *DT_RANGE_S)
    n_exact = scenario.duration_s / dt
    if n_exact > MAX_STEPS:
        raise ConfigError(
            "simulation.dt_s",
            dt,
            f"a {scenario.duration_s:g} s run at this step has {n_exact:.3g} steps; at most {MAX_STEPS} are allowed "
            "(use a larger dt or a shorter scenario)",
        )
    n = round(n_exact)
    if n < 1:
        raise ConfigError("simulation.dt_s", dt, f"must be <= the scenario's duration {scenario.duration_s:g} s")
    steps = [round(t / dt) for t, _ in scenario.setpoints]
    for i in range(1, len(steps)):
        if steps[i] <= steps[i - 1] or steps[i] >= n:
            raise ConfigError(
                f"scenario.setpoint[{i}].t_s",
                scenario.setpoints[i][0],
                f"set-points must be at least one step (dt = {dt:g} s) apart and before the end",
            )
    if control_period_s is not None:
        tc = check_finite_positive("controller.control_period_s", control_period_s)
        m_ratio = tc / dt
        m = round(m_ratio)
        if m < 1 or abs(m_ratio - m) > 1e-9 * max(1.0, m_ratio):
            raise ConfigError("controller.control_period_s", tc, f"must be a positive multiple of dt = {dt:g} s")
        if m > n:
            raise ConfigError(
                "controller.control_period_s", tc, f"must be <= the scenario's duration {scenario.duration_s:g} s"
            )
    return n


def spawn_generators(seed: int, n: int = 2) -> list[np.random.Generator]:
    """``n`` independent generators from one seed: [noise, controller, ...]."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class SimResult:
    """Result of one simulation (arrays are read-only; SI units, radians).

    Attributes
    ----------
    t : ndarray (n+1,)
        Time [s].
    states : ndarray (n+1, 3)
        [v m/s, r rad/s, ψ rad] (ψ not wrapped).
    reference : ndarray (n+1,)
        Heading set-point [rad].
    rudder_cmd, rudder : ndarray (n+1,)
        Commanded and applied rudder [rad] held over [t_k, t_k+1] (last sample repeated).
    utility : ndarray (n+1,)
        γ of eq (28) from the heading error and its rate.
    legs : tuple of (t_start, t_end, setpoint_rad)
    seed : int
    config : dict
        The resolved configuration (TOML-ready).
    diagnostics : dict of ndarray
        Per-control-step diagnostics returned by the controller's ``learn`` (may be empty).
    events : tuple of str
        Notable events (e.g. divergence), in order.
    """

    t: np.ndarray
    states: np.ndarray
    reference: np.ndarray
    rudder_cmd: np.ndarray
    rudder: np.ndarray
    utility: np.ndarray
    legs: tuple[tuple[float, float, float], ...]
    seed: int
    config: dict[str, Any]
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)
    events: tuple[str, ...] = ()

    @property
    def heading(self) -> np.ndarray:
        """ψ [rad]."""
        return self.states[:, 2]

    @property
    def yaw_rate(self) -> np.ndarray:
        """R [rad/s]."""
        return self.states[:, 1]

    @property
    def sway(self) -> np.ndarray:
        """V [m/s]."""
        return self.states[:, 0]

    @property
    def error(self) -> np.ndarray:
        """Heading error wrap(reference − ψ) [rad]."""
        return np.angle(np.exp(1j * (self.reference - self.heading)))


def simulate(
    controller: Controller,
    scenario: Scenario,
    *,
    ship: ShipModel | None = None,
    rudder: RudderLimits | None = None,
    disturbance: WhiteNoise | None = None,
    dt: float = 0.01,
    integrator: str = "zoh",
    seed: int = 0,
    reset_controller: bool = True,
    callback: Callable[[int, Observation, float], bool] | None = None,
) -> SimResult:
    """Simulate one closed-loop run.

    Parameters
    ----------
    controller : Controller
        Acts every ``controller.context.control_period_s`` (a multiple of ``dt``, within 1e-9
        relative): the period is part of the controller, which uses it in its own math.
    scenario : Scenario
        Set-points and duration.
    ship : ShipModel, optional
        Paper ship (Table 1) by default.
    rudder : RudderLimits, optional
        ``unlimited`` by default (paper mode).
    disturbance : WhiteNoise, optional
        The ``default`` preset by default.
    dt : float
        Integration step [s].
    integrator : {"zoh", "rk4"}
        Exact zero-order hold (default) or RK4 with the inputs held over the step.
    seed : int
        Split into [noise, controller] generators by ``SeedSequence``.
    reset_controller : bool
        Call ``controller.reset(rng)`` first (re-initialise, with the seed's controller
        generator); False keeps what the controller learned and only calls ``begin_episode()``.
    callback : callable, optional
        ``callback(k, obs, command) -> bool`` at each control instant; return True to stop early.

    Returns
    -------
    SimResult
    """
    ship = ship if ship is not None else ShipModel()
    rudder = rudder if rudder is not None else RUDDER_PRESETS["unlimited"]
    disturbance = disturbance if disturbance is not None else DISTURBANCE_PRESETS["default"]
    if integrator not in _INTEGRATORS:
        raise ConfigError("simulation.integrator", integrator, f"must be one of {list(_INTEGRATORS)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= MAX_SEED:
        raise ConfigError("seed", seed, "must be an integer in [0, 2**63 - 1]")
    tc = controller.context.control_period_s
    n = check_run_size(scenario, dt, tc)
    dt = float(dt)
    m = round(tc / dt)

    rng_noise, rng_ctrl = spawn_generators(int(seed), 2)
    w = disturbance.sample(rng_noise, n, dt)
    if reset_controller:
        controller.reset(rng_ctrl)
    else:
        controller.begin_episode()

    # set-point schedule on the step grid
    change_steps = [round(ts / dt) for ts, _ in scenario.setpoints]
    ref = np.empty(n + 1)
    for i, (_, h) in enumerate(scenario.setpoints):
        end = change_steps[i + 1] if i + 1 < len(change_steps) else n + 1
        ref[change_steps[i] : end] = h

    A, B = ship.A, ship.B
    if integrator == "zoh":
        Phi, G = zoh_discretise(A, np.column_stack([B, np.eye(3)]), dt)
        (p00, p01, _), (p10, p11, _), (p20, p21, p22) = Phi.tolist()
        g0, g1, g2 = G[:, 0].tolist()
        xi = w @ G[:, 1:].T  # the noise's contribution to each step, computed at once
        xi0, xi1, xi2 = xi[:, 0].tolist(), xi[:, 1].tolist(), xi[:, 2].tolist()
    vs = [0.0] * (n + 1)
    rs = [0.0] * (n + 1)
    ps = [0.0] * (n + 1)
    cmd_l = [0.0] * (n + 1)
    app_l = [0.0] * (n + 1)
    v, r, psi = 0.0, 0.0, scenario.initial_heading_rad
    ps[0] = psi
    amax, rmax, tau = rudder.max_angle_rad, rudder.max_rate_radps, rudder.servo_time_constant_s
    unlimited = rudder.unlimited
    applied = 0.0
    cmd = 0.0
    prev_obs: Observation | None = None
    diag: dict[str, list[float]] = {}
    events: list[str] = []
    n_run = n
    refl = ref.tolist()
    isfinite = math.isfinite

    def f(x: np.ndarray, u: float, wk: np.ndarray) -> np.ndarray:
        return A @ x + B * u + wk

    for k in range(n):
        if k % m == 0:
            if not (isfinite(v) and isfinite(r) and isfinite(psi)):
                events.append(f"non-finite state at t = {k * dt:.3f} s; run stopped")
                n_run = k
                break
            rk = refl[k]
            e = wrap_angle(rk - psi)
            obs = Observation(k * dt, psi, r, v, rk, 0.0, e, -r)
            if prev_obs is not None:
                d = controller.learn(prev_obs, applied, utility_eq28(e, -r), obs)
                for key, val in d.items():
                    diag.setdefault(key, []).append(val)
                if d.get("diverged") and not any(ev.startswith("diverged") for ev in events):
                    events.append(f"diverged at t = {k * dt:.3f} s")
            cmd = controller.act(obs)
            if not isfinite(cmd):
                events.append(f"non-finite rudder command at t = {k * dt:.3f} s; run stopped")
                n_run = k
                break
            prev_obs = obs
            if callback is not None and callback(k, obs, cmd):
                events.append(f"stopped by callback at t = {k * dt:.3f} s")
                n_run = k
                break
        applied = cmd if unlimited else actuator_step(applied, cmd, dt, amax, rmax, tau)
        cmd_l[k] = cmd
        app_l[k] = applied
        if integrator == "zoh":
            v, r, psi = (
                p00 * v + p01 * r + g0 * applied + xi0[k],
                p10 * v + p11 * r + g1 * applied + xi1[k],
                p20 * v + p21 * r + p22 * psi + g2 * applied + xi2[k],
            )
        else:
            x = rk4_step(lambda xx, uu, _w=w[k]: f(xx, uu, _w), np.array([v, r, psi]), applied, dt)
            v, r, psi = float(x[0]), float(x[1]), float(x[2])
        vs[k + 1], rs[k + 1], ps[k + 1] = v, r, psi

    last = n_run
    cmd_l[last] = cmd_l[last - 1] if last > 0 else cmd
    app_l[last] = app_l[last - 1] if last > 0 else applied
    t = np.arange(last + 1) * dt
    X = np.column_stack([vs[: last + 1], rs[: last + 1], ps[: last + 1]])
    cmd_arr = np.array(cmd_l[: last + 1])
    app_arr = np.array(app_l[: last + 1])
    ref = ref[: last + 1]
    err = np.angle(np.exp(1j * (ref - X[:, 2])))
    util = (4.0 * err + 4.0 * (-X[:, 1])) ** 2
    config = {
        "simulation": {
            "dt_s": dt,
            "control_period_s": tc,
            "integrator": integrator,
            "seed": int(seed),
            "duration_s": scenario.duration_s,
            "steps_run": last,
        },
        "ship": ship.particulars.to_dict(),
        "rudder": rudder.to_dict(),
        "disturbance": disturbance.to_dict(),
        "scenario": scenario.to_dict(),
        "controller": controller.config(),
    }
    return SimResult(
        t=_frozen(t),
        states=_frozen(X),
        reference=_frozen(ref),
        rudder_cmd=_frozen(cmd_arr),
        rudder=_frozen(app_arr),
        utility=_frozen(util),
        legs=tuple(scenario.legs),
        seed=int(seed),
        config=config,
        diagnostics={k: _frozen(np.asarray(v, dtype=float)) for k, v in diag.items()},
        events=tuple(events),
    )
