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

import math
import os
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from typing import Any

import numpy as np

from ..control.base import Controller
from ..control.heading_filter import FILTER_CODES, honest_filter
from ..control.wave_estimator import EST_STATE_SIZE
from ..errors import ConfigError
from ..plant.actuator import RudderLimits
from ..plant.disturbance import WhiteNoise
from ..plant.sensors import sensor_noise
from ..plant.ship.model import ShipModel
from .episode import Episode, build_result, prepare
from .plant import NON_FINITE, failure_event, spawn_generators, state_limits, stop_event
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


class _CompiledEpisode(Episode):
    """An :class:`~adpilot.sim.episode.Episode` whose periods are stepped by the compiled kernel.

    For a controller without a kernel (MPC, a policy): the reference loop runs the controller, the
    kernel's :func:`~adpilot.sim.compiled.advance_segment` the plant, actuator and sea between its
    commands (the inner loop of the compiled engine: the same arithmetic as its episodes).
    """

    def __init__(self, mod, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._mod = mod
        n, nl = self.n, self.extra is not None
        X = np.zeros((n + 1, 6 if nl else 3))
        X[0, 0], X[0, 1], X[0, 2] = self.v[0], self.r[0], self.psi[0]
        self._xs = np.zeros(6)
        if nl:
            for i in range(3):
                X[0, 3 + i] = self._xs[3 + i] = self.extra[i][0]  # type: ignore[index]
            self.extra = [X[:, 3], X[:, 4], X[:, 5]]
        self._X = X
        self.v, self.r, self.psi = X[:, 0], X[:, 1], X[:, 2]
        self.cmd = np.zeros(n + 1)
        self.applied_rudder = np.zeros(n + 1)
        self._st = np.zeros(8)
        self._wy = np.zeros(n + 1)
        if self.sea is not None:
            self._st[4], self._st[5] = self._wx
            self._st[6], self._st[7] = self.wave_yaw[0], self._wave_rate[0]  # type: ignore[index]
            self._wy[0] = self.wave_yaw[0]  # type: ignore[index]
            self.wave_yaw = self._wy
            self._wave_rate = np.zeros(n + 1)
            self._wave_rate[0] = self._st[7]
            sp, sig = self.sea.sp, self.sea.sig
            gw = np.asarray(self._gw, dtype=float) if self._gw is not None else np.zeros((3, 3))
        else:
            from ..plant.sea import SEA_LAYOUT

            sp, sig, gw = np.zeros(len(SEA_LAYOUT)), np.zeros((1, 3)), np.zeros((3, 3))
        plant = self.plant
        if nl:
            A, B, pc = np.zeros((3, 3)), np.zeros(3), np.asarray(plant.coef, dtype=float)
        else:
            A, B, pc = np.asarray(plant.A, dtype=float), np.asarray(plant.B, dtype=float), np.zeros(1)
        zoh = self.integrator == "zoh"
        phi = np.asarray(self._phi, dtype=float) if zoh else np.eye(3)
        gd = np.asarray(self._gd, dtype=float) if zoh else np.zeros(3)
        xi = np.ascontiguousarray(np.column_stack(self._xi)) if zoh else np.zeros((1, 3))
        rud = self.rudder
        self._args = (
            self._xs, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(6), np.zeros(6), np.zeros((5, 6)), zoh, phi, gd,
            xi, A, B, int(getattr(plant, "code", 0)), pc, np.ascontiguousarray(self.w), rud.unlimited,
            float(rud.max_angle_rad), float(rud.max_rate_radps), float(rud.servo_time_constant_s), self.dt,
            self.sea is not None, sp, sig, gw, X, self.cmd, self.applied_rudder, self._wy,
        )  # fmt: skip

    def advance(self, command: float) -> None:
        """Hold ``command`` [rad] for one control period, stepped by the kernel."""
        k = self.k
        stop = min(k + self.m, self.n)
        st = self._st
        st[0], st[1], st[2], st[3] = self.v[k], self.r[k], self.psi[k], self.applied
        self._mod.advance_segment(k, stop, float(command), st, *self._args)
        self.applied = float(st[3])
        if self.sea is not None:
            self._wave_rate[stop] = st[7]
        self.k = stop
        self._measure()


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
    heading_filter: str = "none",
    sensors: str = "ideal",
) -> SimResult:
    """:func:`~adpilot.sim.reference.simulate` on the compiled engine (same arguments, same result to ~1e-12).

    Falls back to the reference engine, with a one-line notice, if numba is unavailable or the
    controller's family has no kernel.
    """
    from ..control.keeping import for_filter

    controller = for_filter(controller, heading_filter, dt)  # a course-keeping mode engages behind a wave filter
    mod = _compiled()
    stepper = None  # a controller without a kernel: its periods stepped by the kernel's inner loop
    if scenario.change is not None:
        mod = None  # a ship that changes mid-run: the reference engine (the kernel has one plant)
    elif mod is None:
        _notice(f"{_COMPILED_ERROR}; the reference engine runs instead (pip install numba)")
    elif not mod.supports(controller):
        if getattr(controller, "kernel", True):  # families that never have one (MPC, policies) say nothing
            _notice(
                f"controller {getattr(controller, 'name', '?')!r} has no compiled kernel; the reference engine runs it "
                "(its plant stepped by the kernel)"
            )
        stepper, mod = mod, None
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
            heading_filter=heading_filter,
            sensors=sensors,
            episode=(lambda *a, **kw: _CompiledEpisode(stepper, *a, **kw)) if stepper is not None else None,
            engine="compiled" if stepper is not None else "python",
        )
    from .episode import check_heading_filter

    check_heading_filter(heading_filter)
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
    sea = pre.sea
    wy = np.zeros(n + 1)
    wave0 = np.zeros(4)
    if sea is not None:
        sp, sig = sea.sp, sea.sig
        gw = pre.gw if pre.gw is not None else np.zeros((3, 3))
        if sp[0] != 0.0:
            from ..plant.sea import wave_yaw_initial

            speed = float(sp[30]) if not pk else math.hypot(float(x0[3]), float(x0[0]))
            wave0[:] = wave_yaw_initial(sp, float(scenario.initial_heading_rad), speed, *sea.x0)
    else:
        from ..plant.sea import SEA_LAYOUT

        sp, sig, gw = np.zeros(len(SEA_LAYOUT)), np.zeros((1, 3)), np.zeros((3, 3))
    tc = controller.context.control_period_s
    obs_refs, obs_mats = np.zeros(1), np.zeros((1, 35))
    if heading_filter == "observer-clairvoyant" and sea is not None and sp[0] != 0.0:
        from .episode import observer_table

        obs_refs, obs_mats = observer_table(ship, sp, pre.reference, tc)
    sens_noise, sres = sensor_noise(
        sensors, n // pre.m + 2, spawn_generators(seed, 3)[2] if sensors != "ideal" else None
    )
    est_dec, est_par, est, sched = 1, np.zeros(12), np.zeros(EST_STATE_SIZE), np.zeros((1, 35))
    if heading_filter in ("notch", "observer"):  # the honest filters (heading_filter.honest_filter_step)
        est_par, est, est_dec, s, *_ = honest_filter(heading_filter, tc, controller.filter_model())
        sched = s if s is not None else sched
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
        sea is not None,
        sp,
        sig,
        gw,
        wave0,
        FILTER_CODES[heading_filter],
        wy,
        obs_refs,
        obs_mats,
        est_par,
        est,
        est_dec,
        sched,
        sensors != "ideal",
        sens_noise,
        sres,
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
    if sea is not None:
        diagnostics["wave_yaw"] = wy[: n_run + 1].copy()
    if config is None:
        config = run_config(
            controller, scenario, ship, rudder, disturbance, pre.dt, integrator, seed, heading_filter, sensors
        )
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
        hull=(ship.particulars.length_m, ship.particulars.speed_mps),
        rudder_limit_rad=float(rudder.max_angle_rad),
        sea=disturbance,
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
        heading_filter=spec.heading_filter,
        sensors=spec.sensors,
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
