import math

import pytest

from adpilot.errors import ConfigError
from adpilot.io import dumps_toml
from adpilot.sim.scenarios import SCENARIOS, Scenario, get_scenario, load_scenario


def deg_legs(s):
    return [(a, b, round(math.degrees(h), 9)) for a, b, h in s.legs]


def test_registered_scenarios():
    assert deg_legs(SCENARIOS["turn-90"]) == [(0.0, 50.0, 90.0)]
    assert deg_legs(SCENARIOS["narrow-river"]) == [(0.0, 50.0, 90.0), (50.0, 100.0, 0.0), (100.0, 150.0, 90.0)]
    assert deg_legs(SCENARIOS["turn-90-long"]) == [(0.0, 300.0, 90.0)]
    assert deg_legs(SCENARIOS["narrow-river-long"]) == [(0.0, 150.0, 90.0), (150.0, 300.0, 0.0), (300.0, 450.0, 90.0)]


def test_toml_round_trip(tmp_path):
    s = SCENARIOS["narrow-river"]
    p = tmp_path / "s.toml"
    p.write_text(dumps_toml({"scenario": s.to_dict()}))
    t = load_scenario(p)
    assert t.name == s.name and t.duration_s == s.duration_s
    for (a, h), (b, k) in zip(s.setpoints, t.setpoints):
        assert a == b and h == pytest.approx(k, abs=1e-15)
    assert get_scenario(str(p)).name == "narrow-river"


@pytest.mark.parametrize(
    "body,fragment",
    [
        ("duration_s = 10.0\n[[scenario.setpoint]]\nt_s = 1.0\nheading_deg = 5.0\n", "setpoint[0].t_s"),
        (
            "duration_s = 10.0\n[[scenario.setpoint]]\nt_s = 0.0\nheading_deg = 5.0\n"
            "[[scenario.setpoint]]\nt_s = 0.0\nheading_deg = 6.0\n",
            "setpoint[1].t_s",
        ),
        (
            "duration_s = 1.0\n[[scenario.setpoint]]\nt_s = 0.0\nheading_deg = 5.0\n"
            "[[scenario.setpoint]]\nt_s = 2.0\nheading_deg = 6.0\n",
            "scenario.duration_s",
        ),
        ("duration_s = 10.0\nwind = 3\n[[scenario.setpoint]]\nt_s = 0.0\nheading_deg = 5.0\n", "scenario.wind"),
        ("[[scenario.setpoint]]\nt_s = 0.0\nheading_deg = 5.0\n", "scenario.duration_s"),
        ("duration_s = 10.0\n[[scenario.setpoint]]\nt_s = 0.0\n", "heading_deg"),
        ("duration_s = 10.0\n[[scenario.setpoint]]\nt_s = 0.0\nheading_deg = 'east'\n", "heading_deg"),
    ],
)
def test_bad_scenarios(tmp_path, body, fragment):
    p = tmp_path / "s.toml"
    p.write_text("[scenario]\n" + body)
    with pytest.raises(ConfigError) as ei:
        load_scenario(p)
    assert fragment in str(ei.value) and "\n" not in str(ei.value)


def test_unknown_name():
    with pytest.raises(ConfigError, match="unknown scenario"):
        get_scenario("turn-180")
    with pytest.raises(ConfigError, match="duration_s"):
        Scenario("x", ((0.0, 0.0),), -1.0)
