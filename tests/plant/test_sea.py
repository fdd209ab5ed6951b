"""The sea: spectra, the wave-yaw filter, gusts, wind loads, drift, current — against independent computations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, optimize

from adpilot.errors import ConfigError
from adpilot.plant.sea import (
    BLENDERMANN,
    DAVENPORT_KAPPA,
    GRAVITY,
    SEA_LAYOUT,
    SEA_PRESETS,
    SeaState,
    blendermann_coefficients,
    davenport,
    disturbance_from_mapping,
    disturbance_preset,
    encounter_frequency,
    gauss_markov,
    gust_series,
    jonswap,
    sea_inputs,
    sea_rates,
    wave_filter_design,
    wave_yaw_initial,
    wave_yaw_step,
    wave_yaw_variance,
)
from adpilot.plant.ship import ShipModel
from adpilot.plant.ship.nonlinear import plant_by_name

I = {k: i for i, k in enumerate(SEA_LAYOUT)}  # noqa: E741


@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.3, 5.0])
@pytest.mark.parametrize("hs, tp", [(0.88, 7.5), (3.25, 9.7), (5.0, 12.4)])
def test_jonswap_integral_gives_the_significant_wave_height(hs, tp, gamma):
    m0, _ = integrate.quad(lambda w: float(jonswap(w, hs, tp, gamma)), 0.05, 20.0, limit=400, points=[2 * math.pi / tp])
    assert 4.0 * math.sqrt(m0) == pytest.approx(hs, rel=0.02)  # DNV's normalising factor is a fit (~1 %)


def test_jonswap_with_gamma_one_is_pierson_moskowitz():
    w = np.linspace(0.2, 3.0, 50)
    hs, tp = 2.0, 8.0
    wp = 2 * math.pi / tp
    pm = 5.0 / 16.0 * hs**2 * wp**4 * w**-5 * np.exp(-1.25 * (wp / w) ** 4)
    np.testing.assert_allclose(jonswap(w, hs, tp, 1.0), pm, rtol=1e-12)
    assert jonswap(0.0, hs, tp) == 0.0  # no energy at (or below) zero frequency


def test_the_filter_touches_the_slope_spectrum_at_its_peak():
    hs, tp = 1.88, 8.8
    omega_s, sigma = wave_filter_design(hs, tp)
    slope = lambda w: (w**2 / GRAVITY) ** 2 * jonswap(w, hs, tp)  # noqa: E731
    grid = np.geomspace(0.2, 4.0, 7777)  # the slope spectrum has a second, lower hump near 1.5 ω_p
    w0 = grid[int(np.argmax(slope(grid)))]
    res = optimize.minimize_scalar(lambda w: -float(slope(w)), bounds=(0.95 * w0, 1.05 * w0), method="bounded")
    assert omega_s == pytest.approx(res.x, rel=1e-3)
    assert sigma**2 == pytest.approx(-res.fun, rel=1e-6)
    lam = 0.1
    h = lambda w: 2 * lam * omega_s * sigma * 1j * w / ((1j * w) ** 2 + 2 * lam * omega_s * 1j * w + omega_s**2)  # noqa: E731
    assert abs(h(omega_s)) == pytest.approx(sigma, rel=1e-12)
    # its output variance for unit white noise: ∫|h|² dω / 2π = λ ω σ²
    var, _ = integrate.quad(lambda w: abs(h(w)) ** 2 / math.pi, 0.0, np.inf, limit=400)
    assert var == pytest.approx(wave_yaw_variance(omega_s, sigma, lam), rel=1e-6)


def _sp(omega=1.0, sigma=0.05, lam=0.1, wavelength=1e9, length=100.0, wave_to=0.5 * math.pi):
    sp = np.zeros(len(SEA_LAYOUT))
    sp[I["waves"]], sp[I["omega_s"]], sp[I["sigma"]], sp[I["lam"]] = 1.0, omega, sigma, lam
    sp[I["wavelength"]], sp[I["L"]], sp[I["wave_to"]] = wavelength, length, wave_to
    return sp


@pytest.mark.slow
def test_the_filters_output_variance_matches_its_design():
    sp = _sp()  # beam waves (β = 90°), at rest: ω_e = ω, no attenuation
    rng = np.random.default_rng(1)
    dt, n = 0.02, 1_000_000
    noise = rng.standard_normal(n) / math.sqrt(dt)
    x1, x2, _, _ = wave_yaw_initial(sp, 0.0, 0.0, *rng.standard_normal(2))
    ys = np.empty(n)
    for i in range(n):
        x1, x2, ys[i], _ = wave_yaw_step(sp, x1, x2, noise[i], 0.0, 0.0, dt)
    expected = wave_yaw_variance(1.0, 0.05)
    assert np.var(ys) == pytest.approx(expected, rel=0.06)  # 20 000 s ≈ 300 correlation times: ±~6 %
    assert abs(np.mean(ys)) < 0.1 * math.sqrt(expected)


def test_the_stationary_start_has_the_filters_variance():
    sp = _sp()
    z = np.random.default_rng(2).standard_normal((40_000, 2))
    y = np.array([wave_yaw_initial(sp, 0.0, 0.0, a, b)[2] for a, b in z])
    assert np.var(y) == pytest.approx(wave_yaw_variance(1.0, 0.05), rel=0.03)


def test_wave_yaw_vanishes_in_head_and_following_seas_and_is_attenuated_on_a_long_hull():
    sp = _sp(wave_to=0.0)  # waves travel north: a ship heading north has them from astern
    for psi in (0.0, math.pi):
        _, _, y, r = wave_yaw_initial(sp, psi, 0.0, 1.0, 1.0)
        assert abs(y) < 1e-12 and abs(r) < 1e-12
    beam = wave_yaw_initial(_sp(), 0.0, 0.0, 1.0, 1.0)[2]
    long_hull = wave_yaw_initial(_sp(wavelength=25.0, length=100.0), 0.0, 0.0, 1.0, 1.0)[2]
    assert long_hull == pytest.approx(0.25 * beam, rel=1e-12)  # min(1, λ/L)


def test_encounter_frequency_known_cases():
    w, U = 0.5, 10.0
    assert encounter_frequency(w, U, math.pi) == pytest.approx(0.5 + 0.25 * 10 / 9.81)  # head seas: meet them faster
    assert encounter_frequency(w, U, 0.0) == pytest.approx(0.5 - 0.25 * 10 / 9.81)  # following seas
    assert encounter_frequency(w, U, 0.5 * math.pi) == pytest.approx(w)  # beam seas
    assert encounter_frequency(w, 0.0, 1.0) == pytest.approx(w)  # at rest
    # the filter uses the same ω_e: a ship heading east at 10 m/s, waves travelling west (head seas)
    sp = _sp(omega=w, wave_to=1.5 * math.pi)
    x1, x2 = 1e-3, 0.0
    _, _, _, rate = wave_yaw_step(sp, x1, x2, 0.0, 0.5 * math.pi, U, 1e-9)
    we = encounter_frequency(w, U, math.pi)
    k = 2 * 0.1 * we * 0.05 * abs(math.sin(math.pi))  # head seas: no yaw
    assert rate == pytest.approx(-k * we * we * x1, abs=1e-15)


@pytest.mark.slow
def test_davenport_integral_and_the_gust_series_variance():
    V = 12.0
    low, _ = integrate.quad(lambda f: float(davenport(f, V)), 0.0, 1.0, limit=400, points=[0.001, 0.01, 0.1])
    high, _ = integrate.quad(lambda f: float(davenport(f, V)), 1.0, np.inf, limit=400)
    total = low + high
    assert total == pytest.approx(6.0 * DAVENPORT_KAPPA * V**2, rel=1e-6)
    t = np.arange(0.0, 200_000.0, 1.0)
    g = gust_series(t, V, np.random.default_rng(3))
    assert np.mean(g) == pytest.approx(V, abs=0.2)
    # the harmonic band holds ≥ 97 % of the variance; the realisation's variance is within a few % of it
    assert np.var(g) == pytest.approx(6.0 * DAVENPORT_KAPPA * V**2, rel=0.08)
    assert np.all(gust_series(t[:10], 0.0, np.random.default_rng(0)) == 0.0)


def test_gauss_markov_is_unit_variance_with_its_correlation_time():
    x = gauss_markov(400_000, 0.5, 20.0, np.random.default_rng(4))
    assert np.var(x) == pytest.approx(1.0, rel=0.05)
    lag = 40  # 20 s
    rho = np.corrcoef(x[:-lag], x[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1.0), abs=0.03)


def _mss_blendermann(gamma, kind, af_al):
    """Fossen's MSS blendermann94.m transcribed for γ ≥ 0 (sL = 0)."""
    cdt, bow, stern, delta, _ = BLENDERMANN[kind]
    cdl_af = bow if abs(gamma) <= math.pi / 2 else stern
    cdl = cdl_af * af_al
    den = 1 - 0.5 * delta * (1 - cdl / cdt) * math.sin(2 * gamma) ** 2
    cy = cdt * math.sin(gamma) / den
    return -cdl_af * math.cos(gamma) / den, cy, (0.0 - 0.18 * (gamma - math.pi / 2)) * cy


