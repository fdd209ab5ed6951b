"""The benchmark fleet: each ship is what its name says."""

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


def test_stability_of_each_hull():
    for name, ps in FLEET.items():
        m = ShipModel(ps)
        assert m.rudder_sign == -1.0
        assert m.stable == (name != "unstable"), name
    assert ShipModel(FLEET["unstable"]).nomoto.T1 < 0
    # a slower ship answers its rudder more slowly: |K| halves with the speed (K ∝ U/L)
    assert ShipModel(FLEET["slow"]).nomoto.K == pytest.approx(ShipModel().nomoto.K / 2, rel=1e-6)


def test_unknown_names_list_the_fleet():
    with pytest.raises(ConfigError, match="mariner"):
        fleet_ship("titanic")
