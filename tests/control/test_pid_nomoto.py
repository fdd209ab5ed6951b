"""pid-nomoto: pole placement on the ship's own Nomoto model, scheduled on the course change."""

import math

import numpy as np
import pytest

from adpilot.control.pid_nomoto import NomotoPIDConfig, nomoto_pid_gains, scheduled_pd_gains
from adpilot.errors import ConfigError
from adpilot.metrics import leg_metrics
from adpilot.plant.ship import ShipModel
from adpilot.plant.ship.fleet import FLEET
from adpilot.sim import RunSpec, run


@pytest.mark.parametrize("ship", ["paper", "unstable", "usv-6", "kvlcc2"])
def test_pole_placement_places_the_poles(ship):
    """Closed loop of T ṙ + r = K δ under δ = rudder_sign (Kp e − Kd r): the placed poles (python-control)."""
    control = pytest.importorskip("control")
    m = ShipModel(FLEET[ship])
    n = m.nomoto
    wn, zeta = 0.2 * 20.0 / (m.particulars.length_m / m.particulars.speed_mps), 0.9
    kp, kd = nomoto_pid_gains(n.K, n.T, m.rudder_sign, wn, zeta)
    assert kp > 0 and kd > 0
    Ku = n.K * m.rudder_sign
    plant = control.tf([Ku], [n.T, 1.0, 0.0])  # ψ/u
    loop = control.feedback(plant * control.tf([kd, kp], [1.0]), 1)
    poles = np.sort_complex(control.poles(loop))
    want = np.sort_complex(np.roots([1.0, 2 * zeta * wn, wn * wn]))
    np.testing.assert_allclose(poles, want, rtol=1e-9)


def test_the_switching_time_grows_with_the_course_change_and_the_gains_with_speed():
    Ku, T = 0.4465, 231.7
    small = scheduled_pd_gains(math.radians(10), Ku, T, 8.0, 0.9, 0.25, 0.0, math.inf)
    large = scheduled_pd_gains(math.radians(90), Ku, T, 8.0, 0.9, 0.25, 0.0, math.inf)
    assert large[1] / large[0] > small[1] / small[0] > 0  # K_d/K_p (switching time) grows with Δ
    wn = 2 * 0.9 / (8.0 * 9**0.25)  # ω_n = 2ζ/τ, τ = τ0 (Δ/10°)^p
    assert large[1] / large[0] == pytest.approx(2 * 0.9 / wn - 1.0 / (T * wn * wn), rel=1e-9)
    # gain scheduling with speed: the same hull at half speed has K/2 and 2T; with every time doubled the
    # proportional gain is unchanged and the derivative gain doubles
    half = scheduled_pd_gains(math.radians(30), Ku / 2, 2 * T, 16.0, 0.9, 0.25, 0.0, math.inf)
    full = scheduled_pd_gains(math.radians(30), Ku, T, 8.0, 0.9, 0.25, 0.0, math.inf)
    assert half[0] == pytest.approx(full[0], rel=1e-12) and half[1] == pytest.approx(2 * full[1], rel=1e-9)


def test_the_unstable_pole_bounds_the_frequency_from_below():
    kp_free, _ = scheduled_pd_gains(math.radians(90), 0.5, -3.0, 100.0, 0.9, 0.25, 0.0, math.inf)
    kp_min, _ = scheduled_pd_gains(math.radians(90), 0.5, -3.0, 100.0, 0.9, 0.25, 1.0, math.inf)
    # T < 0 and Ku < 0 (an unstable hull): the gains are positive; with ω_n ≥ 1 the loop is stiffer
    kp_u, kd_u = scheduled_pd_gains(math.radians(90), -0.5, -3.0, 100.0, 0.9, 0.25, 1.0, math.inf)
    assert kp_u > 0 and kd_u > 0
    assert abs(kp_min) > abs(kp_free)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_gains_are_rescheduled_at_every_leg_in_both_engines(engine):
    spec = RunSpec.create("pid-nomoto", scenario="narrow-river-long", rudder="fast", dt_s=0.05)
    res = run(spec, engine)
    other = run(spec, "python" if engine == "compiled" else "compiled")
    np.testing.assert_allclose(res.heading, other.heading, rtol=1e-12, atol=1e-12)
    assert not res.events


@pytest.mark.slow
def test_no_lost_heading_on_any_hull_of_the_fleet():
    from adpilot.experiments.benchmark import BenchCell

    for ship in FLEET:
        for man in ("stbd-90", "river-port"):
            res = run(BenchCell(ship, man).spec("pid-nomoto", 0))
            assert not res.events, (ship, man, res.events)
            legs = leg_metrics(res)
            assert all(math.isfinite(leg["settling_time_s"]) for leg in legs), (ship, man)


def test_bad_design_options_are_refused():
    with pytest.raises(ConfigError, match=r"controller\.zeta"):
        NomotoPIDConfig(zeta=0.0)
    with pytest.raises(ConfigError, match=r"controller\.bandwidth_radps"):
        NomotoPIDConfig(bandwidth_radps=math.inf)
    with pytest.raises(ConfigError, match=r"controller\.switching_factor"):
        RunSpec.create({"type": "pid-nomoto", "switching_factor": -1.0})
    with pytest.raises(ConfigError, match="unknown"):
        RunSpec.create({"type": "pid-nomoto", "kp": 3.0})


def test_the_design_is_recomputed_for_each_ship():
    a = RunSpec.create("pid-nomoto", ship="paper", rudder="fast").build_controller()
    b = RunSpec.create("pid-nomoto", ship="slow", rudder="fast").build_controller()
    assert a.config() == b.config()  # the table is the design, not the gains
    assert a.gains() != b.gains()
