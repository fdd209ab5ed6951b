"""The controllers: each with ``reset(rng)``, ``act(obs)``, ``learn(...)`` (:mod:`.base`).

- classical: :mod:`.pid` (the paper's PID and ``pid_step``), :mod:`.pid_nomoto` (pole placement on
  the Nomoto model), :mod:`.mpc` with its QP solver :mod:`.qp`, :mod:`.lqg` (the course-keeping
  limit's controller, clairvoyant);
- learning: :mod:`.adhdp` (the agent; :mod:`.adhdp_config`, :mod:`.adhdp_math`),
  :mod:`.adhdp_heading` (ADHDP as a heading controller), :mod:`.networks`, :mod:`.rbf_adaptive`
  (the Lyapunov RBF controller), :mod:`.parallel` (the paper's method, Fig. 4), :mod:`.learned`
  (the shipped policy that identifies the ship online), :mod:`.policy` (any callable or SB3 model);
- around a controller: :mod:`.keeping` (the course-keeping mode), :mod:`.heading_filter` and
  :mod:`.wave_estimator` (the wave filters and the sea they estimate from the compass),
  :mod:`.observation`, :mod:`.timing` (a table in the ship's own time);
- making and keeping them: :mod:`.registry` (presets, TOML), :mod:`.saved` (NPZ + JSON),
  :mod:`.check` (a user's controller checked before a run), :mod:`.playback`.
"""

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
