r"""``pid-nomoto``: a PD autopilot designed at run time from the ship's own Nomoto model.

What an autopilot does with known particulars: the gains are not tuned, they are computed from the
first-order Nomoto model T ṙ + r = K δ of the run's ship (K, T = T1 + T2 − T3 from
:attr:`adpilot.plant.ship.ShipModel.nomoto`) by **pole placement** of the heading loop (Fossen,
*Handbook of Marine Craft Hydrodynamics and Motion Control*, Wiley 2011, §12.2.1 "PID control of
the Nomoto model"; Fossen 2021, 2nd ed., §15.2). With the turning effort u (the rudder is
``rudder_sign · u``) and K_u = K · rudder_sign, the PD loop T s² + (1 + K_u K_d) s + K_u K_p is placed
at s² + 2ζω_n s + ω_n²:

.. math::

    K_p = \frac{T\,\omega_n^2}{K_u},\qquad K_d = \frac{2\zeta\omega_n T - 1}{K_u}

and no integral action (Fossen adds K_i = ω_n K_p/10; calm water has no steady yaw moment to
integrate out, and with it the windup under a saturated rudder doubled the settling of small turns
on the fleet: a PD law). The formulas hold with T < 0 too (a directionally unstable hull): the gains
stay positive and the loop is placed all the same.

**Natural frequency, scheduled on the course change.** A linear design is only linear while the
rudder is: a course change of Δ saturates a rate-limited ±δ_max rudder whenever K_p Δ > δ_max, and
the loop then flies a saturated turn that the PD brakes when e < (K_d/K_p)·r. That switching time
K_d/K_p ≈ 2ζ/ω_n is what decides overshoot and settling: it must cover the time to reverse the
rudder, t_rev = 2δ_max/δ̇_max, and the hull's fast lag T₂, and it grows with the turn rate reached,
i.e. with the size of the course change (a braking distance grows faster than the rate). So at
each new set-point the autopilot places the poles at

.. math::

    \omega_n = \frac{2\zeta}{\tau},\qquad \tau = c_\tau\,(t_{rev} + |T_2|)\,(\Delta/10°)^{p},

clamped to ω_n ≥ c_u/|T_u| on a directionally unstable hull (T_u its unstable pole's time
constant) and ω_n ≤ c_h/τ_f (τ_f the fastest mode: the loop must stay slower than the sampling rule
allows). c_τ = 0.5, p = 1/3, ζ = 0.9 were chosen once from the time-optimal braking of the paper's
hull and its variants (docs/controllers.md) and are the same for every hull: nothing is tuned per
ship or per cell. ``bandwidth_radps`` > 0 fixes ω_n instead (the plain textbook design).

**Gain scheduling with speed**: K ∝ U/L and T, T₂ ∝ L/U at a given hull shape (the prime system),
so :func:`scheduled_pd_gains` evaluated with the model at the present speed gives the scheduled
gains; the controller is built at the run's speed.

The PID itself is :class:`~adpilot.control.pid.PIDController` (D on the measured yaw rate,
conditional anti-windup), so both engines run it as a PID; the schedule is the pure function
:func:`scheduled_pd_gains`, which the compiled kernel compiles unchanged.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ..errors import ConfigError, check_finite_positive, check_in_range, check_nonnegative
from .base import ControlContext, Observation
from .pid import PIDConfig, PIDController

__all__ = ["NomotoPIDConfig", "NomotoPIDController", "nomoto_pid_gains", "scheduled_pd_gains"]

#: 10° [rad]: the course change the switching time τ₀ is given for.
_TEN_DEG = 0.17453292519943295


@dataclass(frozen=True)
class NomotoPIDConfig:
    """Design options of ``pid-nomoto`` (see module docstring).

    Parameters
    ----------
    zeta : float
        Relative damping ζ of the placed poles (default 0.9).
    bandwidth_radps : float
        A fixed ω_n [rad/s]; 0 (default) schedules it on the course change.
    switching_factor : float
        c_τ of the schedule.
    switching_exponent : float
        p of the schedule.
    hull_factor : float
        c_h: ω_n ≤ c_h / τ_f.
    unstable_factor : float
        c_u: ω_n ≥ c_u / |T_u| on a directionally unstable hull.
    name : str
    """

    zeta: float = 0.9
    bandwidth_radps: float = 0.0
    switching_factor: float = 0.5
    switching_exponent: float = 0.25
    hull_factor: float = 3.0
    unstable_factor: float = 2.0
    name: str = "pid-nomoto"

    def __post_init__(self) -> None:
        check_in_range("controller.zeta", self.zeta, 0.1, 3.0)
        check_nonnegative("controller.bandwidth_radps", self.bandwidth_radps)
        if math.isinf(self.bandwidth_radps):
            raise ConfigError("controller.bandwidth_radps", self.bandwidth_radps, "must be finite (0 for the schedule)")
        for f in ("switching_factor", "hull_factor", "unstable_factor"):
            check_finite_positive(f"controller.{f}", getattr(self, f))
        check_in_range("controller.switching_exponent", self.switching_exponent, 0.0, 2.0)


def nomoto_pid_gains(K: float, T: float, rudder_sign: float, omega_n: float, zeta: float) -> tuple[float, float]:
    """(kp, kd) of the pole-placement design for T ṙ + r = K δ (module docstring).

    Parameters
    ----------
    K : float
        Nomoto gain [1/s] (signed, paper convention).
    T : float
        Nomoto time constant [s] (negative for an unstable hull).
    rudder_sign : float
        ±1: the rudder that turns to positive heading.
    omega_n : float
        Natural frequency ω_n [rad/s] of the placed poles.
    zeta : float
        Relative damping ζ.
    """
    # the schedule with ω_n pinned to omega_n: one implementation of the formulas
    return scheduled_pd_gains(_TEN_DEG, K * rudder_sign, T, 1.0, zeta, 0.0, omega_n, omega_n)


def scheduled_pd_gains(
    step: float,
    Ku: float,
    T: float,
    tau0: float,
    zeta: float,
    exponent: float,
    wn_min: float,
    wn_max: float,
) -> tuple[float, float]:
    """(kp, kd) for a course change of ``step`` [rad] (module docstring; pure, compiled by the kernel).

    ``tau0`` = c_τ (t_rev + |T₂|) [s] is the switching time of a 10° change; ``Ku`` = K · rudder_sign.
    """
    s = step if step > 1e-3 else 1e-3
    tau = tau0 * (s / _TEN_DEG) ** exponent
    wn = 2.0 * zeta / tau
    if wn < wn_min:
        wn = wn_min
    if wn > wn_max:
        wn = wn_max
    kp = T * wn * wn / Ku
    kd = (2.0 * zeta * wn * T - 1.0) / Ku
    if kd < 0.0:
        kd = 0.0
    return kp, kd


class NomotoPIDController(PIDController):
    """A :class:`~adpilot.control.pid.PIDController` whose gains come from the ship (module docstring)."""

    def __init__(self, design: NomotoPIDConfig, context: ControlContext, model) -> None:
        from ..plant.ship.timescale import time_scales

        self.design = design
        n = model.nomoto
        ts = time_scales(model)
        Ku = n.K * context.rudder_sign
        if not (math.isfinite(Ku) and math.isfinite(n.T)) or Ku == 0.0 or n.T == 0.0 or Ku / n.T <= 0.0:
            raise ConfigError(
                "ship",
                f"K = {n.K:.4g} 1/s, T = {n.T:.4g} s",
                "the first-order Nomoto model has no usable rudder effect (K/T must have the rudder's sign)",
            )
        t_rev = 0.0
        if math.isfinite(context.max_rudder_rad) and math.isfinite(context.max_rudder_rate_radps):
            t_rev = 2.0 * context.max_rudder_rad / context.max_rudder_rate_radps
        wn_min = design.unstable_factor / ts.unstable_pole_time_s if math.isfinite(ts.unstable_pole_time_s) else 0.0
        wn_max = design.hull_factor / ts.fastest_mode_s if math.isfinite(ts.fastest_mode_s) else math.inf
        if design.bandwidth_radps > 0.0:
            wn_min = wn_max = design.bandwidth_radps
        self._model = (float(n.K), float(n.T))
        self._sched = (Ku, n.T, design.switching_factor * (t_rev + abs(n.T2)), design.zeta)
        self._sched += (design.switching_exponent, wn_min, max(wn_max, wn_min))
        kp, kd = scheduled_pd_gains(_TEN_DEG, *self._sched)
        cfg = PIDConfig(
            kp=kp,
            ki=0.0,
            kd=kd,
            derivative_on="measurement",
            filter_coefficient=math.inf,
            anti_windup="conditional",
            name=design.name,
        )
        super().__init__(cfg, context)

    def filter_model(self) -> tuple[float, float]:
        """The first-order Nomoto model its gains are designed from (K [1/s], T [s])."""
        return self._model

    def schedule(self) -> tuple[float, ...] | None:  # noqa: D102 - see PIDController
        return self._sched

    def act(self, obs: Observation) -> float:  # noqa: D102
        if obs.reference != self._leg_ref:  # a new leg (or the first): gains for its course change
            self._kp, self._kd = scheduled_pd_gains(abs(obs.error), *self._sched)
            self._leg_ref = obs.reference
        return super().act(obs)

    def config(self) -> dict:  # noqa: D102 - the design, not the gains: they are recomputed for the run's ship
        d = asdict(self.design)
        d["type"] = "pid-nomoto"
        d["control_period_s"] = self.context.control_period_s
        return d