@pytest.mark.parametrize("kind", ["cargo", "tanker-loaded", "speed-boat"])
def test_blendermann_coefficients_match_mss_and_are_odd_in_the_wind_angle(kind):
    for deg in range(0, 181, 10):
        g = math.radians(deg)
        ours = blendermann_coefficients(g, kind, 0.3)
        np.testing.assert_allclose(ours, _mss_blendermann(g, kind, 0.3), atol=1e-12)
        cx, cy, cn = blendermann_coefficients(-g, kind, 0.3)
        assert (cx, cy, cn) == pytest.approx((ours[0], -ours[1], -ours[2]), abs=1e-12)
    cdt = BLENDERMANN[kind][0]
    assert blendermann_coefficients(math.pi / 2, kind, 0.3)[1] == pytest.approx(cdt)  # beam wind: C_Y = CD_t


def test_wind_from_starboard_pushes_to_port_and_turns_the_bow_away():
    ship = ShipModel()
    sea = SeaState(wind_speed_mps=15.0, wind_from_deg=45.0, gusts=False)
    si = sea_inputs(sea, ship, 10, 0.1, np.random.default_rng(0))
    out = np.zeros(6)
    sea_rates(si.sp, 0.0, 0.0, 0.0, 15.0, 1.0, out)  # at rest, heading north, wind from the starboard bow
    assert out[0] < 0.0 and out[1] < 0.0  # sway to port, yaw to port (bow falls off downwind)
    # the force itself: ½ρ_a V² C_Y A_L through the hull's inverse mass matrix
    cx, cy, cn = blendermann_coefficients(
        -math.radians(45.0), "cargo", ship.particulars.beam_m / ship.particulars.length_m
    )
    L, T = ship.particulars.length_m, ship.particulars.draught_m
    Y = 0.5 * 1.225 * 225.0 * cy * L * T
    N = 0.5 * 1.225 * 225.0 * cn * L * T * L
    X = 0.5 * 1.225 * 225.0 * cx * ship.particulars.beam_m * T
    np.testing.assert_allclose(out[[3, 0, 1]], ship.force_to_acceleration() @ [X, Y, N], rtol=1e-12)


