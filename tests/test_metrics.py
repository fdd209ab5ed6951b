import math

import numpy as np
import pytest

from adpilot.control import ControlContext, Controller
from adpilot.errors import ConfigError
from adpilot.metrics import LEG_METRIC_NAMES, leg_metrics, step_info
from adpilot.plant.disturbance import DISTURBANCE_PRESETS
from adpilot.sim.scenarios import Scenario
from adpilot.simulate import simulate

PC_FIELDS = {
    "rise_time": "RiseTime",
    "settling_time": "SettlingTime",
    "settling_min": "SettlingMin",
    "settling_max": "SettlingMax",
    "overshoot": "Overshoot",
    "undershoot": "Undershoot",
    "peak": "Peak",
    "peak_time": "PeakTime",
    "steady_state_value": "SteadyStateValue",
}


def second_order(zeta, wn=1.0, T=30.0, n=3001, gain=1.0):
    t = np.linspace(0.0, T, n)
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
    return t, gain * y


@pytest.mark.parametrize("zeta", [0.1, 0.3, 0.5, 0.7, 0.95])
@pytest.mark.parametrize("gain", [1.0, 2.5, -1.7])
def test_python_control_convention_equals_control_step_info(zeta, gain):
    control = pytest.importorskip("control")
    t, y = second_order(zeta, gain=gain, T=40.0)
    ref = control.step_info(y, t)
    ours = step_info(t, y, convention="python-control")
    for a, b in PC_FIELDS.items():  # for either sign of the step, peak included (|y| for a step down)
        assert getattr(ours, a) == pytest.approx(ref[b], rel=1e-12, abs=1e-12), a


def test_python_control_convention_on_a_simulated_ship_response():
    control = pytest.importorskip("control")
    from adpilot.control import make_controller
    from adpilot.sim.scenarios import SCENARIOS

    r = simulate(make_controller("pid-paper"), SCENARIOS["turn-90"], seed=1)
    ref = control.step_info(r.heading, r.t)
    ours = step_info(r.t, r.heading, convention="python-control")
    for a, b in PC_FIELDS.items():
        assert getattr(ours, a) == pytest.approx(ref[b], rel=1e-12, abs=1e-12), a


@pytest.mark.parametrize("zeta", [0.2, 0.4, 0.6])
def test_paper_convention_known_second_order_answers(zeta):
    t, y = second_order(zeta, T=200.0, n=200001)
    s = step_info(t, y)
    wd = math.sqrt(1 - zeta**2)
    assert s.overshoot == pytest.approx(100 * math.exp(-zeta * math.pi / wd), rel=1e-6)
    assert s.peak_time == pytest.approx(math.pi / wd, abs=2e-3)
    assert s.peak == pytest.approx(1 + math.exp(-zeta * math.pi / wd), rel=1e-7)
    # rise 0→100 %: first time y = 1, i.e. cos(wd t) + ζ/wd sin(wd t) = 0
    tr = (math.pi - math.atan(wd / zeta)) / wd
    assert s.rise_time == pytest.approx(tr, abs=1e-6)
    # delay (50 %): solve on a fine grid independently
    tf = np.linspace(0, 5, 2_000_001)
    _, yf = second_order(zeta, T=5.0, n=tf.size)
    assert s.delay_time == pytest.approx(tf[np.argmax(yf >= 0.5)], abs=1e-5)
    # settling into ±2 %: last time the envelope-bounded response leaves the band
    out = np.nonzero(np.abs(y - 1) >= 0.02)[0]
    assert s.settling_time == pytest.approx(t[out[-1]], abs=2e-3)


