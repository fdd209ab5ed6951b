"""PID heading controller.

u = kp·e + ki·∫e dt + D, where D is either

- ``"error"``: D on the error through a first-order filter, D(s) = kd·N s/(s + N) (the
  Simulink PID block's form, filter coefficient N), so a set-point step gives a derivative
  kick; or
- ``"measurement"``: D = kd·ė with ė = ṙin − r taken from the measured yaw rate (no kick),
  optionally filtered with the same first-order filter.

The rudder command is ``rudder_sign · u`` (paper sign convention: rudder_sign = −1, so the
PID output is negated). Anti-windup: conditional integration (the integrator is frozen while
the command is saturated at ``max_rudder_rad`` and the error would drive it further), or none.

The per-step math is :func:`pid_step`, a pure function on floats.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ..errors import ConfigError, check_finite_positive, check_nonnegative
from .base import ControlContext, Controller, Observation

__all__ = ["PIDConfig", "PIDController", "pid_step"]

_D_MODES = ("error", "measurement")
_AW_MODES = ("conditional", "none")


@dataclass(frozen=True)
class PIDConfig:
    """PID gains and options (rad of rudder per rad of error; SI).

    Parameters
    ----------
    kp : float
        Proportional gain [rad/rad].
    ki : float
        Integral gain [rad/(rad s)].
    kd : float
        Derivative gain [rad s/rad].
    derivative_on : {"error", "measurement"}
        Where the D term acts (see module docstring).
    filter_coefficient : float
        N [1/s] of the derivative filter; ``inf`` for an unfiltered derivative (measurement only).
    anti_windup : {"conditional", "none"}
        Integrator protection under rudder saturation.
    name : str
        Preset name.
    """

    kp: float = 1.0
    ki: float = 0.0
    kd: float = 0.0
    derivative_on: str = "measurement"
    filter_coefficient: float = 100.0
    anti_windup: str = "conditional"
    name: str = "pid"

    def __post_init__(self) -> None:
        for f in ("kp", "ki", "kd"):
            check_nonnegative(f"controller.{f}", getattr(self, f))
        if self.derivative_on not in _D_MODES:
            raise ConfigError("controller.derivative_on", self.derivative_on, f"must be one of {list(_D_MODES)}")
        if self.anti_windup not in _AW_MODES:
            raise ConfigError("controller.anti_windup", self.anti_windup, f"must be one of {list(_AW_MODES)}")
        n = self.filter_coefficient
        if not (isinstance(n, (int, float)) and not isinstance(n, bool) and n > 0):
            raise ConfigError("controller.filter_coefficient", n, "must be > 0 (inf for no filter)")
        if math.isinf(n) and self.derivative_on == "error":
            raise ConfigError("controller.filter_coefficient", n, "must be finite when derivative_on = 'error'")
        if not math.isinf(n):
            check_finite_positive("controller.filter_coefficient", n)


def pid_step(
    e: float,
    e_dot: float,
    integral: float,
    filt: float,
    kp: float,
    ki: float,
    kd: float,
    n_filter: float,
    dt: float,
    derivative_on_error: bool,
    u_max: float,
    conditional_aw: bool,
) -> tuple[float, float, float]:
    """One PID step. Returns ``(u, integral, filt)``: the turning effort [rad] and new states.

    ``integral`` holds ki·∫e; ``filt`` is the derivative filter state: with D on error it is
    the low-passed error x_f, and D is the mean over the period of the continuous output
    kd·N·(e − x_f(t)), i.e. kd·(e − x_f)(1 − e^{−N dt})/dt (→ kd·N·(e − x_f) as dt → 0); with
    D on measurement the filtered ė. The filter is discretised exactly (ZOH on its input):
    x_f ← x_f + (1 − e^{−N dt})(in − x_f).
    """
    if derivative_on_error:
        g = 1.0 - math.exp(-n_filter * dt)
        # mean of the continuous filter output kd·N·(e − x_f(t)) over the period (e held):
        # keeps the derivative kick's area kd·Δe exact for any dt
        d = kd * (e - filt) * g / dt
        filt_new = filt + g * (e - filt)
    else:
        if math.isinf(n_filter):
            filt_new = e_dot
        else:
            filt_new = filt + (1.0 - math.exp(-n_filter * dt)) * (e_dot - filt)
        d = kd * filt_new
    integral_new = integral + ki * e * dt
    u = kp * e + integral_new + d
    if conditional_aw and abs(u) > u_max and u * e > 0.0:
        integral_new = integral
        u = kp * e + integral_new + d
    return u, integral_new, filt_new


class PIDController(Controller):
    """PID heading controller (see module docstring)."""

    family = "pid"

    def __init__(self, config: PIDConfig, context: ControlContext) -> None:
        super().__init__(context)
        self.cfg = config
        self.name = config.name
        self.reset()

    def reset(self, rng=None) -> None:  # noqa: D102 - documented in base
        self.begin_episode()

    def begin_episode(self, rng=None) -> None:  # noqa: D102
        self._integral = 0.0
        self._filt = 0.0
        self._leg_ref = math.nan  # the set-point the gains were last scheduled for (subclasses)

    def gains(self) -> tuple[float, float]:
        """The (kp, kd) in force (a subclass may schedule them)."""
        return getattr(self, "_kp", self.cfg.kp), getattr(self, "_kd", self.cfg.kd)

    def set_gains(self, kp: float, kd: float) -> None:
        """Put (kp, kd) in force (what the compiled engine leaves a scheduled PID with)."""
        self._kp, self._kd = kp, kd

    def schedule(self) -> tuple[float, ...] | None:
        """The gain schedule's parameters for the compiled engine (None: fixed gains)."""
        return None

    def act(self, obs: Observation) -> float:  # noqa: D102
        c = self.cfg
        kp, kd = self.gains()
        u, self._integral, self._filt = pid_step(
            obs.error,
            obs.error_rate,
            self._integral,
            self._filt,
            kp,
            c.ki,
            kd,
            c.filter_coefficient,
            self.context.control_period_s,
            c.derivative_on == "error",
            self.context.max_rudder_rad,
            c.anti_windup == "conditional",
        )
        return self.context.rudder_sign * u

    def config(self) -> dict:  # noqa: D102
        d = asdict(self.cfg)
        d["type"] = "pid"
        d["control_period_s"] = self.context.control_period_s
        return d
