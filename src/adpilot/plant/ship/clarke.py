r"""Clarke (1983) hydrodynamic derivatives and the linear sway–yaw model (paper eqs 24–26).

State :math:`x = [v, r, \psi]` (sway velocity m/s, yaw rate rad/s, heading rad), input rudder
angle :math:`\delta` (rad): :math:`\dot x = A x + B\delta` (eq 24).

Prime system based on L and V: v' = v/V, r' = rL/V, t' = tV/L; forces scaled by ½ρL²V²,
moments by ½ρL³V², mass by ½ρL³, inertia by ½ρL⁵. With k = π(T/L)² (Clarke, Gedling & Hine
1983; eq 26 read as in paper-reading.md §1: the *first* printed block is the added-mass set)::

    Y'v̇ = -k(1 + 0.16 Cb B/T - 5.1 (B/L)²)     Y'v = -k(1 + 0.40 Cb B/T)
    Y'ṙ = -k(0.67 B/L - 0.0033 (B/T)²)         Y'r = -k(-1/2 + 2.2 B/L - 0.080 B/T)
    N'v̇ = -k(1.1 B/L - 0.041 B/T)              N'v = -k(1/2 + 2.4 T/L)
    N'ṙ = -k(1/12 + 0.017 Cb B/T - 0.33 B/L)   N'r = -k(1/4 + 0.039 B/T - 0.56 B/L)
    Y'δ = 3.0 A_δ/L²,  N'δ = -Y'δ/2

Nondimensional equations of motion::

    (m'-Y'v̇) v̇' + (m'x'G - Y'ṙ) ṙ' = Y'v v' + (Y'r - m') r'      + Y'δ δ
    (m'x'G - N'v̇) v̇' + (I'z - N'ṙ) ṙ' = N'v v' + (N'r - m'x'G) r' + N'δ δ

A and B are built two independent ways: :func:`state_space_closed_form` (the paper's eq 25,
corrected) and :func:`state_space_dimensional` (A = -M⁻¹N, B = M⁻¹b in SI units). A test
holds them to each other.

Sign convention ("paper"): eq (26) as printed gives b11 > 0, b21 < 0 and a Nomoto gain K < 0,
so a *positive rudder angle turns the ship towards negative heading* (to port, heading
measured clockwise from north). Controllers respect this through ``rudder_sign``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .particulars import ShipParticulars

__all__ = [
    "ClarkeDerivatives",
    "clarke_derivatives",
    "state_space_closed_form",
    "state_space_dimensional",
]


@dataclass(frozen=True)
class ClarkeDerivatives:
    """Nondimensional (prime-system) hydrodynamic and rigid-body coefficients.

    Attributes named ``*_dot`` are the acceleration (added-mass) derivatives.
    """

    Yv_dot: float
    Yr_dot: float
    Nv_dot: float
    Nr_dot: float
    Yv: float
    Yr: float
    Nv: float
    Nr: float
    Yd: float
    Nd: float
    m: float
    xg: float
    Iz: float


def clarke_derivatives(ship: ShipParticulars) -> ClarkeDerivatives:
    """Clarke (1983) derivatives of paper eq (26) and the prime mass, x_G and inertia.

    m' = m/(½ρL³) = 2∇/L³, x'G = x_G/L, I'z = I_zz/(½ρL⁵) (paper-reading.md §1: the printed
    m' = ½mρL³ and I'zz = I_zz·½ρL² are typographical errors).
    """
    L, B, T, Cb = ship.length_m, ship.beam_m, ship.draught_m, ship.block_coefficient
    k = math.pi * (T / L) ** 2
    half_rho = 0.5 * ship.water_density_kgpm3
    m_p = ship.mass_kg / (half_rho * L**3)
    Iz_p = ship.inertia_kgm2 / (half_rho * L**5)
    Yd = 3.0 * ship.rudder_area_m2 / L**2
    return ClarkeDerivatives(
        Yv_dot=-k * (1.0 + 0.16 * Cb * B / T - 5.1 * (B / L) ** 2),
        Yr_dot=-k * (0.67 * B / L - 0.0033 * (B / T) ** 2),
        Nv_dot=-k * (1.1 * B / L - 0.041 * B / T),
        Nr_dot=-k * (1.0 / 12.0 + 0.017 * Cb * B / T - 0.33 * B / L),
        Yv=-k * (1.0 + 0.40 * Cb * B / T),
        Yr=-k * (-0.5 + 2.2 * B / L - 0.080 * B / T),
        Nv=-k * (0.5 + 2.4 * T / L),
        Nr=-k * (0.25 + 0.039 * B / T - 0.56 * B / L),
        Yd=Yd,
        Nd=-0.5 * Yd,
        m=m_p,
        xg=ship.xg_m / L,
        Iz=Iz_p,
    )


def state_space_closed_form(ship: ShipParticulars) -> tuple[np.ndarray, np.ndarray]:
    """A (3×3) and B (3,) from the paper's closed form, eq (25), as corrected.

    Returns
    -------
    A : ndarray, shape (3, 3)
        Units: [[1/s, m/(s rad), 0], [rad/(m s), 1/s, 0], [0, 1, 0]].
    B : ndarray, shape (3,)
        Units: [m/(s² rad), 1/s², 0].
    """
    d = clarke_derivatives(ship)
    L, V = ship.length_m, ship.speed_mps
    mxg = d.m * d.xg
    S1 = ((d.Iz - d.Nr_dot) * (d.m - d.Yv_dot) - (mxg - d.Nv_dot) * (mxg - d.Yr_dot)) * L
    a11 = ((d.Iz - d.Nr_dot) * d.Yv - (mxg - d.Yr_dot) * d.Nv) * V / S1
    a12 = ((d.Iz - d.Nr_dot) * (d.Yr - d.m) - (mxg - d.Yr_dot) * (d.Nr - mxg)) * L * V / S1
    a21 = (-(mxg - d.Nv_dot) * d.Yv + (d.m - d.Yv_dot) * d.Nv) * V / L / S1
    a22 = (-(mxg - d.Nv_dot) * (d.Yr - d.m) + (d.m - d.Yv_dot) * (d.Nr - mxg)) * V / S1
    b11 = ((d.Iz - d.Nr_dot) * d.Yd - (mxg - d.Yr_dot) * d.Nd) * V**2 / S1
    b21 = (-(mxg - d.Nv_dot) * d.Yd + (d.m - d.Yv_dot) * d.Nd) * V**2 / L / S1
    A = np.array([[a11, a12, 0.0], [a21, a22, 0.0], [0.0, 1.0, 0.0]])
    B = np.array([b11, b21, 0.0])
    return A, B


def state_space_dimensional(ship: ShipParticulars) -> tuple[np.ndarray, np.ndarray]:
    """A (3×3) and B (3,) from dimensional matrices: A = -M⁻¹N, B = M⁻¹b.

    An independent construction of the same model: every prime derivative is first made
    dimensional (Y_v̇ = ½ρL³Y'v̇, Y_v = ½ρL²V Y'v, N_δ = ½ρL³V² N'δ, …), then
    M = [[m - Y_v̇, m x_G - Y_ṙ], [m x_G - N_v̇, I_z - N_ṙ]],
    N = -[[Y_v, Y_r - mV], [N_v, N_r - m x_G V]], b = [Y_δ, N_δ].
    """
    d = clarke_derivatives(ship)
    L, V, rho = ship.length_m, ship.speed_mps, ship.water_density_kgpm3
    q = 0.5 * rho
    m, xg, Iz = ship.mass_kg, ship.xg_m, ship.inertia_kgm2
    M = np.array(
        [
            [m - q * L**3 * d.Yv_dot, m * xg - q * L**4 * d.Yr_dot],
            [m * xg - q * L**4 * d.Nv_dot, Iz - q * L**5 * d.Nr_dot],
        ]
    )
    N = -np.array(
        [
            [q * L**2 * V * d.Yv, q * L**3 * V * d.Yr - m * V],
            [q * L**3 * V * d.Nv, q * L**4 * V * d.Nr - m * xg * V],
        ]
    )
    b = np.array([q * L**2 * V**2 * d.Yd, q * L**3 * V**2 * d.Nd])
    A2 = -np.linalg.solve(M, N)
    B2 = np.linalg.solve(M, b)
    A = np.zeros((3, 3))
    A[:2, :2] = A2
    A[2, 1] = 1.0
    B = np.zeros(3)
    B[:2] = B2
    return A, B
