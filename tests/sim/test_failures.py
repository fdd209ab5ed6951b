"""Never a silent failure: runs that leave the physical range, controllers that cannot act (both engines)."""

import math

import numpy as np
import pytest

from adpilot.metrics import leg_metrics
from adpilot.sim import RunSpec, run
from adpilot.sim.plant import (
    LOST_AT_END_RATE_PRIME,
    LOST_HEADING_RAD,
    MAX_YAW_RATE_PRIME,
    end_event,
    leg_target,
    range_code,
    state_limits,
)


def test_range_code_and_leg_target():
    assert leg_target(0.0, math.radians(350.0)) == pytest.approx(math.radians(-10.0))
    assert leg_target(4 * math.pi, 0.1) == pytest.approx(4 * math.pi + 0.1)
    psi_lim, r_lim = state_limits(180.0, 9.0)
    assert psi_lim == LOST_HEADING_RAD and r_lim == pytest.approx(MAX_YAW_RATE_PRIME * 9.0 / 180.0)
    assert range_code(0.0, 0.0, 0.0, 0.0, psi_lim, r_lim) == 0
    assert range_code(math.nan, 0.0, 0.0, 0.0, psi_lim, r_lim) == 1
    assert range_code(0.0, 0.0, 2 * math.pi + 0.01, 0.0, psi_lim, r_lim) == 3
    assert range_code(0.0, -1.01 * r_lim, 0.0, 0.0, psi_lim, r_lim) == 4


WEAK = {"type": "pid", "kp": 0.05, "kd": 0.0, "ki": 0.0, "control_period_s": 0.05, "name": "weak"}
TURN_60 = {"name": "t", "duration_s": 60.0, "setpoint": [{"t_s": 0.0, "heading_deg": 90.0}]}


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_a_run_that_loses_the_heading_is_flagged_diverged(engine):
    # a PID far too weak for the directionally unstable 6 m USV: the hull runs away and circles
    spec = RunSpec.create(WEAK, scenario=TURN_60, ship="usv-6", rudder="small-craft", dt_s=0.05, time_scale="ship")
    res = run(spec, engine)
    assert len(res.events) == 1 and "lost the heading" in res.events[0] and res.events[0].endswith("physical range")
    assert res.t[-1] == pytest.approx(60.0)  # flagged, not cut: the arrays keep their length
    t_event = float(res.events[0].split("t = ")[1].split(" s")[0])
    k = round(t_event / spec.dt_s)
    assert abs(res.heading[k] - leg_target(0.0, math.pi / 2)) > LOST_HEADING_RAD
    m = round(spec.controller["control_period_s"] / spec.dt_s)
    assert abs(res.heading[k - m] - math.pi / 2) <= LOST_HEADING_RAD  # the control instant before it was inside
    legs = leg_metrics(res)
    assert math.isnan(legs[0]["settling_time_s"]) and "lost the heading" in legs[0]["reasons"]["all"]


