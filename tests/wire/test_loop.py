"""The closed loop over loopback TCP: ``adpilot autopilot`` ↔ ``adpilot sil``, a 30° course change set
by an APB sentence, on two hulls far apart (the paper's 180 m ship and a 6 m USV), against the same
controller's settling time in the simulator."""

import pytest

from adpilot.wire.loopback import closed_loop

CASES = [
    # (ship, ship time of the APB [s], run length [s])
    ("paper", 10.0, 100.0),
    ("usv-6", 5.0, 40.0),
]


@pytest.mark.parametrize(("ship", "step_at", "duration"), CASES)
def test_lockstep_loop_settles_as_in_the_simulator(tmp_path, ship, step_at, duration):
    r = closed_loop(tmp_path, ship=ship, speed="max", lockstep=True, step_at_s=step_at, duration_s=duration)
    assert r["events"] == []
    assert r["late_orders"] == 0
    # lockstep leaves only the sentences' resolution (0.01° heading, 0.01 °/min rate, 0.01° order)
    assert r["ratio"] == pytest.approx(1.0, abs=0.02), r
    # the log shows every rudder order the ship received
    assert r["orders_logged"] == r["orders_received"] > duration / 0.1


def test_real_time_loop_settles_within_ten_percent(tmp_path):
    r = closed_loop(tmp_path, ship="paper", speed="10", lockstep=False, step_at_s=10.0, duration_s=100.0)
    assert r["events"] == []
    assert r["ratio"] == pytest.approx(1.0, abs=0.10), r
    # the log shows every order the ship received; in real time the simulator may stop with the
    # autopilot's last order on the wire (logged, not read: one CI run saw 1924 logged, 1923 read)
    assert r["orders_received"] > 0
    assert r["orders_received"] <= r["orders_logged"] <= r["orders_received"] + 1