def test_step_down_and_offset_are_mirror_images():
    t, y = second_order(0.3, T=40.0)
    up = step_info(t, y)
    down = step_info(t, 90.0 - 90.0 * y)  # 90° → 0°
    off = step_info(t, 10.0 + 80.0 * y)  # 10° → 90°
    for name in ("rise_time", "settling_time", "overshoot", "peak_time", "delay_time", "undershoot"):
        assert getattr(down, name) == pytest.approx(getattr(up, name), rel=1e-9, abs=1e-12), name
        assert getattr(off, name) == pytest.approx(getattr(up, name), rel=1e-9, abs=1e-12), name
    # the peak of a step down is the lowest value reached
    assert down.peak == pytest.approx(90.0 - 90.0 * up.peak)
    pc_down = step_info(t, 90.0 - 90.0 * y, convention="python-control")
    pc_up = step_info(t, y, convention="python-control")
    assert pc_down.overshoot == pytest.approx(pc_up.overshoot)
    assert pc_down.rise_time == pytest.approx(pc_up.rise_time)
    # python-control's peak is the magnitude of the largest excursion, shifted by the initial value
    assert pc_down.peak == pytest.approx(90.0 + 90.0 * pc_up.peak)


def test_explicit_zero_final_value_is_honoured():
    t, y = second_order(0.5, T=40.0)
    y = 1.0 - y  # 1 → 0
    s = step_info(t, y, final_value=0.0)
    assert s.steady_state_value == 0.0 and math.isfinite(s.rise_time)


def test_never_reaches_and_never_settles_give_nan_with_reason():
    t = np.linspace(0, 10, 101)
    y = 0.4 * (1 - np.exp(-t))  # never reaches 50 % of a step to 1
    s = step_info(t, y, final_value=1.0)
    assert math.isnan(s.delay_time) and "50 %" in s.reasons["delay_time"]
    assert math.isnan(s.rise_time) and "never reaches" in s.reasons["rise_time"]
    assert math.isnan(s.settling_time) and "not settled" in s.reasons["settling_time"]
    z = step_info(t, np.zeros_like(t))
    assert math.isnan(z.overshoot) and "zero step" in z.reasons["overshoot"]
    with pytest.raises(ConfigError, match="convention"):
        step_info(t, y, convention="matlab")


class Slow(Controller):
    """Creeps toward the target: reaches 60 % of the step in a 50 s leg."""

    def act(self, obs):
        return -0.002 * math.copysign(1.0, obs.error)


def test_leg_metrics_unsettled_leg_is_nan_not_a_number_relative_to_the_end():
    sc = Scenario("s", ((0.0, math.radians(90.0)),), 50.0)
    r = simulate(Slow(ControlContext()), sc, disturbance=DISTURBANCE_PRESETS["none"])
    (leg,) = leg_metrics(r)
    assert leg["final_value_source"].startswith("set-point")
    assert math.isnan(leg["settling_time_s"]) and "not settled" in leg["reasons"]["settling_time_s"]
    assert math.isnan(leg["rise_time_s"])
    assert set(LEG_METRIC_NAMES) <= set(leg)


def test_leg_metrics_errors_and_effort():
    from adpilot.control import make_controller
    from adpilot.sim.scenarios import SCENARIOS

    r = simulate(make_controller("pid-paper"), SCENARIOS["narrow-river"], seed=0)
    legs = leg_metrics(r)
    assert [round(leg["setpoint_deg"]) for leg in legs] == [90, 0, 90]
    # leg 1 (90° → 0°) is a step down: the same PID gives nearly the same overshoot
    assert legs[1]["overshoot_pct"] == pytest.approx(legs[0]["overshoot_pct"], rel=0.1)
    assert legs[1]["max_response_deg"] < 0  # it swings past north
    # IAE of the first leg against an independent trapezoid
    i1 = 5000
    e = np.abs(r.error[: i1 + 1])
    assert legs[0]["iae_rad_s"] == pytest.approx(np.trapezoid(e, r.t[: i1 + 1]), rel=1e-12)
    assert legs[0]["max_rudder_deg"] == pytest.approx(np.degrees(np.abs(r.rudder[:i1]).max()))
