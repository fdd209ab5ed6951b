import math

import pytest

from adpilot.errors import ConfigError
from adpilot.plant.actuator import RUDDER_PRESETS, RudderLimits, actuator_step, rudder_preset


def test_presets():
    f = rudder_preset("fast")
    assert math.degrees(f.max_angle_rad) == pytest.approx(35.0)
    assert math.degrees(f.max_rate_radps) == pytest.approx(7.0)
    s = rudder_preset("solas")
    assert math.degrees(s.max_rate_radps) == pytest.approx(2.32)
    assert RUDDER_PRESETS["unlimited"].unlimited and not f.unlimited


def test_rate_limit_and_saturation():
    f = rudder_preset("fast")
    d, dt = 0.0, 0.01
    traj = []
    for _ in range(1000):
        d = actuator_step(d, math.radians(90.0), dt, f.max_angle_rad, f.max_rate_radps, 0.0)
        traj.append(d)
    # moves at exactly 7 deg/s, then stops at 35 deg
    assert math.degrees(traj[99]) == pytest.approx(7.0, rel=1e-9)
    assert math.degrees(traj[-1]) == pytest.approx(35.0, rel=1e-12)
    assert max(traj) <= f.max_angle_rad + 1e-15
    steps = [b - a for a, b in zip([0.0, *traj[:-1]], traj)]
    assert max(steps) <= f.max_rate_radps * dt * (1 + 1e-12)


def test_servo_lag_is_first_order():
    tau, dt = 2.0, 0.01
    d = 0.0
    for _ in range(200):  # 2 s = one time constant
        d = actuator_step(d, 1.0, dt, math.inf, math.inf, tau)
    assert d == pytest.approx(1 - math.exp(-1), rel=1e-12)


def test_rejects_bad_limits():
    with pytest.raises(ConfigError, match="max_angle"):
        RudderLimits(max_angle_rad=0.0)
    with pytest.raises(ConfigError, match="servo_time_constant"):
        RudderLimits(servo_time_constant_s=-1.0)
    with pytest.raises(ConfigError, match="unknown preset"):
        rudder_preset("slow")
