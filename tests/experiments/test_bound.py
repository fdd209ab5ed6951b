import json
import math

import numpy as np
import pytest

from adpilot.cli import main
from adpilot.control import ControlContext
from adpilot.control.playback import PlaybackController
from adpilot.experiments.bound import min_time_first_reach, min_time_reach_and_stop, min_time_settle_in_band
from adpilot.plant.actuator import RudderLimits
from adpilot.plant.disturbance import DISTURBANCE_PRESETS
from adpilot.plant.ship import ShipModel
from adpilot.sim.scenarios import Scenario
from adpilot.simulate import simulate

SHIP = ShipModel()
R90 = math.radians(90.0)
A35 = math.radians(35.0)

# issue 4: paper's ship, 0 → 90°, rudder from 0, 0.25 s grid
KNOWN = [(math.inf, 48.4, 86.0), (7.0, 50.7, 91.5), (2.32, 55.7, 103.2)]


@pytest.mark.parametrize("rate_degps,first,stop", KNOWN)
def test_known_values(rate_degps, first, stop):
    rate = math.radians(rate_degps)
    a = min_time_first_reach(SHIP.A, SHIP.B, 0.0, R90, A35, rate)
    b = min_time_reach_and_stop(SHIP.A, SHIP.B, 0.0, R90, A35, rate)
    assert a.time_s == pytest.approx(first, abs=0.5)
    assert b.time_s == pytest.approx(stop, abs=0.5)
    # limits respected by the optimal rudder
    assert np.max(np.abs(b.rudder)) <= A35 + 1e-9
    if math.isfinite(rate):
        steps = np.diff(np.concatenate([[0.0], b.rudder]))
        assert np.max(np.abs(steps)) <= rate * b.h * (1 + 1e-6) + 1e-12
    # reach-and-stop ends at the target, at rest, rudder at 0
    assert b.states[-1, 2] == pytest.approx(R90, abs=1e-6)
    assert abs(b.states[-1, 0]) < 1e-7 and abs(b.states[-1, 1]) < 1e-8 and abs(b.rudder[-1]) < 1e-9


def double_integrator(b=0.5):
    A = np.zeros((3, 3))
    A[2, 1] = 1.0
    return A, np.array([0.0, b, 0.0])


def test_hand_solvable_double_integrator():
    # ψ̈ = b δ, |δ| ≤ 1, from rest: first reach θ at √(2θ/b); reach and stop (bang-bang) at 2√(θ/b)
    b, theta = 0.5, 1.2
    A, B = double_integrator(b)
    a = min_time_first_reach(A, B, 0.0, theta, 1.0, grid_s=0.05)
    s = min_time_reach_and_stop(A, B, 0.0, theta, 1.0, grid_s=0.05)
    assert a.time_s == pytest.approx(math.sqrt(2 * theta / b), abs=0.06)
    assert s.time_s == pytest.approx(2 * math.sqrt(theta / b), abs=0.06)
    # and a step down is the mirror image
    d = min_time_reach_and_stop(A, B, theta, 0.0, 1.0, grid_s=0.05)
    assert d.time_s == pytest.approx(s.time_s, abs=0.02)


def test_settle_in_band_lies_between():
    rate = math.radians(7.0)
    a = min_time_first_reach(SHIP.A, SHIP.B, 0.0, R90, A35, rate)
    s = min_time_settle_in_band(SHIP.A, SHIP.B, 0.0, R90, A35, rate, band=0.02)
    b = min_time_reach_and_stop(SHIP.A, SHIP.B, 0.0, R90, A35, rate)
    assert a.time_s * 0.95 < s.time_s < b.time_s
    tail = s.states[round(s.time_s / s.h) :, 2]
    assert np.all(np.abs(tail - R90) <= 0.02 * R90 + 1e-9)


@pytest.mark.parametrize("kind", ["first", "stop"])
def test_optimal_trajectory_reaches_the_target_in_our_simulator(kind):
    fast = RudderLimits.from_deg(35.0, 7.0, name="fast")
    f = min_time_first_reach if kind == "first" else min_time_reach_and_stop
    res = f(SHIP.A, SHIP.B, 0.0, R90, fast.max_angle_rad, fast.max_rate_radps)
    ctrl = PlaybackController(res.rudder, ControlContext(control_period_s=res.h, max_rudder_rad=fast.max_angle_rad))
    sc = Scenario("bound", ((0.0, R90),), res.time_s + 5 * res.h)
    sim = simulate(ctrl, sc, rudder=fast, disturbance=DISTURBANCE_PRESETS["none"], dt=res.h)
    n = res.rudder.size
    np.testing.assert_allclose(sim.rudder[:n], res.rudder, atol=1e-12)  # the actuator lets it through
    assert sim.heading[n] == pytest.approx(res.states[-1, 2], abs=1e-9)
    if kind == "first":
        reach = sim.t[np.argmax(sim.heading >= R90 - 1e-9)]
        assert reach == pytest.approx(res.time_s, abs=res.h + 1e-9)
    else:  # at the target at the claimed time, at rest, and it stays there (rudder held at 0)
        assert sim.t[n] == pytest.approx(res.time_s, abs=1e-9)
        assert sim.heading[n] == pytest.approx(R90, abs=1e-6) and abs(sim.yaw_rate[n]) < 1e-8
        np.testing.assert_allclose(sim.heading[n:], R90, atol=1e-6)


def test_bound_cli(tmp_path, capsys):
    out = tmp_path / "b"
    assert main(["bound", "--rudder", "solas", "--to-deg", "45", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert set(s["times_s"]) == {"first-reach", "reach-and-stop", "settle-in-band"}
    assert s["times_s"]["first-reach"] < s["times_s"]["settle-in-band"] < s["times_s"]["reach-and-stop"]
    for k in ("first-reach", "reach-and-stop", "settle-in-band"):
        head = (out / f"{k}.csv").read_text().splitlines()[0]
        assert head == "t_s,heading_deg,rudder_deg,yaw_rate_degps,sway_mps"
    assert (out / "bound.png").read_bytes()[:4] == b"\x89PNG"
    capsys.readouterr()


@pytest.mark.parametrize(
    "argv,fragment",
    [
        (["--to-deg", "0"], "--to-deg"),
        (["--band", "1.5"], "--band"),
        (["--grid-s", "-1"], "--grid-s"),
        (["--max-angle-deg", "-5"], "--max-angle-deg"),
        (["--rudder", "unlimited"], "--rudder"),
        (["--to-deg", "nan"], "--to-deg"),
    ],
)
def test_bound_cli_bad_input(tmp_path, capsys, argv, fragment):
    assert main(["bound", *argv, "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and "Traceback" not in err
