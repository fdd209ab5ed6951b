"""The autopilot's decisions on a fake clock: control instants, the watchdog's timing, nothing sent in
standby, targets (APB, HSC, magnetic with variation), limits, the log of every order, the controller
seeing what the simulator would show it."""

import math

import numpy as np
import pytest

from adpilot.control.base import Observation, wrap_angle
from adpilot.errors import ConfigError
from adpilot.sim import RunSpec
from adpilot.wire import nmea
from adpilot.wire.autopilot import Autopilot, AutopilotConfig, operator_command

R = math.radians


class Recorder:
    """A controller that records what it is shown and returns a fixed command."""

    def __init__(self, period=0.1, cmd=0.1):
        from adpilot.control.base import ControlContext

        self.context = ControlContext(control_period_s=period, rudder_sign=-1.0)
        self.cmd = cmd
        self.seen: list[Observation] = []
        self.learned = 0
        self.failure = None

    def begin_episode(self, rng=None):
        pass

    def act(self, obs):
        self.seen.append(obs)
        return self.cmd

    def learn(self, *a):
        self.learned += 1
        return {}

    def take_failure(self):
        return None

    def config(self):
        return {"name": "recorder"}


def make(cmd=0.1, period=0.1, **kw):
    log = []
    alarms = []
    ctrl = Recorder(period, cmd)
    ap = Autopilot(ctrl, AutopilotConfig(**kw), log=log.append, alarm=alarms.append)
    return ap, ctrl, log, alarms


def orders(lines):
    return [math.degrees(nmea.parse(s).order_rad) for s in lines if "ROR" in s]


def test_one_order_per_control_period_from_the_freshest_heading():
    ap, ctrl, log, _ = make(period=0.1, heading_rad=R(30))
    ap.engage(0.0)
    sent = []
    for i in range(50):  # a 50 Hz compass, a 10 Hz controller
        sent += ap.on_line(nmea.hdt("HE", R(10 + 0.01 * i), 2), 0.001 + 0.02 * i)
    assert len(orders(sent)) == 10
    # each order is computed from the heading that triggered it
    assert [round(math.degrees(o.heading), 2) for o in ctrl.seen] == [round(10 + 0.05 * i, 2) for i in range(10)]
    assert all(o.error == pytest.approx(wrap_angle(R(30) - o.heading)) for o in ctrl.seen)
    assert len([r for r in log if r["why"] == "order"]) == 10  # every order is logged


def test_the_order_is_on_the_wires_sign_and_limited():
    # the controller asks +50° (δ > 0 turns the paper's ship to port): the wire says port, limited to 20°
    ap, _, log, _ = make(cmd=R(50), rudder_limit_rad=R(20), heading_rad=0.0)
    ap.engage(0.0)
    out = ap.on_line(nmea.hdt("HE", R(5)), 0.01)
    assert orders(out) == [pytest.approx(-20.0)]
    rec = [r for r in log if r["why"] == "order"][-1]
    assert rec["limited"] and rec["command_deg"] == pytest.approx(50) and rec["order_deg"] == pytest.approx(20)
    # the operator's status line prints what went on the wire (port −), not the project's sign
    from collections import Counter
    from types import SimpleNamespace

    from adpilot.wire.autopilot import status_line

    line = status_line(ap, SimpleNamespace(counters=Counter(), connected=1))
    assert "order -20.0° (starboard +, as on the wire)" in line


def test_rate_from_rot_else_from_the_headings_and_rudder_feedback_from_rsa():
    ap, ctrl, log, _ = make(period=0.1, heading_rad=0.0)
    ap.engage(0.0)
    ap.on_line(nmea.hdt("HE", R(10)), 0.0)
    ap.on_line(nmea.hdt("HE", R(10.5)), 0.1)  # no ROT: 5 °/s from the two headings
    assert math.degrees(ctrl.seen[-1].yaw_rate) == pytest.approx(5.0)
    assert log[-1]["rate_from"] == "heading"
    ap.on_line(nmea.rot("TI", R(-2.0)), 0.15)
    ap.on_line(nmea.rsa("RC", R(7.0)), 0.15)
    ap.on_line(nmea.hdt("HE", R(10.6)), 0.2)
    assert math.degrees(ctrl.seen[-1].yaw_rate) == pytest.approx(-2.0, abs=1e-3)
    assert log[-1]["rate_from"] == "ROT" and log[-1]["rudder_deg"] == pytest.approx(-7.0)  # project sign
    assert ctrl.learned == 2  # learn before each act but the first, as in the simulator


