import math

import numpy as np
import pytest

from adpilot.control import ControlContext, PIDConfig, PIDController, make_controller, pid_step
from adpilot.control.base import Observation
from adpilot.errors import ConfigError
from adpilot.experiments.paper import PAPER_TABLE2
from adpilot.metrics import leg_metrics
from adpilot.plant.actuator import rudder_preset
from adpilot.plant.disturbance import DISTURBANCE_PRESETS
from adpilot.plant.ship import ShipModel, ShipParticulars
from adpilot.sim.scenarios import SCENARIOS
from adpilot.simulate import simulate


def obs(e, edot=0.0, t=0.0):
    return Observation(t, 0.0, -edot, 0.0, e, 0.0, e, edot)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pid_paper_reproduces_table2_within_3pct(seed):
    r = simulate(make_controller("pid-paper"), SCENARIOS["turn-90"], seed=seed)
    m = leg_metrics(r)[0]
    for k, v in PAPER_TABLE2["pid"].items():
        assert m[k] == pytest.approx(v, rel=0.03), k


def test_sign_convention_turns_toward_target():
    # a positive error (target to starboard, larger heading) must command a negative rudder
    c = make_controller("pid-fast")
    assert c.act(obs(0.5)) < 0
    # and a ship with the opposite sign (mirror the rudder effectiveness) gets a positive rudder
    flipped = ShipModel()
    assert flipped.rudder_sign == -1
    ctx = ControlContext(rudder_sign=+1.0)
    assert PIDController(PIDConfig(kp=1.0), ctx).act(obs(0.5)) > 0


def test_closed_loop_reaches_target_with_real_rudder():
    r = simulate(
        make_controller("pid-fast", rudder=rudder_preset("fast")),
        SCENARIOS["turn-90-long"],
        rudder=rudder_preset("fast"),
    )
    assert math.degrees(r.heading[-1]) == pytest.approx(90.0, abs=1.0)


def test_derivative_kick_area_is_kd_times_step_for_any_period():
    # D on error: the mean-over-period form keeps ∫D dt = kd·Δe exactly
    for dt in (0.001, 0.01, 0.1):
        integral, filt, area = 0.0, 0.0, 0.0
        for _ in range(int(2.0 / dt)):
            u, integral, filt = pid_step(1.0, 0.0, integral, filt, 0.0, 0.0, 3.0, 100.0, dt, True, math.inf, False)
            area += u * dt
        assert area == pytest.approx(3.0, rel=1e-9)


def test_derivative_on_measurement_has_no_kick():
    c = PIDController(
        PIDConfig(kp=1.0, kd=50.0, derivative_on="measurement", filter_coefficient=math.inf),
        ControlContext(rudder_sign=1.0),
    )
    assert c.act(obs(0.5, 0.0)) == pytest.approx(0.5)
    assert c.act(obs(0.5, -0.01)) == pytest.approx(0.5 - 0.5)


def test_integrator_and_conditional_anti_windup():
    ctx = ControlContext(control_period_s=0.1, rudder_sign=1.0, max_rudder_rad=0.1)
    free = PIDController(PIDConfig(kp=0.0, ki=1.0, anti_windup="none"), ctx)
    aw = PIDController(PIDConfig(kp=0.0, ki=1.0, anti_windup="conditional"), ctx)
    for _ in range(100):
        u_free = free.act(obs(0.5))
        u_aw = aw.act(obs(0.5))
    assert u_free == pytest.approx(100 * 0.1 * 0.5)  # ∫e dt = 5
    # conditional integration stops just beyond the limit
    assert 0.1 <= u_aw <= 0.1 + 0.1 * 0.5 + 1e-12
    # and it unwinds at once when the error reverses
    assert aw.act(obs(-0.5)) < u_aw


def test_anti_windup_reduces_overshoot_under_saturation():
    fast = rudder_preset("fast")
    base = dict(kp=2.0, ki=0.02, kd=40.0, derivative_on="measurement", filter_coefficient=math.inf)
    out = {}
    for aw in ("none", "conditional"):
        c = make_controller("pid-fast", rudder=fast)
        c = PIDController(PIDConfig(anti_windup=aw, **base), c.context)
        r = simulate(c, SCENARIOS["turn-90-long"], rudder=fast, disturbance=DISTURBANCE_PRESETS["none"])
        out[aw] = leg_metrics(r)[0]["overshoot_pct"]
    assert out["conditional"] < out["none"]


def test_config_validation():
    with pytest.raises(ConfigError, match=r"controller.derivative_on"):
        PIDConfig(derivative_on="both")
    with pytest.raises(ConfigError, match=r"controller.kp"):
        PIDConfig(kp=-1.0)
    with pytest.raises(ConfigError, match="filter_coefficient"):
        PIDConfig(derivative_on="error", filter_coefficient=math.inf)
    with pytest.raises(ConfigError, match="unknown controller"):
        make_controller("pid-nope")


def test_preset_file(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text('[controller]\ntype = "pid"\nname = "mine"\nkp = 3.0\nkd = 30.0\ncontrol_period_s = 0.1\n')
    c = make_controller(str(p))
    assert c.name == "mine" and c.context.control_period_s == 0.1 and c.cfg.kp == 3.0
    p.write_text('[controller]\ntype = "pid"\nkq = 3.0\n')
    with pytest.raises(ConfigError, match=r"controller.kq"):
        make_controller(str(p))


def test_rudder_sign_follows_ship():
    p = ShipModel().particulars
    # an unstable hull flips the sign of K: the controller follows the model it is given
    vol = p.block_coefficient * p.length_m * p.beam_m * p.draught_m
    unstable = ShipModel(ShipParticulars(**{**p.to_dict(), "displacement_m3": vol}))
    c = make_controller("pid-fast", ship=unstable)
    assert c.context.rudder_sign == unstable.rudder_sign
    assert np.sign(c.act(obs(0.3))) == unstable.rudder_sign
