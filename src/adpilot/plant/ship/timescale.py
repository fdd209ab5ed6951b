r"""A ship's own time scales, and the sampling rule every run must meet.

Two numbers tell how fast a hull answers the helm:

- the **ship time** L/U [s]: the time the ship takes to sail its own length. The prime system of
  eqs 24–26 measures time in it (t' = tU/L): two hulls of the same shape, whatever their size and
  speed, have the same nondimensional model, so the same manoeuvre takes the same number of ship
  times (Froude similarity of the linear model). The paper's ship has L/U = 180 m / 9 m/s = 20 s
  (:data:`REFERENCE_SHIP_TIME_S`); a 6 m USV at 2.5 m/s has 2.4 s, a 320 m tanker at 8 m/s 40 s.
- the **fastest mode** τ_f [s]: 1 / max |Re λ| over the sway–yaw eigenvalues λ of A (stable or
  not). It is what a sampled controller and an integrator must resolve.

**Time-scaled runs** (``[simulation] time_scale = "ship"``, :func:`time_scale_factor`): every
time of the run that is given for the paper's ship (the integration step, the control period, an
MPC horizon, a PID's derivative and integral gains, a filter, the scales of the error rate) is
multiplied by the factor s = (L/U) / 20 s, and every rate divided by it, so a controller set up
for the paper ship acts on another hull in that hull's own time (:mod:`adpilot.control.timing`).
On a geometrically similar hull this maps the run exactly onto the paper ship's run in ship time
(tested).

**The sampling rule** (:func:`check_sampling`): a run is refused when its integration step is
longer than τ_f/10 or its control period longer than τ_f/2. The first keeps RK4 accurate and the
rate-limited rudder resolved (RK4 is unstable beyond |λ|·dt ≈ 2.8, and 10 steps per time constant
keep its error below 1e-4); the second is the usual rule of thumb for sampled control (Åström &
Wittenmark, *Computer-Controlled Systems*, §7: 2–10 samples per closed-loop time constant; a
sampled controller cannot hold an unstable pole it samples less than twice per time constant).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import ConfigError
from .model import Nomoto, ShipModel

__all__ = [
    "MAX_CONTROL_PERIOD_PER_FASTEST_MODE",
    "MAX_DT_PER_FASTEST_MODE",
    "REFERENCE_SHIP_TIME_S",
    "ShipTimeScales",
    "check_sampling",
    "time_scale_factor",
    "time_scaled_noise",
    "time_scales",
]

#: L/U of the paper's ship (Table 1: 180 m at 9 m/s) [s]: the time unit the presets are given in.
REFERENCE_SHIP_TIME_S = 20.0
#: The integration step may be at most this fraction of the fastest mode's time constant.
MAX_DT_PER_FASTEST_MODE = 0.1
#: The control period may be at most this fraction of the fastest mode's time constant.
MAX_CONTROL_PERIOD_PER_FASTEST_MODE = 0.5


@dataclass(frozen=True)
class ShipTimeScales:
    """The time scales of one hull (see module docstring).

    Attributes
    ----------
    ship_time_s : float
        L/U [s].
    factor : float
        (L/U) / :data:`REFERENCE_SHIP_TIME_S`: what a paper-ship time is multiplied by.
    fastest_mode_s : float
        1 / max |Re λ| of the sway–yaw subsystem [s].
    slowest_mode_s : float
        1 / min |Re λ| of the sway–yaw subsystem [s] (the dominant, Nomoto T1, mode).
    unstable_pole_time_s : float
        1 / λ of the unstable pole [s] (a hull that is directionally unstable); ``inf`` if stable.
    nomoto : Nomoto
        The Nomoto parameters of r/δ.
    """

    ship_time_s: float
    factor: float
    fastest_mode_s: float
    slowest_mode_s: float
    unstable_pole_time_s: float
    nomoto: Nomoto

    @property
    def max_dt_s(self) -> float:
        """The longest integration step the sampling rule allows [s]."""
        return MAX_DT_PER_FASTEST_MODE * self.fastest_mode_s

    @property
    def max_control_period_s(self) -> float:
        """The longest control period the sampling rule allows [s]."""
        return MAX_CONTROL_PERIOD_PER_FASTEST_MODE * self.fastest_mode_s

    def to_dict(self) -> dict[str, float]:
        """JSON-ready (``adpilot ship --json``)."""
        return {
            "ship_time_s": self.ship_time_s,
            "factor": self.factor,
            "fastest_mode_s": self.fastest_mode_s,
            "slowest_mode_s": self.slowest_mode_s,
            "unstable_pole_time_s": self.unstable_pole_time_s,
            "max_dt_s": self.max_dt_s,
            "max_control_period_s": self.max_control_period_s,
        }


def time_scale_factor(ship) -> float:
    """S = (L/U) / :data:`REFERENCE_SHIP_TIME_S` (1 for the paper's ship) of a ShipModel or its particulars."""
    p = getattr(ship, "particulars", ship)
    return (p.length_m / p.speed_mps) / REFERENCE_SHIP_TIME_S


def time_scaled_noise(noise, particulars):
    """The eq-27 noise ``noise`` (given for the paper's ship) in the time of the hull ``particulars``.

    :meth:`adpilot.plant.disturbance.WhiteNoise.time_scaled` with this hull's factor and speed ratio:
    what ``time_scale = "ship"`` does to a run's disturbance.
    """
    from .particulars import PAPER_SHIP

    return noise.time_scaled(time_scale_factor(particulars), particulars.speed_mps / PAPER_SHIP.speed_mps)


def time_scales(model: ShipModel) -> ShipTimeScales:
    """The time scales of ``model`` (see module docstring)."""
    p = model.particulars
    ev = np.linalg.eigvals(np.asarray(model.A, dtype=float)[:2, :2])
    re = np.abs(ev.real)
    re = re[re > 0.0]
    fastest = 1.0 / float(np.max(re)) if re.size else math.inf
    slowest = 1.0 / float(np.min(re)) if re.size else math.inf
    unstable = [float(x.real) for x in ev if x.real > 0.0]
    return ShipTimeScales(
        ship_time_s=p.length_m / p.speed_mps,
        factor=time_scale_factor(p),
        fastest_mode_s=fastest,
        slowest_mode_s=slowest,
        unstable_pole_time_s=1.0 / max(unstable) if unstable else math.inf,
        nomoto=model.nomoto,
    )


def check_sampling(model: ShipModel, dt_s: float, control_period_s: float | None = None) -> None:
    """Refuse a step or control period too coarse for the ship's fastest mode (one-line error).

    Raises
    ------
    ConfigError
        Naming ``simulation.dt_s`` or ``controller.control_period_s``, the value, the ship's fastest
        mode and what would work (a shorter value, or ``time_scale = "ship"``).
    """
    ts = time_scales(model)
    if not math.isfinite(ts.fastest_mode_s):
        return
    hint = f"(the ship's fastest mode has a time constant of {ts.fastest_mode_s:.4g} s; L/U = {ts.ship_time_s:.4g} s"
    if dt_s > ts.max_dt_s * (1 + 1e-9):
        raise ConfigError(
            "simulation.dt_s",
            dt_s,
            f"too coarse for this ship: use dt_s <= {ts.max_dt_s:.4g} s {hint}; or time_scale = 'ship')",
        )
    if control_period_s is not None and control_period_s > ts.max_control_period_s * (1 + 1e-9):
        raise ConfigError(
            "controller.control_period_s",
            control_period_s,
            f"too coarse for this ship: use control_period_s <= {ts.max_control_period_s:.4g} s {hint}; "
            "or time_scale = 'ship')",
        )
