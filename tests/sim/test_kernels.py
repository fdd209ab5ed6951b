"""The compiled pieces pinned to the readable functions they stand for."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adpilot.control.base import wrap_angle, wrap_angles
from adpilot.control.networks import mlp_backward, mlp_forward, mlp_init
from adpilot.control.parallel import SELECTION_RULES, select_rudder
from adpilot.control.pid import pid_step
from adpilot.sim import compiled_available

pytestmark = pytest.mark.skipif(not compiled_available(), reason="numba is not installed")

if compiled_available():
    from adpilot.sim import compiled as C
    from adpilot.sim import kernel_nets as N

finite = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(finite)
def test_wrap_angle_compiled_and_vector_forms_are_the_scalar_one(a):
    w = wrap_angle(a)
    assert -math.pi < w <= math.pi
    assert C._wrap(a) == w
    assert wrap_angles(np.array([a]))[0] == w


@pytest.mark.parametrize("sizes", [(2, 6, 1), (3, 6, 1), (2, 4, 5, 1), (3, 7, 3, 2, 1)])
@pytest.mark.parametrize("bias", [False, True])
@pytest.mark.parametrize("output", ["linear", "bipolar"])
def test_network_passes_are_bit_identical(sizes, bias, output):
    rng = np.random.default_rng(len(sizes) * 10 + bias)
    p = mlp_init(rng, sizes, bias=bias, init_range=0.8)
    if bias:
        p = {k: (v + rng.normal(0, 0.3, v.shape) if k.startswith("b") else v) for k, v in p.items()}
    W, b, sz, has_b = N._pack_net(p)
    assert has_b == bias
    for _ in range(20):
        x = rng.normal(0, 2, sizes[0])
        y, acts = mlp_forward(p, x, output)
        kacts = np.zeros((len(sizes), W.shape[1]))
        ky = N._fwd(W, b, sz, bias, output == "bipolar", x, kacts)
        assert ky == y[0]
        for i, a in enumerate(acts):
            assert np.array_equal(kacts[i, : a.size], a)
        dy = rng.normal()
        grads, dx = mlp_backward(p, acts, np.array([dy]), output)
        gW, gb = np.zeros_like(W), np.zeros_like(b)
        delta, tmp = np.zeros(W.shape[1]), np.zeros(W.shape[1])
        N._bwd(W, sz, bias, output == "bipolar", kacts, dy, gW, gb, delta, tmp, True)
        assert np.array_equal(delta[: sizes[0]], dx)
        kg = N._unpack_net(gW, gb, sz, bias)
        for k in grads:
            assert np.array_equal(kg[k], grads[k]), k
    assert N._unpack_net(W, b, sz, bias).keys() == p.keys()


def test_warm_start_kernel_matches_the_numpy_fit():
    from adpilot.control.adhdp import ADHDPAgent, ADHDPConfig

    for bias in (False, True):
        cfg = ADHDPConfig(actor_bias=bias, actor_hidden=(6, 4))
        a, b = ADHDPAgent(cfg, 2, 1), ADHDPAgent(cfg, 2, 1)
        a.reset(np.random.default_rng(4))
        b.reset(np.random.default_rng(4))
        rng = np.random.default_rng(9)
        xs = rng.uniform(-1, 1, (128, 2))
        t = np.clip(3 * xs[:, :1] + xs[:, 1:], -0.9, 0.9)
        rms_a = a.warm_start(xs, t, iterations=200)
        b.fit_backend = C.warm_start_fit
        rms_b = b.warm_start(xs, t, iterations=200)
        assert rms_a < 0.2 and rms_a == pytest.approx(rms_b, rel=1e-9)
        for k in a.actor:
            np.testing.assert_allclose(a.actor[k], b.actor[k], rtol=1e-9, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-3, 3),
    st.floats(-0.1, 0.1),
    st.floats(-1, 1),
    st.floats(-1, 1),
    st.floats(0, 50),
    st.floats(0, 1),
    st.floats(0, 200),
    st.sampled_from([10.0, 100.0, math.inf]),
    st.booleans(),
    st.booleans(),
)
def test_pid_step_compiled_is_the_python_function(e, ed, integ, filt, kp, ki, kd, n, on_error, aw):
    if on_error and math.isinf(n):
        n = 100.0
    args = (e, ed, integ, filt, kp, ki, kd, n, 0.05, on_error, math.radians(35), aw)
    assert C._pid_step(*args) == pid_step(*args)


@settings(max_examples=200, deadline=None)
@given(st.floats(-2, 2), st.floats(-2, 2), st.floats(-1, 1), st.sampled_from([-1.0, 1.0]))
def test_selection_rules_compiled_are_the_python_ones(ua, ur, e, sign):
    for i, rule in enumerate(SELECTION_RULES):
        assert C._select(ua, ur, e, sign, i) == select_rudder(ua, ur, e, sign, rule)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1, 1), st.floats(-2, 2), st.sampled_from([0.0, 0.5, 3.0]))
def test_actuator_step_compiled_is_the_python_function(prev, cmd, tau):
    from adpilot.plant.actuator import actuator_step

    args = (prev, cmd, 0.01, math.radians(35), math.radians(7), tau)
    assert C._actuator_step(*args) == actuator_step(*args)
