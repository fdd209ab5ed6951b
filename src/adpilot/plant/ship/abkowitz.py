r"""The Mariner-class cargo ship: a whole-ship (Abkowitz) polynomial model, the second nonlinear hull.

Source: M. S. Chislett, J. Strøm-Tejsen, "Planar motion mechanism tests and full-scale steering
and manoeuvring predictions for a Mariner class vessel", *Int. Shipbuilding Progress* 12 (1965)
201–224, as given in T. I. Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*
(Wiley 2011, §7.4) and in the MSS toolbox's ``mariner.m`` (MIT licence; its coefficients, ×10⁻⁵,
are :data:`MARINER_COEFFICIENTS`). L = 160.93 m, U_0 = 15 kn = 7.7175 m/s.

The forces are Taylor series in the nondimensional surge perturbation u' = (u − U_0)/U, sway
v' = v/U, yaw rate r' = rL/U and rudder δ (prime system I, forces ÷ ½ρL²U², moment ÷ ½ρL³U²),
with U = √(u² + v²)::

    X' = X_u u' + X_uu u'² + X_uuu u'³ + X_vv v'² + X_rr r'² + X_rv r'v' + X_δδ δ² + X_uδδ u'δ²
         + X_vδ v'δ + X_uvδ u'v'δ
    Y' = Y_v v' + Y_r r' + Y_vvv v'³ + Y_vvr v'²r' + Y_vu v'u' + Y_ru r'u' + Y_δ δ + Y_δδδ δ³
         + Y_uδ u'δ + Y_uuδ u'²δ + Y_vδδ v'δ² + Y_vvδ v'²δ + (Y_0 + Y_0u u' + Y_0uu u'²)
    N' = (the same terms with N)

and the motion (Fossen eq 7.158): m'₁₁ u̇' = X', [m'₂₂ m'₂₃; m'₃₂ m'₃₃] [v̇'; ṙ'] = [Y'; N'] with
m'₁₁ = m' − X_u̇, m'₂₂ = m' − Y_v̇, m'₂₃ = m'x'_G − Y_ṙ, m'₃₂ = m'x'_G − N_v̇, m'₃₃ = I'_z − N_ṙ and
the time derivatives scaled by U²/L (surge, sway) and U²/L² (yaw). The constant terms Y_0, N_0
are the single propeller's asymmetry: with the rudder amidships the ship turns slowly to
starboard. The model is kept as published; its linearisation is taken at the straight-course
trim (:mod:`adpilot.plant.ship.nonlinear`). Positive δ turns the ship to port (Y_δ > 0, N_δ < 0):
rudder sign −1, as the paper's convention.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ABKOWITZ_LAYOUT", "MARINER_COEFFICIENTS", "MARINER_PARTICULARS", "abkowitz_rates", "pack_abkowitz"]

#: Mariner particulars (Chislett & Strøm-Tejsen 1965 via Fossen 2011 Table 7.5; ∇ from m' = 798e-5).
MARINER_PARTICULARS: dict[str, float] = {
    "length_m": 160.93,
    "beam_m": 23.17,
    "draught_m": 8.23,
    "block_coefficient": 0.6,
    "displacement_m3": 18541.0,
    "speed_mps": 7.7175,
    "rudder_area_m2": 22.2,
    "water_density_kgpm3": 1025.0,
    "xg_m": -0.023 * 160.93,
    "radius_of_gyration_m": 0.2216 * 160.93,  # √(I'_z/m') L = √(39.2/798) L
}

#: The Mariner's coefficients (×10⁻⁵ in the sources; here as numbers).
MARINER_COEFFICIENTS: dict[str, float] = {
    k: v * 1e-5
    for k, v in {
        "m": 798.0, "Iz": 39.2, "Xudot": -42.0, "Yvdot": -748.0, "Nvdot": 4.646, "Xu": -184.0,
        "Yrdot": -9.354, "Nrdot": -43.8, "Xuu": -110.0, "Yv": -1160.0, "Nv": -264.0, "Xuuu": -215.0,
        "Yr": -499.0, "Nr": -166.0, "Xvv": -899.0, "Yvvv": -8078.0, "Nvvv": 1636.0, "Xrr": 18.0,
        "Yvvr": 15356.0, "Nvvr": -5483.0, "Xdd": -95.0, "Yvu": -1160.0, "Nvu": -264.0, "Xudd": -190.0,
        "Yru": -499.0, "Nru": -166.0, "Xrv": 798.0, "Yd": 278.0, "Nd": -139.0, "Xvd": 93.0,
        "Yddd": -90.0, "Nddd": 45.0, "Xuvd": 93.0, "Yud": 556.0, "Nud": -278.0, "Yuud": 278.0,
        "Nuud": -139.0, "Yvdd": -4.0, "Nvdd": 13.0, "Yvvd": 1190.0, "Nvvd": -489.0, "Y0": -4.0,
        "N0": 3.0, "Y0u": -8.0, "N0u": 6.0, "Y0uu": -4.0, "N0uu": 3.0,
    }.items()
}  # fmt: skip
MARINER_COEFFICIENTS["xG"] = -0.023

#: Packed layout for :func:`abkowitz_rates`.
ABKOWITZ_LAYOUT = (
    "L", "U0", "m11", "m22", "m23", "m32", "m33",
    "Xu", "Xuu", "Xuuu", "Xvv", "Xrr", "Xrv", "Xdd", "Xudd", "Xvd", "Xuvd",
    "Yv", "Yr", "Yvvv", "Yvvr", "Yvu", "Yru", "Yd", "Yddd", "Yud", "Yuud", "Yvdd", "Yvvd", "Y0", "Y0u", "Y0uu",
    "Nv", "Nr", "Nvvv", "Nvvr", "Nvu", "Nru", "Nd", "Nddd", "Nud", "Nuud", "Nvdd", "Nvvd", "N0", "N0u", "N0uu",
)  # fmt: skip


def pack_abkowitz(particulars: dict[str, float], coefficients: dict[str, float]) -> np.ndarray:
    """The constants :func:`abkowitz_rates` reads (layout :data:`ABKOWITZ_LAYOUT`)."""
    c = coefficients
    vals = {
        "L": particulars["length_m"],
        "U0": particulars["speed_mps"],
        "m11": c["m"] - c["Xudot"],
        "m22": c["m"] - c["Yvdot"],
        "m23": c["m"] * c["xG"] - c["Yrdot"],
        "m32": c["m"] * c["xG"] - c["Nvdot"],
        "m33": c["Iz"] - c["Nrdot"],
    }
    return np.array([vals[k] if k in vals else c[k] for k in ABKOWITZ_LAYOUT], dtype=float)


def abkowitz_rates(c: np.ndarray, u: float, v: float, r: float, delta: float) -> tuple[float, float, float]:
    """(u̇, v̇, ṙ) [m/s², m/s², rad/s²] of the Mariner model (module docstring).

    At surge ``u`` [m/s] (total, not the perturbation), sway ``v`` [m/s], yaw rate ``r`` [rad/s]
    and rudder ``delta`` [rad].

    Pure scalar code: the compiled engine compiles this function.
    """
    L = c[0]
    U0 = c[1]
    U2 = u * u + v * v
    U = math.sqrt(U2)
    if U > 0.0:
        du = (u - U0) / U
        vv = v / U
        rr = r * L / U
    else:
        du = 0.0
        vv = 0.0
        rr = 0.0
    d = delta
    X = (
        c[7] * du
        + c[8] * du * du
        + c[9] * du * du * du
        + c[10] * vv * vv
        + c[11] * rr * rr
        + c[12] * rr * vv
        + c[13] * d * d
        + c[14] * du * d * d
        + c[15] * vv * d
        + c[16] * du * vv * d
    )
    Y = (
        c[17] * vv
        + c[18] * rr
        + c[19] * vv * vv * vv
        + c[20] * vv * vv * rr
        + c[21] * vv * du
        + c[22] * rr * du
        + c[23] * d
        + c[24] * d * d * d
        + c[25] * du * d
        + c[26] * du * du * d
        + c[27] * vv * d * d
        + c[28] * vv * vv * d
        + (c[29] + c[30] * du + c[31] * du * du)
    )
    N = (
        c[32] * vv
        + c[33] * rr
        + c[34] * vv * vv * vv
        + c[35] * vv * vv * rr
        + c[36] * vv * du
        + c[37] * rr * du
        + c[38] * d
        + c[39] * d * d * d
        + c[40] * du * d
        + c[41] * du * du * d
        + c[42] * vv * d * d
        + c[43] * vv * vv * d
        + (c[44] + c[45] * du + c[46] * du * du)
    )
    m11, m22, m23, m32, m33 = c[2], c[3], c[4], c[5], c[6]
    det = m22 * m33 - m23 * m32
    udot = X * (U2 / L) / m11
    vdot = (m33 * Y - m23 * N) * (U2 / L) / det
    rdot = (m22 * N - m32 * Y) * (U2 / (L * L)) / det
    return udot, vdot, rdot
