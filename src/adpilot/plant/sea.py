"""A real sea: first-order wave yaw, wave drift, wind with gusts and current, by sea state.

Everything here is the *environment*, separate from the hull (a deterministic plant) and from the
actuator. A :class:`SeaState` says what the sea is (significant wave height, peak period, wind,
current, directions); :func:`sea_inputs` turns it, for one run on one plant, into a packed array of
constants and the run's pre-drawn random signals (from the run's noise generator, split from the
seed); the engines step the in-loop parts with the *same* scalar functions (:func:`sea_rates`,
:func:`wave_yaw_step`), the reference loop in Python, the compiled one in numba.

Models (sources and choices in docs/sea.md)
-------------------------------------------
Waves
    JONSWAP spectrum in the DNV-RP-C205 form (:func:`jonswap`). The first-order wave yaw is the
    output of Fossen's linear wave-response filter h(s) = K_w s / (s² + 2λω_e s + ω_e²) driven by
    unit white noise (:func:`wave_yaw_step`), with K_w = 2λω_e σ c(β): σ² is the peak value of the
    wave-*slope* spectrum (ω²/g)² S(ω), which lies at ω_s, above the wave spectrum's own peak ω_p
    (:func:`wave_filter_design` returns ω_s and σ), λ = 0.1 (fits the JONSWAP shape, γ = 3.3), ω_e
    the encounter frequency of ω_s at the ship's speed and heading (:func:`encounter_frequency`),
    and c(β) = |sin β| min(1, λ_s/L) the share of the slope a hull of length L follows in waves of
    length λ_s = 2πg/ω_s² meeting it at β (a modelling choice, not a
    hull's RAO: zero in head and following seas, attenuated for a hull longer than the waves). The
    wave yaw is added to the heading the compass measures (first-order wave motion is
    superposed on the manoeuvring motion; the hull's states stay the low-frequency motion).
Wave drift
    A slowly varying force and moment: the mean drift force of the short-wave asymptote on a
    wall-sided hull, F₀ = (1/16) ρ g H_s² L (1 − e^{−2 k_p T}) (Faltinsen 1990 §5; the reflected
    share of the energy flux by Wiegel's power-transmission theory), pushing down-wave:
    Y = F₀ sin β |sin β|, X = F₀ (B/L) cos β |cos β|, N = 0.1 L cos β · Y (the up-wave end takes
    the reflected wave: a modelling choice), times a log-normal Gauss–Markov factor of mean 1,
    standard deviation 0.5 and time constant 15 T_p (the wave groups).
Wind
    Mean wind at 10 m plus gusts from the Davenport spectrum (κ = 0.0026, variance 6κV²), the
    loads by Blendermann's (1994) regression for the hull type (:data:`BLENDERMANN`, the table of
    Fossen's MSS ``blendermann94.m``) on the relative wind; the windage areas default to the
    underwater ones (A_L = L T, A_F = B T).
Current
    Uniform and constant: the hull's velocities are relative to the water, so it changes the track
    (a nonlinear hull's x, y) and the relative wind, not the hull forces.

Directions are compass directions in the earth frame (0 = north, clockwise): waves and wind *from*
(as NMEA and weather reports give them), current *towards* (as charts give it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ConfigError, _as_float, check_in_range, short_repr
from .disturbance import DISTURBANCE_PRESETS, WhiteNoise

__all__ = [
    "BLENDERMANN",
    "GRAVITY",
    "MAX_HS_OVER_LENGTH",
    "MIN_ENCOUNTER_OVER_STEERING",
    "SEA_LAYOUT",
    "SEA_PRESETS",
    "SeaInputs",
    "SeaState",
    "all_disturbance_presets",
    "blendermann_coefficients",
    "davenport",
    "disturbance_from_mapping",
    "disturbance_preset",
    "encounter_frequency",
    "gust_series",
    "jonswap",
    "model_validity",
    "sea_inputs",
    "sea_rates",
    "wave_filter_design",
    "wave_yaw_initial",
    "wave_yaw_step",
    "wave_yaw_variance",
]

GRAVITY = 9.81
#: Density of air [kg/m³] (Blendermann's coefficients are for it).
RHO_AIR = 1.225
#: Damping of the wave-response filter (Fossen: ≈ 0.1 fits JONSWAP with γ = 3.3).
WAVE_LAMBDA = 0.1
#: Davenport's surface drag coefficient over the open sea.
DAVENPORT_KAPPA = 0.0026
#: The wave drift's slow variation: standard deviation of its factor, time constant in peak periods.
DRIFT_SPREAD = 0.5
DRIFT_TIME_TP = 15.0
#: The lever of the drift yaw moment, as a fraction of L (times cos β).
DRIFT_LEVER = 0.1
#: Allowed ranges (SI): the JONSWAP steepness limit Tp ≥ 3.6 √Hs (steeper seas break; DNV-RP-C205).
HS_RANGE_M = (0.0, 20.0)
TP_RANGE_S = (2.0, 30.0)
GAMMA_RANGE = (1.0, 10.0)
WIND_RANGE_MPS = (0.0, 60.0)
CURRENT_RANGE_MPS = (0.0, 5.0)

#: Blendermann (1994) per hull type: (CD_t, CD_l,AF bow, CD_l,AF stern, δ, κ) — Fossen's MSS table.
BLENDERMANN: dict[str, tuple[float, float, float, float, float]] = {
    "car-carrier": (0.95, 0.55, 0.60, 0.80, 1.2),
    "cargo": (0.85, 0.65, 0.55, 0.40, 1.7),
    "cargo-container-deck": (0.85, 0.55, 0.50, 0.40, 1.4),
    "container": (0.90, 0.55, 0.55, 0.40, 1.4),
    "destroyer": (0.85, 0.60, 0.65, 0.65, 1.1),
    "diving-support": (0.90, 0.60, 0.80, 0.55, 1.7),
    "drilling": (1.00, 0.85, 0.925, 0.10, 1.7),
    "ferry": (0.90, 0.45, 0.50, 0.80, 1.1),
    "fishing": (0.95, 0.70, 0.70, 0.40, 1.1),
    "lng-tanker": (0.70, 0.60, 0.65, 0.50, 1.1),
    "offshore-supply": (0.90, 0.55, 0.80, 0.55, 1.2),
    "passenger-liner": (0.90, 0.40, 0.40, 0.80, 1.2),
    "research": (0.85, 0.55, 0.65, 0.60, 1.4),
    "speed-boat": (0.90, 0.55, 0.60, 0.60, 1.1),
    "tanker-loaded": (0.70, 0.90, 0.55, 0.40, 3.1),
    "tanker-ballast": (0.70, 0.75, 0.55, 0.40, 2.2),
    "tender": (0.85, 0.55, 0.55, 0.65, 1.1),
}


# ---------------------------------------------------------------------------------------------
# spectra and the filter design (NumPy, once per run)
# ---------------------------------------------------------------------------------------------


def jonswap(omega: np.ndarray | float, hs_m: float, tp_s: float, gamma: float = 3.3) -> np.ndarray:
    """JONSWAP wave spectrum S(ω) [m² s/rad] (DNV-RP-C205 eq 3.5.5.1, ω in rad/s).

    S = (1 − 0.287 ln γ) (5/16) H_s² ω_p⁴ ω⁻⁵ exp(−1.25 (ω_p/ω)⁴) γ^exp(−(ω−ω_p)²/(2σ²ω_p²)),
    σ = 0.07 for ω ≤ ω_p, 0.09 above; γ = 1 is the Pierson–Moskowitz spectrum. Its zeroth moment is
    H_s²/16 to within about 1 % (the normalising factor is DNV's fit).
    """
    w = np.asarray(omega, dtype=float)
    wp = 2.0 * math.pi / tp_s
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        sig = np.where(w <= wp, 0.07, 0.09)
        pm = (5.0 / 16.0) * hs_m**2 * wp**4 * w**-5.0 * np.exp(-1.25 * (wp / w) ** 4)
        s = (1.0 - 0.287 * math.log(gamma)) * pm * gamma ** np.exp(-((w - wp) ** 2) / (2.0 * sig**2 * wp**2))
    return np.where(w > 0.0, s, 0.0)


def wave_filter_design(hs_m: float, tp_s: float, gamma: float = 3.3) -> tuple[float, float]:
    """(ω_s [rad/s], σ [rad √s]) of the wave-yaw filter: the peak of the slope spectrum (ω²/g)² S(ω).

    The filter h(s) = 2λω σ s / (s² + 2λω s + ω²) has |h(jω_s)| = σ at ω = ω_s, so its output's
    spectrum touches the slope spectrum at the peak (Fossen 2011 §8.2.5).
    """
    if hs_m <= 0.0:
        return 2.0 * math.pi / tp_s, 0.0
    wp = 2.0 * math.pi / tp_s
    w = np.linspace(0.5 * wp, 4.0 * wp, 20001)
    slope = (w**2 / GRAVITY) ** 2 * jonswap(w, hs_m, tp_s, gamma)
    i = int(np.argmax(slope))
    return float(w[i]), math.sqrt(float(slope[i]))


def wave_yaw_variance(omega_e: float, sigma: float, lam: float = WAVE_LAMBDA) -> float:
    """Variance [rad²] of the filter's output at a fixed encounter frequency: K²/(4λω) = λ ω σ²."""
    return lam * omega_e * sigma**2


def encounter_frequency(omega: float, speed_mps: float, beta_rad: float) -> float:
    """ω_e = |ω − ω² U cos β / g| [rad/s]; β between the heading and where the waves go (0: following, π: head)."""
    return abs(omega - omega * omega * speed_mps * math.cos(beta_rad) / GRAVITY)


#: The first-order wave-yaw model's range on a hull (modelling choices, docs/sea.md): waves no higher
#: than this share of the hull's length (beyond it the boat rides the waves: surf-riding and
#: broaching, which no manoeuvring model with superposed wave yaw describes) ...
MAX_HS_OVER_LENGTH = 0.2
#: ... and an encounter frequency at least this many times the hull's steering band U/L (below it the
#: wave yaw arrives where the boat steers, and no filter can separate it from the heading it holds).
MIN_ENCOUNTER_OVER_STEERING = 3.0


def model_validity(sea: SeaState, length_m: float, speed_mps: float, headings_rad) -> list[str]:
    """Where the sea model does not apply to this hull: one phrase per limit broken (empty: it applies).

    ``headings_rad``: the headings the run holds (its set-points); the encounter frequency is
    checked at the lowest of them. Limits :data:`MAX_HS_OVER_LENGTH` and
    :data:`MIN_ENCOUNTER_OVER_STEERING`.
    """
    if sea.is_calm or sea.hs_m <= 0.0:
        return []
    out = []
    if sea.hs_m / length_m > MAX_HS_OVER_LENGTH:
        out.append(f"H_s/L = {sea.hs_m / length_m:.2g} > {MAX_HS_OVER_LENGTH:g}")
    omega_s, _ = wave_filter_design(sea.hs_m, sea.tp_s, sea.gamma)
    wave_to = math.radians(sea.wave_from_deg) + math.pi
    we = min(encounter_frequency(omega_s, speed_mps, wave_to - float(h)) for h in headings_rad)
    band = speed_mps / length_m
    if we < MIN_ENCOUNTER_OVER_STEERING * band:
        out.append(
            f"the encounter frequency {we:.3g} rad/s is {we / band:.2g}× the hull's steering band U/L = "
            f"{band:.3g} rad/s (at least {MIN_ENCOUNTER_OVER_STEERING:g}×)"
        )
    return out


def davenport(f_hz: np.ndarray | float, mean_mps: float, kappa: float = DAVENPORT_KAPPA) -> np.ndarray:
    """Davenport's gust spectrum S(f) [m²/s² per Hz]: f S / (κ V²) = 4 x² / (1 + x²)^{4/3}, x = 1200 f / V.

    Its integral over all f is 6 κ V².
    """
    f = np.asarray(f_hz, dtype=float)
    if mean_mps <= 0.0:
        return np.zeros_like(f)
    x = 1200.0 * f / mean_mps
    with np.errstate(divide="ignore", invalid="ignore"):
        s = 4.0 * kappa * mean_mps**2 * x**2 / ((1.0 + x**2) ** (4.0 / 3.0) * f)
    return np.where(f > 0.0, s, 0.0)


#: The gust harmonics: count and band [Hz] (the band holds 98.3 / 97.4 / 95.9 / 94.6 % of Davenport's
#: variance at 5 / 10 / 20 / 30 m/s mean wind: the rest is below 2e-4 Hz, slower than any run).
GUST_HARMONICS = 200
GUST_BAND_HZ = (2e-4, 2.0)
#: The grid the gusts are summed on [s] (they are interpolated to dt: nothing above 2 Hz).
GUST_GRID_S = 0.1


def gust_harmonics(mean_mps: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(frequencies [Hz], amplitudes [m/s], phases) of the gusts: a_i = √(2 S(f_i) Δf_i), random f_i in each bin."""
    edges = np.geomspace(*GUST_BAND_HZ, GUST_HARMONICS + 1)
    f = edges[:-1] + rng.random(GUST_HARMONICS) * np.diff(edges)
    amp = np.sqrt(2.0 * davenport(f, mean_mps) * np.diff(edges))
    phase = rng.random(GUST_HARMONICS) * 2.0 * math.pi
    return f, amp, phase


def gust_series(t: np.ndarray, mean_mps: float, rng: np.random.Generator) -> np.ndarray:
    """Wind speed [m/s] at the times ``t``: the mean plus Davenport gusts (never below 0)."""
    if mean_mps <= 0.0:
        return np.zeros_like(t)
    f, amp, phase = gust_harmonics(mean_mps, rng)
    tg = np.arange(0.0, float(t[-1]) + 2 * GUST_GRID_S, GUST_GRID_S)
    g = np.zeros_like(tg)
    for i in range(0, tg.size, 4096):
        tt = tg[i : i + 4096, None]
        g[i : i + 4096] = np.sum(amp * np.cos(2.0 * math.pi * f * tt + phase), axis=1)
    return np.maximum(mean_mps + np.interp(t, tg, g), 0.0)


def gauss_markov(n: int, dt: float, tau_s: float, rng: np.random.Generator) -> np.ndarray:
    """A unit-variance first-order Gauss–Markov sequence (exact discretisation), stationary from the start."""
    from scipy.signal import lfilter

    a = math.exp(-dt / tau_s)
    b = math.sqrt(1.0 - a * a)
    xi = rng.standard_normal(n)
    if n == 1:
        return xi
    rest = lfilter([b], [1.0, -a], xi[1:], zi=[a * xi[0]])[0]
    return np.concatenate([xi[:1], rest])


def blendermann_coefficients(gamma_rw: float, kind: str, af_over_al: float) -> tuple[float, float, float]:
    """(C_X, C_Y, C_N) of Blendermann (1994) at the relative wind angle γ [rad] (0: head wind).

    C_X = −CD_l,AF cos γ / D, C_Y = CD_t sin γ / D, C_N = (s_L/L − 0.18 (|γ| − π/2)) C_Y, with
    D = 1 − ½δ (1 − CD_l/CD_t) sin² 2γ, CD_l = CD_l,AF A_F/A_L and CD_l,AF the bow value for
    |γ| ≤ 90°, the stern value beyond; s_L = 0 (the windage centroid amidships). |γ| in C_N keeps
    the moment odd in γ (MSS's ``blendermann94.m`` uses γ, which is right for γ ≥ 0 only).

    Evaluated by :func:`sea_rates` itself (unit wind, unit areas, a ship at rest heading north), so
    that the engines' loads and this function are one implementation.
    """
    cdt, bow, stern, delta, _ = BLENDERMANN[kind]
    sp = np.zeros(len(SEA_LAYOUT))
    sp[_I["wind"]] = 1.0
    sp[_I["wind_from"]] = -gamma_rw  # heading 0, at rest: the relative wind angle is −(where it comes from)
    sp[_I["q_af"]] = sp[_I["q_al"]] = sp[_I["L"]] = 1.0
    sp[_I["cdt"]], sp[_I["cdl_bow"]], sp[_I["cdl_stern"]], sp[_I["bl_delta"]] = cdt, bow, stern, delta
    sp[_I["af_over_al"]] = af_over_al
    sp[_I["e_vX"]] = sp[_I["e_rY"]] = sp[_I["e_uN"]] = 1.0  # out[0] = X, out[1] = Y, out[3] = N
    out = np.zeros(6)
    sea_rates(sp, 0.0, 0.0, 0.0, 1.0, 1.0, out)
    return float(out[0]), float(out[1]), float(out[3])


# ---------------------------------------------------------------------------------------------
# the sea state
# ---------------------------------------------------------------------------------------------


def _angle(field_name: str, value: object) -> float:
    return _as_float(field_name, value)


@dataclass(frozen=True)
class SeaState:
    """Waves, wind and current (SI units; directions in degrees at this edge).

    Parameters
    ----------
    name : str
        Preset name or ``"custom"``.
    hs_m : float
        Significant wave height H_s [m] (0: no waves), in [0, 20].
    tp_s : float
        Peak period T_p [s], in [2, 30] and ≥ 3.6 √H_s.
    gamma : float
        JONSWAP peak enhancement γ, in [1, 10] (1: Pierson–Moskowitz).
    wave_from_deg : float
        Where the waves come from [deg, compass].
    wind_speed_mps : float
        Mean wind at 10 m [m/s], in [0, 60].
    wind_from_deg : float
        Where the wind comes from [deg, compass].
    gusts : bool
        Davenport gusts on the mean wind.
    current_speed_mps : float
        Current [m/s], in [0, 5].
    current_to_deg : float
        Where the current sets towards [deg, compass].
    windage : str
        Hull type of Blendermann's table (:data:`BLENDERMANN`).
    lateral_wind_area_m2, frontal_wind_area_m2 : float
        Windage areas [m²]; 0 estimates them as L·T and B·T.
    drift : bool
        Second-order wave drift.
    noise : WhiteNoise
        The eq-27 white noise on top (``none`` by default).
    """

    name: str = "custom"
    hs_m: float = 0.0
    tp_s: float = 8.0
    gamma: float = 3.3
    wave_from_deg: float = 30.0
    wind_speed_mps: float = 0.0
    wind_from_deg: float = 30.0
    gusts: bool = True
    current_speed_mps: float = 0.0
    current_to_deg: float = 90.0
    windage: str = "cargo"
    lateral_wind_area_m2: float = 0.0
    frontal_wind_area_m2: float = 0.0
    drift: bool = True
    noise: WhiteNoise = field(default_factory=lambda: DISTURBANCE_PRESETS["none"])

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ConfigError("disturbance.name", short_repr(self.name), "must be a string")
        hs = check_in_range("disturbance.hs_m", self.hs_m, *HS_RANGE_M)
        tp = check_in_range("disturbance.tp_s", self.tp_s, *TP_RANGE_S)
        if hs > 0.0 and tp < 3.6 * math.sqrt(hs):
            raise ConfigError(
                "disturbance.tp_s",
                self.tp_s,
                f"must be >= 3.6 sqrt(hs_m) = {3.6 * math.sqrt(hs):.3g} s (steeper seas break)",
            )
        check_in_range("disturbance.gamma", self.gamma, *GAMMA_RANGE)
        check_in_range("disturbance.wind_speed_mps", self.wind_speed_mps, *WIND_RANGE_MPS)
        check_in_range("disturbance.current_speed_mps", self.current_speed_mps, *CURRENT_RANGE_MPS)
        for f in ("wave_from_deg", "wind_from_deg", "current_to_deg"):
            _angle(f"disturbance.{f}", getattr(self, f))
        for f in ("lateral_wind_area_m2", "frontal_wind_area_m2"):
            check_in_range(f"disturbance.{f}", getattr(self, f), 0.0, 1e6)
        for f in ("gusts", "drift"):
            if not isinstance(getattr(self, f), bool):
                raise ConfigError(f"disturbance.{f}", short_repr(getattr(self, f)), "must be true or false")
        if self.windage not in BLENDERMANN:
            raise ConfigError(
                "disturbance.windage", short_repr(self.windage), f"unknown hull type; allowed: {sorted(BLENDERMANN)}"
            )
        if not isinstance(self.noise, WhiteNoise):
            raise ConfigError("disturbance.noise", short_repr(self.noise), "must be a white-noise table or preset name")

    @property
    def is_calm(self) -> bool:
        """True when there are no waves, no wind and no current."""
        return self.hs_m == 0.0 and self.wind_speed_mps == 0.0 and self.current_speed_mps == 0.0

    @property
    def is_zero(self) -> bool:
        """True when nothing at all disturbs the ship (calm and no white noise)."""
        return self.is_calm and self.noise.is_zero

    def sample(self, rng: np.random.Generator, n: int, dt: float) -> np.ndarray:
        """The eq-27 white noise part (:meth:`WhiteNoise.sample`)."""
        return self.noise.sample(rng, n, dt)

    def time_scaled(self, factor: float, speed_ratio: float) -> SeaState:
        """The sea in a hull's own time: its white noise rescaled (:meth:`WhiteNoise.time_scaled`).

        Waves, wind and current are physical quantities in seconds and metres: they stay as given.
        """
        from dataclasses import replace

        return replace(self, noise=self.noise.time_scaled(factor, speed_ratio))

    def to_dict(self) -> dict[str, Any]:
        """TOML-ready mapping (``type = "sea"`` tells it from a white-noise table)."""
        return {
            "type": "sea",
            "name": self.name,
            "hs_m": self.hs_m,
            "tp_s": self.tp_s,
            "gamma": self.gamma,
            "wave_from_deg": self.wave_from_deg,
            "wind_speed_mps": self.wind_speed_mps,
            "wind_from_deg": self.wind_from_deg,
            "gusts": self.gusts,
            "current_speed_mps": self.current_speed_mps,
            "current_to_deg": self.current_to_deg,
            "windage": self.windage,
            "lateral_wind_area_m2": self.lateral_wind_area_m2,
            "frontal_wind_area_m2": self.frontal_wind_area_m2,
            "drift": self.drift,
            "noise": self.noise.to_dict(),
        }


#: The sea-state table gives its winds at 19.5 m above the sea; the loads (Blendermann) and the gusts
#: (Davenport) take the 10 m wind. The 1/7 power law of the wind profile over the open sea (a stated
#: modelling choice; the log law with z₀ ≈ 0.2 mm gives 0.94): U₁₀ = U₁₉.₅ (10 / 19.5)^(1/7) = 0.909 U₁₉.₅.
WIND_19_5_TO_10 = (10.0 / 19.5) ** (1.0 / 7.0)


def _wmo(name: str, hs: float, tp: float, wind_kn_19_5: float) -> SeaState:
    wind = wind_kn_19_5 * 0.514444 * WIND_19_5_TO_10
    return SeaState(name, hs_m=hs, tp_s=tp, wind_speed_mps=round(wind, 6), current_speed_mps=0.5)


#: Sea-state presets. ``calm``: nothing. ``ss3``–``ss6``: the WMO sea-state code's H_s band
#: centres with the most probable modal period and the mean wind of the open-ocean table of
#: Lee & Bales (1984) / NATO STANAG 4194 (its 19.5 m winds brought to 10 m: :data:`WIND_19_5_TO_10`),
#: waves and wind from 30° off the starboard bow of a ship heading north, a 0.5 m/s current setting
#: east (docs/sea.md). The JONSWAP peak factor is γ = 3.3, the JONSWAP mean (Hasselmann et al. 1973):
#: DNV-RP-C205's own rule (γ from T_p/√H_s) gives γ = 1, a Pierson–Moskowitz sea, for all four; we
#: keep 3.3 because the wave-yaw filter's damping λ = 0.1 is Fossen's fit to that shape (0.26 would
#: be PM's), a choice that makes the wave yaw narrower-band, and so easier to filter, than a fully
#: developed sea.
SEA_PRESETS: dict[str, SeaState] = {
    "calm": SeaState("calm"),
    "ss3": _wmo("ss3", 0.88, 7.5, 13.5),
    "ss4": _wmo("ss4", 1.88, 8.8, 19.0),
    "ss5": _wmo("ss5", 3.25, 9.7, 24.5),
    "ss6": _wmo("ss6", 5.0, 12.4, 37.5),
}


def sea_from_mapping(data: Any, where: str = "disturbance") -> SeaState:
    """A :class:`SeaState` from its table (``type = "sea"``; ``noise`` a table or a white-noise preset name)."""
    from ..config import config_from_mapping

    if not isinstance(data, dict):
        raise ConfigError(where, short_repr(data), "must be a table")
    d = {k: v for k, v in data.items() if k != "type"}
    noise = d.get("noise")
    if isinstance(noise, str):
        if noise not in DISTURBANCE_PRESETS:
            raise ConfigError(f"{where}.noise", noise, f"unknown preset; allowed: {sorted(DISTURBANCE_PRESETS)}")
        d["noise"] = DISTURBANCE_PRESETS[noise]
    return config_from_mapping(SeaState, d, where)


# ---------------------------------------------------------------------------------------------
# one run's inputs: constants packed for the engines, pre-drawn signals
# ---------------------------------------------------------------------------------------------

#: Indices of the packed sea constants (:func:`sea_inputs`).
SEA_LAYOUT = (
    "waves", "omega_s", "lam", "sigma", "wave_to", "wavelength", "L", "drift_f0", "beam_over_l",
    "wind", "wind_from", "q_af", "q_al", "cdt", "cdl_bow", "cdl_stern", "bl_delta", "af_over_al",
    "sl_over_l", "current_n", "current_e",
    "e_uX", "e_uY", "e_uN", "e_vX", "e_vY", "e_vN", "e_rX", "e_rY", "e_rN", "u0", "nonlinear",
)  # fmt: skip
_I = {k: i for i, k in enumerate(SEA_LAYOUT)}


@dataclass(frozen=True)
class SeaInputs:
    """One run's sea: the packed constants ``sp`` and the per-step signals ``sig`` (n, 3).

    ``sig[:, 0]`` is the wave filter's unit white noise held over each step (ξ/√dt), ``sig[:, 1]``
    the wind speed [m/s], ``sig[:, 2]`` the drift's slowly varying factor (mean 1).
    """

    sp: np.ndarray
    sig: np.ndarray
    #: Two unit normals: the wave filter's state at t = 0 is drawn from its stationary distribution.
    x0: tuple[float, float] = (0.0, 0.0)


def sea_inputs(sea: SeaState, plant: Any, n: int, dt: float, rng: np.random.Generator) -> SeaInputs:
    """Pack ``sea`` for ``plant`` and draw its signals for ``n`` steps of ``dt`` from ``rng``.

    The draws come in a fixed order (wave noise, drift, gusts) after the eq-27 noise, so a seed
    gives the same sea on both engines and on every machine.
    """
    dims = plant.particulars
    L, B, T = dims.length_m, dims.beam_m, dims.draught_m
    rho = dims.water_density_kgpm3
    sp = np.zeros(len(SEA_LAYOUT))
    waves = sea.hs_m > 0.0
    omega_s, sigma = wave_filter_design(sea.hs_m, sea.tp_s, sea.gamma)
    sp[_I["waves"]] = 1.0 if waves else 0.0
    sp[_I["omega_s"]] = omega_s
    sp[_I["lam"]] = WAVE_LAMBDA
    sp[_I["sigma"]] = sigma
    sp[_I["wave_to"]] = math.radians(sea.wave_from_deg) + math.pi
    sp[_I["wavelength"]] = 2.0 * math.pi * GRAVITY / omega_s**2
    sp[_I["L"]] = L
    kp = (2.0 * math.pi / sea.tp_s) ** 2 / GRAVITY
    if waves and sea.drift:
        sp[_I["drift_f0"]] = rho * GRAVITY * sea.hs_m**2 * L * (1.0 - math.exp(-2.0 * kp * T)) / 16.0
    sp[_I["beam_over_l"]] = B / L
    al = sea.lateral_wind_area_m2 or L * T
    af = sea.frontal_wind_area_m2 or B * T
    cdt, bow, stern, delta, _ = BLENDERMANN[sea.windage]
    sp[_I["wind"]] = 1.0 if sea.wind_speed_mps > 0.0 else 0.0
    sp[_I["wind_from"]] = math.radians(sea.wind_from_deg)
    sp[_I["q_af"]] = 0.5 * RHO_AIR * af
    sp[_I["q_al"]] = 0.5 * RHO_AIR * al
    sp[_I["cdt"]], sp[_I["cdl_bow"]], sp[_I["cdl_stern"]], sp[_I["bl_delta"]] = cdt, bow, stern, delta
    sp[_I["af_over_al"]] = af / al
    sp[_I["sl_over_l"]] = 0.0
    to = math.radians(sea.current_to_deg)
    sp[_I["current_n"]] = sea.current_speed_mps * math.cos(to)
    sp[_I["current_e"]] = sea.current_speed_mps * math.sin(to)
    sp[_I["e_uX"] : _I["e_rN"] + 1] = plant.force_to_acceleration().ravel()
    sp[_I["u0"]] = dims.speed_mps
    sp[_I["nonlinear"]] = 0.0 if getattr(plant, "kind", "linear") == "linear" else 1.0
    sig = np.zeros((n, 3))
    x0 = (0.0, 0.0)
    if waves:
        z = rng.standard_normal(2)
        x0 = (float(z[0]), float(z[1]))
        sig[:, 0] = rng.standard_normal(n) / math.sqrt(dt)
    s_l = math.sqrt(math.log(1.0 + DRIFT_SPREAD**2))  # the log-normal factor's spread for std DRIFT_SPREAD
    g = gauss_markov(n, dt, DRIFT_TIME_TP * sea.tp_s, rng) if waves and sea.drift else np.zeros(n)
    sig[:, 2] = np.exp(s_l * g - 0.5 * s_l * s_l)
    t = np.arange(n) * dt
    if sea.wind_speed_mps > 0.0:
        sig[:, 1] = gust_series(t, sea.wind_speed_mps, rng) if sea.gusts else sea.wind_speed_mps
    return SeaInputs(sp, np.ascontiguousarray(sig), x0)


# ---------------------------------------------------------------------------------------------
# the in-loop pieces: pure scalar functions, the same in both engines
# ---------------------------------------------------------------------------------------------


def sea_rates(sp: np.ndarray, psi: float, u: float, v: float, wind: float, drift: float, out: np.ndarray) -> None:
    """The sea's additive rates on the 6 states [v, r, ψ, u, x, y] at heading ψ, surge u, sway v.

    ``out`` gets [v̇, ṙ, 0, u̇] from the wind and drift loads (through the hull's inverse mass
    matrix) and the current [ẋ, ẏ] (north, east) [m/s]; ``wind`` is the wind speed now [m/s],
    ``drift`` the drift factor now. Held over the integration step, like the rudder.
    """
    c = math.cos(psi)
    s = math.sin(psi)
    X = 0.0
    Y = 0.0
    N = 0.0
    cn = sp[19]
    ce = sp[20]
    if sp[9] != 0.0 and wind > 0.0:
        # the ship's velocity over ground in the body frame, minus the wind's (it blows towards from + π)
        ug = u + cn * c + ce * s
        vg = v - cn * s + ce * c
        wf = sp[10]
        wn = -wind * math.cos(wf)
        we = -wind * math.sin(wf)
        urw = ug - (wn * c + we * s)
        vrw = vg - (-wn * s + we * c)
        v2 = urw * urw + vrw * vrw
        g = -math.atan2(vrw, urw)  # the relative wind's angle off the bow (Blendermann 1994)
        ag = abs(g)
        cdl_af = sp[14] if ag <= 0.5 * math.pi else sp[15]
        s2 = math.sin(2.0 * g)
        den = 1.0 - 0.5 * sp[16] * (1.0 - cdl_af * sp[17] / sp[13]) * s2 * s2
        cx = -cdl_af * math.cos(g) / den
        cy = sp[13] * math.sin(g) / den
        cnn = (sp[18] - 0.18 * (ag - 0.5 * math.pi)) * cy
        X += sp[11] * v2 * cx
        Y += sp[12] * v2 * cy
        N += sp[12] * v2 * cnn * sp[6]
    if sp[7] != 0.0:
        beta = sp[4] - psi
        cb = math.cos(beta)
        sb = math.sin(beta)
        f = sp[7] * drift
        yd = f * sb * abs(sb)
        X += f * sp[8] * cb * abs(cb)
        Y += yd
        N += DRIFT_LEVER * sp[6] * cb * yd
    out[0] = sp[24] * X + sp[25] * Y + sp[26] * N
    out[1] = sp[27] * X + sp[28] * Y + sp[29] * N
    out[2] = 0.0
    out[3] = sp[21] * X + sp[22] * Y + sp[23] * N
    out[4] = cn
    out[5] = ce


def _wave_omega(sp: np.ndarray, psi: float, speed: float) -> tuple[float, float]:
    """(ω_e, K) of the wave-yaw filter at heading ψ and speed (see :func:`wave_yaw_step`)."""
    beta = sp[4] - psi
    we = abs(sp[1] - sp[1] * sp[1] * speed * math.cos(beta) / GRAVITY)
    if we < 1e-3:
        we = 1e-3
    att = sp[5] / sp[6]
    if att > 1.0:
        att = 1.0
    return we, 2.0 * sp[2] * we * sp[3] * abs(math.sin(beta)) * att  # K = 2λω_e σ c(β)


def wave_yaw_initial(
    sp: np.ndarray, psi: float, speed: float, z1: float, z2: float
) -> tuple[float, float, float, float]:
    """The filter's state at t = 0 from two unit normals: its stationary distribution at ψ and speed.

    P₁₁ = 1/(4λω_e³), P₂₂ = 1/(4λω_e), P₁₂ = 0. Returns (x1, x2, ψ_w, ψ̇_w) like :func:`wave_yaw_step`.
    """
    we, k = _wave_omega(sp, psi, speed)
    x1 = z1 / math.sqrt(4.0 * sp[2] * we * we * we)
    x2 = z2 / math.sqrt(4.0 * sp[2] * we)
    return x1, x2, k * x2, k * (-we * we * x1 - 2.0 * sp[2] * we * x2)


def wave_yaw_step(
    sp: np.ndarray, x1: float, x2: float, w: float, psi: float, speed: float, dt: float
) -> tuple[float, float, float, float]:
    """One step of the wave-yaw filter (RK4, the noise ``w`` held): returns (x1, x2, ψ_w, ψ̇_w) after it.

    The filter ẋ₁ = x₂, ẋ₂ = −ω_e² x₁ − 2λω_e x₂ + w, ψ_w = K x₂ with K = 2λω_e σ c(β), ω_e and β
    at the ship's heading ψ and speed now; ψ̇_w = K (−ω_e² x₁ − 2λω_e x₂) is its rate without the
    white noise (what a rate gyro's bandwidth passes).
    """
    # ω_e and K as in _wave_omega (a test pins the two); written out so that numba compiles one function
    beta = sp[4] - psi
    we = abs(sp[1] - sp[1] * sp[1] * speed * math.cos(beta) / GRAVITY)
    if we < 1e-3:
        we = 1e-3
    att = sp[5] / sp[6]
    if att > 1.0:
        att = 1.0
    w2 = we * we
    zw = 2.0 * sp[2] * we
    k = zw * sp[3] * abs(math.sin(beta)) * att
    a1 = x2
    a2 = -w2 * x1 - zw * x2 + w
    y1 = x1 + 0.5 * dt * a1
    y2 = x2 + 0.5 * dt * a2
    b1 = y2
    b2 = -w2 * y1 - zw * y2 + w
    y1 = x1 + 0.5 * dt * b1
    y2 = x2 + 0.5 * dt * b2
    c1 = y2
    c2 = -w2 * y1 - zw * y2 + w
    y1 = x1 + dt * c1
    y2 = x2 + dt * c2
    d1 = y2
    d2 = -w2 * y1 - zw * y2 + w
    x1 = x1 + (dt / 6.0) * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
    x2 = x2 + (dt / 6.0) * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
    return x1, x2, k * x2, k * (-w2 * x1 - zw * x2)


# ---------------------------------------------------------------------------------------------
# every disturbance preset (the eq-27 white noise of adpilot.plant.disturbance and the sea states)
# ---------------------------------------------------------------------------------------------


def all_disturbance_presets() -> dict:
    """Every disturbance preset: the eq-27 white noise and the sea states.

    White noise: ``none``, ``default``; sea states: ``calm``, ``ss3``–``ss6`` (:data:`adpilot.plant.sea.SEA_PRESETS`).
    """
    return {**DISTURBANCE_PRESETS, **SEA_PRESETS}


def disturbance_preset(name: str):
    """Look up a disturbance preset by name (white noise or a sea state)."""
    presets = all_disturbance_presets()
    if not isinstance(name, str) or name not in presets:
        raise ConfigError("disturbance", name, f"unknown preset; allowed: {sorted(presets)} or a table")
    return presets[name]


def disturbance_from_mapping(data, where: str = "disturbance"):
    """A disturbance from its table: a :class:`WhiteNoise`, or a sea state (``type = "sea"``)."""
    from ..config import config_from_mapping

    if isinstance(data, str):
        return disturbance_preset(data)
    if isinstance(data, dict) and data.get("type") == "sea":
        return sea_from_mapping(data, where)
    if isinstance(data, dict) and "type" in data:
        raise ConfigError(f"{where}.type", data["type"], "must be 'sea' (or left out for the white noise)")
    return config_from_mapping(WhiteNoise, data, where)
