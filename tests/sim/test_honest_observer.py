"""The honest wave filters: the observer gets the controller's model and a sea estimated from the compass.

A spy on :func:`adpilot.control.heading_filter.observer_matrices` (the one function every filter of
the schedule is built by) records what each filter was designed from, in both engines; the
clairvoyant table (built from the plant and the sea) must not be touched.
"""

import math

import numpy as np
import pytest

import adpilot.control.heading_filter as hf
from adpilot.control.keeping import for_filter
from adpilot.sim import RunSpec, run
from adpilot.sim.scenarios import Scenario

KEEP = Scenario("keep", ((0.0, 0.0),), 120.0)


@pytest.fixture
def spy(monkeypatch):
    calls = []
    real = hf.observer_matrices

    def observer_matrices(K, T, w, lam, sigma, tc, kinematic=False):
        calls.append((K, T, w, lam, sigma, tc, kinematic))
        return real(K, T, w, lam, sigma, tc, kinematic)

    def no_clairvoyance(*a, **k):
        raise AssertionError("the honest observer asked for the plant's and the sea's table")

    monkeypatch.setattr(hf, "observer_matrices", observer_matrices)
    monkeypatch.setattr(hf, "_SCHEDULES", {})
    monkeypatch.setattr("adpilot.sim.episode.observer_table", no_clairvoyance)
    return calls


@pytest.mark.parametrize("controller", ["learned", "mpc-adaptive", "pid-tuned", "pid-nomoto"])
def test_the_observer_is_built_from_the_controllers_model_and_the_estimated_sea(spy, controller):
    # kvlcc2: a 320 m tanker none of these controllers' nominal models is
    spec = RunSpec.create(controller, ship="kvlcc2", time_scale="ship", scenario=KEEP, rudder="solas",
                          disturbance="ss4", heading_filter="observer", seed=3)  # fmt: skip
    res = run(spec)
    # the controller as the run steered with it (a course-keeping mode engaged behind the observer)
    ctrl = for_filter(spec.build_controller(), "observer", spec.dt_s)
    model = ctrl.filter_model()
    plant = spec.plant().nomoto
    assert res.config["simulation"]["heading_filter"] == "observer"
    assert len(spy) == hf.SCHEDULE_SIZE  # the schedule, built once, and nothing else
    grid = {round(hf.schedule_point(i)[0], 12) for i in range(hf.SCHEDULE_SIZE)}
    sea = spec.disturbance
    for K, T, w, lam, _sigma, tc, kinematic in spy:
        assert tc == ctrl.context.control_period_s
        assert lam == hf.DESIGN_WAVE_DAMPING  # the design damping, not the sea's
        assert round(w, 12) in grid  # a grid point of the schedule, not the sea's encounter frequency
        if model is None:
            assert kinematic
        else:
            assert not kinematic and (K, T) == pytest.approx(model, rel=1e-12)
    if controller == "pid-nomoto":  # designed from the run ship's own model: that is its knowledge
        assert model == pytest.approx((plant.K, plant.T))
    elif model is not None:  # learned, mpc-adaptive: the prior of what they identify, not the ship
        assert abs(model[0] / plant.K - 1) > 0.5 or abs(model[1] / plant.T - 1) > 0.5
    else:
        assert controller == "pid-tuned"
    assert math.isfinite(sea.hs_m)


@pytest.mark.parametrize("engine", ["compiled", "python"])
def test_the_clairvoyant_observer_is_the_plants_and_the_seas(engine):
    spec = RunSpec.create("pid-tuned", ship="kvlcc2", time_scale="ship", scenario=KEEP, rudder="solas",
                          disturbance="ss4", heading_filter="observer-clairvoyant", seed=3)  # fmt: skip
    honest = RunSpec.create("pid-tuned", ship="kvlcc2", time_scale="ship", scenario=KEEP, rudder="solas",
                            disturbance="ss4", heading_filter="observer", seed=3)  # fmt: skip
    a, b = run(spec, engine), run(honest, engine)
    assert not np.array_equal(a.rudder, b.rudder)  # a different filter, the same sea
    assert a.diagnostics["wave_yaw"][0] == b.diagnostics["wave_yaw"][0]  # (it then follows each heading)


@pytest.mark.parametrize("hfilt", ["observer", "notch"])
def test_the_honest_filters_agree_between_engines_in_calm_water_too(hfilt):
    # no waves: the honest filter still runs (it cannot know there are none); the engines agree
    spec = RunSpec.create("pid-tuned", scenario="turn-90", rudder="fast", dt_s=0.05, disturbance="calm",
                          heading_filter=hfilt, seed=1)  # fmt: skip
    a, b = run(spec, "compiled"), run(spec, "python")
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-9)
    plain = run(RunSpec.create("pid-tuned", scenario="turn-90", rudder="fast", dt_s=0.05, disturbance="calm", seed=1))
    assert not np.array_equal(a.rudder, plain.rudder)


@pytest.mark.parametrize("hfilt", ["observer", "none"])
def test_the_marine_instruments_are_the_same_in_both_engines_and_leave_the_sea_alone(hfilt):
    spec = RunSpec.create("pid-tuned", scenario=KEEP, rudder="fast", dt_s=0.05, disturbance="ss4",
                          heading_filter=hfilt, sensors="marine", seed=2)  # fmt: skip
    a, b = run(spec, "compiled"), run(spec, "python")
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-9)
    ideal = run(spec.replace(**{"simulation.sensors": "ideal"}), "compiled")
    assert not np.array_equal(a.rudder, ideal.rudder)  # the controller saw the noise
    assert a.diagnostics["wave_yaw"][0] == ideal.diagnostics["wave_yaw"][0]  # the same sea (its own stream)
    assert spec.to_dict()["simulation"]["sensors"] == "marine"
    assert RunSpec.from_dict(spec.to_dict()).key() == spec.key()