def test_both_engines_flag_the_same_step_with_the_same_words():
    spec = RunSpec.create(WEAK, scenario=TURN_60, ship="usv-6", rudder="small-craft", dt_s=0.05, time_scale="ship")
    a, b = run(spec, "compiled"), run(spec, "python")
    assert a.events == b.events
    np.testing.assert_allclose(a.heading, b.heading, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_a_ship_turning_in_circles_is_caught(engine):
    hard = "callable:tests.helpers.policies:hard_over"
    spec = RunSpec.create(hard, scenario="turn-90-long", rudder="fast", dt_s=0.05)
    res = run(spec, engine)
    assert len(res.events) == 1 and "lost the heading" in res.events[0], res.events
    assert float(res.events[0].split("t = ")[1].split(" s")[0]) < 100.0  # a full turn past 90° in ~90 s


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_non_finite_commands_go_to_midships_and_are_counted(engine):
    spec = RunSpec.create(
        "callable:tests.helpers.policies:nan_near_target", scenario="turn-90-long", rudder="fast", dt_s=0.05
    )
    res = run(spec, engine)  # a policy has no kernel: both engines run the reference loop
    fails = [e for e in res.events if e.startswith("controller-failure")]
    assert len(fails) == 1 and "non-finite rudder command: rudder to midships (in " in fails[0]
    n_failed = int(fails[0].split("(in ")[-1].split(" of ")[0])
    assert n_failed > 10
    assert np.all(np.isfinite(res.rudder_cmd))
    # once it failed the command is midships: the last commands are 0
    assert res.rudder_cmd[-1] == 0.0
    assert "controller-failure" in leg_metrics(res)[0]["reasons"]["all"]


def test_kernel_and_reference_count_non_finite_actor_outputs_alike():
    spec = RunSpec.create("adhdp-frozen", scenario="turn-90-long", rudder="fast", dt_s=0.05)
    outs = []
    for engine in ("compiled", "python"):
        from adpilot.sim.engine import simulate_with

        c = spec.build_controller()
        c.reset(np.random.default_rng(0))
        c.agent.actor["W0"][:] = np.nan  # a network that cannot act (load_state_dict refuses it)
        res = simulate_with(engine)(
            c, spec.scenario, ship=spec.plant(), rudder=spec.rudder, dt=spec.dt_s, seed=0, reset_controller=False
        )
        outs.append(res)
    assert outs[0].events == outs[1].events
    assert outs[0].events and outs[0].events[0].startswith("controller-failure at t = 0.000 s")
    np.testing.assert_array_equal(outs[0].rudder_cmd, outs[1].rudder_cmd)


def test_a_failed_qp_is_recorded_and_the_rudder_is_held(monkeypatch):
    import adpilot.control.qp as qp

    real = qp.solve_qp
    calls = {"n": 0}

    def flaky(*a, **kw):
        calls["n"] += 1
        x, status, it = real(*a, **kw)
        return (x, "numerical-failure", it) if 100 <= calls["n"] < 110 else (x, status, it)

    monkeypatch.setattr(qp, "solve_qp", flaky)
    spec = RunSpec.create("mpc", scenario="turn-90-long", rudder="fast", dt_s=0.05)
    res = run(spec, "python")
    fails = [e for e in res.events if e.startswith("controller-failure")]
    assert len(fails) == 1
    assert "MPC QP failed (numerical-failure): rudder held at its present angle (in 10 of 600 control" in fails[0]
    assert fails[0].startswith("controller-failure at t = 49.500 s")
    # held: over the failed periods the command is the rudder angle at the start of each period
    k = [990 + 10 * i for i in range(10)]
    np.testing.assert_array_equal(res.rudder_cmd[k], res.rudder[[j - 1 for j in k]])


def test_mpc_counts_its_solver_statuses():
    spec = RunSpec.create("mpc", scenario="turn-90-long", rudder="fast", dt_s=0.05)
    c = spec.build_controller()
    from adpilot.sim.reference import simulate

    simulate(c, spec.scenario, ship=spec.plant(), rudder=spec.rudder, dt=spec.dt_s, seed=0)
    assert sum(c.qp_status_counts.values()) == 600
    assert c.qp_status_counts.get("numerical-failure", 0) == 0


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_a_yaw_rate_beyond_any_hull_ends_the_run(engine):
    # PID with an absurd gain and an unlimited rudder on the fast 40 m boat: the yaw rate leaves every
    # physical range long before the heading has turned a full circle
    table = {"type": "pid", "kp": 1e4, "kd": 0.0, "ki": 0.0, "control_period_s": 0.01, "name": "absurd"}
    spec = RunSpec.create(table, scenario="turn-90", ship="patrol-40", rudder="unlimited", dt_s=0.01)
    res = run(spec, engine)
    assert "yaw rate" in res.events[0] and "beyond any hull" in res.events[0]
    r_lim = MAX_YAW_RATE_PRIME * 12.0 / 40.0
    k = round(float(res.events[0].split("t = ")[1].split(" s")[0]) / 0.01)
    assert abs(res.yaw_rate[k]) > r_lim and abs(res.yaw_rate[k - 1]) <= r_lim


def _states(psi, r):
    x = np.zeros((len(psi), 3))
    x[:, 1], x[:, 2] = r, psi
    return x


def test_the_end_of_a_run_that_runs_away_is_lost_and_a_settling_one_is_not():
    n, dt, L, U = 101, 1.0, 180.0, 9.0
    legs = ((0.0, 100.0, math.pi / 2),)
    ref = np.full(n, math.pi / 2)
    # ends 359.97° off, still turning away: lost, although the range check (a full turn) never fired
    psi = np.linspace(0.0, math.pi / 2 - math.radians(359.97), n)
    ev = end_event(_states(psi, -0.05), ref, legs, dt, L, U)
    assert ev is not None and ev.startswith("diverged at t = 100.000 s (the run's end): lost, the heading 360°")
    # 134° off, turning away at r' = 1.2: lost; the same rate towards the set-point: not lost (still turning)
    psi = np.full(n, math.pi / 2 - math.radians(134.0))
    r_fast = 1.2 * U / L
    ev = end_event(_states(psi, -r_fast), ref, legs, dt, L, U)
    assert ev is not None and "turning away" in ev and "r' = 1.2" in ev
    assert end_event(_states(psi, +r_fast), ref, legs, dt, L, U) is None
    # turning away slower than the limit (an overshoot at the window's end): not lost
    assert end_event(_states(psi, -0.9 * LOST_AT_END_RATE_PRIME * U / L), ref, legs, dt, L, U) is None
    # settled, and a target 350° away on the compass that is 10° away on the unwrapped axis: not lost
    assert end_event(_states(np.full(n, math.pi / 2), 0.0), ref, legs, dt, L, U) is None
    psi = np.full(n, math.radians(-10.0))
    assert end_event(_states(psi, 0.0), np.full(n, math.radians(340.0)), ((0.0, 100.0, 0.0),), dt, L, U) is None


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_a_run_that_ends_lost_is_flagged_in_both_engines(engine):
    # the paper's PID on the 320 m tanker in its own time: 314° off at the end of turn-90-long, still turning
    # away, inside the full-turn range check (stored ok before)
    spec = RunSpec.create("pid-paper", scenario="turn-90-long", ship="kvlcc2", rudder="fast", time_scale="ship")
    res = run(spec, engine)
    assert len(res.events) == 1 and "(the run's end): lost, the heading 314° from its set-point" in res.events[0]
    # on the 40 m patrol boat pid-tuned ends its 90° turn swinging away from the set-point at r' > 1
    spec = RunSpec.create("pid-tuned", scenario="turn-90", ship="patrol-40", rudder="fast", time_scale="ship")
    res = run(spec, engine)
    assert len(res.events) == 1 and "lost, turning away from its set-point" in res.events[0]
    assert not math.isfinite(leg_metrics(res)[0]["settling_time_s"])


def test_a_lost_run_is_stored_diverged_and_counted(tmp_path):
    from adpilot.experiments.store import RunStore
    from adpilot.experiments.sweep import SweepPlan, SweepPoint, run_sweep, summary_rows

    spec = RunSpec.create("pid-paper", scenario="turn-90-long", ship="kvlcc2", rudder="fast", time_scale="ship")
    plan = SweepPlan("lost", (0,), (SweepPoint(0, {"controller": "pid-paper"}, spec),), ("controller",), 0.02)
    run_sweep(plan, tmp_path, workers=1, quiet=True)
    with RunStore(tmp_path / "runs.sqlite", create=False) as store:
        (row,) = store.runs()
    assert row["status"] == "diverged" and "lost" in row["reason"]
    rows = summary_rows(plan, [row])
    assert rows and all(r["n_diverged"] == 1 and r["n_lost"] == 1 for r in rows)


def _square(n_half, half_s, dt, amp):
    k = round(half_s / dt)
    return np.concatenate([np.full(k, amp * (1 if i % 2 == 0 else -1)) for i in range(n_half)])


def test_a_hard_over_oscillation_is_a_limit_cycle_and_a_course_change_is_not():
    from adpilot.sim.plant import LIMIT_CYCLE_SWINGS, limit_cycle_event

    dt, lim = 0.1, math.radians(35.0)
    ref = np.zeros(10_000)
    d = np.zeros(10_000)
    sq = _square(LIMIT_CYCLE_SWINGS, 24.0, dt, 0.95 * lim)
    d[1000 : 1000 + sq.size] = sq
    ev = limit_cycle_event(d, ref, dt, lim)
    assert ev is not None and ev.startswith("limit-cycle at t = 100.000 s") and f"{LIMIT_CYCLE_SWINGS} times" in ev
    assert "period ≈ 48 s" in ev
    # one swing fewer, a smaller amplitude (85 % of the limit), an unlimited rudder: none
    d2 = np.zeros_like(d)
    d2[1000 : 1000 + sq.size - 240] = sq[: sq.size - 240]
    assert limit_cycle_event(d2, ref, dt, lim) is None
    assert limit_cycle_event(d * 0.85 / 0.95, ref, dt, lim) is None
    assert limit_cycle_event(d, ref, dt, math.inf) is None
    # a narrow river done time-optimally: hard over and back in each of three legs (six swings in all)
    ref3 = np.repeat([math.pi / 2, 0.0, math.pi / 2], 3000)
    d3 = np.concatenate(
        [np.concatenate([np.full(200, s * lim), np.full(200, -s * lim), np.zeros(2600)]) for s in (1, -1, 1)]
    )
    assert limit_cycle_event(d3, ref3, dt, lim) is None


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_the_pid_nomoto_limit_cycle_in_ss5_is_detected_in_both_engines(engine):
    # the limits issue's case: pid-nomoto behind the wave observer built from the true hull and sea
    # (now `observer-clairvoyant`) on the paper hull in ss5, seed 0, hard over both ways with a period
    # of ~48 s for the whole ten minutes; seed 1 keeps its course
    # (pid-nomoto's own law: its course-keeping mode off)
    def spec(seed, keeping="off"):
        return RunSpec.create("pid-nomoto", scenario="course-keeping", rudder="fast", dt_s=0.05, disturbance="ss5",
                              heading_filter="observer-clairvoyant", seed=seed,
                              **{"controller.keeping.mode": keeping})  # fmt: skip

    ev = [e for e in run(spec(0), engine).events if e.startswith("limit-cycle")]
    assert (len(ev) == 1 and "period ≈ 4" in ev[0]) or "period ≈ 5" in ev[0]
    assert not [e for e in run(spec(1), engine).events if e.startswith("limit-cycle")]
    # its course-keeping mode (the default) keeps seed 0's course without one
    assert not [e for e in run(spec(0, "lq"), engine).events if e.startswith("limit-cycle")]


def test_a_limit_cycle_is_counted_on_the_leaderboard():
    from adpilot.experiments import benchmark as bm
    from adpilot.experiments.benchmark import BenchCell
    from adpilot.report.leaderboard import cell_rows, controller_lines

    cells = [BenchCell("paper", "stbd-10")]
    plan = bm.benchmark_plan(cells, ("pid-tuned",), 2, {})
    legs = [{"settling_time_s": 30.0, "overshoot_cmd_pct": 1.0, "iae_rad_s": 1.0, "rudder_travel_deg": 10.0}]
    p = {"controller": "pid-tuned", "ship": "paper", "manoeuvre": "stbd-10"}
    runs = [{"params": p, "status": "ok", "legs": legs, "events": ["limit-cycle at t = 1.000 s: …"]},
            {"params": p, "status": "ok", "legs": legs, "events": []}]  # fmt: skip
    (row,) = cell_rows(plan, runs, {"paper:10": 20.0}, cells)
    assert row["runs_limit_cycle"] == 1
    assert controller_lines([row])[0]["runs_limit_cycle"] == 1
