"""The compiled engine pinned to the reference loop (the oracle), and determinism of both."""

import math

import numpy as np
import pytest

from adpilot.control.registry import CONTROLLER_PRESETS
from adpilot.sim import RunSpec, compiled_available, run, run_batch
from adpilot.sim.scenarios import SCENARIOS

pytestmark = pytest.mark.skipif(not compiled_available(), reason="numba is not installed")

#: families with a kernel (MPC runs on the reference engine by design: its QP is not compiled)
# adhdp-rl (replay, markov observation) runs on the reference engine too (tests/control/test_adhdp_rl.py)
# MPC and the LQG have no kernel (their engines' equivalence is the sea engines' test's: tests/sim/test_sea_engines.py)
PRESETS = sorted(
    p for p, (family, _, _) in CONTROLLER_PRESETS.items() if family not in ("mpc", "lqg") and p != "adhdp-rl"
)
RUDDERS = ("unlimited", "fast")


def _close(a: np.ndarray, b: np.ndarray, rtol: float = 1e-9) -> None:
    """Equal to ``rtol`` relative to each signal's range (a trace near zero is compared to its scale)."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    scale = np.maximum(np.max(np.abs(a), axis=0), 1e-300)
    np.testing.assert_array_less(np.max(np.abs(a - b), axis=0), rtol * scale + 1e-300)


#: The presets that learn every 0.01 s over ``course-keeping`` (600 s, one set-point) take 54 s of the
#: reference loop and add no code path to ``turn-90-long`` (300 s, one set-point), which they still run.
_LONG_AND_FINE = {
    (p, "course-keeping")
    for p, (family, _, period) in CONTROLLER_PRESETS.items()
    if family in ("adhdp", "parallel") and period < 0.05
}
CASES = [
    pytest.param(p, r, s, id=f"{p}-{r}-{s}")
    for s in sorted(SCENARIOS)
    for r in RUDDERS
    for p in PRESETS
    if (p, s) not in _LONG_AND_FINE
]


@pytest.mark.parametrize(("preset", "rudder", "scenario"), CASES)
def test_compiled_engine_matches_the_reference(preset, rudder, scenario):
    spec = RunSpec.create(preset, scenario=scenario, rudder=rudder, seed=7)
    ref = run(spec, "python")
    cmp = run(spec, "compiled")
    assert ref.engine == "python" and cmp.engine == "compiled"
    _close(ref.states, cmp.states)
    _close(ref.rudder, cmp.rudder)
    _close(ref.rudder_cmd, cmp.rudder_cmd)
    assert ref.events == cmp.events
    assert sorted(ref.diagnostics) == sorted(cmp.diagnostics)
    for k, v in ref.diagnostics.items():
        w = cmp.diagnostics[k]
        assert v.shape == w.shape
        fin = np.isfinite(v)
        assert np.array_equal(fin, np.isfinite(w)), k
        if fin.any():
            _close(v[fin], w[fin])


def test_families_without_a_kernel_run_on_the_reference_engine_silently(capfd):
    # MPC runs in the reference loop, its plant stepped by the kernel's inner loop: the same result bit for bit
    spec = RunSpec.create("mpc", scenario="turn-90", rudder="fast", seed=1)
    res = run(spec, "compiled")
    assert res.engine == "compiled"
    np.testing.assert_array_equal(res.states, run(spec, "python").states)
    assert "notice" not in capfd.readouterr().err


def _learning_specs():
    return [
        RunSpec.create(p, scenario="narrow-river", rudder=r, seed=3)
        for p in ("adhdp", "adhdp-paper", "parallel", "parallel-paper", "rbf")
        for r in RUDDERS
    ]


@pytest.mark.parametrize("spec", _learning_specs(), ids=lambda s: f"{s.controller['name']}-{s.rudder.name}")
def test_both_engines_leave_the_controller_in_the_same_state(spec):
    # training runs episodes back to back on one controller: its learned state must not depend on the engine
    a, b = spec.build_controller(), spec.build_controller()
    run(spec, "python", controller=a)
    run(spec, "compiled", controller=b)
    sa, sb = a.state_dict(), b.state_dict()
    assert sorted(sa) == sorted(sb)
    for k in sa:
        np.testing.assert_allclose(sa[k], sb[k], rtol=1e-9, atol=1e-12, err_msg=k)
    assert getattr(a, "diverged", False) == getattr(b, "diverged", False)
    # a second episode that keeps learning
    from adpilot.sim.engine import simulate_with

    kw = dict(ship=spec.plant(), rudder=spec.rudder, disturbance=spec.disturbance, dt=spec.dt_s, seed=11)
    ra = simulate_with("python")(a, spec.scenario, reset_controller=False, **kw)
    rb = simulate_with("compiled")(b, spec.scenario, reset_controller=False, **kw)
    _close(ra.states, rb.states)


def test_the_same_seed_gives_bit_identical_results_on_each_engine():
    spec = RunSpec.create("parallel", scenario="narrow-river", rudder="fast", seed=5)
    for engine in ("python", "compiled"):
        r1, r2 = run(spec, engine), run(spec, engine)
        assert np.array_equal(r1.states, r2.states) and np.array_equal(r1.rudder, r2.rudder)
    other = run(spec.replace(seed=6), "compiled")
    assert not np.array_equal(other.states, run(spec, "compiled").states)


def test_batch_results_do_not_depend_on_the_number_of_threads():
    base = RunSpec.create("parallel", scenario="turn-90", rudder="unlimited")
    specs = [base.replace(seed=s) for s in range(6)] + [RunSpec.create("pid-fast", rudder="fast", seed=1)]
    one = run_batch(specs, "compiled", threads=1)
    two = run_batch(specs, "compiled", threads=2)
    for a, b in zip(one, two, strict=True):
        assert np.array_equal(a.states, b.states) and a.seed == b.seed
    assert [r.seed for r in one] == [s.seed for s in specs]
    from adpilot.metrics import leg_metrics

    legs = run_batch(specs, "compiled", threads=2, map_result=leg_metrics)
    assert [m[0]["iae_rad_s"] for m in legs] == [leg_metrics(r)[0]["iae_rad_s"] for r in one]


def test_exploration_draws_the_same_stream_on_both_engines():
    spec = RunSpec.create(
        "adhdp",
        scenario="turn-90",
        seed=2,
        **{"controller.agent.exploration_std": {"initial": 0.05, "final": 0.01, "time_constant": 20.0}},
    )
    a, b = run(spec, "python"), run(spec, "compiled")
    _close(a.states, b.states)
    assert not np.array_equal(
        a.states, run(spec.replace(**{"controller.agent.exploration_std.initial": 0.0}), "python").states
    )


def test_rk4_integrator_matches():
    spec = RunSpec.create("pid-fast", scenario="turn-90", rudder="fast", integrator="rk4", dt_s=0.05)
    a, b = run(spec, "python"), run(spec, "compiled")
    _close(a.states, b.states)
    zoh = run(spec.replace(**{"simulation.integrator": "zoh"}), "compiled")
    assert np.max(np.abs(zoh.heading - b.heading)) < 1e-4  # RK4 at 0.05 s is close to the exact ZOH


def test_a_diverging_state_is_reported_identically():
    # an absurd gain on a fast rudder is fine; a huge unlimited PID gain blows the state up to inf
    spec = RunSpec.create(
        {"type": "pid", "kp": 1e300, "kd": 1e300, "control_period_s": 0.01}, scenario="turn-90", seed=0
    )
    a, b = run(spec, "python"), run(spec, "compiled")
    assert a.events == b.events and a.events
    assert a.t.size == b.t.size
    assert math.isfinite(a.heading[0])
