"""Controllers in the ship's own time: every time parameter of a controller table, rescaled.

:func:`scale_controller_table` takes a *resolved* controller table (what ``config()`` returns,
every default filled in) whose times are given for the paper's ship (L/U = 20 s) and returns the
table for a hull whose ship time is ``factor`` × 20 s (:func:`adpilot.plant.ship.timescale.time_scale_factor`):
times are multiplied by the factor, rates divided by it, dimensionless numbers left alone. What is
scaled, per family (docs/model.md, "Time scales"):

========== ====================================================================================
family     multiplied by s (times)                        divided by s (rates)
========== ====================================================================================
all        ``control_period_s``
pid        ``kd`` [s]                                     ``ki`` [1/s], ``filter_coefficient`` [1/s]
mpc        ``horizon_s``; ``weight_yaw_rate`` × s² (on r²) —
           (move blocks are counted in periods; ``model = "nominal"`` becomes ``"nominal-scaled"``:
           the paper's hull at this ship's length and speed)
adhdp      warm-start kd (``warm_start_gains[1]``, ``warm_start_gains_limited[1]``); the learning-rate
           and exploration schedules' ``time_constant`` [s]   ``input_scale[1]`` (the ė scale) [rad/s]
rbf        —                                               ``k`` = (k1 [1/s²] ÷ s², k2 [1/s] ÷ s), also
                                                           ``k_limited``; ``input_scale[1]``
parallel   its ``actor`` (adhdp) and ``adaptive`` (rbf) tables as above
keeping    ``keeping.period_s`` (any family's course-keeping mode)
policy     ``control_period_s`` only (an agent's observation scales are its own)
========== ====================================================================================

The discount α of ADHDP is per control step, so it keeps its horizon in ship time unchanged; the
RBF adaptation gain φ and the utility's weights are left as given. A saved controller (``.npz``)
carries trained weights for its own period and cannot be rescaled: it is refused.
"""

from __future__ import annotations

import copy
import math
from typing import Any

from ..errors import ConfigError

__all__ = ["scale_controller_table"]


def _mul(table: dict[str, Any], key: str, f: float) -> None:
    if key in table and isinstance(table[key], (int, float)) and not isinstance(table[key], bool):
        table[key] = float(table[key]) * f


def _mul_index(table: dict[str, Any], key: str, i: int, f: float) -> None:
    if key in table and isinstance(table[key], (list, tuple)) and len(table[key]) > i:
        v = list(table[key])
        v[i] = float(v[i]) * f
        table[key] = v


def _adhdp(t: dict[str, Any], s: float) -> None:
    _mul_index(t, "warm_start_gains", 1, s)
    _mul_index(t, "warm_start_gains_limited", 1, s)
    _mul_index(t, "input_scale", 1, 1.0 / s)
    agent = t.get("agent")
    if isinstance(agent, dict):
        for key in ("critic_lr", "actor_lr", "exploration_std"):
            sched = agent.get(key)
            if isinstance(sched, dict):
                _mul(sched, "time_constant", s)


def _rbf(t: dict[str, Any], s: float) -> None:
    for key in ("k", "k_limited"):
        _mul_index(t, key, 0, 1.0 / (s * s))
        _mul_index(t, key, 1, 1.0 / s)
    _mul_index(t, "input_scale", 1, 1.0 / s)


def scale_controller_table(table: dict[str, Any], factor: float) -> dict[str, Any]:
    """The controller table with its times in a ship time of ``factor`` × 20 s (module docstring).

    Parameters
    ----------
    table : dict
        A resolved controller table (``Controller.config()``), times for the paper's ship.
    factor : float
        s = (L/U) / 20 s of the run's ship (> 0, finite).

    Returns
    -------
    dict
        A new table (``table`` is not changed).
    """
    if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
        raise ConfigError("simulation.time_scale", factor, "the time-scale factor must be finite and > 0")
    if "saved" in table:
        raise ConfigError(
            "simulation.time_scale",
            "ship",
            "a saved controller keeps the period it was trained with and cannot be rescaled (time_scale = as-given)",
        )
    t = copy.deepcopy(table)
    s = float(factor)
    _mul(t, "control_period_s", s)
    family = t.get("type")
    if family == "pid":
        _mul(t, "kd", s)
        _mul(t, "ki", 1.0 / s)
        _mul(t, "filter_coefficient", 1.0 / s)
    elif family == "mpc":
        _mul(t, "horizon_s", s)
        _mul(t, "weight_yaw_rate", s * s)
        if t.get("model") == "nominal":
            t["model"] = "nominal-scaled"
    elif family == "adhdp":
        _adhdp(t, s)
    elif family == "rbf":
        _rbf(t, s)
    elif family == "parallel":
        if isinstance(t.get("actor"), dict):
            _adhdp(t["actor"], s)
        if isinstance(t.get("adaptive"), dict):
            _rbf(t["adaptive"], s)
    if isinstance(t.get("keeping"), dict):  # the course-keeping mode's own period
        _mul(t["keeping"], "period_s", s)
    return t
