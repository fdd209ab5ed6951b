"""The wave filters between the compass and the controller: the notch and the observer."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from adpilot.control.heading_filter import (
    NOTCH_ZETA,
    biquad_step,
    notch_coefficients,
    notch_frequency,
    observer_matrices,
    observer_step,
)


def test_notch_coefficients_are_tustins_prewarped_discretisation():
    wn, tc = 1.2, 0.1
    b0, b1, b2, a1, a2 = notch_coefficients(wn, NOTCH_ZETA, tc)
    num, den = signal.bilinear([1.0, 0.0, wn * wn], [1.0, 2 * NOTCH_ZETA * wn, wn * wn], fs=1.0 / tc)
    # scipy's bilinear is not prewarped: compare at the prewarped analog frequency
    k = wn / math.tan(0.5 * wn * tc)
    wa = 2.0 / tc * math.tan(0.5 * wn * tc)  # analog frequency that maps onto wn
    num, den = signal.bilinear([1.0, 0.0, wa * wa], [1.0, 2 * NOTCH_ZETA * wa, wa * wa], fs=1.0 / tc)
    np.testing.assert_allclose([b0, b1, b2], num / den[0], rtol=1e-10)
    np.testing.assert_allclose([a1, a2], den[1:] / den[0], rtol=1e-10)
    assert k == pytest.approx(2.0 / tc * (wn / wa))
    _, h = signal.freqz([b0, b1, b2], [1.0, a1, a2], worN=[0.0, wn * tc])
    assert abs(h[0]) == pytest.approx(1.0, abs=1e-12) and abs(h[1]) < 1e-12  # unity at DC, zero at ω_n


def test_biquad_step_is_the_difference_equation():
    c = notch_coefficients(0.9, NOTCH_ZETA, 0.2)
    x = np.random.default_rng(0).standard_normal(500)
    s = [0.0, 0.0, 0.0, 0.0]
    ours = np.array([biquad_step(c, s, v) for v in x])
    np.testing.assert_allclose(ours, signal.lfilter(c[:3], [1.0, c[3], c[4]], x), rtol=1e-12, atol=1e-14)


def test_a_notch_above_nyquist_or_at_zero_is_the_identity():
    assert notch_coefficients(40.0, NOTCH_ZETA, 0.1) == (1.0, 0.0, 0.0, 0.0, 0.0)
    assert notch_coefficients(0.0, NOTCH_ZETA, 0.1) == (1.0, 0.0, 0.0, 0.0, 0.0)
    assert notch_frequency(1.0, 9.0, math.pi, 0.0) == pytest.approx(abs(1.0 + 9.0 / 9.81))  # following-sea sign


def test_observer_discretisation_matches_scipy_and_it_removes_the_wave_yaw():
    K, T, we, lam, sigma, tc = -0.05, 40.0, 1.1, 0.1, 0.05, 0.2
    m = observer_matrices(K, T, we, lam, sigma, tc)
    Phi = np.array(m[:25]).reshape(5, 5)
    Gam = np.array(m[25:30])
    A = np.zeros((5, 5))
    A[0, 1] = 1.0
    A[1, 0], A[1, 1] = -we * we, -2 * lam * we
    A[2, 3] = 1.0
    A[3, 3], A[3, 4] = -1.0 / T, K / T
    B = np.array([[0.0], [0.0], [0.0], [K / T], [0.0]])
    Ad, Bd, *_ = signal.cont2discrete((A, B, np.eye(5), np.zeros((5, 1))), tc, method="zoh")
    np.testing.assert_allclose(Phi, Ad, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(Gam, Bd[:, 0], rtol=1e-10, atol=1e-14)
    L = np.array(m[30:])
    H = np.array([0.0, 1.0, 1.0, 0.0, 0.0])
    assert np.all(np.abs(np.linalg.eigvals(Phi - np.outer(Phi @ L, H))) < 1.0)  # the error dynamics are stable
    # a steady course of 10° with a wave yaw of 1° at the encounter frequency: the estimate keeps the course
    t = np.arange(0.0, 2000.0, tc)
    y = math.radians(10.0) + math.radians(1.0) * np.sin(we * t)
    x = [0.0] * 5
    est = []
    for i, yi in enumerate(y):
        observer_step(m, x, float(yi), 0.0, i == 0)
        est.append(x[2])
    est = np.degrees(np.array(est[len(est) // 2 :]))
    assert np.mean(est) == pytest.approx(10.0, abs=0.05)
    assert np.std(est) < 0.2 * (1.0 / math.sqrt(2.0))  # ≥ 5× less wave yaw than the compass
