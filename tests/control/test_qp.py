"""The dense interior-point QP solver against the KKT conditions, SciPy and (if installed) OSQP."""

import numpy as np
import pytest
from scipy.optimize import minimize

from adpilot.control import qp as qpmod
from adpilot.control.qp import qp_workspace, solve_qp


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


def _mpc_qps():
    """The QPs an MPC solves on a 10° turn in ss5 (the solver's real load: 34 moves, one or two sides)."""
    from adpilot.sim import RunSpec, run

    seen = []
    orig = qpmod.solve_qp

    def capture(*a, **k):
        seen.append(a)
        return orig(*a, **k)

    qpmod.solve_qp = capture
    try:
        scen = {"name": "t", "duration_s": 20.0, "setpoint": [{"t_s": 0.0, "heading_deg": 10.0}]}
        run(RunSpec.create("mpc", scenario=scen, rudder="fast", dt_s=0.05, seed=0, disturbance="ss5"), "python")
    finally:
        qpmod.solve_qp = orig
    return seen[::2]


@pytest.mark.skipif(not qpmod.COMPILED, reason="numba is not installed")
def test_the_loop_form_is_the_numpy_form_to_rounding():
    """The allocation-free loops and the NumPy iteration: the same statuses and iteration counts, the
    same solutions to 1e-9 (relative), on random QPs with chains and on an MPC's own QPs."""
    rng = np.random.default_rng(7)
    cases = []
    for _ in range(20):  # at 1e-10: at 1e-12 a random QP is at the precision floor, where rounding decides
        H, q, G, h, lb, ub = _random_qp(rng, n=int(rng.integers(2, 20)), m=int(rng.integers(0, 30)))
        k = int(rng.integers(0, len(q) + 1))
        cases.append(((H, q, G, h, lb, ub, -np.full(k, 0.3), np.full(k, 0.3)), 1e-10))
    cases += [(a, 1e-12) for a in _mpc_qps()]  # the MPC's own tolerance
    assert len(cases) > 30
    for (H, q, G, h, lb, ub, clo, chi), tol in cases:
        x0, st0, it0 = solve_qp(H, q, G, h, lb, ub, clo, chi, tol=tol, method="numpy")
        x1, st1, it1 = solve_qp(H, q, G, h, lb, ub, clo, chi, tol=tol, method="loops")
        assert st1 == st0 == "solved"
        assert abs(it1 - it0) <= 1
        assert np.max(np.abs(x1 - x0)) <= 1e-9 * (1.0 + np.max(np.abs(x0)))


def test_an_unknown_method_is_refused():
    with pytest.raises(ValueError, match="method"):
        solve_qp(np.eye(2), np.ones(2), np.zeros((0, 2)), np.zeros(0), method="simplex")


def test_a_workspace_gives_the_same_solution_and_a_small_one_is_replaced():
    rng = np.random.default_rng(3)
    H, q, G, h, lb, ub = _random_qp(rng, n=6, m=9)
    fresh = solve_qp(H, q, G, h, lb, ub)
    ws = qp_workspace(6, 9, 0)
    for _ in range(3):  # reused: nothing of a solve is left in it for the next
        x, st, it = solve_qp(H, q, G, h, lb, ub, workspace=ws)
        assert st == fresh[1] and it == fresh[2] and np.array_equal(x, fresh[0])
    x2 = solve_qp(2 * H, q, G, h, lb, ub, workspace=ws)[0]
    assert not np.array_equal(x2, fresh[0])
    small = qp_workspace(2, 2, 0)
    assert np.array_equal(solve_qp(H, q, G, h, lb, ub, workspace=small)[0], fresh[0])


@pytest.mark.parametrize("method", ["numpy", "loops"])
def test_beyond_double_precision_the_iterate_is_inaccurate_not_a_failure(method):
    """Asked for 1e-16, the normal matrix stops being positive definite at the precision floor: the
    solver says ``inaccurate`` (every residual within √tol) and its iterate is the minimum (SciPy's
    objective to 1e-9, feasible to 1e-12)."""
    if method == "loops" and not qpmod.COMPILED:
        pytest.skip("numba is not installed")
    statuses = []
    for seed in range(8):
        H, q, G, h, lb, ub = _random_qp(np.random.default_rng(seed))
        x, st, _ = solve_qp(H, q, G, h, lb, ub, tol=1e-16, max_iter=200, method=method)
        statuses.append(st)
        if st == "inaccurate":
            ref = _scipy(H, q, G, h, lb, ub)
            assert 0.5 * x @ H @ x + q @ x <= 0.5 * ref @ H @ ref + q @ ref + 1e-9
            assert np.all(G @ x <= h + 1e-12) and np.all(x >= lb - 1e-12) and np.all(x <= ub + 1e-12)
    assert statuses.count("inaccurate") >= 6, statuses
