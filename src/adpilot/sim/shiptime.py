"""A run in its ship's own time: the one place a run's times are rescaled.

``[simulation] time_scale = "ship"`` (:class:`~adpilot.sim.spec.RunSpec`) and the benchmark's
per-cell PID tuner (which searches in the paper ship's time and lets :class:`RunSpec` map each
candidate onto the hull) both go through :func:`in_ship_time`. It puts the three parts of a run
given for the paper's ship (L/U = 20 s) into the time of the run's ship, with the factor
s = (L/U) / 20 s (:func:`adpilot.plant.ship.timescale.time_scale_factor`):

- the integration step: dt × s;
- the controller's table: :func:`adpilot.control.timing.scale_controller_table` (times × s, rates ÷ s);
- the eq-27 noise: :func:`adpilot.plant.ship.timescale.time_scaled_noise` (a sea state is physical
  and is left as it is).

A rescaled step or control period outside its allowed range is refused with a one-line error that
says it was derived, and from what. The scenario's set-point times are the caller's: they are in
the ship's seconds already (the benchmark scales its manoeuvres by s itself).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError

__all__ = ["ShipTimeRun", "in_ship_time"]


@dataclass(frozen=True)
class ShipTimeRun:
    """The rescaled parts of a run (see module docstring).

    Attributes
    ----------
    controller : dict
        The controller table in the ship's time.
    dt_s : float
        The integration step [s] in the ship's time.
    disturbance : WhiteNoise or SeaState
        The disturbance in the ship's time.
    factor : float
        s = (L/U) / 20 s.
    """

    controller: dict[str, Any]
    dt_s: float
    disturbance: Any
    factor: float


def _check_scaled(dt: float, ctrl: dict[str, Any], factor: float) -> None:
    """A rescaled dt or control period outside its range: say that it was derived, and from what."""
    from ..control.registry import CONTROL_PERIOD_RANGE_S
    from .plant import DT_RANGE_S

    why = f"(time_scale = 'ship' multiplied the given value by (L/U)/20 s = {factor:.4g}; give smaller or larger"
    lo, hi = DT_RANGE_S
    if not lo <= dt <= hi:
        raise ConfigError("simulation.dt_s", dt, f"must be in [{lo:g}, {hi:g}] s {why} dt_s)")
    period = ctrl.get("control_period_s")
    lo, hi = CONTROL_PERIOD_RANGE_S
    if isinstance(period, (int, float)) and not lo <= period <= hi:
        raise ConfigError("controller.control_period_s", period, f"must be in [{lo:g}, {hi:g}] s {why} periods)")


def in_ship_time(controller: dict[str, Any], dt_s: float, disturbance: Any, particulars: Any) -> ShipTimeRun:
    """The run's controller table, step and disturbance, given for the paper's ship, in the time of ``particulars``.

    Parameters
    ----------
    controller : dict
        A resolved controller table (``Controller.config()``), times for the paper's ship.
    dt_s : float
        The integration step for the paper's ship [s].
    disturbance : WhiteNoise or SeaState
        The run's disturbance (eq-27 noise given for the paper's ship, or a physical sea).
    particulars : ShipParticulars
        The run's ship (its length and speed set the factor).

    Returns
    -------
    ShipTimeRun

    Raises
    ------
    ConfigError
        A saved controller (it keeps its trained period), or a rescaled step or period out of range.
    """
    from ..control.timing import scale_controller_table
    from ..plant.ship.timescale import time_scale_factor, time_scaled_noise

    factor = time_scale_factor(particulars)
    ctrl = scale_controller_table(controller, factor)
    dt = float(dt_s) * factor
    _check_scaled(dt, ctrl, factor)
    return ShipTimeRun(ctrl, dt, time_scaled_noise(disturbance, particulars), factor)
