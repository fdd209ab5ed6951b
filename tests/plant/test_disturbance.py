import numpy as np
import pytest

from adpilot.control.base import ControlContext, Controller
from adpilot.errors import ConfigError
from adpilot.plant.disturbance import DISTURBANCE_PRESETS, WhiteNoise
from adpilot.plant.sea import disturbance_preset
from adpilot.sim.scenarios import Scenario
from adpilot.simulate import simulate


class Zero(Controller):
    def act(self, obs):
        return 0.0


def heading_spread(dt, n_runs=200):
    # heading-only noise on a ship at rest: ψ is a random walk with variance σ² T
    noise = WhiteNoise(0.0, 0.0, 1e-2)
    sc = Scenario("hold", ((0.0, 0.0),), 20.0)
    ctrl = Zero(ControlContext(control_period_s=dt))
    end = [simulate(ctrl, sc, disturbance=noise, dt=dt, seed=s).heading[-1] for s in range(n_runs)]
    return float(np.var(end))


@pytest.mark.slow
def test_intensity_is_per_sqrt_second_independent_of_dt():
    v1 = heading_spread(0.1)
    v2 = heading_spread(0.025)
    expected = (1e-2) ** 2 * 20.0
    assert v1 == pytest.approx(expected, rel=0.25)
    assert v2 == pytest.approx(expected, rel=0.25)


def test_seeded_and_zero():
    g1 = np.random.default_rng(1)
    g2 = np.random.default_rng(1)
    d = disturbance_preset("default")
    np.testing.assert_array_equal(d.sample(g1, 10, 0.01), d.sample(g2, 10, 0.01))
    assert not DISTURBANCE_PRESETS["none"].sample(np.random.default_rng(0), 5, 0.1).any()
    with pytest.raises(ConfigError, match=r"disturbance.heading_rad_per_sqrt_s"):
        WhiteNoise(0.0, 0.0, -1.0)
