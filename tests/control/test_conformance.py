import numpy as np
import pytest

from adpilot.control import CONTROLLER_PRESETS, ControlContext, Controller, make_controller
from adpilot.control.check import check_controller
from adpilot.errors import ConfigError
from adpilot.plant.actuator import rudder_preset

# literal ADHDP from random weights picks its turn direction by chance (paper-reading §4)
NO_SIGN = {"adhdp-paper", "adhdp-cold", "parallel-paper", "adhdp-rl"}
# the rudder rate as action needs a rate-limited rudder
RATE_ACTION = {"adhdp-rl"}
# the course-keeping limit's controller is designed for a sea state
NEEDS_SEA = {"lqg"}


@pytest.mark.parametrize("rudder", ["unlimited", "fast"])
@pytest.mark.parametrize("spec", sorted(CONTROLLER_PRESETS))
def test_every_registered_controller_conforms(spec, rudder):
    R = rudder_preset(rudder)
    if spec in RATE_ACTION and rudder == "unlimited":
        with pytest.raises(ConfigError, match="rate limits"):
            make_controller(spec, rudder=R)
        return
    if spec in NEEDS_SEA:  # designed for a sea: built for one
        from adpilot.control.registry import controller_from_mapping
        from adpilot.plant.ship import ShipModel

        table = {"type": "lqg", "control_period_s": 0.5, "sea": "ss3"}
        check_controller(lambda: controller_from_mapping(table, ShipModel(), R), check_sign=True)
        with pytest.raises(ConfigError, match="sea"):
            make_controller(spec, rudder=R)
        return
    check_controller(lambda: make_controller(spec, rudder=R), check_sign=spec not in NO_SIGN)


def test_checker_catches_a_broken_controller():
    class Wrong(Controller):
        name = "wrong"

        def act(self, obs):
            return float(np.sign(obs.error))  # ignores the rudder sign

        def config(self):
            return {"type": "wrong"}

    with pytest.raises(AssertionError, match="sign"):
        check_controller(lambda: Wrong(ControlContext(rudder_sign=-1.0)))

    class Nondeterministic(Controller):
        name = "nd"

        def reset(self, rng=None):
            self.g = np.random.default_rng()

        def act(self, obs):
            return float(self.g.standard_normal())

        def config(self):
            return {"type": "nd"}

    with pytest.raises(AssertionError, match="identical"):
        check_controller(lambda: Nondeterministic(ControlContext()), check_sign=False)