def test_watchdog_midships_and_one_alarm_within_its_time_then_recovery():
    ap, _, log, alarms = make(period=0.1, watchdog_s=0.5, heading_rad=0.0)
    ap.engage(0.0)
    assert orders(ap.on_line(nmea.hdt("HE", R(3)), 0.0)) != []
    assert ap.tick(0.5) == [] and not ap.alarmed  # exactly the watchdog's age: still fresh
    out = ap.tick(0.5001)
    assert orders(out) == [0.0] and ap.alarmed and len(alarms) == 1 and "midships" in alarms[0]
    assert ap.tick(0.55) == []  # repeated once per control period, not at every tick
    assert orders(ap.tick(0.61)) == [0.0]
    assert len(alarms) == 1
    assert [r["why"] for r in log].count("watchdog") == 1
    assert ap.next_wakeup(0.61) == pytest.approx(0.1)
    ap.on_line(nmea.hdt("HE", R(4)), 0.7)  # the heading is back: control resumes
    assert not ap.alarmed and log[-2]["why"] == "heading-restored" and log[-1]["why"] == "order"


def test_a_stale_heading_is_never_used_after_the_watchdog():
    ap, ctrl, _, _ = make(period=0.1, watchdog_s=0.5, heading_rad=0.0)
    ap.engage(0.0)
    ap.on_line(nmea.hdt("HE", R(3)), 0.0)
    n = len(ctrl.seen)
    for t in (0.6, 0.8, 1.0, 2.0):
        assert orders(ap.tick(t)) in ([], [0.0])
    assert len(ctrl.seen) == n  # the controller was not asked again


def test_no_heading_at_all_after_engage_trips_the_watchdog():
    ap, _, _, alarms = make(watchdog_s=1.0)
    ap.engage(10.0)
    assert ap.tick(10.9) == []
    assert orders(ap.tick(11.01)) == [0.0] and "since engaged" in alarms[0]


def test_nothing_is_sent_in_standby_and_after_disengage():
    ap, _ctrl, log, _ = make(heading_rad=0.0, watchdog_s=0.2)
    for t in (0.0, 0.2, 0.4):  # never engaged
        assert ap.on_line(nmea.hdt("HE", R(1)), t) == [] and ap.tick(t + 0.1) == []
    ap.engage(1.0)
    assert orders(ap.on_line(nmea.hdt("HE", R(1)), 1.0))
    ap.disengage(1.05)
    for t in (1.1, 1.5, 3.0, 9.0):
        assert ap.on_line(nmea.hdt("HE", R(2)), t) == [] and ap.tick(t) == []
    assert log[-1]["why"] == "disengage"


def test_targets_from_apb_hsc_magnetic_and_the_heading_at_engage():
    ap, _ctrl, log, _ = make()
    ap.engage(0.0)
    ap.on_line(nmea.hdt("HE", R(123.0)), 0.0)
    assert math.degrees(ap.target) == pytest.approx(123.0) and ap.target_source == "heading at engage"
    ap.on_line(nmea.apb("GP", R(200.0)), 0.05)
    assert math.degrees(ap.target) == pytest.approx(200.0) and ap.target_source == "APB"
    ap.on_line(nmea.apb("GP", R(10.0), valid=False), 0.06)  # a warning flag: ignored, counted
    assert math.degrees(ap.target) == pytest.approx(200.0) and ap.counters["target-invalid"] == 1
    ap.on_line(nmea.hsc("GP", R(250.0)), 0.07)
    assert math.degrees(ap.target) == pytest.approx(250.0) and ap.target_source == "HSC"
    # magnetic: HDG gives its own variation; HDM needs one known
    magnetic_apb = nmea.sentence("GP", "APB", "A,A,0.0,R,N,V,V,90.0,M,DEST,90.0,M,90.0,M".split(","))
    ap.on_line(magnetic_apb, 0.08)
    assert ap.counters["magnetic-without-variation"] == 1
    ap.on_line(nmea.hdg("HC", R(120.0), R(-5.0)), 0.09)  # variation 5° W
    ap.on_line(magnetic_apb, 0.1)
    assert math.degrees(ap.target) == pytest.approx(85.0, abs=0.06)
    assert [r["source"] for r in log if r["why"] == "target"] == ["heading at engage", "APB", "HSC", "APB"]


