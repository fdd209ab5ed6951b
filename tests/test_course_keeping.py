"""Course-keeping metrics (adpilot.metrics.course_keeping) against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adpilot.metrics import course_keeping, rudder_reversals


def test_a_sine_rudder_has_the_closed_form_rate_rms_reversals_and_travel():
    t = np.arange(0.0, 600.0 + 1e-9, 0.01)
    A, w = math.radians(5.0), 0.4
    d = A * np.sin(w * t)
    m = course_keeping(t, np.zeros_like(t), 0.0, d)
    assert m["rudder_rate_rms_degps"] == pytest.approx(math.degrees(A * w / math.sqrt(2)), rel=1e-3)
    assert m["rudder_rms_deg"] == pytest.approx(math.degrees(A / math.sqrt(2)), rel=1e-3)
    periods = 600.0 * w / (2 * math.pi)
    assert m["rudder_reversals_per_min"] == pytest.approx(2 * periods / 10.0, abs=0.2)


def test_reversals_ignore_dither_below_the_deadband():
    x = np.radians(0.05) * np.sign(np.sin(np.arange(1000)))  # ±0.05° chatter
    assert rudder_reversals(x) == 0
    assert rudder_reversals(np.radians([0.0, 1.0, 0.0, 1.0, 0.0])) == 3
    assert rudder_reversals(np.radians([0.0, 0.05, 1.0, 0.95, 2.0])) == 0  # a 0.05° back-step is not a reversal


def test_heading_rms_is_of_the_compass_heading_and_wraps():
    t = np.linspace(0.0, 32.0 * math.pi, 16000, endpoint=False)  # 16 whole periods of the wave yaw
    psi = np.full_like(t, math.radians(359.0))
    wy = math.radians(2.0) * np.sin(t)
    m = course_keeping(t, psi, math.radians(1.0), np.zeros_like(t), wy)  # 2° off across north, plus wave yaw
    assert m["heading_mean_error_deg"] == pytest.approx(2.0, abs=1e-3)
    assert m["heading_rms_deg"] == pytest.approx(math.sqrt(4.0 + 2.0), rel=1e-3)
    assert m["wave_yaw_rms_deg"] == pytest.approx(math.sqrt(2.0), rel=1e-3)


def _reversals_by_hand(x, db):
    """Every sample through the hysteresis rule (the definition, without the turning-point shortcut)."""
    n, direction, ext = 0, 0, x[0]
    for val in x[1:]:
        if direction == 0:
            if abs(val - ext) >= db:
                direction, ext = (1 if val > ext else -1), val
        elif direction == 1:
            if val > ext:
                ext = val
            elif ext - val >= db:
                n, direction, ext = n + 1, -1, val
        else:
            if val < ext:
                ext = val
            elif val - ext >= db:
                n, direction, ext = n + 1, 1, val
    return n


@pytest.mark.parametrize("seed", range(5))
def test_reversals_equal_the_sample_by_sample_definition(seed):
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.standard_normal(5000)) * 1e-3
    x[::7] = x[1::7][: x[::7].size]  # flat steps too
    db = math.radians(0.1)
    assert rudder_reversals(x, db) == _reversals_by_hand(x.tolist(), db)
