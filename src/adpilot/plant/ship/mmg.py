r"""The MMG standard method (Yasukawa & Yoshimura 2015): a modular nonlinear 3-DOF manoeuvring model.

Source: H. Yasukawa, Y. Yoshimura, "Introduction of MMG standard method for ship maneuvering
predictions", *J. Mar. Sci. Technol.* 20 (2015) 37–52, doi:10.1007/s00773-014-0293-y (cited below
as Y&Y with their equation numbers). Axes at midship, x forward, y to starboard, z down; the sway
velocity ``v`` is the one at midship (Y&Y's v_m); positive rudder δ turns the ship to starboard
(positive r).

Motion (Y&Y eq 4)::

    (m + m_x) u̇ − (m + m_y) v r − x_G m r² = X_H + X_R + X_P
    (m + m_y) v̇ + (m + m_x) u r + x_G m ṙ  = Y_H + Y_R
    (I_zG + x_G² m + J_z) ṙ + x_G m (v̇ + u r) = N_H + N_R

Hull (eqs 7–8), with U = √(u² + v²), v' = v/U, r' = r L/U::

    X_H = ½ρ L d U² (−R'_0 + X'_vv v'² + X'_vr v'r' + X'_rr r'² + X'_vvvv v'⁴)
    Y_H = ½ρ L d U² (Y'_v v' + Y'_r r' + Y'_vvv v'³ + Y'_vvr v'²r' + Y'_vrr v'r'² + Y'_rrr r'³)
    N_H = ½ρ L² d U² (N'_v v' + N'_r r' + N'_vvv v'³ + N'_vvr v'²r' + N'_vrr v'r'² + N'_rrr r'³)

Propeller (eqs 9–16): X_P = (1 − t_P) ρ n_P² D_P⁴ K_T(J_P), K_T = k₀ + k₁J + k₂J²,
J_P = u (1 − w_P)/(n_P D_P), (1 − w_P)/(1 − w_P0) = 1 + [1 − exp(−C₁|β_P|)](C₂ − 1),
β_P = β − x'_P r', β = atan(−v/u); C₂ takes its value for the sign of β_P.

Rudder (eqs 17–26): X_R = −(1 − t_R) F_N sin δ, Y_R = −(1 + a_H) F_N cos δ,
N_R = −(x_R + a_H x_H) F_N cos δ, F_N = ½ρ A_R U_R² f_α sin α_R, α_R = δ − atan(v_R/u_R),
U_R² = u_R² + v_R², v_R = U γ_R β_R, β_R = β − l'_R r' (γ_R for the sign of β_R),
u_R = ε u (1 − w_P) √(η {1 + κ(√(1 + 8K_T/(πJ_P²)) − 1)}² + (1 − η)), η = D_P/H_R,
x_R = x'_R L, x_H = x'_H L (lengths: x'_R is *times* L — a pitfall of open transcriptions).

:func:`mmg_rates` is the one implementation of these equations; the reference engine calls it, the
compiled engine compiles it (:mod:`adpilot.sim.compiled`). It reads its constants from a packed
array (:func:`pack_mmg`, layout :data:`MMG_LAYOUT`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "KVLCC2_MMG",
    "KVLCC2_PARTICULARS",
    "MMG_COEFFICIENTS",
    "MMG_LAYOUT",
    "MMG_PARTICULARS",
    "mmg_rates",
    "pack_mmg",
    "self_propulsion_rps",
]

#: The particulars an MMG hull needs (SI): Y&Y Table 1 names.
MMG_PARTICULARS = (
    "length_m",  # L_pp
    "beam_m",  # B
    "draught_m",  # d
    "displacement_m3",  # ∇
    "xg_m",  # x_G from midship, forward positive
    "block_coefficient",  # C_b
    "propeller_diameter_m",  # D_P
    "rudder_span_m",  # H_R
    "rudder_area_m2",  # A_R
    "radius_of_gyration_m",  # k_zz
    "speed_mps",  # approach speed U_0
    "water_density_kgpm3",  # ρ
)

#: The nondimensional coefficients of an MMG hull (Y&Y Tables 2–4), in the order of the equations.
MMG_COEFFICIENTS = (
    # added masses (prime: ÷ ½ρL²d, J_z ÷ ½ρL⁴d)
    "mx", "my", "Jz",
    # hull (Table 3)
    "R0", "Xvv", "Xvr", "Xrr", "Xvvvv",
    "Yv", "Yr", "Yvvv", "Yvvr", "Yvrr", "Yrrr",
    "Nv", "Nr", "Nvvv", "Nvvr", "Nvrr", "Nrrr",
    # propeller (Table 4)
    "tP", "wP0", "k0", "k1", "k2", "C1", "C2_plus", "C2_minus", "xP",
    # rudder (Table 4)
    "tR", "aH", "xH", "xR", "gammaR_minus", "gammaR_plus", "lR", "epsilon", "kappa", "f_alpha",
)  # fmt: skip

#: KVLCC2 at full scale: Y&Y Table 1 (the SIMMAN tanker; its L7 tank model is 1/45.714 of it, and
#: Y&Y's model-scale column is this one rounded: d 0.46 for 0.455 m). 15.5 kn service speed.
KVLCC2_PARTICULARS: dict[str, float] = {
    "length_m": 320.0,
    "beam_m": 58.0,
    "draught_m": 20.8,
    "displacement_m3": 312600.0,
    "xg_m": 11.2,
    "block_coefficient": 0.810,
    "propeller_diameter_m": 9.86,
    "rudder_span_m": 15.80,
    "rudder_area_m2": 112.5,
    "radius_of_gyration_m": 0.24 * 320.0,  # SIMMAN 2020 case 1.2 (open transcriptions use 0.25 L)
    "speed_mps": 15.5 * 1852.0 / 3600.0,  # 7.974 m/s, Fn 0.142
    "water_density_kgpm3": 1025.0,
}

#: KVLCC2 coefficients (Y&Y Tables 2–4, the L7 model; docs/nonlinear.md gives each source and the
#: choices where transcriptions disagree: x'_P and k_zz).
KVLCC2_MMG: dict[str, float] = {
    "mx": 0.022,
    "my": 0.223,
    "Jz": 0.011,
    "R0": 0.022,
    "Xvv": -0.040,
    "Xvr": 0.002,
    "Xrr": 0.011,
    "Xvvvv": 0.771,
    "Yv": -0.315,
    "Yr": 0.083,
    "Yvvv": -1.607,
    "Yvvr": 0.379,
    "Yvrr": -0.391,
    "Yrrr": 0.008,
    "Nv": -0.137,
    "Nr": -0.049,
    "Nvvv": -0.030,
    "Nvvr": -0.294,
    "Nvrr": 0.055,
    "Nrrr": -0.013,
    "tP": 0.220,
    "wP0": 0.40,
    "k0": 0.2931,
    "k1": -0.2753,
    "k2": -0.1385,
    "C1": 2.0,
    "C2_plus": 1.6,
    "C2_minus": 1.1,
    "xP": -0.48,
    "tR": 0.387,
    "aH": 0.312,
    "xH": -0.464,
    "xR": -0.500,
    "gammaR_minus": 0.395,
    "gammaR_plus": 0.640,
    "lR": -0.710,
    "epsilon": 1.09,
    "kappa": 0.50,
    "f_alpha": 2.747,
}

#: Index of each packed constant of :func:`pack_mmg` (what :func:`mmg_rates` reads).
MMG_LAYOUT = (
    "L", "d", "rho", "m11", "m22", "mxg", "m66",
    "R0", "Xvv", "Xvr", "Xrr", "Xvvvv",
    "Yv", "Yr", "Yvvv", "Yvvr", "Yvrr", "Yrrr",
    "Nv", "Nr", "Nvvv", "Nvvr", "Nvrr", "Nrrr",
    "tP", "wP0", "k0", "k1", "k2", "C1", "C2_plus", "C2_minus", "xP", "DP", "nP",
    "tR", "aH", "xH", "xR", "gammaR_minus", "gammaR_plus", "lR", "epsilon", "kappa", "f_alpha", "AR", "eta",
    # constants of the above, precomputed (the rate function runs 4× per RK4 step)
    "inv_m11", "inv_det", "thrust_k", "normal_k", "inv_nD",
)  # fmt: skip


def pack_mmg(particulars: dict[str, float], coefficients: dict[str, float], rps: float) -> np.ndarray:
    """The constants :func:`mmg_rates` reads (layout :data:`MMG_LAYOUT`), dimensional where Y&Y's are.

    m11 = m + m_x, m22 = m + m_y, mxg = x_G m, m66 = I_zG + x_G² m + J_z (eq 4), with m = ρ∇,
    I_zG = m k_zz², m_x = m'_x ½ρL²d, J_z = J'_z ½ρL⁴d.
    """
    p, c = particulars, coefficients
    L, d, rho = p["length_m"], p["draught_m"], p["water_density_kgpm3"]
    m = rho * p["displacement_m3"]
    q2 = 0.5 * rho * L * L * d
    izg = m * p["radius_of_gyration_m"] ** 2
    xg = p["xg_m"]
    vals = {
        "L": L,
        "d": d,
        "rho": rho,
        "m11": m + c["mx"] * q2,
        "m22": m + c["my"] * q2,
        "mxg": xg * m,
        "m66": izg + xg * xg * m + c["Jz"] * q2 * L * L,
        "DP": p["propeller_diameter_m"],
        "nP": rps,
        "AR": p["rudder_area_m2"],
        "eta": p["propeller_diameter_m"] / p["rudder_span_m"],
    }
    D = p["propeller_diameter_m"]
    vals["inv_m11"] = 1.0 / vals["m11"]
    vals["inv_det"] = 1.0 / (vals["m22"] * vals["m66"] - vals["mxg"] ** 2)
    vals["thrust_k"] = (1.0 - c["tP"]) * rho * rps * rps * D**4  # X_P = thrust_k K_T
    vals["normal_k"] = 0.5 * rho * p["rudder_area_m2"] * c["f_alpha"]  # F_N = normal_k U_R (u_R sin δ − v_R cos δ)
    vals["inv_nD"] = 1.0 / (rps * D) if rps > 0.0 else 0.0  # J_P = u (1 − w_P) inv_nD
    return np.array([vals[k] if k in vals else c[k] for k in MMG_LAYOUT], dtype=float)


def mmg_rates(c: np.ndarray, u: float, v: float, r: float, delta: float) -> tuple[float, float, float]:
    """(u̇, v̇, ṙ) [m/s², m/s², rad/s²] of the MMG model (Y&Y eqs 4–26; module docstring).

    At surge ``u``, sway ``v`` [m/s] (at midship), yaw rate ``r`` [rad/s] and rudder ``delta`` [rad].

    ``c`` is :func:`pack_mmg`'s array. Pure scalar code: the compiled engine compiles this function
    (powers are written as products, so that both engines evaluate the same floating-point operations).
    """
    L = c[0]
    d = c[1]
    rho = c[2]
    m11 = c[3]
    m22 = c[4]
    mxg = c[5]
    m66 = c[6]
    U = math.sqrt(u * u + v * v)
    if U > 0.0:
        inv_U = 1.0 / U
        vp = v * inv_U
        rp = r * L * inv_U
    else:
        vp = 0.0
        rp = 0.0
    beta = math.atan2(-v, u)
    # hull (eqs 7-8)
    qx = 0.5 * rho * L * d * U * U
    XH = qx * (-c[7] + c[8] * vp * vp + c[9] * vp * rp + c[10] * rp * rp + c[11] * vp * vp * vp * vp)
    YH = qx * (
        c[12] * vp
        + c[13] * rp
        + c[14] * vp * vp * vp
        + c[15] * vp * vp * rp
        + c[16] * vp * rp * rp
        + c[17] * rp * rp * rp
    )
    NH = (
        qx
        * L
        * (
            c[18] * vp
            + c[19] * rp
            + c[20] * vp * vp * vp
            + c[21] * vp * vp * rp
            + c[22] * vp * rp * rp
            + c[23] * rp * rp * rp
        )
    )
    # propeller (eqs 9-16)
    wP0, k0, k1, k2, C1 = c[25], c[26], c[27], c[28], c[29]
    betaP = beta - c[32] * rp
    C2 = c[30] if betaP > 0.0 else c[31]
    one_wP = (1.0 - wP0) * (1.0 + (1.0 - math.exp(-C1 * abs(betaP))) * (C2 - 1.0))
    JP = u * one_wP * c[51]
    KT = k0 + k1 * JP + k2 * JP * JP
    XP = c[49] * KT
    # rudder (eqs 17-26)
    tR, aH, xH, xR = c[35], c[36], c[37] * L, c[38] * L
    lR, eps, kappa, eta = c[41], c[42], c[43], c[46]
    betaR = beta - lR * rp
    gammaR = c[40] if betaR > 0.0 else c[39]
    vR = U * gammaR * betaR
    if JP > 0.0:
        inner = 1.0 + kappa * (math.sqrt(1.0 + 8.0 * KT / (math.pi * JP * JP)) - 1.0)
    else:  # the propeller at rest or backing: no slipstream term (the ship is far out of range)
        inner = 1.0
    uR = eps * u * one_wP * math.sqrt(eta * inner * inner + (1.0 - eta))
    # F_N = ½ρ A_R U_R² f_α sin α_R with α_R = δ − atan(v_R/u_R): U_R² sin α_R = U_R (u_R sin δ − v_R cos δ)
    sd = math.sin(delta)
    cd = math.cos(delta)
    FN = c[50] * math.sqrt(uR * uR + vR * vR) * (uR * sd - vR * cd)
    XR = -(1.0 - tR) * FN * sd
    YR = -(1.0 + aH) * FN * cd
    NR = -(xR + aH * xH) * FN * cd
    # motion (eq 4): surge alone, sway-yaw a 2x2 system
    X = XH + XR + XP + m22 * v * r + mxg * r * r
    Y = YH + YR - m11 * u * r
    N = NH + NR - mxg * u * r
    inv_det = c[48]
    vdot = (m66 * Y - mxg * N) * inv_det
    rdot = (m22 * N - mxg * Y) * inv_det
    return X * c[47], vdot, rdot


def self_propulsion_rps(particulars: dict[str, float], coefficients: dict[str, float]) -> float:
    """The propeller speed n_P [1/s] at which the ship sails straight at its approach speed U_0.

    X = 0 at u = U_0, v = r = δ = 0 (no rudder force there): (1 − t_P) ρ n² D⁴ K_T(J) = ½ρ L d U_0² R'_0
    with J = U_0 (1 − w_P0)/(n D), a quadratic in n, solved in closed form (the positive root).
    Raises ValueError when no positive root exists (then no rps propels the ship at U_0).
    """
    p, c = particulars, coefficients
    L, d, rho, U, D = (
        p[k] for k in ("length_m", "draught_m", "water_density_kgpm3", "speed_mps", "propeller_diameter_m")
    )
    ua = U * (1.0 - c["wP0"])
    resistance = 0.5 * rho * L * d * U * U * c["R0"]
    # (1 - tP) rho [k0 n² D⁴ + k1 ua n D³ + k2 ua² D²] = resistance
    a = c["k0"] * D**4
    b = c["k1"] * ua * D**3
    cc = c["k2"] * ua * ua * D * D - resistance / ((1.0 - c["tP"]) * rho)
    disc = b * b - 4.0 * a * cc
    if a <= 0.0 or disc < 0.0:
        raise ValueError("no propeller speed gives the approach speed (K_T never balances the resistance)")
    n = (-b + math.sqrt(disc)) / (2.0 * a)
    if not n > 0.0:
        raise ValueError("no positive propeller speed gives the approach speed")
    return n
