"""The dense interior-point QP solver against the KKT conditions, SciPy and (if installed) OSQP."""

import numpy as np
import pytest
from scipy.optimize import minimize

from adpilot.control.qp import solve_qp


def _random_qp(rng, n=8, m=12):
    A = rng.standard_normal((n, n))
    H = A @ A.T + 0.1 * np.eye(n)
    q = rng.standard_normal(n) * 3
    G = rng.standard_normal((m, n))
    h = rng.uniform(0.1, 1.0, m)  # x = 0 is strictly feasible
    lb = -rng.uniform(0.2, 2.0, n)
    ub = rng.uniform(0.2, 2.0, n)
    return H, q, G, h, lb, ub


def _scipy(H, q, G, h, lb, ub, clo=None, chi=None):
    n = len(q)
    cons = [{"type": "ineq", "fun": lambda x: h - G @ x, "jac": lambda x: -G}]
    if clo is not None:
        D = (np.eye(n) - np.eye(n, k=-1))[: len(clo)]
        cons += [
            {"type": "ineq", "fun": lambda x: chi - D @ x, "jac": lambda x: -D},
            {"type": "ineq", "fun": lambda x: D @ x - clo, "jac": lambda x: D},
        ]
    r = minimize(
        lambda x: 0.5 * x @ H @ x + q @ x,
        np.zeros(n),
        jac=lambda x: H @ x + q,
        bounds=list(zip(lb, ub, strict=True)),
        constraints=cons,
        method="SLSQP",
        options={"ftol": 1e-12, "maxiter": 1000},
    )
    # SLSQP may stop with "positive directional derivative" at this tolerance: its point is checked feasible
    assert r.success or r.status == 8
    return r.x


@pytest.mark.parametrize("seed", range(6))
def test_random_qps_match_scipy_and_satisfy_kkt(seed):
    rng = np.random.default_rng(seed)
    H, q, G, h, lb, ub = _random_qp(rng)
    x, status, it = solve_qp(H, q, G, h, lb, ub)
    assert status == "solved" and it < 40
    assert np.all(G @ x <= h + 1e-8) and np.all(x >= lb - 1e-8) and np.all(x <= ub + 1e-8)
    ref = _scipy(H, q, G, h, lb, ub)
    assert np.all(G @ ref <= h + 1e-6)
    f = lambda v: 0.5 * v @ H @ v + q @ v  # noqa: E731
    assert f(x) <= f(ref) + 1e-7  # no worse than SciPy (whose point may be 1e-8 infeasible); H ≻ 0: unique minimiser
    np.testing.assert_allclose(x, ref, atol=1e-4)


def test_unconstrained_minimum_is_the_linear_solve():
    rng = np.random.default_rng(1)
    A = rng.standard_normal((5, 5))
    H = A @ A.T + np.eye(5)
    q = rng.standard_normal(5)
    x, status, _ = solve_qp(H, q, np.zeros((0, 5)), np.zeros(0))
    assert status == "solved"
    np.testing.assert_allclose(x, np.linalg.solve(H, -q), rtol=1e-8, atol=1e-10)


def test_chain_constraints_limit_the_differences():
    # min Σ (x_i − 1)² with |x_0| ≤ 0.3 and |x_j − x_{j−1}| ≤ 0.3: a ramp 0.3, 0.6, 0.9, 1, 1
    n = 5
    H = 2 * np.eye(n)
    q = -2 * np.ones(n)
    x, status, _ = solve_qp(H, q, np.zeros((0, n)), np.zeros(0), chain_lo=np.full(n, -0.3), chain_hi=np.full(n, 0.3))
    assert status == "solved"
    np.testing.assert_allclose(x, [0.3, 0.6, 0.9, 1.0, 1.0], atol=1e-7)


def test_chain_and_rows_together_match_scipy():
    rng = np.random.default_rng(7)
    H, q, G, h, lb, ub = _random_qp(rng, n=6, m=4)
    clo, chi = -np.full(4, 0.4), np.full(4, 0.4)
    x, status, _ = solve_qp(H, q, G, h, lb, ub, clo, chi)
    assert status == "solved"
    np.testing.assert_allclose(x, _scipy(H, q, G, h, lb, ub, clo, chi), atol=1e-5)


def test_matches_osqp_when_installed():
    osqp = pytest.importorskip("osqp")
    from scipy import sparse

    rng = np.random.default_rng(3)
    H, q, G, h, lb, ub = _random_qp(rng, n=10, m=15)
    x, _, _ = solve_qp(H, q, G, h, lb, ub)
    solver = osqp.OSQP()
    A = sparse.csc_matrix(np.vstack([G, np.eye(10)]))
    solver.setup(
        P=sparse.csc_matrix(np.triu(H)),
        q=q,
        A=A,
        l=np.concatenate([np.full(15, -np.inf), lb]),
        u=np.concatenate([h, ub]),
        verbose=False,
        eps_abs=1e-10,
        eps_rel=1e-10,
        max_iter=100000,
        polishing=True,
    )
    ref = solver.solve().x
    np.testing.assert_allclose(x, ref, atol=1e-5)


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match="chain"):
        solve_qp(np.eye(2), np.zeros(2), np.zeros((0, 2)), np.zeros(0), chain_lo=np.zeros(3), chain_hi=np.zeros(3))
