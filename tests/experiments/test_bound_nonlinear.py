"""The nonlinear settle-in-band bound (CasADi/IPOPT): its model pinned to the plant's, and checked against the LP."""

import math

import numpy as np
import pytest

from adpilot.experiments.bound_nonlinear import casadi_available, min_time_settle_in_band_nonlinear, symbolic_rates
from adpilot.plant.actuator import RUDDER_PRESETS
from adpilot.plant.ship.nonlinear import NonlinearShip, nonlinear_hull

pytestmark = pytest.mark.skipif(not casadi_available(), reason="CasADi is not installed (the nonlinear extra)")


@pytest.mark.parametrize("name", ["kvlcc2-mmg", "mariner-nl"])
def test_the_symbolic_rates_equal_the_plants(name):
    import casadi as ca

    plant = NonlinearShip(nonlinear_hull(name))
    U = plant.particulars.speed_mps
    u, v, r, d = (ca.SX.sym(s) for s in "uvrd")
    f = ca.Function("f", [u, v, r, d], [ca.vertcat(*symbolic_rates(plant.kind, plant.coef, u, v, r, d))])
    rng = np.random.default_rng(0)
    for _ in range(200):
        r_scale = 0.5 * U / plant.particulars.length_m
        x = (U * (0.4 + 0.7 * rng.random()), 0.2 * U * rng.normal(), r_scale * rng.normal(), 0.6 * rng.normal())
        np.testing.assert_allclose(np.asarray(f(*x)).ravel(), plant.rates(*x), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(("name", "rudder"), [("kvlcc2-mmg", "solas"), ("mariner-nl", "fast")])
def test_small_steps_agree_with_the_linearised_lp_bound(name, rudder):
    plant = NonlinearShip(nonlinear_hull(name))
    lim = RUDDER_PRESETS[rudder]
    f = plant.particulars.length_m / plant.particulars.speed_mps / 20.0
    b = min_time_settle_in_band_nonlinear(
        plant,
        0.0,
        math.radians(5.0),
        lim.max_angle_rad,
        lim.max_rate_radps,
        grid_s=1.0 * f,  # the benchmark's grid is 0.25 s; the agreement holds at any grid, and this one is 8× cheaper
        tail_start_s=60 * f,
        tol=0.01 * f,
    )
    assert b.ok and b.status == "ok"
    assert b.resim_band_excess_deg < 0.01 * 0.1  # the plant, re-simulated under the optimal rudder, stays in the band
    assert 1.0 <= b.time_s / b.linearised_s < 1.05  # within a few percent of the LP on the linearisation
    # the optimal rudder respects the limits
    assert np.max(np.abs(b.rudder)) <= lim.max_angle_rad + 1e-6
    steps = np.diff(np.concatenate([[plant.trim[1]], b.rudder]))
    # each step within the rate limit over its interval (the tail's intervals are the LP's, ≤ b.h here)
    assert np.max(np.abs(steps)) <= lim.max_rate_radps * b.h * (1 + 1e-6)


def test_the_bound_command_on_a_nonlinear_hull_gives_both_bounds(tmp_path, capsys):
    import json

    from adpilot.cli import main

    out = tmp_path / "b"
    assert main(["bound", "--particulars", "kvlcc2-mmg", "--rudder", "solas", "--to-deg", "10", "--grid-s", "1",
                 "--out", str(out)]) == 0  # fmt: skip
    s = json.loads((out / "summary.json").read_text())
    nl = s["nonlinear"]
    assert nl["status"] == "ok" and s["ship"]["model"] == "mmg"
    assert 1.0 <= nl["settle_in_band_s"] / s["times_s"]["settle-in-band"] < 1.06
    assert "its linearisation's (LP)" in capsys.readouterr().out


@pytest.fixture(scope="module")
def kvlcc2_90():
    """The benchmark's kvlcc2-mmg +90° cell bound (its own time, the SOLAS rudder), with its tail found.

    On a grid 4× the benchmark's (1 s in the paper ship's time, 4.4× cheaper): the tail search and what
    it finds (the linearisation's tail 2 % long, the next one converged) are the same as on the
    benchmark's grid, where the bound differs by 0.5 %.
    """
    from adpilot.experiments.benchmark import BOUND_GRID_S, BOUND_TAIL_S, BOUND_TOL_S
    from adpilot.experiments.cells import bench_ship

    h = bench_ship("kvlcc2-mmg")
    lim, f = RUDDER_PRESETS[h.rudder], h.factor
    plant = NonlinearShip(h.particulars)
    kw = {"band": 0.02, "grid_s": 4 * BOUND_GRID_S * f, "t_max": 2000 * f, "tol": 4 * BOUND_TOL_S * f}
    args = (plant, 0.0, math.radians(90.0), lim.max_angle_rad, lim.max_rate_radps)
    return args, kw, min_time_settle_in_band_nonlinear(*args, tail_start_s=BOUND_TAIL_S * f, **kw)


def test_the_nonlinear_bound_takes_the_nonlinear_hulls_own_converged_tail(kvlcc2_90):
    args, kw, b = kvlcc2_90
    assert b.ok and b.info["tail_converged"]
    tails, times = b.info["tails_s"], b.info["times_s"]
    # the linearisation's tail (the first tried) was too short for the nonlinear hull: > 0.5 % long
    assert len(tails) >= 2 and times[0] > 1.005 * b.time_s
    # independently: the NLP with twice the returned tail, fixed, changes the bound by < 0.5 %
    longer = min_time_settle_in_band_nonlinear(*args, tail_s=2 * b.tail_s, **kw)
    assert longer.ok and abs(longer.time_s - b.time_s) < 0.005 * b.time_s
    assert longer.info["tail_converged"] is False and longer.tail_s == pytest.approx(2 * b.tail_s, rel=0.01)


def test_the_bound_commands_tail_reaches_the_nonlinear_bound(tmp_path):
    import json

    from adpilot.cli import main

    out = tmp_path / "b"
    assert main(["bound", "--particulars", "kvlcc2-mmg", "--rudder", "solas", "--to-deg", "10", "--grid-s", "1",
                 "--tail-s", "200", "--out", str(out)]) == 0  # fmt: skip
    nl = json.loads((out / "summary.json").read_text())["nonlinear"]
    assert nl["status"] == "ok" and nl["tail_s"] == pytest.approx(200.0, rel=0.01) and nl["tail_converged"] is False
