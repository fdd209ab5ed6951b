import math

import numpy as np
import pytest

from adpilot.control import ControlContext, make_controller
from adpilot.control.networks import rbf_features, rbf_grid_centres
from adpilot.control.rbf_adaptive import (
    RBFAdaptiveConfig,
    RBFAdaptiveController,
    RBFDesign,
    lyapunov_P,
    rbf_adapt,
    rbf_command,
    rbf_input_features,
)
from adpilot.errors import ConfigError
from adpilot.plant.actuator import rudder_preset
from adpilot.plant.ship import ShipModel
from adpilot.sim.scenarios import SCENARIOS
from adpilot.simulate import simulate


@pytest.mark.parametrize("k1,k2", [(0.08, 0.52), (1.0, 2.0), (0.0074, 0.148), (4.0, 0.1)])
def test_lyapunov_residual(k1, k2):
    P = lyapunov_P(k1, k2)
    lam = np.array([[0.0, 1.0], [-k1, -k2]])
    np.testing.assert_allclose(lam.T @ P + P @ lam, -np.eye(2), atol=1e-10 * max(1, np.abs(P).max()))
    assert np.allclose(P, P.T) and np.all(np.linalg.eigvalsh(P) > 0)


def test_hurwitz_check():
    with pytest.raises(ConfigError, match="Hurwitz"):
        RBFAdaptiveConfig(k=(0.1, -0.2))
    with pytest.raises(ConfigError, match="Hurwitz"):
        lyapunov_P(0.0, 1.0)


def test_g_sign_must_match_the_ship():
    ctx = ControlContext(rudder_sign=-1.0)
    with pytest.raises(ConfigError, match=r"controller\.g"):
        RBFAdaptiveController(RBFAdaptiveConfig(g=0.004), ctx, g=-0.0037)
    c = make_controller("rbf")
    assert c.g == pytest.approx(ShipModel().B[1])


def test_adaptation_law_makes_lyapunov_function_decrease():
    # error dynamics with an exactly representable f: ψ̈ = f + g δ, f = W*ᵀ h(E)
    k1, k2, phi, g = 1.0, 1.5, 2.0, -0.5
    P = lyapunov_P(k1, k2)
    pb = P @ np.array([0.0, 1.0])
    centres = rbf_grid_centres([-1, -1], [1, 1], 3)
    width = 0.7
    design = RBFDesign(k1, k2, g, phi, 0.0, pb[0], pb[1], centres, width, 1.0, 1.0, math.inf, False)
    anti = design._replace(phi=-phi)
    w_star = np.random.default_rng(0).uniform(-1, 1, 9)
    W = np.zeros(9)
    e, ed = 0.8, -0.3
    dt = 1e-3
    V = []
    for _ in range(20000):
        h = rbf_input_features(design, e, ed)
        delta, _ = rbf_command(design, W, h, e, ed)
        W = rbf_adapt(design, W, h, e, ed, delta, dt)
        f = float(w_star @ rbf_features(np.array([e, ed]), centres, np.full(9, width)))
        psi_dd = f + g * delta
        E = np.array([e, ed])
        wt = W - w_star
        V.append(0.5 * E @ P @ E + wt @ wt / (2 * phi))
        # e = rin − ψ with rin const: ë = −ψ̈
        e, ed = e + dt * ed, ed - dt * psi_dd
    V = np.array(V)
    assert np.all(np.diff(V) <= 1e-9)  # V̇ = −½‖E‖² ≤ 0
    assert V[-1] < V[0] and abs(e) < 0.05 and abs(ed) < 0.05  # the error converges
    # the opposite sign of the law makes V grow: the sign matters
    W = np.zeros(9)
    e, ed = 0.8, -0.3
    V2 = []
    for _ in range(5000):
        h = rbf_input_features(anti, e, ed)
        delta, _ = rbf_command(anti, W, h, e, ed)
        W = rbf_adapt(anti, W, h, e, ed, delta, dt)
        f = float(w_star @ rbf_features(np.array([e, ed]), centres, np.full(9, width)))
        E = np.array([e, ed])
        wt = W - w_star
        V2.append(0.5 * E @ P @ E + wt @ wt / (2 * phi))
        e, ed = e + dt * ed, ed - dt * (f + g * delta)
    assert np.any(np.diff(V2) > 1e-9)


def test_without_adaptation_it_is_the_designed_second_order_law():
    # φ = 0: δ = (k1 e + k2 ė)/g, exactly
    c = make_controller("rbf")
    c = RBFAdaptiveController(RBFAdaptiveConfig(phi=0.0), c.context, g=c.g)
    from adpilot.control.base import Observation

    u = c.act(Observation(0.0, 0.0, 0.01, 0.0, 0.3, 0.0, 0.3, -0.01))
    assert u == pytest.approx((0.08 * 0.3 + 0.52 * -0.01) / c.g)


def test_adaptation_frozen_when_saturated():
    fast = rudder_preset("fast")
    c = make_controller("rbf", rudder=fast)
    from adpilot.control.base import Observation

    big = Observation(0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0)  # |δ| ≫ 35°: saturated
    c.act(big)
    assert not c.W.any()  # act never adapts
    c.learn(big, 0.0, 0.0, big)
    assert not c.W.any()  # frozen
    tiny = Observation(0.0, 0.0, 0.0, 0.0, 0.001, 0.0, 0.001, 0.0)
    c.act(tiny)
    assert not c.W.any()
    c.learn(tiny, 0.0, 0.0, tiny)  # tiny command: adapts
    assert c.W.any()


def test_rbf_alone_turns_the_ship():
    r = simulate(make_controller("rbf"), SCENARIOS["turn-90"], seed=0)
    assert math.degrees(r.heading[-1]) == pytest.approx(90.0, abs=1.0)