def test_force_to_acceleration_reproduces_the_rudder_column_of_the_linear_model():
    from adpilot.plant.ship.clarke import clarke_derivatives

    ship = ShipModel()
    p = ship.particulars
    d = clarke_derivatives(p)
    q = 0.5 * p.water_density_kgpm3 * p.speed_mps**2
    Y = d.Yd * q * p.length_m**2  # the rudder's force and moment per radian (prime → SI)
    N = d.Nd * q * p.length_m**3
    acc = ship.force_to_acceleration() @ [0.0, Y, N]
    np.testing.assert_allclose(acc[1:], ship.B[:2], rtol=1e-12)


def test_force_to_acceleration_of_the_mariner_matches_its_constant_force_terms():
    plant = plant_by_name("mariner-nl")
    c = np.array(plant.coef)
    from adpilot.plant.ship.abkowitz import ABKOWITZ_LAYOUT, abkowitz_rates

    i = ABKOWITZ_LAYOUT.index("Y0")
    u, v, r = 7.7175, 0.1, 0.002
    base = np.array(abkowitz_rates(c, u, v, r, 0.0))
    eps = 1e-4
    c2 = c.copy()
    c2[i] += eps
    d = np.array(abkowitz_rates(c2, u, v, r, 0.0)) - base
    L = plant.particulars.length_m
    Y = eps * 0.5 * plant.particulars.water_density_kgpm3 * L**2 * (u * u + v * v)
    np.testing.assert_allclose(d, plant.force_to_acceleration() @ [0.0, Y, 0.0], rtol=1e-6)


