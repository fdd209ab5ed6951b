"""Open-loop playback of a rudder sequence (e.g. a time-optimal solution from ``adpilot bound``)."""

from __future__ import annotations

import numpy as np

from .base import ControlContext, Controller, Observation

__all__ = ["PlaybackController"]


class PlaybackController(Controller):
    """Commands ``rudder[k]`` at the k-th control instant (then holds the last value).

    Parameters
    ----------
    rudder : array_like
        Rudder commands [rad], one per control period.
    context : ControlContext
        Its ``control_period_s`` is the sequence's step.
    """

    name = "playback"

    def __init__(self, rudder: np.ndarray, context: ControlContext) -> None:
        super().__init__(context)
        self.rudder = np.asarray(rudder, dtype=float)
        self._k = 0

    def reset(self, rng: np.random.Generator | None = None) -> None:  # noqa: D102
        self._k = 0

    def begin_episode(self) -> None:  # noqa: D102
        self._k = 0

    def act(self, obs: Observation) -> float:  # noqa: D102
        k = min(self._k, self.rudder.size - 1)
        self._k += 1
        return float(self.rudder[k]) if self.rudder.size else 0.0

    def config(self) -> dict:  # noqa: D102
        return {
            "type": "playback",
            "name": self.name,
            "steps": int(self.rudder.size),
            "control_period_s": self.context.control_period_s,
        }
