import math

import pytest

from adpilot.errors import ConfigError
from adpilot.plant.ship import PAPER_SHIP, ShipParticulars, load_particulars, particulars_from_mapping

GOOD = dict(
    length_m=180.0,
    beam_m=27.8,
    draught_m=10.3,
    block_coefficient=0.64,
    displacement_m3=30000.0,
    speed_mps=9.0,
    rudder_area_m2=38.0,
)


def test_paper_default_is_table1():
    assert PAPER_SHIP == ShipParticulars(**GOOD)
    assert PAPER_SHIP.radius_of_gyration == pytest.approx(45.0)
    assert PAPER_SHIP.mass_kg == pytest.approx(1025.0 * 30000.0)


def test_load_from_toml(tmp_path):
    p = tmp_path / "ship.toml"
    p.write_text("[ship]\n" + "\n".join(f"{k} = {v}" for k, v in GOOD.items()) + "\nxg_m = 1.5\n")
    s = load_particulars(p)
    assert s.xg_m == 1.5 and s.length_m == 180.0


@pytest.mark.parametrize(
    "field,value,fragment",
    [
        ("length_m", 0.0, "[1, 500]"),
        ("length_m", 5e-324, "[1, 500]"),
        ("length_m", 1e300, "[1, 500]"),
        ("beam_m", -1.0, "[0.1, 100]"),
        ("speed_mps", math.inf, "finite"),
        ("speed_mps", 1e-300, "[0.1, 30]"),
        ("draught_m", math.nan, "finite"),
        ("block_coefficient", 0.29, "[0.3, 1]"),
        ("block_coefficient", 1.01, "[0.3, 1]"),
        ("beam_m", 99.0, "B/L"),
        ("draught_m", 27.8, "T/B"),
        ("displacement_m3", 3000.0, "contradicts Cb·L·B·T"),
        ("displacement_m3", 60000.0, "contradicts Cb·L·B·T"),
        ("rudder_area_m2", 0.1, "A_δ/(L·T)"),
        ("xg_m", 60.0, "x_G/L"),
        ("rudder_area_m2", "big", "number"),
        ("displacement_m3", True, "number"),
    ],
)
def test_invalid_values_name_field_and_range(field, value, fragment):
    data = dict(GOOD, **{field: value})
    with pytest.raises(ConfigError) as ei:
        particulars_from_mapping(data)
    msg = str(ei.value)
    assert "\n" not in msg
    assert f"ship.{field}" in msg
    assert fragment in msg


def test_unknown_and_missing_keys():
    with pytest.raises(ConfigError, match=r"ship\.lenght_m.*unknown key"):
        particulars_from_mapping(dict(GOOD, lenght_m=1.0))
    bad = dict(GOOD)
    del bad["speed_mps"]
    with pytest.raises(ConfigError, match=r"ship\.speed_mps.*missing"):
        particulars_from_mapping(bad)


def test_bad_files(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_particulars(tmp_path / "nope.toml")
    p = tmp_path / "bad.toml"
    p.write_text("[ship\nlength_m = 1")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_particulars(p)
    p.write_text("[hull]\nlength_m = 1\n")
    with pytest.raises(ConfigError, match="hull"):
        load_particulars(p)


def test_to_dict_round_trip():
    assert ShipParticulars(**PAPER_SHIP.to_dict()) == PAPER_SHIP
