"""The simulator's public names (kept here for ``from adpilot.simulate import simulate``).

The implementation lives in :mod:`adpilot.sim`: :func:`simulate` is the reference engine
(:mod:`adpilot.sim.reference`); :func:`adpilot.sim.run` runs a :class:`~adpilot.sim.RunSpec` on
either engine.
"""

from __future__ import annotations

from .sim.plant import DT_RANGE_S, MAX_SEED, MAX_STEPS, check_run_size, spawn_generators
from .sim.reference import simulate
from .sim.result import SimResult

__all__ = ["DT_RANGE_S", "MAX_SEED", "MAX_STEPS", "SimResult", "check_run_size", "simulate", "spawn_generators"]
