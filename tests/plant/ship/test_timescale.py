"""Ship time scales, the sampling rule, and runs in the ship's own time (Froude similarity)."""

import math

import numpy as np
import pytest

from adpilot.errors import ConfigError
from adpilot.plant.ship import PAPER_SHIP, ShipModel
from adpilot.plant.ship.fleet import FLEET
from adpilot.plant.ship.particulars import scaled_paper_ship
from adpilot.plant.ship.timescale import (
    MAX_CONTROL_PERIOD_PER_FASTEST_MODE,
    MAX_DT_PER_FASTEST_MODE,
    check_sampling,
    time_scale_factor,
    time_scales,
)
from adpilot.sim import RunSpec, run


def test_factor_is_ship_time_over_the_papers():
    assert time_scale_factor(ShipModel()) == pytest.approx(1.0)
    usv = ShipModel(FLEET["usv-6"])
    assert time_scale_factor(usv) == pytest.approx((6.0 / 2.5) / 20.0)


def test_fastest_mode_is_the_largest_eigenvalue():
    m = ShipModel(FLEET["kvlcc2"])
    ev = np.linalg.eigvals(m.A[:2, :2])
    ts = time_scales(m)
    assert ts.fastest_mode_s == pytest.approx(1.0 / np.max(np.abs(ev.real)))
    assert ts.unstable_pole_time_s == pytest.approx(1.0 / np.max(ev.real))  # KVLCC2 is unstable under Clarke
    assert math.isinf(time_scales(ShipModel()).unstable_pole_time_s)
    # the paper's ship: the fast mode is the second Nomoto time constant
    assert time_scales(ShipModel()).fastest_mode_s == pytest.approx(ShipModel().nomoto.T2, rel=1e-9)


def test_sampling_rule_refuses_coarse_steps_and_says_what_works():
    m = ShipModel(FLEET["usv-6"])
    ts = time_scales(m)
    check_sampling(m, ts.max_dt_s, ts.max_control_period_s)  # at the edge: accepted
    with pytest.raises(ConfigError, match=r"simulation.dt_s.*too coarse.*dt_s <= 0.08"):
        check_sampling(m, ts.max_dt_s * 1.01)
    with pytest.raises(ConfigError, match=r"controller.control_period_s.*control_period_s <= 0.41"):
        check_sampling(m, 0.01, ts.max_control_period_s * 1.01)
    assert ts.max_dt_s == pytest.approx(MAX_DT_PER_FASTEST_MODE * ts.fastest_mode_s)
    assert ts.max_control_period_s == pytest.approx(MAX_CONTROL_PERIOD_PER_FASTEST_MODE * ts.fastest_mode_s)


def test_run_spec_refuses_the_paper_period_on_a_small_usv():
    with pytest.raises(ConfigError, match=r"control_period_s.*too coarse"):
        RunSpec.create("mpc", ship="usv-6", rudder="small-craft", dt_s=0.05)  # 0.5 s on a 0.82 s fast mode
    spec = RunSpec.create("mpc", ship="usv-6", rudder="small-craft", dt_s=0.05, time_scale="ship")
    assert spec.dt_s == pytest.approx(0.05 * 0.12)
    assert spec.controller["control_period_s"] == pytest.approx(0.5 * 0.12)
    assert spec.controller["horizon_s"] == pytest.approx(150.0 * 0.12)
    assert spec.to_dict()["run"]["time_scale_factor"] == pytest.approx(0.12)
    # the written spec holds the rescaled numbers: reading it back changes nothing
    again = RunSpec.from_dict(spec.to_dict())
    assert again.dt_s == spec.dt_s and again.controller == spec.controller


def test_time_scale_is_validated():
    with pytest.raises(ConfigError, match=r"simulation.time_scale.*as-given.*ship"):
        RunSpec.create("pid-tuned", time_scale="shipp")
    with pytest.raises(ConfigError, match="saved controller"):
        RunSpec.create("adhdp-trained", rudder="fast", dt_s=0.05, time_scale="ship")


def test_the_paper_ship_is_unchanged_by_its_own_time_scale():
    a = RunSpec.create("pid-tuned", scenario="turn-90-long", rudder="fast", dt_s=0.05)
    b = RunSpec.create("pid-tuned", scenario="turn-90-long", rudder="fast", dt_s=0.05, time_scale="ship")
    assert a.dt_s == b.dt_s and a.controller == b.controller


@pytest.mark.parametrize("controller", ["pid-tuned", "mpc", "adhdp-frozen", "pid-nomoto"])
@pytest.mark.parametrize("lam", [1 / 30, 2.0])
def test_froude_similar_hull_in_its_own_time_repeats_the_paper_run(controller, lam):
    """The paper's hull scaled by λ (speed ∝ √λ) with every time rescaled: the same run in ship time.

    The rudder's rate is a time too: it is rescaled with the hull (1/s) for the two runs to be similar.
    """
    L, U = PAPER_SHIP.length_m * lam, PAPER_SHIP.speed_mps * math.sqrt(lam)
    small = scaled_paper_ship(L, U)
    s = time_scale_factor(ShipModel(small))
    assert s == pytest.approx(math.sqrt(lam))
    scenario = {"name": "t", "duration_s": 120.0, "setpoint": [{"t_s": 0.0, "heading_deg": 40.0}]}
    scaled = {**scenario, "duration_s": 120.0 * s}
    rud = {"name": "r", "max_angle_deg": 35.0, "max_rate_degps": 7.0}
    rud_s = {"name": "r", "max_angle_deg": 35.0, "max_rate_degps": 7.0 / s}
    base = RunSpec.create(controller, scenario=scenario, rudder=rud, dt_s=0.05, disturbance="none")
    other = RunSpec.create(
        controller, scenario=scaled, ship=small, rudder=rud_s, dt_s=0.05, disturbance="none", time_scale="ship"
    )
    ra, rb = run(base), run(other)
    assert ra.heading.shape == rb.heading.shape
    np.testing.assert_allclose(rb.heading, ra.heading, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(rb.rudder, ra.rudder, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(rb.t, ra.t * s, rtol=1e-12)
