"""The simulated ship on its own (no sockets): its internal controller is the simulator's, bit for bit;
targets and orders from the wire; what it writes; a controller that raises; determinism."""

import math

import numpy as np
import pytest

from adpilot.sim import RunSpec, run
from adpilot.wire import nmea
from adpilot.wire.sil import SilConfig, SilShip

R = math.radians


def drive(ship: SilShip, on_instant=None) -> list[str]:
    """Run the ship to its end the way run_sil does, without a clock; returns what it wrote."""
    out = []
    while not ship.done:
        if not ship.check_range():
            break
        out += ship.sentences_now()
        ship.act_internal()
        if on_instant is not None:
            on_instant(ship)
        ship.step_to(ship.next_event())
    return out


def spec(**kw):
    return RunSpec.create("pid-nomoto", rudder="fast", disturbance="none", **{"simulation.time_scale": "ship", **kw})


def test_the_internal_controller_is_the_simulators_bit_for_bit():
    s = spec()
    ship = SilShip(s, SilConfig(), duration_s=60.0, target_rad=R(30))
    drive(ship)
    res = ship.result()
    sc = {"name": "s", "duration_s": 60.0, "setpoint": [{"t_s": 0.0, "heading_deg": 30.0}]}
    ref = run(RunSpec.from_dict({**s.to_dict(), "scenario": sc}), "python")
    assert np.array_equal(res.states, ref.states) and np.array_equal(res.rudder, ref.rudder)


def test_apb_starts_a_leg_and_ror_steers_with_the_wire_sign():
    ship = SilShip(spec(), SilConfig(rudder_source="external"), duration_s=20.0)
    assert ship.rudder_sign == -1.0

    def plotter_and_autopilot(sh):
        if sh.k == round(5.0 / sh.dt):
            sh.on_message(nmea.parse(nmea.apb("GP", R(350.0))))  # -10°, the short way round
        sh.on_message(nmea.parse(nmea.ror("AP", R(-5.0))))  # 5° to port on the wire

    drive(ship, plotter_and_autopilot)
    res = ship.result()
    assert res.legs[1][0] == pytest.approx(5.0) and math.degrees(res.legs[1][2]) == pytest.approx(-10.0)
    assert math.degrees(res.rudder_cmd[10]) == pytest.approx(5.0)  # project sign: δ = rudder_sign × wire
    assert res.heading[-1] < 0  # and the ship turned to port
    assert ship.orders_received > 0 and res.engine == "sil"


def test_the_instruments_write_what_the_ship_does_at_their_periods():
    cfg = SilConfig(sentences=("HDT", "ROT", "RSA", "RMC"), sensor_period_s=0.1, position_period_s=1.0)
    ship = SilShip(spec(), cfg, duration_s=10.0, initial_heading_rad=R(100), target_rad=R(120))
    lines = drive(ship)
    kinds = [ln[3:6] for ln in lines]
    assert kinds.count("HDT") == kinds.count("ROT") == kinds.count("RSA") == 100
    assert kinds.count("RMC") == 10
    res = ship.result()
    hdt = [nmea.parse(ln).heading_rad for ln in lines if "HDT" in ln]
    assert math.degrees(hdt[-1]) == pytest.approx(math.degrees(res.heading[-11]), abs=0.005)
    rmc = [nmea.parse(ln) for ln in lines if "RMC" in ln]
    assert rmc[-1].speed_mps == pytest.approx(9.0, rel=0.02)  # the paper's ship at 9 m/s


def test_noise_and_drops_are_deterministic_by_seed():
    cfg = SilConfig(heading_noise_rad=R(0.5), drop=0.2)
    a = drive(SilShip(spec(seed=3), cfg, duration_s=5.0))
    b = drive(SilShip(spec(seed=3), cfg, duration_s=5.0))
    c = drive(SilShip(spec(seed=4), cfg, duration_s=5.0))
    assert a == b and a != c


def test_a_controller_that_raises_is_recorded_and_the_ship_goes_on():
    ship = SilShip(spec(), SilConfig(), duration_s=5.0, target_rad=R(30))

    def boom(obs):
        raise ZeroDivisionError("in the controller")

    ship.controller.act = boom
    drive(ship)
    res = ship.result()
    assert ship.done and res.t[-1] == pytest.approx(5.0)
    assert res.events[0].startswith("controller-failure at t = 0.000 s: controller raised ZeroDivisionError")
    assert np.all(res.rudder_cmd == 0.0)


def test_a_ship_that_turns_round_and_round_keeps_its_record():
    ship = SilShip(spec(), SilConfig(rudder_source="external"), duration_s=200.0)
    heading = [0.0]

    def plotter(sh):  # a new course 120° further round every 20 s: 1200° in all
        if sh.k % round(20.0 / sh.dt) == 0 and sh.k:
            heading[0] += 120.0
            sh.on_message(nmea.parse(nmea.apb("GP", R(heading[0] % 360.0))))
        sh.order = -R(35.0)  # hard over: the ship turns to starboard all the time

    drive(ship, plotter)
    res = ship.result()
    assert len(res.legs) == 10 and res.t[-1] == pytest.approx(200.0)
    assert any("mod 360" in e for e in res.events)
