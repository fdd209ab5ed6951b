"""The course-keeping mode: its LQ law against python-control, its loop's margins on every hull, its behaviour."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from adpilot.control.heading_filter import SCHEDULE_SIZE, observer_schedule
from adpilot.control.keeping import (
    KEEPING_PERIOD_S,
    CourseKeeping,
    _zoh_cost,
    for_filter,
    keeping_config_from_mapping,
    keeping_gains,
    keeping_loop,
    loop_margins,
)
from adpilot.errors import ConfigError
from adpilot.experiments.cells import BENCH_FLEET, MANOEUVRES, BenchCell, bench_ship, bench_spec
from adpilot.metrics import leg_metrics
from adpilot.sim import RunSpec, run


def test_the_gains_are_python_controls_dlqr_of_the_sampled_problem():
    control = pytest.importorskip("control")
    from scipy.signal import cont2discrete

    Ku, T, h, lam = 0.3, 40.0, 0.05, 0.1
    G, w0 = keeping_gains(Ku, T, h, lam, 0.3, 1.0)
    a, b = -1.0 / T, Ku / T
    A = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, a, b], [0, 0, 0, 0]], float)
    B = np.array([0, 0, 0, 1.0])
    Ad, Bd, Qd, Nd, Rd = _zoh_cost(A, B, np.diag([(0.3 * w0) ** 2, 1.0, 0.0, lam]), lam / w0**2, h)
    # the sampling is scipy's zero-order hold
    Ad2, Bd2, *_ = cont2discrete((A, B.reshape(-1, 1), np.eye(4), np.zeros((4, 1))), h, method="zoh")
    np.testing.assert_allclose(Ad, Ad2, atol=1e-12)
    np.testing.assert_allclose(Bd, Bd2.ravel(), atol=1e-12)
    K, _, _ = control.dlqr(Ad, Bd.reshape(-1, 1), Qd, np.array([[Rd]]), Nd.reshape(-1, 1))
    np.testing.assert_allclose(G, np.asarray(K).ravel(), rtol=1e-6)
    # ω₀ is the criterion's loop alone: python-control's continuous LQR poles as h → 0
    _, _, E = control.lqr(np.array([[0, 1], [0, a]]), np.array([[0], [b]]), np.diag([1.0, 0.0]), lam)
    assert keeping_gains(Ku, T, 1e-3, lam)[1] == pytest.approx(float(np.min(np.abs(E))), rel=2e-3)


def test_a_model_without_gain_is_a_clear_error():
    with pytest.raises(ConfigError, match=r"keeping\.model"):
        keeping_gains(0.0, 10.0, 0.05)


def test_the_margin_finder_agrees_with_python_control():
    control = pytest.importorskip("control")
    # a plain discrete loop: k / (s (s + 1)) sampled at 0.05 s, gain 2
    sysd = control.c2d(control.tf([2.0], [1.0, 1.0, 0.0]), 0.05)
    ss = control.ss(sysd)
    A, B, C = np.asarray(ss.A), np.asarray(ss.B).ravel(), np.asarray(ss.C).ravel()
    m = loop_margins(A, B, -C, 0.05, 20000)  # loop_margins takes the loop gain as −C(zI−A)⁻¹B
    gm, pm, *_ = control.stability_margins(ss)
    assert m["phase_margin_deg"] == pytest.approx(pm, abs=0.1)
    assert m["gain_margin_db"] == pytest.approx(20 * math.log10(gm), abs=0.1)


def _fleet_models():
    out = []
    for name in BENCH_FLEET:
        for c in ("pid-nomoto", "learned"):  # the design model, and the prior the identifying controllers start from
            spec = bench_spec(c, MANOEUVRES["stbd-90"], bench_ship(name))
            ctrl = for_filter(spec.build_controller(spec.plant()), "observer", spec.dt_s)  # engaged, as in a run
            out.append((f"{name}/{c}", ctrl))
    return out


@pytest.mark.slow
@pytest.mark.parametrize(("name", "ctrl"), _fleet_models(), ids=lambda v: v if isinstance(v, str) else "")
def test_the_loop_with_the_observer_is_stable_with_margins_on_every_hull(name, ctrl):
    """The keeping law behind the honest observer, on the controller's own model: every schedule point.

    The margins asked of it (docs/sea.md): gain margin ≥ 20 dB up and ≥ 6 dB down (a loop with an
    integral on a double integrator is conditionally stable), phase margin ≥ 30°.
    """
    assert isinstance(ctrl, CourseKeeping)
    K, T = ctrl.law_model
    h = ctrl.context.control_period_s
    tab = observer_schedule(ctrl.filter_model(), h)
    worst = {"gain_margin_db": math.inf, "gain_reduction_margin_db": math.inf, "phase_margin_deg": math.inf}
    for idx in range(0, SCHEDULE_SIZE, 5):
        A, B, C = keeping_loop(K, T, ctrl.context.rudder_sign, ctrl.law_gains, tab[idx], h)
        assert np.max(np.abs(np.linalg.eigvals(A + np.outer(B, C)))) < 1.0, (name, idx)
        m = loop_margins(A, B, C, h, 600)
        worst = {k: min(worst[k], m[k]) for k in worst}
    assert worst["gain_margin_db"] >= 20.0, worst
    assert worst["gain_reduction_margin_db"] >= 6.0, worst
    assert worst["phase_margin_deg"] >= 30.0, worst


FLAT = {"disturbance.hs_m": 0.01, "disturbance.wind_speed_mps": 0.0, "disturbance.current_speed_mps": 0.0}


@pytest.mark.slow
def test_a_small_change_in_flat_water_through_the_observer_overshoots_under_five_percent():
    sc = {"name": "small", "duration_s": 300.0, "setpoint": [{"t_s": 0.0, "heading_deg": 0.5}]}

    def spec(c, **kw):
        return RunSpec.create(c, scenario=sc, rudder="fast", disturbance="ss3", heading_filter="observer", dt_s=0.05,
                              **FLAT, **kw)  # fmt: skip

    for c in ("pid-nomoto", "mpc", "mpc-adaptive", "learned"):
        (leg,) = leg_metrics(run(spec(c)))
        assert leg["overshoot_pct"] <= 5.0, (c, leg["overshoot_pct"])
        assert math.isfinite(leg["settling_time_s"]), c
    # without the mode, pid-nomoto's law (its gains scheduled on a 0.5° change) overshoots by far
    assert leg_metrics(run(spec("pid-nomoto", **{"controller.keeping.mode": "off"})))[0]["overshoot_pct"] > 50.0


@pytest.mark.slow
def test_without_a_wave_filter_the_run_is_the_inner_controllers_bit_for_bit():
    """``engage = "filtered"``: calm water and the paper's white noise are the inner controller's runs."""
    for c in ("pid-nomoto", "learned"):
        for man in ("stbd-90", "port-10"):
            cell = BenchCell("paper", man)
            on = run(cell.spec(c))
            off = run(cell.spec({**RunSpec.create(c).to_dict()["controller"], "keeping": "off"}))
            assert np.array_equal(on.heading, off.heading) and np.array_equal(on.rudder, off.rudder), (c, man)


@pytest.mark.slow
def test_behind_the_observer_a_course_change_in_flat_water_settles_as_the_inner_law():
    """A 90° change in flat water behind the observer: the handover does not spoil the inner law's settling."""
    for c in ("pid-nomoto", "learned"):
        legs = []
        for mode in ("lq", "off"):
            spec = RunSpec.create(c, scenario="turn-90-long", rudder="fast", disturbance="ss3", dt_s=0.05,
                                  heading_filter="observer", **FLAT, **{"controller.keeping.mode": mode})  # fmt: skip
            legs.append(leg_metrics(run(spec))[0])
        # measured: pid-nomoto 1.09×, learned 0.76× its law alone (the mode finishes what the observer's lag spoils)
        assert legs[0]["settling_time_s"] <= 1.15 * legs[1]["settling_time_s"], (c, legs[0]["settling_time_s"])
        assert legs[0]["overshoot_pct"] <= legs[1]["overshoot_pct"] + 0.5, c


