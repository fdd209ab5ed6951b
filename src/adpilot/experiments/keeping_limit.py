"""The course-keeping limit of a hull in a sea: J*, its frontier over λ, and its checks.

:func:`keeping_limit` is J* (:mod:`adpilot.control.lqg`) for one hull × sea × instruments, sampled
at ``period_s`` (the benchmark uses its integration step, the finest any controller acts at, so
that J* bounds every controller of a cell); :func:`frontier` the optimum's heading variance against
its rudder and rudder-rate variances as λ goes from 0.01 to 1; :func:`check_by_simulation` runs the
``lqg`` controller itself (unlimited rudder) over many seeds and compares its mean J with its own
prediction. A nonlinear hull's limit is that of its linearisation, marked ``linearised``: a
nonlinear hull can do worse than it predicts, so there it is no bound.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..control.lqg import DEFAULT_LAMBDA, keeping_model, lqg_design, spectral, stationary
from ..errors import ConfigError

__all__ = ["FRONTIER_LAMBDAS", "cell_limits", "check_by_simulation", "frontier", "keeping_limit"]

#: The λ of the frontier (log-spaced, 0.01 to 1).
FRONTIER_LAMBDAS = tuple(float(x) for x in np.round(np.geomspace(0.01, 1.0, 9), 6))


def keeping_limit(
    plant: Any,
    sea: Any,
    *,
    lam: float = DEFAULT_LAMBDA,
    sensors: str = "marine",
    period_s: float = 0.05,
    course_rad: float = 0.0,
    check: bool = False,
) -> dict[str, Any]:
    """J* [rad²] and the optimum's variances for ``plant`` keeping ``course_rad`` in ``sea``.

    ``check``: also the same numbers by :func:`~adpilot.control.lqg.spectral` (an independent
    computation, ``J_spectral``).
    """
    if isinstance(lam, bool) or not isinstance(lam, (int, float)) or not (math.isfinite(lam) and lam > 0.0):
        raise ConfigError("--lambda", lam, "must be a finite number > 0 (the steering criterion's weight)")
    model = keeping_model(plant, sea, course_rad, sensors)
    d = lqg_design(model, float(lam), float(period_s))
    out: dict[str, Any] = {
        **stationary(d),
        "lambda": float(lam),
        "period_s": float(period_s),
        "sensors": sensors,
        "linearised": bool(model.linearised),
        "gust_fit_error_log10": float(model.info["gust_fit"][3]),
    }
    if check:
        out["J_spectral"] = spectral(d)["J"]
    return out


def frontier(plant: Any, sea: Any, *, sensors: str = "marine", period_s: float = 0.05) -> list[dict[str, Any]]:
    """The optimum for each λ of :data:`FRONTIER_LAMBDAS` (variances in deg², deg²/s²; J in deg²)."""
    rows = []
    for lam in FRONTIER_LAMBDAS:
        k = keeping_limit(plant, sea, lam=lam, sensors=sensors, period_s=period_s)
        deg2 = math.degrees(1.0) ** 2
        rows.append(
            {
                "lambda": lam,
                "J_deg2": k["J"] * deg2,
                "heading_rms_deg": math.sqrt(k["heading_var"]) * math.degrees(1.0),
                "rudder_rms_deg": math.sqrt(k["rudder_var"] + k["rudder_mean"] ** 2) * math.degrees(1.0),
                "rudder_rate_rms_degps": math.sqrt(k["rudder_rate_var"]) * math.degrees(1.0),
                "linearised": k["linearised"],
            }
        )
    return rows


def check_by_simulation(spec_of_seed, seeds: int = 20) -> dict[str, float]:
    """The ``lqg`` controller's mean J over ``seeds`` runs against its own prediction for such a run.

    ``spec_of_seed(seed)`` gives the run (an ``lqg`` controller, course keeping, unlimited rudder).
    The prediction is :func:`~adpilot.control.lqg.expected_window_cost` over the run's steering
    window (from :data:`~adpilot.metrics.STEERING_WARMUP_S` to its end); ``stationary`` is the
    controller's stationary J beside it. Returns the prediction, the mean, the ratio and the spread
    of the seeds' ratios.
    """
    from ..control.lqg import expected_window_cost
    from ..metrics import STEERING_WARMUP_S, leg_metrics
    from ..sim import run

    spec = spec_of_seed(0)
    ctrl = spec.build_controller()
    tc = ctrl.context.control_period_s
    n = round(spec.scenario.duration_s / tc) + 1
    pred = expected_window_cost(ctrl.design, n, math.ceil(STEERING_WARMUP_S / tc - 1e-9))
    stat = stationary(ctrl.design)["J"]
    js = []
    for seed in range(seeds):
        r = run(spec_of_seed(seed))
        js.append(leg_metrics(r)[0]["steering_cost"])
    js_arr = np.array(js)
    return {
        "predicted": pred,
        "stationary": stat,
        "mean": float(js_arr.mean()),
        "ratio": float(js_arr.mean() / pred),
        "ratio_standard_error": float(js_arr.std(ddof=1) / math.sqrt(seeds) / pred) if seeds > 1 else math.nan,
        "min_ratio": float(js_arr.min() / pred),
        "max_ratio": float(js_arr.max() / pred),
        "seeds": seeds,
    }


def cell_limits(cells) -> dict[str, dict[str, Any]]:
    """J* of every course-keeping cell of a benchmark (its hull, sea, instruments and step), by cell name."""
    out = {}
    for c in cells:
        if not getattr(c, "keeping", False):
            continue
        spec = c.spec("pid-tuned")
        out[c.name] = keeping_limit(spec.plant(), spec.disturbance, sensors=spec.sensors, period_s=spec.dt_s)
    return out
