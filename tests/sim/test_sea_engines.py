"""Runs in a sea: both engines on every preset and filter, determinism, what the result records."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adpilot.metrics import leg_metrics
from adpilot.sim import run
from adpilot.sim.engine import compiled_available
from adpilot.sim.scenarios import Scenario
from adpilot.sim.spec import RunSpec

needs_numba = pytest.mark.skipif(not compiled_available(), reason="numba not installed")
TURN = Scenario("turn-40", ((0.0, math.radians(40.0)),), 60.0)
PRESETS = ["none", "default", "calm", "ss3", "ss4", "ss5", "ss6"]


def _spec(controller, ship, dist, hf="none", integrator=None, seed=4, scenario=TURN):
    kw = {"integrator": integrator} if integrator else {}
    return RunSpec.create(
        controller,
        ship=ship,
        disturbance=dist,
        scenario=scenario,
        rudder="fast",
        seed=seed,
        dt_s=0.05,
        heading_filter=hf,
        time_scale="as-given" if ship == "paper" else "ship",
        **kw,
    )


def _pin(spec):
    a, b = run(spec, "python"), run(spec, "compiled")
    assert a.engine == "python" and b.engine == "compiled"
    assert a.events == b.events
    scale = 1.0 + np.abs(a.states)
    assert np.max(np.abs(a.states - b.states) / scale) < 1e-9
    np.testing.assert_allclose(b.rudder, a.rudder, rtol=1e-9, atol=1e-12)
    if "wave_yaw" in a.diagnostics:
        np.testing.assert_allclose(b.diagnostics["wave_yaw"], a.diagnostics["wave_yaw"], rtol=1e-9, atol=1e-13)
    return a


@needs_numba
@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize(
    "ship, integrator", [("paper", "zoh"), ("paper", "rk4"), ("kvlcc2-mmg", None), ("mariner-nl", None)]
)
def test_engines_agree_on_every_preset(preset, ship, integrator):
    _pin(_spec("pid-tuned", ship, preset, integrator=integrator))


@pytest.mark.slow
@needs_numba
@pytest.mark.parametrize("hf", ["notch", "observer"])
@pytest.mark.parametrize("controller", ["pid-tuned", "parallel", "mpc"])
def test_engines_agree_with_each_wave_filter(hf, controller):
    _pin(_spec(controller, "paper", "ss5", hf))
    _pin(_spec(controller, "kvlcc2-mmg", "ss4", hf))


@needs_numba
@pytest.mark.parametrize("sensors", ["ideal", "marine"])
def test_engines_agree_for_the_lqg_on_the_raw_instruments(sensors):
    spec = _spec("lqg", "paper", "ss5", scenario=Scenario("keep", ((0.0, 0.0),), 200.0))
    _pin(spec.replace(**{"simulation.sensors": sensors}))


def test_the_same_seed_gives_bit_identical_runs_and_another_seed_another_sea():
    a = run(_spec("pid-tuned", "paper", "ss5", "observer"))
    b = run(_spec("pid-tuned", "paper", "ss5", "observer"))
    c = run(_spec("pid-tuned", "paper", "ss5", "observer", seed=5))
    assert np.array_equal(a.states, b.states) and np.array_equal(a.diagnostics["wave_yaw"], b.diagnostics["wave_yaw"])
    assert not np.array_equal(a.diagnostics["wave_yaw"], c.diagnostics["wave_yaw"])


def test_calm_sea_is_exactly_calm_and_the_wave_yaw_is_on_the_compass_only():
    calm = run(_spec("pid-tuned", "paper", "calm"))
    none = run(_spec("pid-tuned", "paper", "none"))
    np.testing.assert_array_equal(calm.states, none.states)  # a calm sea state is no disturbance at all
    waves = run(_spec("pid-tuned", "paper", {"type": "sea", "hs_m": 2.0, "tp_s": 8.0, "drift": False}))
    assert np.std(waves.diagnostics["wave_yaw"]) > math.radians(0.05)
    leg = leg_metrics(waves)[0]
    assert leg["wave_yaw_rms_deg"] == pytest.approx(math.degrees(np.sqrt(np.mean(waves.diagnostics["wave_yaw"] ** 2))))


def test_the_current_moves_a_nonlinear_hulls_track():
    keep = Scenario("keep", ((0.0, 0.0),), 100.0)
    still = run(_spec("pid-tuned", "kvlcc2-mmg", "calm", scenario=keep))
    east = run(
        _spec(
            "pid-tuned", "kvlcc2-mmg", {"type": "sea", "current_speed_mps": 0.5, "current_to_deg": 90.0}, scenario=keep
        )
    )
    dy = east.states[-1, 5] - still.states[-1, 5]
    assert dy == pytest.approx(0.5 * east.t[-1], rel=1e-6)  # a uniform current: the same hull motion, carried east
    np.testing.assert_allclose(east.states[:, :4], still.states[:, :4], atol=1e-12)


@pytest.mark.parametrize(("hf", "factor"), [("observer", 1.0), ("observer-clairvoyant", 0.5)])
def test_the_observer_beats_no_filter_on_rudder_work_in_waves(hf, factor):
    # measured (paper hull, ss4, 300 s): rudder rate RMS 6.99 °/s unfiltered, under half behind the
    # observer that knows hull and sea; behind the honest one (kinematic: pid-tuned has no model) 6.93,
    # and a heading RMS 0.26° against 0.97° (a slower kinematic filter halves the rudder work but puts
    # this loop into a hard-over limit cycle: see KINEMATIC_BANDWIDTH_FACTOR)
    keep = Scenario("keep", ((0.0, 0.0),), 300.0)
    raw = leg_metrics(run(_spec("pid-tuned", "paper", "ss4", "none", scenario=keep)))[0]
    obs = leg_metrics(run(_spec("pid-tuned", "paper", "ss4", hf, scenario=keep)))[0]
    assert obs["rudder_rate_rms_degps"] < factor * raw["rudder_rate_rms_degps"]
    assert obs["heading_rms_deg"] < raw["heading_rms_deg"]


def test_spec_round_trips_the_sea_and_the_filter():
    s = _spec("pid-tuned", "paper", "ss3", "observer")
    d = s.to_dict()
    assert d["disturbance"]["type"] == "sea" and d["simulation"]["heading_filter"] == "observer"
    assert RunSpec.from_dict(d).key() == s.key()
    assert "heading_filter" not in _spec("pid-tuned", "paper", "ss3").to_dict()["simulation"]  # keys of old runs kept


@needs_numba
@pytest.mark.parametrize(
    "ship, dist, hf",
    [
        ("paper", "ss5", "observer"),
        ("kvlcc2-mmg", "ss4", "notch"),
        ("paper", "default", "none"),
        ("paper", "ss5", "observer-clairvoyant"),
        ("kvlcc2-mmg", "ss4", "notch-clairvoyant"),
    ],
)
def test_the_segment_stepper_is_the_kernels_inner_loop(ship, dist, hf):
    # a kernel controller stepped period by period through advance_segment (the path of MPC and the
    # policies on the compiled engine) gives the kernel's own episode bit for bit
    from adpilot.sim import engine as eng
    from adpilot.sim.reference import simulate

    spec = _spec("pid-tuned", ship, dist, hf)
    whole = run(spec, "compiled")
    mod = eng._compiled()
    stepped = simulate(
        spec.build_controller(),
        spec.scenario,
        ship=spec.plant(),
        rudder=spec.rudder,
        disturbance=spec.disturbance,
        dt=spec.dt_s,
        integrator=spec.integrator,
        seed=spec.seed,
        heading_filter=spec.heading_filter,
        episode=lambda *a, **kw: eng._CompiledEpisode(mod, *a, **kw),
        engine="compiled",
    )
    np.testing.assert_array_equal(stepped.states, whole.states)
    np.testing.assert_array_equal(stepped.rudder, whole.rudder)
