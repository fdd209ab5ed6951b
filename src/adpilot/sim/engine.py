"""Run specs on an engine: one at a time (:func:`run`) or many at once (:func:`run_batch`).

Engines (:data:`ENGINES`):

``"compiled"`` (default)
    :mod:`adpilot.sim.compiled`, numba. If numba cannot be imported, or the controller's family
    has no kernel, the reference engine runs instead, with a one-line notice on stderr.
``"python"``
    :func:`adpilot.sim.reference.simulate`, the readable loop (the oracle).

Both leave the controller object in the same state, so multi-episode training works on either.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from typing import Any

import numpy as np

from ..control.base import Controller
from ..errors import ConfigError
from ..plant.actuator import RudderLimits
from ..plant.disturbance import WhiteNoise
from ..plant.ship.model import ShipModel
from .episode import build_result, prepare
from .plant import NON_FINITE, failure_event, state_limits, stop_event
from .reference import loop_parts, run_config, simulate
from .result import SimResult
from .scenarios import Scenario
from .spec import RunSpec

__all__ = ["ENGINES", "compiled_available", "run", "run_batch", "simulate_compiled", "simulate_with"]

ENGINES = ("compiled", "python")

_COMPILED: Any = None
_COMPILED_ERROR = ""
_NOTICED: set[str] = set()


def _compiled():
    global _COMPILED, _COMPILED_ERROR
    if _COMPILED is None and not _COMPILED_ERROR:
        if os.environ.get("ADPILOT_NO_NUMBA"):
            _COMPILED_ERROR = "ADPILOT_NO_NUMBA is set"
        else:
            try:
                from . import compiled as mod

                _COMPILED = mod
            except Exception as exc:  # ImportError, or a broken numba/llvmlite install
                _COMPILED_ERROR = f"numba is not available ({type(exc).__name__}: {exc})"
    return _COMPILED


def compiled_available() -> bool:
    """True if the compiled engine can run here."""
    return _compiled() is not None


def _notice(msg: str) -> None:
    if msg not in _NOTICED:
        _NOTICED.add(msg)
        print(f"adpilot: notice: {msg}", file=sys.stderr, flush=True)


def check_engine(engine: str) -> str:
    """``engine`` if it is one of :data:`ENGINES`, else a one-line :class:`ConfigError`."""
    if engine not in ENGINES:
        raise ConfigError("engine", engine, f"must be one of {list(ENGINES)}")
    return engine


@contextmanager
def _compiled_warm_start(controller: Controller, mod):
    agents = [a for a in _agents(controller)]
    for a in agents:
        a.fit_backend = mod.warm_start_fit
    try:
        yield
    finally:
        for a in agents:
            a.fit_backend = None


def _agents(controller: Controller):
    fam = getattr(controller, "family", None)
    if fam == "adhdp":
        yield controller.agent
    elif fam == "parallel":
        yield controller.actor.agent


def simulate_compiled(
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
    config: dict[str, Any] | None = None,
) -> SimResult:
    """:func:`~adpilot.sim.reference.simulate` on the compiled engine (same arguments, same result to ~1e-12).

    Falls back to the reference engine, with a one-line notice, if numba is unavailable or the
    controller's family has no kernel.
    """
    mod = _compiled()
    if scenario.change is not None:
        mod = None  # a ship that changes mid-run: the reference engine (the kernel has one plant)
    elif mod is None:
        _notice(f"{_COMPILED_ERROR}; the reference engine runs instead (pip install numba)")
    elif not mod.supports(controller):
        if getattr(controller, "kernel", True):  # families that never have one (MPC, policies) say nothing
            _notice(
                f"controller {getattr(controller, 'name', '?')!r} has no compiled kernel; the reference engine runs it"
            )
        mod = None
    if mod is None:
        return simulate(
            controller,
            scenario,
            ship=ship,
            rudder=rudder,
            disturbance=disturbance,
            dt=dt,
            integrator=integrator,
            seed=seed,
            reset_controller=reset_controller,
            config=config,
        )
    ship, rudder, disturbance, seed, rng_noise, rng_ctrl = loop_parts(controller, ship, rudder, disturbance, seed)
    pre = prepare(ship, scenario, disturbance, dt, controller.context.control_period_s, integrator, rng_noise)
    with _compiled_warm_start(controller, mod):
        if reset_controller:
            controller.reset(rng_ctrl)
        else:
            controller.begin_episode(rng_ctrl)
    p = mod.pack(controller)
    n = pre.n
    pk = int(getattr(ship, "code", 0))
    if pk:
        pc, x0 = np.asarray(ship.coef, dtype=float), ship.initial_state(float(scenario.initial_heading_rad))
        A, B = np.zeros((3, 3)), np.zeros(3)
    else:
        pc, x0 = np.zeros(1), np.zeros(6)
        A, B = np.asarray(ship.A, dtype=float), np.asarray(ship.B, dtype=float)
    X = np.empty((n + 1, 6 if pk else 3))
    cmd = np.zeros(n + 1)
    app = np.zeros(n + 1)
    n_ctrl = -(-n // pre.m) + 1
    diag = np.full((n_ctrl, 7), np.nan)
    info = np.zeros(9)
    psi_lim, r_lim = state_limits(ship.particulars.length_m, ship.particulars.speed_mps)
    n_run, stop, n_learn, div_k = mod.run_kernel(
        p["fam"],
        p["sign"],
        p["tc"],
        n,
        pre.m,
        pre.dt,
        integrator == "zoh",
        pre.phi,
        pre.gd,
        pre.xi,
        A,
        B,
        pk,
        pc,
        x0,
        pre.w,
        float(scenario.initial_heading_rad),
        pre.reference,
        rudder.unlimited,
        float(rudder.max_angle_rad),
        float(rudder.max_rate_radps),
        float(rudder.servo_time_constant_s),
        p["pp"],
        p["pst"],
        p["ap"],
        p["ai"],
        p["ast"],
        p["Wc"],
        p["bc"],
        p["sc"],
        p["Wa"],
        p["ba"],
        p["sa"],
        p["rng"],
        p["rp"],
        p["cen"],
        p["Wr"],
        p["sel"],
        X,
        cmd,
        app,
        diag,
        psi_lim,
        r_lim,
        info,
    )
    mod.unpack(controller, p)
    events: list[str] = []
    diagnostics: dict[str, np.ndarray] = {}
    if p["fam"] in (1, 3):
        names = ["q", "critic_error", "actor_error", "critic_lr", "actor_lr", "diverged"]
        if p["fam"] == 3:
            names.append("source")
        diagnostics = {k: diag[:n_learn, i].copy() for i, k in enumerate(names)}
    if div_k >= 0 and (stop == 0 or div_k < n_run):
        events.append(f"diverged at t = {div_k * pre.dt:.3f} s")
    if info[1] > 0:
        events.insert(0, failure_event(info[2] * pre.dt, NON_FINITE, int(info[1]), int(info[3])))
    if info[4] > 0:  # the order of the reference loop: the range event when it happened, before a stop
        events.append(stop_event(int(info[4]), info[5] * pre.dt, info[6], info[8], info[7], r_lim))
    if stop:
        events.append(stop_event(stop, n_run * pre.dt, X[n_run, 2], info[0], X[n_run, 1], r_lim))
    if config is None:
        config = run_config(controller, scenario, ship, rudder, disturbance, pre.dt, integrator, seed)
    return build_result(
        X[: n_run + 1],
        pre.reference[: n_run + 1],
        cmd[: n_run + 1],
        app[: n_run + 1],
        pre.dt,
        scenario,
        seed,
        config,
        diagnostics,
        events,
        "compiled",
    )


def simulate_with(engine: str) -> Callable[..., SimResult]:
    """The simulate function of ``engine`` (both take the same arguments)."""
    return simulate_compiled if check_engine(engine) == "compiled" else simulate


def run(
    spec: RunSpec, engine: str = "compiled", controller: Controller | None = None, reset: bool | None = None
) -> SimResult:
    """Run one spec.

    ``controller`` (built by ``spec.build_controller()``) may be passed to keep it afterwards;
    ``reset=False`` keeps what it learned (a further training episode). By default a controller is
    reset with the seed's generator, except a saved one, which keeps its weights.
    """
    plant = spec.plant()
    ctrl = controller if controller is not None else spec.build_controller(plant)
    return simulate_with(engine)(
        ctrl,
        spec.scenario,
        ship=plant,
        rudder=spec.rudder,
        disturbance=spec.disturbance,
        dt=spec.dt_s,
        integrator=spec.integrator,
        seed=spec.seed,
        reset_controller=(not spec.is_saved_controller) if reset is None else reset,
        config=spec.to_dict(),
    )


def run_batch(
    specs: Sequence[RunSpec],
    engine: str = "compiled",
    threads: int | None = None,
    on_done: Callable[[int, Any], None] | None = None,
    map_result: Callable[[SimResult], Any] | None = None,
) -> list[Any]:
    """Run many independent specs; results in the order of ``specs``.

    With ``threads`` > 1 (default: the number of cores) episodes run concurrently; the compiled
    kernel releases the GIL. Each run is seeded on its own, so the results do not depend on the
    number of threads. ``map_result`` (e.g. :func:`adpilot.metrics.leg_metrics`) is applied to each
    result as it is produced, so that only what it returns is kept (a 150 s trace is ~1 MB).
    """
    check_engine(engine)
    threads = threads if threads is not None else min(len(specs), os.cpu_count() or 1)

    def one(s: RunSpec) -> Any:
        r = run(s, engine)
        return map_result(r) if map_result is not None else r

    if threads <= 1 or len(specs) <= 1:
        results = [one(s) for s in specs]
    else:
        with ThreadPoolExecutor(max_workers=threads) as ex:
            results = list(ex.map(one, specs))
    if on_done is not None:
        for i, r in enumerate(results):
            on_done(i, r)
    return results
