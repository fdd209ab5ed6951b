"""Heading controllers: the protocol, PID, and (later) learning controllers."""

from .base import ControlContext, Controller, Observation, utility_eq28, wrap_angle
from .pid import PIDConfig, PIDController, pid_step
from .registry import CONTROLLER_PRESETS, make_controller

__all__ = [
    "CONTROLLER_PRESETS",
    "ControlContext",
    "Controller",
    "Observation",
    "PIDConfig",
    "PIDController",
    "make_controller",
    "pid_step",
    "utility_eq28",
    "wrap_angle",
]

from . import saved as _saved  # noqa: F401  (registers the .npz spec hook)
