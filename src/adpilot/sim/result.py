"""The immutable results the report draws: one run's (every engine's), and a time-optimal solution's."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["BoundResult", "SimResult", "frozen_array"]


def frozen_array(a: Any) -> np.ndarray:
    """A contiguous read-only float copy-or-view of ``a``."""
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class SimResult:
    """Result of one simulation (arrays are read-only; SI units, radians).

    Attributes
    ----------
    t : ndarray (n+1,)
        Time [s].
    states : ndarray (n+1, 3)
        [v m/s, r rad/s, ψ rad] (ψ not wrapped).
    reference : ndarray (n+1,)
        Heading set-point [rad].
    rudder_cmd, rudder : ndarray (n+1,)
        Commanded and applied rudder [rad] held over [t_k, t_k+1] (last sample repeated).
    utility : ndarray (n+1,)
        γ of eq (28) from the heading error and its rate.
    legs : tuple of (t_start, t_end, setpoint_rad)
    seed : int
    config : dict
        The resolved configuration (TOML-ready; with a ``run`` table when built from a RunSpec).
    diagnostics : dict of ndarray
        Per-control-step diagnostics returned by the controller's ``learn`` (may be empty).
    events : tuple of str
        Notable events (e.g. divergence), in order.
    engine : str
        ``"python"`` (the reference loop) or ``"compiled"``.
    """

    t: np.ndarray
    states: np.ndarray
    reference: np.ndarray
    rudder_cmd: np.ndarray
    rudder: np.ndarray
    utility: np.ndarray
    legs: tuple[tuple[float, float, float], ...]
    seed: int
    config: dict[str, Any]
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)
    events: tuple[str, ...] = ()
    engine: str = "python"

    @property
    def heading(self) -> np.ndarray:
        """ψ [rad]."""
        return self.states[:, 2]

    @property
    def yaw_rate(self) -> np.ndarray:
        """R [rad/s]."""
        return self.states[:, 1]

    @property
    def sway(self) -> np.ndarray:
        """V [m/s]."""
        return self.states[:, 0]

    @property
    def error(self) -> np.ndarray:
        """Heading error wrap(reference − ψ) [rad]."""
        from ..control.base import wrap_angles

        return wrap_angles(self.reference - self.heading)


@dataclass(frozen=True)
class BoundResult:
    """A time-optimal solution.

    Attributes
    ----------
    kind : str
        "first-reach", "reach-and-stop" or "settle-in-band".
    time_s : float
        The minimum time [s] (NaN if infeasible within the search horizon).
    h : float
        Grid step of the solution [s].
    rudder : ndarray (N,)
        Optimal rudder sequence [rad], δ_k held over [k h, (k+1) h].
    states : ndarray (N+1, 3)
        [v, r, ψ] on the grid.
    tail_s : float
        Settle-in-band only: the tail used [s] (0 for the other kinds).
    tail_converged : bool
        Settle-in-band only: True when doubling the tail was checked not to lower the bound by a
        grid step.
    """

    kind: str
    time_s: float
    h: float
    rudder: np.ndarray
    states: np.ndarray
    tail_s: float = 0.0
    tail_converged: bool = False

    @property
    def t(self) -> np.ndarray:
        """Grid times [s]."""
        return np.arange(self.states.shape[0]) * self.h
