"""The course-keeping limit: the LQG design against python-control, J* two ways, and the simulation."""

import math

import numpy as np
import pytest

from adpilot.control.lqg import gust_fit, keeping_model, lqg_design, spectral, stationary
from adpilot.errors import ConfigError
from adpilot.plant.sea import GUST_BAND_HZ, SEA_PRESETS, davenport
from adpilot.sim import RunSpec


def _plant(name="paper"):
    return RunSpec.create(
        "pid-tuned", ship=name, dt_s=0.05, time_scale="as-given" if name == "paper" else "ship"
    ).plant()


@pytest.mark.parametrize("wind", [5.0, 12.6, 20.0])
def test_the_gust_fit_keeps_davenports_variance_and_shape(wind):
    k, a, b, err = gust_fit(wind)
    w = np.geomspace(1e-6, 100.0, 400_000)
    fit_var = np.trapezoid(k * k * w * w / ((w * w + a * a) * (w * w + b * b)), w) / math.pi
    f = np.geomspace(*GUST_BAND_HZ, 100_000)
    band_var = np.trapezoid(davenport(f, wind), f)
    assert fit_var == pytest.approx(band_var, rel=0.01)  # the band's variance, by construction
    assert err < 0.2  # RMS of log10(fit / Davenport) over the band: within a factor ~1.6
    assert a < 2 * math.pi * wind / 1200 < b  # the fit's band brackets Davenport's peak (x = 1)


@pytest.mark.slow
@pytest.mark.parametrize(("ship", "sea"), [("paper", "ss3"), ("paper", "ss5"), ("kvlcc2-mmg", "ss4")])
def test_the_gains_are_python_controls_and_j_star_is_the_same_two_ways(ship, sea):
    control = pytest.importorskip("control")
    m = keeping_model(_plant(ship), SEA_PRESETS[sea], 0.0, "marine")
    d = lqg_design(m, 0.1, 0.5)
    K, _, _ = control.dlqr(d.Phi, d.Gam[:, None], np.diag([0, 0, 1.0, 0, 0, 0, 0, 0]), np.array([[0.1]]))
    np.testing.assert_allclose(d.K, np.asarray(K)[0], rtol=1e-6, atol=1e-12)
    _, P, _ = control.dlqe(d.Phi, np.eye(m.n), m.C, d.Qd + 1e-18 * np.eye(m.n), np.diag(m.Rv))
    np.testing.assert_allclose(d.P, P, rtol=1e-5, atol=1e-14)
    a, b = stationary(d), spectral(d)
    for key in ("J", "heading_var", "rudder_var", "rudder_rate_var"):
        assert b[key] == pytest.approx(a[key], rel=0.01)  # Lyapunov against the integral of the spectra
    assert m.linearised == (ship == "kvlcc2-mmg")


def test_the_limit_moves_as_it_must():
    plant = _plant()
    base = stationary(lqg_design(keeping_model(plant, SEA_PRESETS["ss5"], 0.0, "marine"), 0.1, 0.5))
    ideal = stationary(lqg_design(keeping_model(plant, SEA_PRESETS["ss5"], 0.0, "ideal"), 0.1, 0.5))
    calmer = stationary(lqg_design(keeping_model(plant, SEA_PRESETS["ss3"], 0.0, "marine"), 0.1, 0.5))
    assert ideal["J"] < base["J"] and calmer["J"] < base["J"]  # better instruments, a calmer sea
    lams = [0.01, 0.1, 1.0]
    opt = [stationary(lqg_design(keeping_model(plant, SEA_PRESETS["ss5"], 0.0, "marine"), lam, 0.5)) for lam in lams]
    hv = [o["heading_var"] for o in opt]
    rv = [o["rudder_var"] for o in opt]
    assert hv[0] < hv[1] < hv[2] and rv[0] > rv[1] > rv[2]  # the frontier: heading against rudder


@pytest.mark.slow
def test_the_lqg_controller_recovers_its_prediction_in_the_projects_own_sea():
    # 20 seeds × 10 minutes on the paper hull in ss5, unlimited rudder: the mean J (after the first
    # minute) within 10 % of the prediction for such a run (the closed loop's mean and covariance
    # propagated from the simulator's start; measured 0.87–1.02 on the linear fleet hulls over 20
    # seeds, one seed's ratio spans 0.3–2.3: docs/data/keeping-limits.csv)
    def spec(seed):
        return RunSpec.create("lqg", scenario="course-keeping", rudder="unlimited", dt_s=0.05, disturbance="ss5",
                              sensors="marine", seed=seed)  # fmt: skip

    from adpilot.experiments.keeping_limit import check_by_simulation

    c = check_by_simulation(spec, seeds=20)
    assert c["ratio"] == pytest.approx(1.0, abs=0.1)


def test_j_star_bounds_the_lqg_controllers_own_cost():
    spec = RunSpec.create("lqg", scenario="course-keeping", rudder="unlimited", dt_s=0.05, disturbance="ss3",
                          sensors="marine")  # fmt: skip
    d = spec.build_controller().design
    opt = stationary(lqg_design(d.model, d.lam, d.tc))["J"]
    own = stationary(d)["J"]
    assert opt <= own <= 1.05 * opt  # the shipped filter's regularisation costs under 5 %


@pytest.mark.parametrize(
    ("kw", "field"),
    [({"disturbance": "default"}, "controller.sea"), ({"heading_filter": "observer"}, "simulation.heading_filter"),
     ({"sensors": "perfect"}, "simulation.sensors"), ({"controller.lambda": -1.0}, "controller.lambda"),
     ({"controller.lambda": math.nan}, "controller.lambda"),
     ({"controller.course_deg": "north"}, "controller.course_deg")],
)  # fmt: skip
def test_bad_lqg_settings_are_one_line_errors(kw, field):
    over = {k: v for k, v in kw.items() if k.startswith("controller.")}
    plain = {k: v for k, v in kw.items() if not k.startswith("controller.")}
    base = {"disturbance": "ss3", **plain}
    with pytest.raises(ConfigError) as e:
        ctrl = {"type": "lqg", "control_period_s": 0.5, **{k.split(".", 1)[1]: v for k, v in over.items()}}
        RunSpec.create(ctrl, scenario="course-keeping", dt_s=0.05, **base)
    assert e.value.field == field
    assert "\n" not in str(e.value)


def test_the_window_prediction_tends_to_the_stationary_cost_and_a_nonlinear_hull_is_marked():
    from adpilot.control.lqg import expected_window_cost

    spec = RunSpec.create("lqg", ship="kvlcc2-mmg", scenario="course-keeping", rudder="unlimited", dt_s=0.05,
                          disturbance="ss3", sensors="marine", time_scale="ship")  # fmt: skip
    d = spec.build_controller().design
    assert d.model.linearised
    stat = stationary(d)["J"]
    assert expected_window_cost(d, 20000, 19000) == pytest.approx(stat, rel=1e-6)  # long after the start
    assert expected_window_cost(d, 600, 60) > stat  # a 10-minute run pays for starting at rest
    assert RunSpec.from_dict(spec.to_dict()).key() == spec.key()
