"""With a real rudder (fast: ±35°, 7 °/s) no controller reaches 90° before 48 s (paper-reading §2)."""

import math

import numpy as np
import pytest

from adpilot.control import CONTROLLER_PRESETS, ControlContext, Controller, make_controller
from adpilot.plant.actuator import rudder_preset
from adpilot.plant.disturbance import DISTURBANCE_PRESETS
from adpilot.sim.scenarios import SCENARIOS
from adpilot.simulate import simulate


class HardOver(Controller):
    """The most aggressive possible controller: full rudder toward the target, always."""

    name = "hard-over"

    def act(self, obs):
        return self.context.rudder_sign * math.copysign(10.0, obs.error)


def first_reach(r, target_deg=90.0):
    idx = np.nonzero(np.degrees(r.heading) >= target_deg)[0]
    return r.t[idx[0]] if idx.size else math.inf


@pytest.mark.slow
@pytest.mark.parametrize("spec", [*sorted(CONTROLLER_PRESETS), "hard-over"])
def test_no_controller_reaches_90_before_48s(spec):
    fast = rudder_preset("fast")
    if spec == "hard-over":
        ctrl = HardOver(ControlContext(control_period_s=0.01, rudder_sign=-1.0, max_rudder_rad=fast.max_angle_rad))
    elif spec == "lqg":  # designed for a sea state: the one for ss3
        from adpilot.control.registry import controller_from_mapping
        from adpilot.plant.ship import ShipModel

        ctrl = controller_from_mapping({"type": "lqg", "control_period_s": 0.5, "sea": "ss3"}, ShipModel(), fast)
    else:
        ctrl = make_controller(spec, rudder=fast)
    r = simulate(ctrl, SCENARIOS["turn-90-long"], rudder=fast, disturbance=DISTURBANCE_PRESETS["none"])
    assert np.max(np.abs(r.rudder)) <= fast.max_angle_rad + 1e-12
    assert first_reach(r) >= 48.0
    if spec == "hard-over":
        assert first_reach(r) < 52.0  # and the bound is nearly attained by hard-over
