"""The online encounter-frequency estimator: its high-pass against SciPy, a known narrow-band process, a real sea."""

import math

import numpy as np
import pytest
from scipy import signal

from adpilot.control.wave_estimator import EncounterFrequencyEstimator, highpass_coefficients
from adpilot.errors import ConfigError


@pytest.mark.parametrize(("cutoff", "h"), [(0.3, 0.5), (0.05, 0.1), (1.0, 1.0)])
def test_the_high_pass_is_scipys_butterworth(cutoff, h):
    b, a = highpass_coefficients(cutoff, h)
    bs, as_ = signal.butter(2, cutoff / (math.pi / h), btype="high")  # SciPy pre-warps the same way
    np.testing.assert_allclose(b, bs, rtol=1e-12)
    np.testing.assert_allclose(a, as_, rtol=1e-12)
    _, g = signal.freqz(b, a, worN=[cutoff * h])
    assert abs(g[0]) == pytest.approx(1 / math.sqrt(2), rel=1e-9)


def _resonance(omega, zeta, h, n, seed):
    """The sampled velocity of a lightly damped resonator driven by white noise, plus a slow random walk."""
    from scipy.linalg import expm

    rng = np.random.default_rng(seed)
    M = np.zeros((3, 3))
    M[:2, :2] = [[0.0, 1.0], [-(omega**2), -2 * zeta * omega]]
    M[1, 2] = 1.0
    E = expm(M * h)  # zero-order-hold discretisation of the resonator
    A, B = E[:2, :2], E[:2, 2]
    x = np.zeros(2)
    y = np.empty(n)
    for k in range(n):
        x = A @ x + B * rng.normal()
        y[k] = x[1]
    y = 0.01 * y / np.std(y)  # 0.6° of wave yaw
    return y + 0.0005 * np.cumsum(rng.normal(size=n))  # and the ship's slow heading wander


@pytest.mark.parametrize("omega", [0.5, 0.9, 1.5])
def test_a_narrow_band_process_gives_its_frequency(omega):
    h = 0.5
    est = EncounterFrequencyEstimator(h)
    for v in _resonance(omega, 0.1, h, 2400, seed=int(omega * 10)):
        w = est.update(float(v))
    assert w == pytest.approx(omega, rel=0.1)  # measured: -8 % at 0.5 rad/s (near the cutoff), +9 % at 0.9
    assert est.update(math.nan) == w  # a lost heading keeps the estimate


def test_it_follows_the_sea_from_the_compass_alone():
    from adpilot.control.heading_filter import notch_frequency
    from adpilot.plant.sea import wave_filter_design
    from adpilot.sim import RunSpec, run

    spec = RunSpec.create("pid-tuned", scenario="course-keeping", rudder="solas", dt_s=0.05, disturbance="ss4",
                          ship="kvlcc2", time_scale="ship")  # fmt: skip
    r = run(spec)
    compass = r.heading + r.diagnostics["wave_yaw"]
    sea = spec.disturbance
    ws, _ = wave_filter_design(sea.hs_m, sea.tp_s, sea.gamma)
    true = notch_frequency(ws, spec.plant().particulars.speed_mps, math.radians(sea.wave_from_deg) + math.pi, 0.0)
    est = EncounterFrequencyEstimator(0.5)
    m = round(0.5 / spec.dt_s)
    out = np.array([est.update(float(x)) for x in compass[::m]])
    assert abs(out[-1] / true - 1) <= 0.1
    assert abs(out[0] / true - 1) > 0.2  # it started far from it (0.6 rad/s)


@pytest.mark.parametrize(
    ("kw", "field"),
    [({"period_s": 0.0}, "period_s"), ({"period_s": 0.5, "cutoff_radps": 10.0}, "cutoff_radps"),
     ({"period_s": 0.5, "memory_s": -1}, "memory_s"), ({"period_s": 0.5, "initial_radps": 0.01}, "initial_radps")],
)  # fmt: skip
def test_bad_settings_are_one_line_errors(kw, field):
    with pytest.raises(ConfigError, match=field):
        EncounterFrequencyEstimator(**kw)
