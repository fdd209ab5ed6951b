"""``adpilot benchmark``: ships × manoeuvres × controllers, each cell against its time-optimal bound.

The benchmark is data (:data:`MANOEUVRES`, :data:`adpilot.plant.ship.fleet.FLEET`, each ship's
:class:`BenchShip` conditions: the ``fast`` rudder and the paper's times for the original nine, the
rudder of its class and its own time scale for the scale fleet and for hulls given as files; the
``default`` disturbance, ``dt`` = 0.05 s) run as a predefined sweep (:func:`benchmark_plan`)
on the sweep machinery: the runs go into ``OUT/runs.sqlite`` (resumable: a killed benchmark
continues where it stopped), on a process pool or Dask. Two things are computed once per case and
cached in ``OUT``:

- ``bounds.json``: the settle-in-band (±2 %) time-optimal bound (:mod:`adpilot.experiments.bound`) of every
  ship and step size, from rest;
- ``tuned/<ship>-<step>.json``: the ``pid-cell`` baseline, a PID tuned for that ship and that step
  size by :func:`adpilot.experiments.tune.tune_pid` (settling objective, overshoot ≤ 5 % on every
  seed, rudder travel ≤ 400° on the noise-free turn: the same constraints as the shipped
  ``pid-tuned``), starting from ``pid-nomoto``'s gains for that ship and step, on the worst of three
  noise seeds (1000–1002) that the benchmark's own runs (seeds 0–4) do not use.

The leaderboard (:mod:`adpilot.report.leaderboard`) is a function of the stored runs and the bounds.
Every cell, metric and baseline is defined in docs/benchmark.md.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from ..errors import ConfigError, RunAbortedError
from ..io import atomic_write_text, json_clean
from ..plant.actuator import RUDDER_PRESETS
from ..sim.spec import RunSpec
from .store import RunStore
from .sweep import SweepPlan, SweepPoint

__all__ = [
    "BAND",
    "BENCH_DT_S",
    "BENCH_RUDDER",
    "DEFAULT_CONTROLLERS",
    "MANOEUVRES",
    "QUICK_MANOEUVRES",
    "QUICK_SEEDS",
    "QUICK_SHIPS",
    "RIVER_LEG_S",
    "SEEDS",
    "TURN_S",
    "VALIDATION_MANOEUVRES",
    "BenchCell",
    "BenchShip",
    "bench_bounds",
    "bench_ship",
    "bench_spec",
    "benchmark",
    "benchmark_plan",
    "cell_pid_tables",
    "default_cells",
    "parse_ships",
]

from .cells import (  # re-exported: the cells are defined in adpilot.experiments.cells
    BAND,
    BENCH_DT_S,
    BENCH_FLEET,
    BENCH_RUDDER,
    BOUND_GRID_S,
    MANOEUVRES,
    QUICK_MANOEUVRES,
    QUICK_SEEDS,
    QUICK_SHIPS,
    RIVER_LEG_S,
    SEA_FLEET,
    SEA_SEEDS,
    SEA_STATES,
    SEEDS,
    TURN_S,
    VALIDATION_MANOEUVRES,
    BenchCell,
    BenchShip,
    _scaled_scenario,
    _turn,
    bench_ship,
    bench_spec,
    default_cells,
    parse_ships,
    sea_cells,
)

#: The controllers of the default leaderboard. ``pid-cell`` is the per-cell tuned PID.
DEFAULT_CONTROLLERS = ("pid-tuned", "pid-cell", "pid-nomoto", "mpc", "mpc-adaptive", "learned", "parallel", "adhdp")


def _progress(msg: str, quiet: bool) -> None:
    if not quiet:
        print(msg, file=sys.stderr, flush=True)


def _key(data: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(json_clean(data, True), sort_keys=True).encode()).hexdigest()[:16]


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _pool_map(fn, items: list, workers: int) -> list:
    """``map`` on a spawn process pool (serial for one worker or one item); order kept."""
    if workers <= 1 or len(items) <= 1:
        return [fn(x) for x in items]
    import multiprocessing as mp
    import os
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    from .sweep import _watch_parent

    try:
        with ProcessPoolExecutor(
            max_workers=min(workers, len(items)),
            mp_context=mp.get_context("spawn"),
            initializer=_watch_parent,
            initargs=(os.getpid(),),
        ) as ex:
            return list(ex.map(fn, items))
    except BrokenProcessPool:
        raise RunAbortedError("a worker process died; what was finished is cached: run again to resume") from None


# ---------------------------------------------------------------------------------------------
# bounds (cached)
# ---------------------------------------------------------------------------------------------

BOUNDS_FORMAT_VERSION = 1


def _bound_key(hull: BenchShip, step_deg: float) -> dict[str, Any]:
    key = {
        "v": BOUNDS_FORMAT_VERSION,
        "ship": hull.particulars.to_dict(),
        "rudder": RUDDER_PRESETS[hull.rudder].to_dict(),
        "step_deg": step_deg,
        "band": BAND,
    }
    if hull.factor != 1.0:  # the grid, tail and tolerance in the ship's time (keys of the others unchanged)
        key["time_factor"] = hull.factor
        key["tail_start_s"] = BOUND_TAIL_S * hull.factor
    if hull.nonlinear:  # recomputed when CasADi is installed (or removed)
        from .bound_nonlinear import casadi_available

        # the nonlinear bound's tail is the nonlinear hull's own (converged), not the linearisation's
        key["bound"] = "nonlinear-ipopt-own-tail" if casadi_available() else "linearised-lp"
    return key


#: The bound's starting tail and bisection tolerance [s] for the paper's ship (scaled per hull); its
#: grid is :data:`~adpilot.experiments.cells.BOUND_GRID_S`.
BOUND_TAIL_S = 60.0
BOUND_TOL_S = 0.01


def _compute_bound(item: tuple[BenchShip, float]) -> dict[str, Any]:
    from ..plant.ship import ShipModel
    from .bound import min_time_settle_in_band

    hull, step = item
    lim = RUDDER_PRESETS[hull.rudder]
    f = hull.factor
    t0 = time.monotonic()
    kw: dict[str, Any] = {}
    if f != 1.0:
        kw = {"grid_s": BOUND_GRID_S * f, "t_max": 2000.0 * f, "tol": BOUND_TOL_S * f, "tail_start_s": BOUND_TAIL_S * f}
    if hull.nonlinear:
        return _compute_nonlinear_bound(hull, step, lim, kw, t0)
    m = ShipModel(hull.particulars)
    r = min_time_settle_in_band(
        m.A, m.B, 0.0, math.radians(step), lim.max_angle_rad, lim.max_rate_radps, band=BAND, **kw
    )
    return {"settle_in_band_s": r.time_s, "tail_s": r.tail_s, "wall_s": time.monotonic() - t0}


def _compute_nonlinear_bound(hull: BenchShip, step: float, lim, kw: dict[str, Any], t0: float) -> dict[str, Any]:
    """The bound of a nonlinear hull: on the nonlinear model (CasADi/IPOPT), else its linearisation's LP.

    Which one was used, and why, is kept in the entry (``kind``, ``status``) and shown by the leaderboard.
    """
    from ..plant.ship.nonlinear import NonlinearShip
    from .bound import min_time_settle_in_band
    from .bound_nonlinear import casadi_available, min_time_settle_in_band_nonlinear

    plant = NonlinearShip(hull.particulars)
    args = (plant, 0.0, math.radians(step), lim.max_angle_rad, lim.max_rate_radps)
    if casadi_available():
        nb = min_time_settle_in_band_nonlinear(*args, band=BAND, **kw)
        if nb.ok:
            return {
                "settle_in_band_s": nb.time_s,
                "tail_s": nb.tail_s,
                "tail_converged": bool(nb.info.get("tail_converged", False)),
                "kind": "nonlinear",
                "status": nb.status,
                "linearised_s": nb.linearised_s,
                "wall_s": time.monotonic() - t0,
            }
        why = nb.status
    else:
        why = "CasADi is not installed (pip install 'adpilot[nonlinear]')"
    lin = plant.linearised
    r = min_time_settle_in_band(lin.A, lin.B, *args[1:], band=BAND, **kw)
    return {
        "settle_in_band_s": r.time_s,
        "tail_s": r.tail_s,
        "kind": "linearised",
        "status": f"the linearised model's LP bound: {why}",
        "linearised_s": r.time_s,
        "wall_s": time.monotonic() - t0,
    }


def _cached(need, lookup, compute, store, what: str, workers: int, quiet: bool, done: dict | None = None):
    """``{item: value}`` for each item of ``need``, from the cache or computed on the pool.

    ``lookup(item)`` gives the cached value (None if absent); the missing items are computed by
    ``compute`` and kept by ``store(item, result) -> value``. ``done`` holds results already computed
    for some missing items (:func:`_precompute`); ``done is False`` only returns the missing items.
    """
    got: dict = {}
    missing = []
    for item in need:
        v = lookup(item)
        if v is None:
            missing.append(item)
        else:
            got[item] = v
    if done is False:
        return missing
    done = done or {}
    todo = [x for x in missing if x not in done]
    if todo:
        _progress(f"benchmark: {what.format(n=len(todo))}", quiet)
    results = dict(zip(todo, _pool_map(compute, todo, workers), strict=True))
    for item in missing:
        got[item] = store(item, done[item] if item in done else results[item])
    return got


def _compute_job(job: tuple[str, tuple]) -> dict[str, Any]:
    kind, item = job
    return _compute_bound(item) if kind == "bound" else _tune_one(item)


def _precompute(out: Path, cells: list[BenchCell], tune: bool, workers: int, quiet: bool) -> tuple[dict, dict]:
    """The missing bounds and ``pid-cell`` tunes, computed on one pool (the longest first), not one after the other."""
    bounds = bench_bounds(out, cells, workers=workers, quiet=True, done=False)
    tunes = cell_pid_tables(out, cells, workers=workers, quiet=True, done=False) if tune else []
    jobs = [("tune", x) for x in tunes] + [("bound", x) for x in bounds]
    if not jobs:
        return {}, {}
    _progress(
        f"benchmark: computing {len(bounds)} time-optimal bound(s) (LP; IPOPT on a nonlinear hull) and tuning "
        f"pid-cell for {len(tunes)} ship × step case(s) (cached in {out})",
        quiet,
    )
    res = _pool_map(_compute_job, jobs, workers)
    done_t = {x: r for (k, x), r in zip(jobs, res, strict=True) if k == "tune"}
    done_b = {x: r for (k, x), r in zip(jobs, res, strict=True) if k == "bound"}
    return done_b, done_t


def bench_bounds(
    out: Path, cells: list[BenchCell], *, workers: int = 1, quiet: bool = False, done: dict | bool | None = None
) -> dict[str, float]:
    """The settle-in-band bound [s] of every (ship, step) the cells need, keyed ``"ship:step"``.

    Cached in ``out/bounds.json`` (one entry per case, keyed by the ship's particulars, the rudder
    and the band, so a changed definition is recomputed and a damaged file is rebuilt).
    """
    path = out / "bounds.json"
    cached = _read_json(path)
    entries = cached.get("entries", {}) if isinstance(cached, dict) and cached.get("v") == 1 else {}
    if path.exists() and not entries and not quiet:
        _progress(f"{path} is damaged or from another version; the bounds are recomputed", quiet)

    def lookup(item):
        e = entries.get(f"{item[0].name}:{item[1]:g}")
        ok = isinstance(e, dict) and e.get("key") == _key(_bound_key(*item))
        return e["settle_in_band_s"] if ok and isinstance(e.get("settle_in_band_s"), float) else None

    def store(item, res):
        entries[f"{item[0].name}:{item[1]:g}"] = {"key": _key(_bound_key(*item)), **res}
        atomic_write_text(path, json.dumps(json_clean({"v": 1, "entries": entries}, True), indent=1) + "\n")
        return res["settle_in_band_s"]

    hulls = {c.ship: c.base_hull for c in cells}
    need = [(hulls[n], s) for n, s in sorted({(c.ship, s) for c in cells for s in c.bound_steps_deg()})]
    what = f"computing {{n}} time-optimal bound(s) (LP; IPOPT on a nonlinear hull; cached in {path})"
    got = _cached(need, lookup, _compute_bound, store, what, workers, quiet, done)
    if done is False:
        return got
    return {f"{hull.name}:{step:g}": v for (hull, step), v in got.items()}


# ---------------------------------------------------------------------------------------------
# the per-cell tuned PID (cached)
# ---------------------------------------------------------------------------------------------

TUNE_FORMAT_VERSION = 3
#: How ``pid-cell`` is tuned (the constraints of the shipped ``pid-tuned``; a smaller search).
TUNE_SETTINGS = {
    "objective": "settling",
    "max_overshoot_pct": 5.0,
    "max_rudder_travel_deg": 400.0,
    "n_seeds": 3,
    "seed_offset": 1000,
    "maxiter": 15,
    "popsize": 8,
    "seed": 0,
    "start": "pid-nomoto",
}


def _tune_key(hull: BenchShip, step: float) -> dict[str, Any]:
    key = {
        "v": TUNE_FORMAT_VERSION,
        "ship": hull.particulars.to_dict(),
        "rudder": RUDDER_PRESETS[hull.rudder].to_dict(),
        "step_deg": step,
        "turn_s": TURN_S,
        "dt_s": BENCH_DT_S,
        "settings": TUNE_SETTINGS,
    }
    if hull.factor != 1.0:
        key["time_factor"] = hull.factor
    if hull.disturbance != "default":
        key["disturbance"] = hull.disturbance
    return key


def _tune_one(item: tuple[BenchShip, float]) -> dict[str, Any]:
    """Tune ``pid-cell`` for one hull and step; the table is returned in the paper ship's time.

    The search is in the paper ship's time (the start, the gain bounds, the period, dt and the
    noise as for the paper's ship) and a hull that runs in its own time runs each candidate there,
    mapped by the run's ``time_scale = "ship"`` (:mod:`adpilot.sim.shiptime`), as the benchmark's
    runs are.
    """
    from ..config import config_to_dict
    from ..control.pid import PIDConfig
    from ..control.registry import CONTROLLER_PRESETS
    from ..plant.disturbance import DISTURBANCE_PRESETS
    from ..plant.ship.nonlinear import plant_of
    from .tune import tune_pid

    hull, step = item
    f = hull.factor
    scenario = _scaled_scenario(_turn("tune", step), f)  # the manoeuvre in the hull's seconds, as the runs have it
    _, params, period = CONTROLLER_PRESETS["pid-tuned"]  # its options and period; the gains from pid-nomoto
    start_table = dict(params)
    if TUNE_SETTINGS["start"] == "pid-nomoto":  # the model-based design for this hull and step as the start
        from ..control.pid_nomoto import scheduled_pd_gains

        nomoto = bench_spec("pid-nomoto", scenario, hull)
        kp, kd = scheduled_pd_gains(math.radians(step), *nomoto.build_controller().schedule())
        start_table.update(kp=kp, kd=kd / f, ki=0.0)  # its kd [s] in the hull's time, here in the paper ship's
    start = PIDConfig(**start_table)
    t0 = time.monotonic()
    res = tune_pid(
        scenario,
        ship=plant_of(hull.particulars),
        rudder=RUDDER_PRESETS[hull.rudder],
        objective=TUNE_SETTINGS["objective"],
        max_overshoot_pct=TUNE_SETTINGS["max_overshoot_pct"],
        max_rudder_travel_deg=TUNE_SETTINGS["max_rudder_travel_deg"],
        n_seeds=TUNE_SETTINGS["n_seeds"],
        seed_offset=TUNE_SETTINGS["seed_offset"],
        maxiter=TUNE_SETTINGS["maxiter"],
        popsize=TUNE_SETTINGS["popsize"],
        seed=TUNE_SETTINGS["seed"],
        start=start,
        kp_bounds=(0.05, 50.0),
        ki_bounds=(0.0, 0.05),
        kd_bounds=(0.5, 500.0),
        control_period_s=period,
        dt=BENCH_DT_S,
        disturbance=DISTURBANCE_PRESETS[hull.disturbance],
        name="pid-cell",
        quiet=True,
        time_scale=hull.time_scale,
    )
    table = {"type": "pid", "control_period_s": period, **config_to_dict(res.config)}
    return {"controller": table, "cost_s": res.cost, "feasible": res.feasible, "wall_s": time.monotonic() - t0}


def _tune_step(cell: BenchCell) -> float:
    """The step the cell's PID is tuned for: the cell's largest step (the river: 90°; course keeping: 90°)."""
    return 90.0 if cell.keeping else max(cell.steps_deg())


def cell_pid_tables(
    out: Path, cells: list[BenchCell], *, workers: int = 1, quiet: bool = False, done: dict | bool | None = None
) -> dict[str, dict[str, Any]]:
    """The ``pid-cell`` controller table of every (ship, step), keyed ``"ship:step"`` (cached in ``out/tuned``)."""
    folder = out / "tuned"
    folder.mkdir(parents=True, exist_ok=True)

    def lookup(item):
        e = _read_json(folder / f"{item[0].name}-{item[1]:g}.json")
        ok = isinstance(e, dict) and e.get("key") == _key(_tune_key(*item))
        return e["controller"] if ok and isinstance(e.get("controller"), dict) else None

    def store(item, res):
        doc = {"key": _key(_tune_key(*item)), "ship": item[0].name, "step_deg": item[1], **res}
        name = f"{item[0].name}-{item[1]:g}.json"
        atomic_write_text(folder / name, json.dumps(json_clean(doc, True), indent=1) + "\n")
        return res["controller"]

    hulls = {c.ship: c.base_hull for c in cells}
    need = [(hulls[n], s) for n, s in sorted({(c.ship, _tune_step(c)) for c in cells})]
    what = f"tuning pid-cell for {{n}} ship × step case(s) (cached in {folder})"
    got = _cached(need, lookup, _tune_one, store, what, workers, quiet, done)
    if done is False:
        return got
    return {f"{hull.name}:{step:g}": v for (hull, step), v in got.items()}


# ---------------------------------------------------------------------------------------------
# the plan and the run
# ---------------------------------------------------------------------------------------------


def _label(spec: str) -> str:
    """A controller's name on the leaderboard.

    The name in its table (a preset's, a file's, ``callable:FN``, ``sb3:STEM``), else the file name
    without extension.
    """
    if spec == "pid-cell":
        return spec
    table = RunSpec.create(spec, rudder=BENCH_RUDDER).to_dict()["controller"]
    name = table.get("name") if isinstance(table, dict) else None
    return name if isinstance(name, str) and name else Path(spec).stem


def _adaptive_from_linearisation() -> dict[str, Any]:
    from ..control.registry import CONTROLLER_PRESETS

    family, params, period = CONTROLLER_PRESETS["mpc-adaptive"]
    return {"type": family, "control_period_s": period, **params, "model": "known"}


#: ``mpc-adaptive`` on a nonlinear hull: it starts from the hull's linearisation (``model = "known"``
#: is the linearisation there), not from the paper's hull scaled as on the linear hulls.
ADAPTIVE_FROM_LINEARISATION = _adaptive_from_linearisation()


def benchmark_plan(
    cells: list[BenchCell],
    controllers: tuple[str, ...],
    seeds: int,
    pid_tables: dict[str, dict[str, Any]],
    sea_seeds: int | None = None,
) -> SweepPlan:
    """One grid point per (controller, cell), ``seeds`` seeds each (a sea cell: ``sea_seeds``, if given)."""
    points = []
    labels = [_label(c) for c in controllers]
    if len(set(labels)) != len(labels):
        raise ConfigError("--controllers", ",".join(controllers), "two controllers have the same name")
    for ctrl, label in zip(controllers, labels, strict=True):
        for cell in cells:
            table: Any = ctrl
            if ctrl == "pid-cell":
                # the tuned PID changes course; keeping is the course-keeping mode (control/keeping.py)
                table = {**pid_tables[f"{cell.ship}:{_tune_step(cell):g}"], "keeping": {}}
            elif ctrl == "mpc-adaptive" and cell.hull.nonlinear:
                table = ADAPTIVE_FROM_LINEARISATION
            spec = cell.spec(table)
            params = {"controller": label, "ship": cell.ship, "manoeuvre": cell.manoeuvre}
            few = tuple(range(sea_seeds)) if sea_seeds is not None and cell.sea is not None else None
            points.append(SweepPoint(len(points), params, spec, seeds=few))
    return SweepPlan("benchmark", tuple(range(seeds)), tuple(points), ("controller", "ship", "manoeuvre"), BAND)


def parse_controllers(text: str | None) -> tuple[str, ...]:
    """``--controllers a,b,c`` (default :data:`DEFAULT_CONTROLLERS`); each is checked by building it."""
    if text is None:
        return DEFAULT_CONTROLLERS
    items = [t.strip() for t in text.split(",")]
    if not items or any(not t for t in items):
        raise ConfigError("--controllers", text, "must be a comma-separated list of controller names or files")
    for t in items:
        if t != "pid-cell":
            RunSpec.create(t, rudder=BENCH_RUDDER)  # a clear error here, not in a worker
    return tuple(dict.fromkeys(items))


def benchmark(
    out: str | Path,
    *,
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS,
    quick: bool = False,
    seeds: int | None = None,
    workers: int = 1,
    dask: str | None = None,
    engine: str = "compiled",
    quiet: bool = False,
    cells: list[BenchCell] | None = None,
    ships: list[BenchShip] | None = None,
    disturbance: str = "default",
    seas: tuple[str, ...] | None = None,
) -> dict[str, Any]:
    """Run the benchmark into ``out`` and write the leaderboard; return a summary (files, timings).

    ``cells`` replaces the default cells (:func:`default_cells` and :func:`sea_cells`), e.g. for a
    study of one ship; ``ships`` (:func:`parse_ships`) replaces the fleet, every manoeuvre on each
    (the sea axis on those of them in :data:`SEA_FLEET`); ``disturbance`` ``"none"`` runs the default
    fleet without the paper's noise (given ``ships`` carry their own); ``seas`` the sea axis's sea
    states (default :data:`SEA_STATES`; ``()``: no sea cells).
    """
    from ..report.leaderboard import write_leaderboard
    from .sweep import run_sweep

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    n = seeds if seeds is not None else (QUICK_SEEDS if quick else SEEDS)
    if cells is None:
        if ships is None:
            ships = [bench_ship(c, disturbance=disturbance) for c in (QUICK_SHIPS if quick else BENCH_FLEET)]
        cells = default_cells(quick, ships)
        seas = SEA_STATES if seas is None else seas
        if seas:  # the sea axis, on the hulls of SEA_FLEET among the ships (quick: QUICK_SEA's pairs)
            extra = sea_cells(quick, [s for s in ships if s.name in SEA_FLEET])
            cells += [c for c in extra if c.sea in seas]
    cells = list(cells)
    done_b, done_t = _precompute(out, cells, "pid-cell" in controllers, workers, quiet)
    bounds = bench_bounds(out, cells, workers=workers, quiet=quiet, done=done_b)
    t_bounds = time.monotonic() - t0  # bounds and tunes now share one pool: this is both
    tables = cell_pid_tables(out, cells, workers=workers, quiet=quiet, done=done_t) if "pid-cell" in controllers else {}
    t_tune = time.monotonic() - t0 - t_bounds
    sea_n = None if seeds is not None else (min(SEA_SEEDS, n) if quick else SEA_SEEDS)
    plan = benchmark_plan(cells, controllers, n, tables, sea_n if sea_n != n else None)
    s = run_sweep(plan, out, engine=engine, workers=workers, dask=dask, quiet=quiet)
    keys = {spec.key(): p for p, spec in plan.runs()}
    with RunStore(out / "runs.sqlite", create=False) as store:
        stored = [r for r in store.runs(keys) if r["run_key"] in keys]
    from .keeping_limit import cell_limits

    files = write_leaderboard(out, plan, stored, bounds, cells, limits=cell_limits(cells))
    elapsed = time.monotonic() - t0
    summary = {
        "quick": quick,
        "seeds": n,
        "sea_seeds": sea_n if sea_n is not None else n,
        "cells": len(cells),
        "controllers": list(controllers),
        "runs": s["runs"],
        "ran": s["ran"],
        "elapsed_s": elapsed,
        "bounds_s": t_bounds,
        "tune_s": t_tune,
        "runs_s": s["elapsed_s"],
        "files": ["runs.sqlite", "bounds.json", *files],
    }
    atomic_write_text(out / "summary.json", json.dumps(json_clean(summary, True), indent=2) + "\n")
    return summary
