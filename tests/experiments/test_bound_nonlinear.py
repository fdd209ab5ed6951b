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
        grid_s=0.25 * f,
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
    assert main(["bound", "--particulars", "kvlcc2-mmg", "--rudder", "solas", "--to-deg", "10", "--grid-s", "0.5",
                 "--out", str(out)]) == 0  # fmt: skip
    s = json.loads((out / "summary.json").read_text())
    nl = s["nonlinear"]
    assert nl["status"] == "ok" and s["ship"]["model"] == "mmg"
    assert 1.0 <= nl["settle_in_band_s"] / s["times_s"]["settle-in-band"] < 1.06
    assert "its linearisation's (LP)" in capsys.readouterr().out