def test_drift_pushes_down_wave_and_the_current_sets_the_track():
    ship = plant_by_name("kvlcc2-mmg")
    sea = SeaState(hs_m=3.0, tp_s=9.0, wave_from_deg=90.0, current_speed_mps=0.5, current_to_deg=0.0)
    si = sea_inputs(sea, ship, 10, 0.1, np.random.default_rng(0))
    out = np.zeros(6)
    sea_rates(si.sp, 0.0, 8.0, 0.0, 0.0, 1.0, out)  # waves from the east onto a ship heading north
    assert out[0] < 0.0  # pushed west: to port
    p = ship.particulars
    kp = (2 * math.pi / 9.0) ** 2 / GRAVITY
    f0 = p.water_density_kgpm3 * GRAVITY * 9.0 * p.length_m * (1 - math.exp(-2 * kp * p.draught_m)) / 16
    np.testing.assert_allclose(out[[3, 0, 1]], ship.force_to_acceleration() @ [0.0, -f0, 0.0], rtol=1e-12, atol=1e-15)
    assert out[4] == pytest.approx(0.5) and out[5] == pytest.approx(0.0, abs=1e-15)


def test_presets_and_validation():
    assert set(SEA_PRESETS) == {"calm", "ss3", "ss4", "ss5", "ss6"}
    hs = [SEA_PRESETS[k].hs_m for k in ("ss3", "ss4", "ss5", "ss6")]
    assert hs == sorted(hs) and SEA_PRESETS["calm"].is_calm
    assert disturbance_preset("ss4") is SEA_PRESETS["ss4"]
    assert disturbance_from_mapping(SEA_PRESETS["ss5"].to_dict()) == SEA_PRESETS["ss5"]
    assert disturbance_from_mapping({**SEA_PRESETS["ss5"].to_dict(), "noise": "default"}).noise.name == "default"
    for bad, msg in [
        ({"hs_m": -1.0}, "disturbance.hs_m"),
        ({"hs_m": 2.0, "tp_s": 3.0}, "steeper seas break"),
        ({"tp_s": 40.0}, "disturbance.tp_s"),
        ({"wind_speed_mps": math.nan}, "finite"),
        ({"wind_speed_mps": math.inf}, "finite"),
        ({"windage": "submarine"}, "disturbance.windage"),
        ({"gusts": 1}, "disturbance.gusts"),
        ({"current_speed_mps": -0.1}, "disturbance.current_speed_mps"),
        ({"wave_from_deg": math.nan}, "disturbance.wave_from_deg"),
    ]:
        with pytest.raises(ConfigError, match=msg) as e:
            SeaState(**bad)
        assert "\n" not in str(e.value)
    with pytest.raises(ConfigError, match="unknown preset"):
        disturbance_preset("ss9")
    with pytest.raises(ConfigError, match=r"disturbance\.type"):
        disturbance_from_mapping({"type": "tsunami"})
    with pytest.raises(ConfigError, match=r"disturbance\.hs"):
        disturbance_from_mapping({"type": "sea", "hs": 2.0})


def test_the_sea_is_drawn_from_the_seed_alone():
    ship = ShipModel()
    a = sea_inputs(SEA_PRESETS["ss5"], ship, 500, 0.05, np.random.default_rng(7))
    b = sea_inputs(SEA_PRESETS["ss5"], ship, 500, 0.05, np.random.default_rng(7))
    c = sea_inputs(SEA_PRESETS["ss5"], ship, 500, 0.05, np.random.default_rng(8))
    assert np.array_equal(a.sig, b.sig) and a.x0 == b.x0
    assert not np.array_equal(a.sig, c.sig)


def test_the_filters_two_transcriptions_of_its_gain_and_frequency_agree():
    # wave_yaw_step writes out ω_e and K (numba compiles one function); wave_yaw_initial takes them
    # from _wave_omega: both must be the same numbers at any heading and speed
    from adpilot.plant.sea import _wave_omega

    rng = np.random.default_rng(5)
    for _ in range(50):
        sp = _sp(omega=rng.uniform(0.3, 2.0), sigma=rng.uniform(0.01, 0.1), wavelength=rng.uniform(20, 300),
                 length=rng.uniform(5, 400), wave_to=rng.uniform(0, 2 * math.pi))  # fmt: skip
        psi, U = rng.uniform(-4, 4), rng.uniform(0, 15)
        we, k = _wave_omega(sp, psi, U)
        _, _, yaw, _ = wave_yaw_step(sp, 0.0, 1.0, 0.0, psi, U, 0.0)  # dt = 0: the output of x2 = 1 is K
        _, _, _, rate = wave_yaw_step(sp, 1.0, 0.0, 0.0, psi, U, 0.0)  # and of x1 = 1 the rate −K ω_e²
        assert yaw == pytest.approx(k, rel=1e-14, abs=1e-300)
        if k != 0.0:
            assert -rate / k == pytest.approx(we * we, rel=1e-12)