def test_a_fixed_heading_is_not_overridden_by_the_bus():
    ap, _, _, _ = make(heading_rad=R(45))
    ap.on_line(nmea.apb("GP", R(200.0)), 0.0)
    assert math.degrees(ap.target) == pytest.approx(45.0)


def test_heading_clock_counts_one_period_per_heading():
    ap, ctrl, _, _ = make(period=0.05, clock="heading", heading_rad=0.0)
    ap.engage(0.0)
    for i in range(20):  # all at once on the wall clock (a simulator in lockstep)
        ap.on_line(nmea.hdt("HE", R(i * 0.1), 2), 1.0)
    assert len(ctrl.seen) == 20 and [o.t for o in ctrl.seen] == pytest.approx([0.05 * i for i in range(20)])
    assert math.degrees(ctrl.seen[-1].yaw_rate) == pytest.approx(2.0)  # 0.1° per 0.05 s


def test_a_non_finite_command_goes_to_midships():
    ap, _, log, _ = make(cmd=math.nan, heading_rad=0.0)
    ap.engage(0.0)
    assert orders(ap.on_line(nmea.hdt("HE", R(1)), 0.0)) == [0.0]
    assert "non-finite" in log[-1]["failure"] and ap.counters["controller-failures"] == 1


def test_a_controller_that_raises_gets_midships_and_an_alarm_and_the_autopilot_goes_on():
    ap, ctrl, log, alarms = make(heading_rad=0.0)

    def boom(obs):
        raise FloatingPointError("overflow in the critic")

    ctrl.act = boom
    ap.engage(0.0)
    assert orders(ap.on_line(nmea.hdt("HE", R(1)), 0.0)) == [0.0]
    assert orders(ap.on_line(nmea.hdt("HE", R(1)), 0.2)) == [0.0]
    assert "FloatingPointError" in log[-1]["failure"] and ap.counters["controller-exceptions"] == 2
    assert len(alarms) == 1 and "overflow" in alarms[0]


