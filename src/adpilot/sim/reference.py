"""The reference engine: the readable closed loop, one control instant at a time (the oracle).

:func:`simulate` runs a controller object through an :class:`~adpilot.sim.episode.Episode`. At each
control instant it calls ``learn(prev_obs, applied_rudder, γ, obs)`` (after the first) and then
``act(obs)``; the command is held until the next instant. The seed is split with ``SeedSequence``
into one generator for the noise and one for the controller, so the same seed gives bit-identical
results and no global RNG is touched. The compiled engine (:mod:`adpilot.sim.compiled`) is pinned
to this loop by tests.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..control.base import Controller, Observation, utility_eq28
from ..errors import ConfigError
from ..plant.actuator import RUDDER_PRESETS, RudderLimits
from ..plant.disturbance import DISTURBANCE_PRESETS, WhiteNoise
from ..plant.sea import SeaState
from ..plant.ship.model import ShipModel
from .episode import Episode, build_result
from .plant import (
    NON_FINITE,
    check_seed,
    failure_event,
    leg_target,
    range_code,
    spawn_generators,
    state_limits,
    stop_event,
)
from .result import SimResult
from .scenarios import Scenario

__all__ = ["check_context", "loop_parts", "run_config", "simulate"]


def check_context(controller: Controller, plant: ShipModel, rudder: RudderLimits) -> None:
    """Refuse a controller built for another rudder or ship sign than the loop it is placed in."""
    ctx = controller.context
    same_limit = ctx.max_rudder_rad == rudder.max_angle_rad
    if not same_limit or ctx.rudder_sign != plant.rudder_sign:
        raise ConfigError(
            "rudder" if not same_limit else "ship",
            rudder.name if not same_limit else f"rudder_sign {plant.rudder_sign:+g}",
            f"the controller was built for a rudder limit of {math.degrees(ctx.max_rudder_rad):g}° and rudder sign "
            f"{ctx.rudder_sign:+g}; build the controller and the loop from one RunSpec",
        )


def loop_parts(
    controller: Controller,
    ship: ShipModel | None,
    rudder: RudderLimits | None,
    disturbance: WhiteNoise | None,
    seed: int,
) -> tuple[ShipModel, RudderLimits, WhiteNoise, int, np.random.Generator, np.random.Generator]:
    """The defaults, the checks and the seed split that every engine starts a run with.

    Returns ``(ship, rudder, disturbance, seed, rng_noise, rng_controller)``.
    """
    ship = ship if ship is not None else ShipModel()
    rudder = rudder if rudder is not None else RUDDER_PRESETS["unlimited"]
    disturbance = disturbance if disturbance is not None else DISTURBANCE_PRESETS["default"]
    seed = check_seed(seed)
    check_context(controller, ship, rudder)
    rng_noise, rng_ctrl = spawn_generators(seed, 2)
    return ship, rudder, disturbance, seed, rng_noise, rng_ctrl


def run_config(
    controller: Controller,
    scenario: Scenario,
    plant: ShipModel,
    rudder: RudderLimits,
    disturbance: WhiteNoise,
    dt: float,
    integrator: str,
    seed: int,
    heading_filter: str = "none",
    sensors: str = "ideal",
) -> dict[str, Any]:
    """The run mapping of these parts (the layout of :meth:`RunSpec.to_dict`)."""
    sim: dict[str, Any] = {"dt_s": float(dt), "integrator": integrator}
    if heading_filter != "none":
        sim["heading_filter"] = heading_filter
    if sensors != "ideal":
        sim["sensors"] = sensors
    return {
        "seed": int(seed),
        "simulation": sim,
        "ship": plant.hull.to_dict() if hasattr(plant, "hull") else plant.particulars.to_dict(),
        "rudder": rudder.to_dict(),
        "disturbance": disturbance.to_dict(),
        "scenario": scenario.to_dict(),
        "controller": controller.config(),
    }


def simulate(
    controller: Controller,
    scenario: Scenario,
    *,
    ship: ShipModel | None = None,
    rudder: RudderLimits | None = None,
    disturbance: WhiteNoise | SeaState | None = None,
    dt: float = 0.01,
    integrator: str = "zoh",
    seed: int = 0,
    reset_controller: bool = True,
    callback: Callable[[int, Observation, float], bool] | None = None,
    config: dict[str, Any] | None = None,
    heading_filter: str = "none",
    sensors: str = "ideal",
    episode: Callable[..., Episode] | None = None,
    engine: str = "python",
) -> SimResult:
    """Simulate one closed-loop run with the reference engine.

    Parameters
    ----------
    controller : Controller
        Acts every ``controller.context.control_period_s`` (a multiple of ``dt``, within 1e-9
        relative); its context must match ``ship`` and ``rudder`` (checked).
    scenario : Scenario
        Set-points and duration.
    ship : ShipModel, optional
        Paper ship (Table 1) by default.
    rudder : RudderLimits, optional
        ``unlimited`` by default (paper mode).
    disturbance : WhiteNoise or SeaState, optional
        The ``default`` preset by default.
    dt : float
        Integration step [s].
    integrator : {"zoh", "rk4"}
        Exact zero-order hold (default) or RK4 with the inputs held over the step.
    seed : int
        Split into [noise, controller] generators by ``SeedSequence``.
    reset_controller : bool
        Call ``controller.reset(rng)`` first (re-initialise, with the seed's controller
        generator); False keeps what the controller learned and calls ``begin_episode(rng)``.
    callback : callable, optional
        ``callback(k, obs, command) -> bool`` at each control instant; return True to stop early.
    config : dict, optional
        The run mapping to record (default: built from the parts).
    heading_filter : str
        The filter between the compass and the controller (:mod:`adpilot.control.heading_filter`);
        the honest ``"observer"`` uses ``controller.filter_model()``.
    sensors : str
        The instruments (:mod:`adpilot.plant.sensors`; default ``"ideal"``).
    episode, engine
        Internal: the compiled engine passes an :class:`Episode` whose periods its kernel steps, and
        its name for the result.

    Returns
    -------
    SimResult
    """
    from ..control.keeping import for_filter

    controller = for_filter(controller, heading_filter, dt)  # a course-keeping mode engages behind a wave filter
    ship, rudder, disturbance, seed, rng_noise, rng_ctrl = loop_parts(controller, ship, rudder, disturbance, seed)
    ep = (episode or Episode)(
        ship,
        scenario,
        rudder,
        disturbance,
        dt,
        controller.context.control_period_s,
        integrator,
        rng_noise,
        heading_filter,
        filter_model=controller.filter_model(),
        sensors=sensors,
        rng_sensor=spawn_generators(seed, 3)[2] if sensors != "ideal" else None,
    )
    if reset_controller:
        controller.reset(rng_ctrl)
    else:
        controller.begin_episode(rng_ctrl)

    prev_obs: Observation | None = None
    diag: dict[str, list[float]] = {}
    events: list[str] = []
    n_run = ep.n
    isfinite = math.isfinite
    psi_lim, r_lim = state_limits(ship.particulars.length_m, ship.particulars.speed_mps)
    ref_prev = math.nan
    target = 0.0
    n_fail, k_fail, fail_reason, n_periods = 0, 0, "", 0
    flagged = False
    while not ep.done:
        k = ep.k
        v, r, psi, ref = ep.v[k], ep.r[k], ep.psi[k], ep.reference[k]
        if ref != ref_prev:  # a new leg (or the first): its target on the unwrapped axis
            target = leg_target(psi, ref) if isfinite(psi) else 0.0
            ref_prev = ref
        code = range_code(v, r, psi, target, psi_lim, r_lim)
        if code == 1:
            events.append(stop_event(code, k * ep.dt, psi, target, r, r_lim))
            n_run = k
            break
        if code and not flagged:  # out of the physical range: flagged once, the run goes on
            events.append(stop_event(code, k * ep.dt, psi, target, r, r_lim))
            flagged = True
        obs = ep.observation()
        if prev_obs is not None:
            d = controller.learn(prev_obs, ep.applied, utility_eq28(obs.error, obs.error_rate), obs)
            for key, val in d.items():
                diag.setdefault(key, []).append(val)
            if d.get("diverged") and not any(ev.startswith("diverged") for ev in events):
                events.append(f"diverged at t = {k * ep.dt:.3f} s")
        cmd = controller.act(obs)
        n_periods += 1
        failure = controller.take_failure()  # the controller could not act; cmd is its own safe action
        if not isfinite(cmd):
            failure, cmd = NON_FINITE, 0.0  # the engines' safe action: rudder to midships
        if failure is not None:
            if n_fail == 0:
                k_fail, fail_reason = k, failure
            n_fail += 1
        prev_obs = obs
        if callback is not None and callback(k, obs, cmd):
            events.append(f"stopped by callback at t = {k * ep.dt:.3f} s")
            n_run = k
            break
        ep.advance(cmd)
    if n_fail:
        events.insert(0, failure_event(k_fail * ep.dt, fail_reason, n_fail, n_periods))
    X, ref, cmd_arr, app_arr = ep.arrays(n_run)
    if ep.wave_yaw is not None:
        diag["wave_yaw"] = ep.wave_yaw[: n_run + 1]
    if config is None:
        config = run_config(
            controller, scenario, ship, rudder, disturbance, ep.dt, integrator, seed, heading_filter, sensors
        )
    return build_result(
        X,
        ref,
        cmd_arr,
        app_arr,
        ep.dt,
        scenario,
        seed,
        config,
        {k: np.asarray(v, dtype=float) for k, v in diag.items()},
        events,
        engine,
        hull=(ship.particulars.length_m, ship.particulars.speed_mps),
        rudder_limit_rad=float(rudder.max_angle_rad),
        sea=disturbance,
    )