@pytest.mark.slow
def test_course_keeping_in_ss5_has_no_limit_cycle_and_a_quiet_rudder():
    cell = BenchCell("paper", "keep@ss5", replace(bench_ship("paper"), disturbance="ss5"))
    for seed in range(3):
        on = run(cell.spec("pid-nomoto", seed))
        assert not [e for e in on.events if e.startswith("limit-cycle")]
        (leg,) = leg_metrics(on)
        assert leg["rudder_reversals_per_min"] < 20.0
        assert leg["rudder_rate_rms_degps"] < 0.5
    off = run(cell.spec({**RunSpec.create("pid-nomoto").to_dict()["controller"], "keeping": "off"}, 0))
    assert [e for e in off.events if e.startswith("limit-cycle")]


def test_the_inner_controller_learns_over_its_own_period():
    spec = RunSpec.create("learned", scenario="turn-90", rudder="fast", dt_s=0.05, disturbance="ss3",
                          heading_filter="observer")  # fmt: skip
    ctrl = spec.build_controller()
    # until a run engages it, the wrapper runs at the policy's period (what the run's checks see)
    assert isinstance(ctrl, CourseKeeping) and ctrl.n_inner == 1
    assert ctrl.context.control_period_s == pytest.approx(0.25)
    seen = []
    real = ctrl.inner.learn

    def spy(prev, applied, utility, obs):
        seen.append(obs.t - prev.t)
        return real(prev, applied, utility, obs)

    ctrl.inner.learn = spy
    run(spec, controller=ctrl)
    assert ctrl.n_inner == 5 and ctrl.context.control_period_s == pytest.approx(KEEPING_PERIOD_S)
    assert len(seen) > 100
    np.testing.assert_allclose(seen, 0.25, atol=1e-9)


def test_the_keeping_table_round_trips_and_rescales_with_the_ship_time():
    spec = RunSpec.create("pid-nomoto", ship="kvlcc2", rudder="fast", time_scale="ship",
                          **{"controller.keeping.lambda": 0.3, "controller.keeping.weather_deg": 0.5})  # fmt: skip
    table = spec.to_dict()["controller"]["keeping"]
    assert table["lambda"] == 0.3 and table["weather_deg"] == 0.5
    assert table["period_s"] == pytest.approx(KEEPING_PERIOD_S * spec.time_scale_factor)
    again = RunSpec.from_dict(spec.to_dict())
    assert again.to_dict()["controller"] == spec.to_dict()["controller"]
    assert again.build_controller().keeping.lam == 0.3


@pytest.mark.parametrize(
    ("table", "field"),
    [
        ({"lambda": -1.0}, "controller.keeping.lambda"),
        ({"lambda": float("nan")}, "controller.keeping.lambda"),
        ({"weather_deg": 50.0}, "controller.keeping.weather_deg"),
        ({"mode": "lqq"}, "controller.keeping.mode"),
        ({"lamda": 0.1}, "controller.keeping.lamda"),
        ({"period_s": "fast"}, "controller.keeping.period_s"),
        (3, "controller.keeping"),
    ],
)
def test_bad_keeping_settings_are_one_line_errors(table, field):
    with pytest.raises(ConfigError) as e:
        keeping_config_from_mapping(table)
    assert e.value.field == field
    assert "\n" not in str(e.value)
