"""The shipped examples keep working."""

import runpy
from pathlib import Path

import pytest

from adpilot.control import make_controller
from adpilot.plant.ship import load_particulars
from adpilot.sim.scenarios import load_scenario

EX = Path(__file__).resolve().parents[1] / "examples"


def test_example_inputs_load():
    assert load_particulars(EX / "ship.toml").length_m == 60.0
    assert len(load_scenario(EX / "zigzag.toml").legs) == 4
    c = make_controller(str(EX / "parallel-lesser-reducing.toml"))
    assert c.selection == "lesser-reducing" and c.adaptive.cfg.phi == 5e-6


@pytest.mark.slow
def test_compare_controllers_example_runs(capsys):
    runpy.run_path(str(EX / "compare_controllers.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "time-optimal bound" in out and out.count("× bound") == 5


@pytest.mark.slow
def test_wire_loopback_example_runs(tmp_path):
    mod = runpy.run_path(str(EX / "wire_loopback.py"))
    rows = mod["main"]([str(tmp_path), "--quick"])
    assert len(rows) == 1 and abs(rows[0]["ratio"] - 1.0) < 0.02
    assert (tmp_path / "wire-loopback.csv").read_text().count("\n") == 2
