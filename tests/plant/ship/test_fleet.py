"""The benchmark fleet: each ship is what its name says."""

import numpy as np
import pytest

from adpilot.errors import ConfigError
from adpilot.plant.ship import PAPER_SHIP, ShipModel
from adpilot.plant.ship.fleet import FLEET, fleet_ship


def test_the_variants_differ_from_the_paper_ship_as_documented():
    p = PAPER_SHIP
    assert FLEET["paper"] == p
    assert FLEET["slow"].speed_mps == p.speed_mps / 2 and FLEET["fast"].speed_mps == 1.5 * p.speed_mps
    for name, t in (("loaded", 11.5), ("ballast", 7.5)):
        s = FLEET[name]
        assert s.draught_m == t
        # the same block coefficient: displacement in proportion to the draught
        assert s.displacement_m3 / (s.length_m * s.beam_m * s.draught_m) == pytest.approx(
            p.displacement_m3 / (p.length_m * p.beam_m * p.draught_m)
        )
    assert FLEET["half-rudder"].rudder_area_m2 == p.rudder_area_m2 / 2
    assert FLEET["cg-aft"].xg_m == -3.0 and FLEET["unstable"].xg_m == -8.0
    assert FLEET["mariner"].length_m == pytest.approx(160.93)


UNSTABLE = {"unstable", "usv-6", "kvlcc2", "ulcv-400"}  # Clarke makes the full-form and the small hulls unstable


def test_stability_of_each_hull():
    for name, ps in FLEET.items():
        m = ShipModel(ps)
        assert m.rudder_sign == -1.0
        assert m.stable == (name not in UNSTABLE), name
    assert ShipModel(FLEET["unstable"]).nomoto.T1 < 0
    # a slower ship answers its rudder more slowly: |K| halves with the speed (K ∝ U/L)
    assert ShipModel(FLEET["slow"]).nomoto.K == pytest.approx(ShipModel().nomoto.K / 2, rel=1e-6)


def test_unknown_names_list_the_fleet():
    with pytest.raises(ConfigError, match="mariner"):
        fleet_ship("titanic")


def test_every_hull_turns_the_way_its_rudder_sign_says():
    """A rudder of rudder_sign × 10° turns every hull of the fleet toward positive heading at first."""
    import math

    from adpilot.plant.integrate import rk4_step

    for name, ps in FLEET.items():
        m = ShipModel(ps)
        x = np.zeros(3)
        dx = m.derivatives(x, m.rudder_sign * math.radians(10.0))
        assert dx[1] > 0, name  # the yaw rate starts toward positive heading
        # and over the first tenth of the ship time the heading goes that way too
        x = np.zeros(3)
        h = 0.001 * ps.length_m / ps.speed_mps
        for _ in range(100):
            x = rk4_step(m.derivatives, x, m.rudder_sign * math.radians(10.0), h)
        assert x[2] > 0, name


def test_the_scale_fleet_spans_the_scale():
    from adpilot.plant.ship.fleet import SCALE_FLEET, size_class

    lengths = [FLEET[n].length_m for n in SCALE_FLEET]
    speeds = [FLEET[n].speed_mps for n in SCALE_FLEET]
    assert len(SCALE_FLEET) >= 4 and min(lengths) < 15 and max(lengths) <= 400 and min(lengths) >= 5
    assert all(1.5 <= u <= 15 for u in speeds)
    assert {size_class(x) for x in lengths} == {"small", "medium", "large"}
