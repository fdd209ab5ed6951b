"""Stable, marginally stable and unstable hulls: the rudder sign and every controller's direction."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from adpilot.control import make_controller
from adpilot.metrics import leg_metrics
from adpilot.plant.actuator import rudder_preset
from adpilot.plant.ship import PAPER_SHIP, ShipModel
from adpilot.sim.scenarios import SCENARIOS
from adpilot.simulate import simulate

# x_G = 0: stable (C' = 6e-6); -6.04 m: marginal (C' ≈ 1e-8, |K| ≈ 500); -8 and -12 m: unstable (T1 < 0, K > 0)
HULLS = {"stable": 0.0, "aft-3m": -3.0, "marginal": -6.04, "unstable": -8.0, "very-unstable": -12.0}


def ship_with(xg: float) -> ShipModel:
    return ShipModel(replace(PAPER_SHIP, xg_m=xg))


def initial_heading_response(ship: ShipModel, delta: float, t: float = 5.0) -> float:
    """Heading after ``t`` s of a constant rudder ``delta`` from rest (independent of the simulator)."""
    from scipy.linalg import expm

    M = np.zeros((4, 4))
    M[:3, :3] = ship.A
    M[:3, 3] = ship.B
    x = expm(M * t)[:3, 3] * delta  # exact response to a held rudder, from rest
    return float(x[2])


def test_the_hulls_are_what_they_claim():
    assert ship_with(HULLS["stable"]).stable and ship_with(HULLS["stable"]).nomoto.K < 0
    marginal = ship_with(HULLS["marginal"])
    assert abs(marginal.stability_criterion) < 1e-7 and abs(marginal.nomoto.K) > 100
    for name in ("unstable", "very-unstable"):
        s = ship_with(HULLS[name])
        assert not s.stable and s.nomoto.T1 < 0 and s.nomoto.K > 0  # K's sign has flipped


@pytest.mark.parametrize("name", sorted(HULLS))
def test_rudder_sign_matches_the_initial_response(name):
    ship = ship_with(HULLS[name])
    for delta in (math.radians(5.0), math.radians(-5.0)):
        psi = initial_heading_response(ship, delta)
        assert np.sign(psi) == ship.rudder_sign * np.sign(delta)
    # and the sentence that `adpilot ship` prints says the same
    s = ship.summary()["sign_convention"]
    assert ("negative heading" in s) == (ship.rudder_sign < 0)


@pytest.mark.parametrize("name", sorted(HULLS))
@pytest.mark.parametrize("ctrl", ["pid-tuned", "parallel", "adhdp"])
def test_controllers_turn_the_right_way(name, ctrl):
    ship = ship_with(HULLS[name])
    fast = rudder_preset("fast")
    r = simulate(make_controller(ctrl, ship=ship, rudder=fast), SCENARIOS["turn-90-long"], ship=ship, rudder=fast)
    leg = leg_metrics(r)[0]
    assert math.degrees(r.heading[-1]) == pytest.approx(90.0, abs=1.8)  # within the ±2 % band
    assert math.isfinite(leg["settling_time_s"])
    # it turned toward the set-point from the start: the heading never goes the wrong way by more than noise
    assert math.degrees(r.heading.min()) > -1.0


def test_rbf_builds_on_an_unstable_hull():
    ship = ship_with(HULLS["unstable"])
    c = make_controller("rbf", ship=ship, rudder=rudder_preset("fast"))
    assert c.g == pytest.approx(float(ship.B[1])) and c.context.rudder_sign == -1.0


def test_tune_on_an_unstable_hull_turns_the_right_way_or_reports_infeasible():
    from adpilot.control.base import ControlContext
    from adpilot.control.pid import PIDController
    from adpilot.experiments.tune import tune_pid

    ship = ship_with(HULLS["unstable"])
    fast = rudder_preset("fast")
    sc = SCENARIOS["turn-90-long"]
    res = tune_pid(sc, ship=ship, rudder=fast, max_overshoot_pct=5.0, maxiter=3, popsize=5, n_seeds=1, quiet=True)
    r = simulate(
        PIDController(res.config, ControlContext(0.05, ship.rudder_sign, fast.max_angle_rad)),
        sc,
        ship=ship,
        rudder=fast,
        dt=0.05,
    )
    leg = leg_metrics(r)[0]
    if res.feasible:  # "constraints met" means it settles, within the overshoot limit
        assert math.isfinite(leg["settling_time_s"]) and leg["overshoot_cmd_pct"] <= 5.0
    assert math.degrees(r.heading[-1]) > 0  # never the wrong way round


def test_ship_cli_on_an_unstable_hull(tmp_path, capsys):
    from adpilot.cli import main

    p = tmp_path / "s.toml"
    d = replace(PAPER_SHIP, xg_m=-8.0).to_dict()
    p.write_text("[ship]\n" + "".join(f"{k} = {v!r}\n" for k, v in d.items()))
    assert main(["ship", "--particulars", str(p)]) == 0
    out = capsys.readouterr().out
    assert "UNSTABLE" in out and "no steady turn" in out and "negative heading" in out
