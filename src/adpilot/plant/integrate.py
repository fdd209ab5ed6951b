"""Integrators: pure functions, no state.

- :func:`zoh_discretise` gives the exact zero-order-hold discretisation of ẋ = A x + B u
  (inputs held constant over the step): x⁺ = Φ x + Γ u, with Φ = e^{A dt},
  Γ = ∫₀^dt e^{A s} ds B, from one matrix exponential of the augmented matrix (Van Loan).
- :func:`rk4_step` is the classical fourth-order Runge–Kutta step for any ẋ = f(x, u).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.linalg import expm

__all__ = ["rk4_step", "zoh_discretise"]


def zoh_discretise(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation of ẋ = A x + B u.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        System matrix.
    B : ndarray, shape (n,) or (n, m)
        Input matrix; a vector is treated as one input column.
    dt : float
        Step [s], > 0.

    Returns
    -------
    Phi : ndarray, shape (n, n)
        e^{A dt}.
    Gamma : ndarray, same shape as ``B``
        ∫₀^dt e^{A s} ds · B.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    vec = B.ndim == 1
    Bm = B[:, None] if vec else B
    n, m = Bm.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A * dt
    M[:n, n:] = Bm * dt
    E = expm(M)
    Phi = E[:n, :n]
    Gamma = E[:n, n:]
    return Phi, (Gamma[:, 0] if vec else Gamma)


def rk4_step(f: Callable[[np.ndarray, float], np.ndarray], x: np.ndarray, u: float, dt: float) -> np.ndarray:
    """One classical RK4 step of ẋ = f(x, u) with ``u`` held over the step."""
    k1 = f(x, u)
    k2 = f(x + 0.5 * dt * k1, u)
    k3 = f(x + 0.5 * dt * k2, u)
    k4 = f(x + dt * k3, u)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
