import numpy as np
import pytest

from adpilot.control.networks import (
    bipolar_sigmoid,
    mlp_backward,
    mlp_forward,
    mlp_init,
    rbf_features,
    rbf_grid_centres,
)


def test_bipolar_sigmoid_is_eq5():
    q = np.linspace(-30, 30, 101)
    np.testing.assert_allclose(bipolar_sigmoid(q), (1 - np.exp(-q)) / (1 + np.exp(-q)), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("output", ["linear", "bipolar"])
@pytest.mark.parametrize("bias", [False, True])
@pytest.mark.parametrize("sizes", [(3, 6, 1), (2, 5, 4, 2)])
def test_gradients_match_finite_differences(output, bias, sizes):
    rng = np.random.default_rng(7)
    p = mlp_init(rng, sizes, bias=bias, init_range=0.8)
    if bias:
        for k in p:
            if k.startswith("b"):
                p[k] = rng.uniform(-0.5, 0.5, p[k].shape)
    x = rng.uniform(-1, 1, sizes[0])
    c = rng.standard_normal(sizes[-1])  # L = c · y

    def loss(pp, xx):
        return float(c @ mlp_forward(pp, xx, output)[0])

    _, acts = mlp_forward(p, x, output)
    grads, dx = mlp_backward(p, acts, c, output)
    h = 1e-6
    for k, w in p.items():
        num = np.zeros_like(w)
        for idx in np.ndindex(w.shape):
            wp = {**p, k: w.copy()}
            wm = {**p, k: w.copy()}
            wp[k][idx] += h
            wm[k][idx] -= h
            num[idx] = (loss(wp, x) - loss(wm, x)) / (2 * h)
        np.testing.assert_allclose(grads[k], num, rtol=1e-6, atol=1e-9)
    num_dx = np.array([(loss(p, x + h * e) - loss(p, x - h * e)) / (2 * h) for e in np.eye(x.size)])
    np.testing.assert_allclose(dx, num_dx, rtol=1e-6, atol=1e-9)


def test_batch_equals_sum_of_single():
    rng = np.random.default_rng(1)
    p = mlp_init(rng, (2, 6, 1), bias=True, init_range=0.5)
    X = rng.uniform(-1, 1, (10, 2))
    Y, acts = mlp_forward(p, X, "bipolar")
    D = rng.standard_normal((10, 1))
    G, dX = mlp_backward(p, acts, D, "bipolar")
    tot = {k: np.zeros_like(v) for k, v in p.items()}
    for i in range(10):
        y, a = mlp_forward(p, X[i], "bipolar")
        np.testing.assert_allclose(y, Y[i], rtol=1e-14)
        g, dx = mlp_backward(p, a, D[i], "bipolar")
        np.testing.assert_allclose(dx, dX[i], rtol=1e-12, atol=1e-15)
        for k in tot:
            tot[k] += g[k]
    for k in tot:
        np.testing.assert_allclose(G[k], tot[k], rtol=1e-12, atol=1e-15)


def test_no_bias_network_is_odd():
    p = mlp_init(np.random.default_rng(3), (2, 6, 1), bias=False, init_range=1.0)
    x = np.array([0.3, -0.7])
    assert mlp_forward(p, -x, "bipolar")[0] == pytest.approx(-mlp_forward(p, x, "bipolar")[0])
    assert mlp_forward(p, np.zeros(2), "bipolar")[0][0] == 0.0


def test_rbf_features_known_values():
    c = rbf_grid_centres([-1, -1], [1, 1], 3)
    assert c.shape == (9, 2) and np.allclose(c[4], [0, 0])
    h = rbf_features(np.array([0.0, 0.0]), c, np.full(9, 0.5))
    assert h[4] == 1.0
    assert h[0] == pytest.approx(np.exp(-2.0 / (2 * 0.25)))
