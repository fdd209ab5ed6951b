"""The MPC QP's row: the solver against its NumPy-form iteration, OSQP and Clarabel on the same QPs."""

from __future__ import annotations

import sys

import numpy as np

from adpilot.sim import RunSpec, run

from .common import best_of, row


def bench_mpc() -> None:
    import adpilot.control.qp as qpmod

    captured = []
    orig = qpmod.solve_qp

    def capture(*a, **k):
        captured.append((a, k))
        return orig(*a, **k)

    qpmod.solve_qp = capture
    try:
        scen = {"name": "t", "duration_s": 60.0, "setpoint": [{"t_s": 0.0, "heading_deg": 10.0}]}
        run(RunSpec.create("mpc", scenario=scen, rudder="fast", dt_s=0.05, seed=0), "python")
    finally:
        qpmod.solve_qp = orig
    probs = captured[::4]

    def ours():
        for a, k in probs:
            orig(*a, **k)

    t_ours = best_of(ours) / len(probs)

    def numpy_form():  # the solver before the allocation-free loops: the NumPy iteration, compiled
        for a, k in probs:
            orig(*a, **{**k, "method": "numpy"})

    if qpmod.COMPILED:
        t_np = best_of(numpy_form) / len(probs)
        row("one MPC QP solve (33 moves), interior point", t_ours, t_np, "the NumPy-form iteration", "≥ 2×",
            t_np / t_ours >= 2.0)  # fmt: skip
    from scipy import sparse

    def stacked(a):
        H, q, G, h, lb, ub, clo, chi = a
        n = len(q)
        D = (np.eye(n) - np.eye(n, k=-1))[: len(clo)]
        return H, q, np.vstack([G, np.eye(n), -np.eye(n), D, -D]), np.concatenate([h, ub, -lb, chi, -clo])

    try:
        import osqp

        def run_osqp():
            for a, _ in probs:
                H, q, A, b = stacked(a)
                s = osqp.OSQP()
                s.setup(
                    P=sparse.csc_matrix(np.triu(H)),
                    q=q,
                    A=sparse.csc_matrix(A),
                    l=np.full(len(b), -np.inf),
                    u=b,
                    verbose=False,
                    eps_abs=1e-6,
                    eps_rel=1e-6,
                    max_iter=4000,
                )
                s.solve()

        row("one MPC QP solve (33 moves), interior point", t_ours, best_of(run_osqp, 1) / len(probs), "OSQP, cold")
    except ImportError:
        print("  (osqp not installed: row skipped)", file=sys.stderr)
    try:
        import clarabel

        def run_clarabel():
            st = clarabel.DefaultSettings()
            st.verbose = False
            for a, _ in probs:
                H, q, A, b = stacked(a)
                clarabel.DefaultSolver(
                    sparse.csc_matrix(np.triu(H)), q, sparse.csc_matrix(A), b, [clarabel.NonnegativeConeT(len(b))], st
                ).solve()

        row("one MPC QP solve (33 moves), interior point", t_ours, best_of(run_clarabel, 1) / len(probs), "Clarabel")
    except ImportError:
        print("  (clarabel not installed: row skipped)", file=sys.stderr)