@pytest.mark.parametrize("ratio", [1.0, 2.5, 0.4])
def test_the_wave_notch_passes_the_heading_as_its_frequency_response_says(ratio):
    from scipy.signal import freqz

    from adpilot.control.heading_filter import NOTCH_ZETA, notch_coefficients

    period, wave_t = 0.1, 8.0
    ap, ctrl, _, _ = make(period=period, clock="heading", heading_rad=R(10), wave_period_s=wave_t)
    ap.engage(0.0)
    w = ratio * 2 * math.pi / wave_t  # the wave yaw's frequency
    n = 3000
    for k in range(n):
        ap.on_line(nmea.hdt("HE", R(10.0 + 3.0 * math.sin(w * k * period)), 4), 0.0)
    seen = np.degrees([o.heading for o in ctrl.seen[n // 2 :]]) - 10.0
    b0, b1, b2, a1, a2 = notch_coefficients(2 * math.pi / wave_t, NOTCH_ZETA, period)
    _, h = freqz([b0, b1, b2], [1.0, a1, a2], worN=[w * period])
    amplitude = 0.5 * (seen.max() - seen.min())
    assert amplitude == pytest.approx(3.0 * abs(h[0]), abs=0.01)  # (0.0001° sentences)
    if ratio == 1.0:
        assert amplitude < 0.02  # at the encounter frequency the wave yaw is gone


@pytest.mark.parametrize("kind", ["notch", "observer"])
def test_the_wave_filter_finds_the_wave_period_itself(kind):
    # nobody types the wave period: a 2° wave yaw at 0.8 rad/s on a 10° course, the estimator (sampled
    # every 0.5 s) finds its frequency from the heading alone and the filter takes the yaw out
    from adpilot.control.wave_estimator import EST_OMEGA

    period, w = 0.1, 0.8
    ap, ctrl, _, _ = make(period=period, clock="heading", heading_rad=R(10), wave_filter=kind)
    ap.engage(0.0)
    rng = np.random.default_rng(0)
    n = 6000  # ten minutes
    phase = np.cumsum(w * period + 0.02 * rng.normal(size=n))  # a narrow band around w
    for k in range(n):
        ap.on_line(nmea.hdt("HE", R(10.0 + 2.0 * math.sin(phase[k])), 4), 0.0)
    assert ap.wave[1][EST_OMEGA] == pytest.approx(w, rel=0.05)
    seen = np.degrees(np.unwrap([o.heading for o in ctrl.seen[-1200:]])) - 10.0  # the last two minutes
    assert np.sqrt(np.mean(seen**2)) < 0.25 * 2.0 / math.sqrt(2)  # the wave yaw down by 4× or more


def test_a_notch_above_nyquist_is_refused():
    with pytest.raises(ConfigError) as e:
        make(period=0.5, wave_period_s=1.0)
    assert e.value.field == "--wave-period-s" and "Nyquist" in str(e.value)


def test_operator_commands():
    ap, _, _, _ = make()
    assert operator_command(ap, "engage", 0.0) == "engaged" and ap.engaged
    ap.on_line(nmea.hdt("HE", R(100)), 0.0)
    assert operator_command(ap, "+10", 0.1) == "heading 110.0"
    assert operator_command(ap, "heading -5", 0.2) == "heading 355.0"
    assert "unknown" in operator_command(ap, "fly", 0.3)
    assert operator_command(ap, "standby", 0.4) == "disengaged" and not ap.engaged


def test_a_real_controller_sees_on_the_wire_what_it_sees_in_the_simulator():
    spec = RunSpec.create("pid-nomoto", rudder="fast")
    ctrl = spec.build_controller()
    import numpy as np

    ctrl.reset(np.random.default_rng(0))
    ap = Autopilot(ctrl, AutopilotConfig(heading_rad=R(30), clock="heading", rudder_limit_rad=R(35)))
    ap.engage(0.0)
    twin = spec.build_controller()
    twin.reset(np.random.default_rng(0))
    for i, (h, r) in enumerate([(0.0, 0.0), (0.5, 0.2), (1.2, 0.3)]):
        ap.on_line(nmea.rot("TI", R(r)), 0.0)
        out = ap.on_line(nmea.hdt("HE", R(h), 2), 0.0)
        obs = Observation(i * twin.context.control_period_s, R(h), R(r), 0.0, R(30), 0.0, R(30 - h), -R(r))
        want = min(max(twin.act(obs), -R(35)), R(35))
        assert nmea.parse(out[0]).order_rad == pytest.approx(nmea.to_wire_rudder(want, -1.0), abs=R(0.005))


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"talker": "x"}, "--talker"),
        ({"watchdog_s": 0.0}, "--watchdog-s"),
        ({"watchdog_s": math.nan}, "--watchdog-s"),
        ({"rudder_limit_rad": -0.1}, "--rudder-limit-deg"),
        ({"time_factor": 0.0}, "--time-factor"),
        ({"heading_rad": math.inf}, "--heading-deg"),
        ({"clock": "sun"}, "--clock"),
        ({"wave_period_s": -1.0}, "--wave-period-s"),
        ({"wave_filter": "kalman"}, "--wave-filter"),
        ({"wave_filter": "notch", "wave_period_s": 8.0}, "--wave-filter"),
    ],
)
def test_bad_settings_name_their_flag(kw, field):
    with pytest.raises(ConfigError) as e:
        AutopilotConfig(**kw)
    assert e.value.field == field
