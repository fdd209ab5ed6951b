"""PID tuning by global optimisation (``adpilot tune``).

The gains (kp, ki, kd) are searched with SciPy's differential evolution (a fixed seed, so the
result is reproducible) in log space for kp and kd and linearly for ki, over the given bounds.
Each candidate is simulated on the scenario for ``n_seeds`` disturbance seeds; its cost is the
worst case over seeds of the chosen objective:

``itae`` / ``iae``
    Sum over legs of ITAE / IAE of the heading error;
``settling``
    Sum over legs of the ±band settling time (a leg that does not settle costs its window ×2);
``weighted``
    settling + ``w_iae``·IAE + ``w_effort``·rudder travel [deg];
``targets``
    Fit to target metrics: Σ ((m − m*)/m*)² over the given Table 2 metrics of the first leg (this is
    how ``pid-paper`` was obtained from the paper's PID column).

Constraints (every leg settles, with overshoot ≤ ``max_overshoot_pct``, on every seed; total rudder
travel ≤ ``max_rudder_travel_deg``) are enforced with a penalty that makes any violating candidate
worse than any feasible one. The rudder travel is measured on a noise-free run of the manoeuvre, so
that the budget is spent on the turn, not on answering the disturbance (with noise the shipped
``pid-tuned`` moves its rudder 385–430° even on a 10° turn). The search is deterministic given
``seed``; every option is validated before it starts.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import differential_evolution

from ..control.pid import PIDConfig
from ..errors import ConfigError, check_in_range, check_int, check_nonnegative
from ..metrics import leg_metrics
from ..plant.actuator import RudderLimits
from ..plant.disturbance import DISTURBANCE_PRESETS, WhiteNoise
from ..plant.ship.model import ShipModel
from ..sim import RunSpec, run
from ..sim.scenarios import Scenario

__all__ = ["OBJECTIVES", "TuneResult", "evaluate_pid", "pid_spec", "tune_pid"]

OBJECTIVES = ("itae", "iae", "settling", "weighted", "targets")
PENALTY = 1e6


@dataclass(frozen=True)
class TuneResult:
    """Outcome of a tuning run."""

    config: PIDConfig
    cost: float
    feasible: bool
    start_config: PIDConfig
    start_cost: float
    history: list[dict[str, float]] = field(default_factory=list)
    evaluations: int = 0
    per_seed: list[list[dict[str, Any]]] = field(default_factory=list)


def evaluate_pid(
    cfg: PIDConfig,
    scenario: Scenario,
    *,
    ship: ShipModel,
    rudder: RudderLimits,
    seeds: list[int],
    control_period_s: float,
    dt: float,
    disturbance: WhiteNoise,
    settling_band: float = 0.02,
    engine: str = "compiled",
    time_scale: str = "as-given",
) -> list[list[dict[str, Any]]]:
    """Leg metrics of ``cfg`` for each seed (each run a :class:`~adpilot.sim.RunSpec`)."""
    spec = pid_spec(
        cfg,
        scenario,
        ship=ship,
        rudder=rudder,
        control_period_s=control_period_s,
        dt=dt,
        disturbance=disturbance,
        time_scale=time_scale,
    )
    return [leg_metrics(run(spec.with_seed(s), engine), settling_band=settling_band, keeping=False) for s in seeds]


def pid_spec(
    cfg: PIDConfig,
    scenario: Scenario,
    *,
    ship: ShipModel,
    rudder: RudderLimits,
    control_period_s: float,
    dt: float,
    disturbance: WhiteNoise,
    time_scale: str = "as-given",
) -> RunSpec:
    """The run of one PID candidate (seed 0).

    With ``time_scale = "ship"`` the gains, ``control_period_s``, ``dt`` and ``disturbance`` are
    given for the paper's ship and the spec maps them onto ``ship``'s own time
    (:func:`adpilot.sim.shiptime.in_ship_time`); the scenario is in the ship's seconds either way.
    """
    from ..config import config_to_dict

    table = {"type": "pid", "control_period_s": control_period_s, **config_to_dict(cfg)}
    return RunSpec.create(
        table,
        scenario=scenario,
        ship=getattr(ship, "hull", ship.particulars),  # a nonlinear plant: its hull
        rudder=rudder,
        disturbance=disturbance,
        dt_s=dt,
        time_scale=time_scale,
    )


def _cost(
    runs: list[list[dict[str, Any]]],
    objective: str,
    scenario: Scenario,
    max_overshoot_pct: float,
    max_rudder_travel_deg: float,
    weights: dict[str, float],
    targets: dict[str, float],
    travel_deg: float = math.inf,
    aggregate: str = "worst",
) -> tuple[float, bool]:
    worst = -math.inf
    violation = 0.0
    per_seed: list[float] = []
    for legs in runs:
        if objective == "targets":
            c = 0.0
            for k, v in targets.items():
                m = legs[0][k]
                c += 1e3 if not math.isfinite(m) else ((m - v) / v) ** 2
        else:
            c = 0.0
            for leg in legs:
                window = leg["t_end_s"] - leg["t_start_s"]
                st = leg["settling_time_s"] if math.isfinite(leg["settling_time_s"]) else 2.0 * window
                if objective == "itae":
                    c += leg["itae_rad_s2"]
                elif objective == "iae":
                    c += leg["iae_rad_s"]
                elif objective == "settling":
                    c += st
                else:
                    c += (
                        st
                        + weights.get("iae", 0.0) * leg["iae_rad_s"]
                        + weights.get("effort", 0.0) * leg["rudder_travel_deg"]
                    )
        worst = max(worst, c)
        per_seed.append(c)
        for leg in legs:
            violation += max(0.0, leg["overshoot_cmd_pct"] - max_overshoot_pct)
            if objective != "targets" and not math.isfinite(leg["settling_time_s"]):
                violation += 1.0  # a leg that never settles meets no constraint
    if math.isfinite(max_rudder_travel_deg):
        violation += max(0.0, travel_deg - max_rudder_travel_deg) / max(max_rudder_travel_deg, 1.0)
    if not math.isfinite(worst):
        return PENALTY * 10, False
    if aggregate == "median":  # the constraints still hold on every seed
        worst = float(np.median(per_seed))
    elif aggregate == "mean":
        worst = float(np.mean(per_seed))
    if violation > 0:
        return PENALTY + 1e3 * violation + worst, False
    return worst, True


def tune_pid(
    scenario: Scenario,
    *,
    ship: ShipModel,
    rudder: RudderLimits,
    objective: str = "settling",
    max_overshoot_pct: float = math.inf,
    max_rudder_travel_deg: float = math.inf,
    n_seeds: int = 3,
    seed_offset: int = 0,
    aggregate: str = "worst",
    seed: int = 0,
    maxiter: int = 30,
    popsize: int = 10,
    start: PIDConfig | None = None,
    kp_bounds: tuple[float, float] = (0.05, 50.0),
    ki_bounds: tuple[float, float] = (0.0, 0.05),
    kd_bounds: tuple[float, float] = (0.5, 500.0),
    derivative_on: str = "measurement",
    filter_coefficient: float = math.inf,
    anti_windup: str = "conditional",
    control_period_s: float = 0.05,
    dt: float = 0.05,
    disturbance: WhiteNoise | None = None,
    weights: dict[str, float] | None = None,
    targets: dict[str, float] | None = None,
    settling_band: float = 0.02,
    name: str = "pid-tuned",
    quiet: bool = False,
    time_scale: str = "as-given",
) -> TuneResult:
    """Tune a PID (see module docstring). Returns the best gains, their cost and the history.

    ``time_scale = "ship"``: the search is in the paper ship's time (the gains and their bounds,
    ``start``, ``control_period_s``, ``dt`` and ``disturbance`` are given for it) and every
    candidate runs on ``ship`` in its own time, mapped there by :class:`~adpilot.sim.RunSpec`
    (:mod:`adpilot.sim.shiptime`). The result is in the paper ship's time too.
    """
    # every option is checked here, before the optimiser starts (an error inside its map would be
    # wrapped in SciPy's own RuntimeError)
    if objective not in OBJECTIVES:
        raise ConfigError("objective", objective, f"must be one of {list(OBJECTIVES)}")
    if objective == "targets" and not targets:
        raise ConfigError("targets", targets, "objective 'targets' needs target metrics")
    for nm, pair in (("kp_bounds", kp_bounds), ("ki_bounds", ki_bounds), ("kd_bounds", kd_bounds)):
        if len(pair) != 2 or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in pair):
            raise ConfigError(nm, list(pair), "must be two numbers LOW,HIGH")
    for nm, (lo, hi) in (("kp_bounds", kp_bounds), ("kd_bounds", kd_bounds)):
        if not (0 < lo < hi and math.isfinite(hi)):
            raise ConfigError(nm, [lo, hi], "must satisfy 0 < LOW < HIGH < inf")
    if not (0 <= ki_bounds[0] <= ki_bounds[1] and math.isfinite(ki_bounds[1])):
        raise ConfigError("ki_bounds", list(ki_bounds), "must satisfy 0 <= LOW <= HIGH < inf")
    if not (max_overshoot_pct >= 0):
        raise ConfigError("max_overshoot_pct", max_overshoot_pct, "must be >= 0 (inf for no limit)")
    if not (max_rudder_travel_deg > 0):
        raise ConfigError("max_rudder_travel_deg", max_rudder_travel_deg, "must be > 0 (inf for no limit)")
    check_int("n_seeds", n_seeds, 1, 100)
    check_in_range("settling_band", settling_band, 0.0, 1.0, lo_open=True, hi_open=True)
    weights = dict(weights) if weights else {"iae": 1.0, "effort": 0.0}
    for k, v in weights.items():
        check_nonnegative(f"weights.{k}", v)
    from ..sim.spec import TIME_SCALES

    if time_scale not in TIME_SCALES:
        raise ConfigError("time_scale", time_scale, f"must be one of {list(TIME_SCALES)}")
    disturbance = disturbance if disturbance is not None else DISTURBANCE_PRESETS["default"]
    targets = targets or {}
    check_int("seed_offset", seed_offset, 0, 2**62)
    if aggregate not in ("worst", "median", "mean"):
        raise ConfigError("aggregate", aggregate, "must be 'worst' (over the seeds), 'median' or 'mean'")
    seeds = list(range(seed_offset, seed_offset + n_seeds))
    base = dict(derivative_on=derivative_on, filter_coefficient=filter_coefficient, anti_windup=anti_windup, name=name)

    def make(v: np.ndarray) -> PIDConfig:
        return PIDConfig(kp=float(10 ** v[0]), ki=float(v[1]), kd=float(10 ** v[2]), **base)

    # what every candidate's run shares; the spec of one candidate checks the run (its step count, the
    # step and period in the ship's time) before the search starts
    run_kw = dict(ship=ship, rudder=rudder, control_period_s=control_period_s, dt=dt, time_scale=time_scale)
    lowest = make(np.array([math.log10(kp_bounds[0]), ki_bounds[0], math.log10(kd_bounds[0])]))  # validates them
    pid_spec(lowest, scenario, disturbance=disturbance, **run_kw)
    quiet_run = DISTURBANCE_PRESETS["none"]

    def cost_of(cfg: PIDConfig) -> tuple[float, bool, list]:
        runs = evaluate_pid(cfg, scenario, seeds=seeds, disturbance=disturbance, settling_band=settling_band, **run_kw)
        # the travel budget is measured on what the controller does to the manoeuvre: a noise-free run
        travel = math.inf
        if math.isfinite(max_rudder_travel_deg):
            clean = evaluate_pid(
                cfg, scenario, seeds=[0], disturbance=quiet_run, settling_band=settling_band, **run_kw
            )[0]
            travel = sum(leg["rudder_travel_deg"] for leg in clean)
        c, ok = _cost(
            runs, objective, scenario, max_overshoot_pct, max_rudder_travel_deg, weights, targets, travel, aggregate
        )
        return c, ok, runs

    n_eval = 0

    def f(v: np.ndarray) -> float:
        nonlocal n_eval
        n_eval += 1
        return cost_of(make(v))[0]

    history: list[dict[str, float]] = []

    def cb(intermediate_result) -> None:
        x = intermediate_result.x
        history.append(
            {
                "generation": len(history) + 1,
                "cost": float(intermediate_result.fun),
                "kp": float(10 ** x[0]),
                "ki": float(x[1]),
                "kd": float(10 ** x[2]),
                "evaluations": n_eval,
            }
        )
        if not quiet:
            h = history[-1]
            print(
                f"[generation {h['generation']:3d}/{maxiter}] best cost {h['cost']:.4g} "
                f"(kp {h['kp']:.4g}, ki {h['ki']:.4g}, kd {h['kd']:.4g}), {n_eval} evaluations",
                file=sys.stderr,
                flush=True,
            )

    bounds = [
        (math.log10(kp_bounds[0]), math.log10(kp_bounds[1])),
        ki_bounds,
        (math.log10(kd_bounds[0]), math.log10(kd_bounds[1])),
    ]
    x0 = None
    if start is not None:
        x0 = np.array(
            [
                math.log10(min(max(start.kp, kp_bounds[0]), kp_bounds[1])),
                min(max(start.ki, ki_bounds[0]), ki_bounds[1]),
                math.log10(min(max(start.kd, kd_bounds[0]), kd_bounds[1])),
            ]
        )
    res = differential_evolution(
        f,
        bounds,
        seed=seed,
        maxiter=maxiter,
        popsize=popsize,
        tol=1e-6,
        polish=False,
        init="sobol",
        x0=x0,
        callback=cb,
        updating="deferred",
    )
    best = make(res.x)
    c, ok, runs = cost_of(best)
    start_cfg = start if start is not None else best
    start_cost = cost_of(start_cfg)[0] if start is not None else c
    return TuneResult(best, c, ok, start_cfg, start_cost, history, n_eval, runs)
