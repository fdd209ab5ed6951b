import math

import numpy as np
import pytest

from adpilot.control import ControlContext, Controller, make_controller
from adpilot.errors import ConfigError
from adpilot.plant.actuator import rudder_preset
from adpilot.plant.disturbance import DISTURBANCE_PRESETS
from adpilot.plant.ship import ShipModel
from adpilot.sim.scenarios import SCENARIOS, Scenario
from adpilot.simulate import simulate


class Const(Controller):
    def __init__(self, ctx, value):
        super().__init__(ctx)
        self.value = value

    def act(self, obs):
        return self.value


class Counter(Controller):
    def __init__(self, ctx):
        super().__init__(ctx)
        self.k = 0

    def reset(self, rng=None):
        self.k = 0

    def act(self, obs):
        self.k += 1
        return 0.001 * self.k


def test_result_is_immutable_and_complete():
    c = make_controller("pid-paper")
    r = simulate(c, SCENARIOS["turn-90"], seed=3)
    assert r.t.shape == (5001,) and r.states.shape == (5001, 3)
    for a in (r.t, r.states, r.rudder, r.rudder_cmd, r.reference, r.utility):
        with pytest.raises(ValueError):
            a[0] = 1.0
    with pytest.raises(AttributeError):
        r.seed = 4
    assert r.seed == 3 and r.config["seed"] == 3
    assert r.config["controller"]["name"] == "pid-paper"
    # utility is eq (28) on the recorded error and its rate
    e = r.error
    np.testing.assert_allclose(r.utility, (4 * e - 4 * r.yaw_rate) ** 2)


def test_same_seed_identical_different_seed_differs():
    c = make_controller("pid-fast", rudder=rudder_preset("fast"))
    a = simulate(c, SCENARIOS["turn-90"], rudder=rudder_preset("fast"), seed=7)
    b = simulate(c, SCENARIOS["turn-90"], rudder=rudder_preset("fast"), seed=7)
    d = simulate(c, SCENARIOS["turn-90"], rudder=rudder_preset("fast"), seed=8)
    assert np.array_equal(a.states, b.states) and np.array_equal(a.rudder, b.rudder)
    assert not np.array_equal(a.states, d.states)


def test_control_period_zero_order_hold():
    ctx = ControlContext(control_period_s=0.5)
    r = simulate(Counter(ctx), SCENARIOS["turn-90"], dt=0.1, disturbance=DISTURBANCE_PRESETS["none"])
    cmd = r.rudder_cmd[:-1]
    changes = np.nonzero(np.diff(cmd))[0] + 1
    assert np.all(changes % 5 == 0)
    assert cmd[0] == pytest.approx(0.001) and cmd[5] == pytest.approx(0.002)


def test_bad_control_period_and_integrator():
    ctx = ControlContext(control_period_s=0.015)
    with pytest.raises(ConfigError, match="control_period_s"):
        simulate(Const(ctx, 0.0), SCENARIOS["turn-90"], dt=0.01)
    with pytest.raises(ConfigError, match="integrator"):
        simulate(Const(ControlContext(), 0.0), SCENARIOS["turn-90"], integrator="euler")
    with pytest.raises(ConfigError, match="seed"):
        simulate(Const(ControlContext(), 0.0), SCENARIOS["turn-90"], seed=-1)


def test_open_loop_steady_turn_rate_is_nomoto_K():
    m = ShipModel()
    delta = math.radians(-2.0)
    sc = Scenario("hold", ((0.0, 0.0),), 2500.0)
    ctrl = Const(ControlContext(control_period_s=0.5), delta)
    r = simulate(ctrl, sc, dt=0.5, disturbance=DISTURBANCE_PRESETS["none"])
    assert r.yaw_rate[-1] == pytest.approx(m.nomoto.K * delta, rel=1e-4)


def test_rk4_agrees_with_zoh():
    c = make_controller("pid-fast", rudder=rudder_preset("fast"))
    kw = dict(rudder=rudder_preset("fast"), disturbance=DISTURBANCE_PRESETS["none"], dt=0.05)
    a = simulate(c, SCENARIOS["turn-90-long"], integrator="zoh", **kw)
    b = simulate(c, SCENARIOS["turn-90-long"], integrator="rk4", **kw)
    np.testing.assert_allclose(a.heading, b.heading, atol=1e-8)


def test_callback_stops_early():
    c = make_controller("pid-paper")
    r = simulate(c, SCENARIOS["turn-90"], callback=lambda k, obs, u: obs.t >= 10.0)
    assert r.t[-1] == pytest.approx(10.0)
    assert any("callback" in e for e in r.events)
