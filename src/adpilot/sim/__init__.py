"""Simulation: a run specification, two engines and a batch runner.

- :class:`RunSpec` (:mod:`.spec`): one frozen, validated description of a run.
- :func:`~.shiptime.in_ship_time` (:mod:`.shiptime`): a run's times in its ship's own time (``time_scale = "ship"``).
- :func:`simulate` (:mod:`.reference`): the readable reference loop over controller objects (the oracle).
- :mod:`.compiled`: the same loop compiled with numba over packed arrays (the default engine), with
  :mod:`.kernel_base`, :mod:`.kernel_nets`, :mod:`.kernel_learners`, :mod:`.kernel_plant` and
  :mod:`.kernel_pack`.
- :func:`run` / :func:`run_batch` (:mod:`.engine`): run specs on either engine, many at once.
- :class:`~.plant.Plant` (:mod:`.plant`): the plant interface, and the pieces both engines share.
"""

from .engine import ENGINES, compiled_available, run, run_batch
from .plant import Plant
from .reference import simulate
from .result import SimResult
from .spec import RunSpec, apply_overrides

__all__ = [
    "ENGINES",
    "Plant",
    "RunSpec",
    "SimResult",
    "apply_overrides",
    "compiled_available",
    "run",
    "run_batch",
    "simulate",
]
