import numpy as np
import pytest
import scipy.signal

from adpilot.plant.integrate import rk4_step, zoh_discretise
from adpilot.plant.ship import ShipModel


def test_zoh_scalar_known_answer():
    a, b, dt = -0.7, 2.0, 0.3
    Phi, G = zoh_discretise(np.array([[a]]), np.array([b]), dt)
    assert Phi[0, 0] == pytest.approx(np.exp(a * dt), rel=1e-14)
    assert G[0] == pytest.approx((np.exp(a * dt) - 1) / a * b, rel=1e-13)


def test_zoh_matches_scipy_cont2discrete():
    m = ShipModel()
    Phi, G = zoh_discretise(m.A, m.B, 0.25)
    Ad, Bd, *_ = scipy.signal.cont2discrete((m.A, m.B[:, None], np.eye(3), np.zeros((3, 1))), 0.25, method="zoh")
    np.testing.assert_allclose(Phi, Ad, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(G, Bd[:, 0], rtol=1e-12, atol=1e-15)


def test_zoh_is_exact_for_linear_plant_under_held_input():
    # integrate with many tiny RK4 steps: must agree with one exact ZOH step
    m = ShipModel()
    x0 = np.array([0.3, -0.01, 0.2])
    u = 0.1
    Phi, G = zoh_discretise(m.A, m.B, 2.0)
    exact = Phi @ x0 + G * u
    x = x0.copy()
    for _ in range(2000):
        x = rk4_step(lambda xx, uu: m.A @ xx + m.B * uu, x, u, 0.001)
    np.testing.assert_allclose(x, exact, rtol=1e-10, atol=1e-13)


def test_rk4_error_falls_16x_when_dt_halves():
    # ẋ = -x + sin(x) u (nonlinear), reference from a very fine RK4
    def f(x, u):
        return -x + np.sin(x) * u

    def run(dt, T=2.0):
        x = np.array([1.0])
        for _ in range(round(T / dt)):
            x = rk4_step(f, x, 2.0, dt)
        return x[0]

    ref = run(1e-4)
    e1 = abs(run(0.1) - ref)
    e2 = abs(run(0.05) - ref)
    assert 12.0 < e1 / e2 < 20.0
