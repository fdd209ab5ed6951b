import numpy as np
import pytest

from adpilot.control import make_controller
from adpilot.control.base import Observation
from adpilot.control.parallel import SELECTION_RULES, select_rudder
from adpilot.errors import ConfigError
from adpilot.sim.scenarios import SCENARIOS
from adpilot.simulate import simulate


@pytest.mark.parametrize(
    "ua,ur,e,rule,expect",
    [
        (-2.0, -1.0, 0.5, "lesser", (-1.0, 1)),
        (-0.5, -1.0, 0.5, "lesser", (-0.5, 0)),
        (0.3, -1.0, 0.5, "lesser", (0.3, 0)),  # lesser magnitude even if it turns the wrong way
        (0.3, -1.0, 0.5, "lesser-reducing", (-1.0, 1)),  # sign −1: a negative rudder reduces e > 0
        (-0.3, -1.0, 0.5, "lesser-reducing", (-0.3, 0)),
        (0.3, 0.2, 0.5, "lesser-reducing", (0.2, 1)),  # neither reduces: the lesser
        (-2.0, -1.0, 0.5, "larger", (-2.0, 0)),
        (-2.0, -1.0, 0.5, "mean", (-1.5, 2)),
        (-2.0, -1.0, 0.5, "signed-min", (-2.0, 0)),
        (-2.0, -1.0, 0.5, "signed-max", (-1.0, 1)),
        (-2.0, -1.0, 0.5, "actor", (-2.0, 0)),
        (-2.0, -1.0, 0.5, "adaptive", (-1.0, 1)),
    ],
)
def test_selection_rules(ua, ur, e, rule, expect):
    assert select_rudder(ua, ur, e, -1.0, rule) == expect


@pytest.mark.parametrize("rule", [r for r in SELECTION_RULES if not r.startswith("signed")])
def test_rules_are_mirror_symmetric(rule):
    rng = np.random.default_rng(0)
    for _ in range(50):
        ua, ur, e = rng.standard_normal(3)
        u, _ = select_rudder(ua, ur, e, -1.0, rule)
        um, _ = select_rudder(-ua, -ur, -e, -1.0, rule)
        assert um == pytest.approx(-u)


def test_unknown_rule():
    with pytest.raises(ConfigError, match=r"controller\.selection"):
        select_rudder(1.0, 2.0, 0.1, -1.0, "smallest")


def test_critic_learns_from_the_applied_rudder():
    c = make_controller("parallel")
    seen = []
    orig = c.actor.agent.learn

    def spy(x_prev, u_prev, utility, x, terminal=False):
        seen.append(float(u_prev[0]))
        return orig(x_prev, u_prev, utility, x, terminal)

    c.actor.agent.learn = spy
    r = simulate(c, SCENARIOS["turn-90"], seed=0, reset_controller=False)
    applied = r.rudder[49:-1:50][: len(seen)]  # rudder applied over the period that just ended
    scale = c.actor.context.rudder_sign * c.actor.rudder_scale
    np.testing.assert_allclose(np.array(seen), applied / scale, rtol=1e-12)


def test_parallel_source_switches_and_matches_lesser():
    c = make_controller("parallel")
    obs = Observation(0.0, 0.0, 0.0, 0.0, 1.5, 0.0, 1.5, 0.0)
    u = c.act(obs)
    ua = c.actor.act(obs)
    assert abs(u) <= abs(ua) + 1e-12
