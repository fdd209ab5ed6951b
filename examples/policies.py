"""Plain Python policies for ``type = "policy"`` controllers (``callable:policies:pd``).

A policy receives the observation vector of ``adpilot.control.observation`` (default layout
``normalised``: [e/π, ė/0.02, δ/δ_max, ∫e dt/30]) and returns a normalised rudder in [−1, 1].
Run it with the examples folder on the path::

    PYTHONPATH=examples adpilot benchmark --out bench --controllers pid-tuned,callable:policies:pd --quick
"""

from __future__ import annotations

import numpy as np


def pd(obs: np.ndarray) -> float:
    """A PD law on the normalised error: full rudder beyond ~18° of error (ships with rudder sign −1)."""
    e, e_rate = float(obs[0]), float(obs[1])
    return -float(np.clip(10.0 * e + 0.9 * e_rate, -1.0, 1.0))
