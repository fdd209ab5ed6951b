"""Hulls far from the fleet, ship time scales and too-coarse steps.

Every case ends with exit status 2 and one line on stderr naming the field, the value and what is
allowed, with no traceback and no output claiming success (:func:`tests.hardening.common.check_refused`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from adpilot.cli import main
from adpilot.plant.ship import PAPER_SHIP
from tests.hardening.common import check_refused, toml_table


def _hull(tmp_path: Path, name: str, L: float, U: float) -> str:
    """A hull with the paper's proportions at length L and speed U, as a particulars file."""
    lam = L / PAPER_SHIP.length_m
    d = {
        "length_m": L,
        "beam_m": PAPER_SHIP.beam_m * lam,
        "draught_m": PAPER_SHIP.draught_m * lam,
        "block_coefficient": PAPER_SHIP.block_coefficient,
        "displacement_m3": PAPER_SHIP.displacement_m3 * lam**3,
        "speed_mps": U,
        "rudder_area_m2": PAPER_SHIP.rudder_area_m2 * lam**2,
    }
    p = tmp_path / f"{name}.toml"
    p.write_text(toml_table("ship", d))
    return str(p)


SIM_SHIP = ["simulate", "--controller", "mpc", "--scenario", "turn-90-long"]

SCALE_CASES = [
    # (name, hull (L, U) or a fleet name, extra flags, what the message must say)
    ("coarse-dt-usv", "usv-6", ["--rudder", "small-craft", "--dt", "0.1"], "--dt = 0.1"),
    ("coarse-dt-flag", "usv-6", ["--rudder", "small-craft", "--dt", "0.1"], "too coarse"),
    ("coarse-period-usv", "usv-6", ["--rudder", "small-craft", "--dt", "0.05"], "control_period_s <= 0.41"),
    ("one-metre-hull", (1.0, 1.0), ["--rudder", "small-craft", "--dt", "0.01"], "too coarse"),
    ("500-m-crawling", (500.0, 0.1), ["--rudder", "solas", "--dt", "0.05", "--time-scale", "ship"], "[0.0001, 10]"),
    ("tiny-fast-hull", (1.0, 30.0), ["--rudder", "small-craft", "--dt", "0.05", "--time-scale", "ship"], "multiplied"),
    ("time-scale-misspelt", "paper", ["--rudder", "fast", "--time-scale", "shipp"], "--time-scale"),
    ("time-scale-empty", "paper", ["--rudder", "fast", "--time-scale", ""], "as-given"),
]


@pytest.mark.parametrize("name, hull, flags, msg", SCALE_CASES, ids=[c[0] for c in SCALE_CASES])
def test_hulls_outside_the_fleet_and_coarse_steps(name, hull, flags, msg, tmp_path, capsys):
    ship = hull if isinstance(hull, str) else _hull(tmp_path, name, *hull)
    out = tmp_path / "o"
    err = check_refused([*SIM_SHIP, "--particulars", ship, *flags, "--out", str(out)], capsys, out)
    assert msg in err


def test_a_500_m_hull_and_a_1_m_hull_run_in_their_own_time(tmp_path, capsys):
    for L, U, rudder in ((500.0, 10.0, "solas"), (1.0, 1.0, "small-craft")):
        ship = _hull(tmp_path, f"h{L:g}", L, U)
        out = tmp_path / f"o{L:g}"
        argv = [*SIM_SHIP, "--particulars", ship, "--rudder", rudder, "--dt", "0.05", "--time-scale", "ship"]
        rc = main([*argv, "--out", str(out)])
        cap = capsys.readouterr()
        assert rc == 0, cap.err
        doc = json.loads((out / "metrics.json").read_text())
        assert math.isfinite(doc["legs"][0]["settling_time_s"])


BENCH_SHIPS_CASES = [
    ("unknown-ship", ["--ships", "paper,nope"], "--ships"),
    ("empty-ship", ["--ships", "paper,,"], "comma-separated"),
    ("bad-rudder", ["--ships", "paper", "--rudder", "quick"], "--rudder"),
    ("ships-and-quick", ["--ships", "paper", "--quick"], "--quick"),
    ("calm-misspelt", ["--quick", "--disturbance", "calm"], "--disturbance"),
    ("disturbance-empty", ["--ships", "paper", "--disturbance", ""], "none: calm water"),
]


@pytest.mark.parametrize("name, flags, msg", BENCH_SHIPS_CASES, ids=[c[0] for c in BENCH_SHIPS_CASES])
def test_bad_benchmark_ships(name, flags, msg, tmp_path, capsys):
    err = check_refused(["benchmark", "--out", str(tmp_path / "b"), *flags, "--quiet"], capsys)
    assert msg in err


def test_a_benchmark_hull_file_outside_the_ranges_is_refused(tmp_path, capsys):
    bad = tmp_path / "huge.toml"
    d = {**PAPER_SHIP.to_dict(), "length_m": 600.0}
    bad.write_text(toml_table("ship", d))
    err = check_refused(["benchmark", "--out", str(tmp_path / "b"), "--ships", str(bad), "--quiet"], capsys)
    assert "ship.length_m" in err


@pytest.mark.parametrize(
    "table, msg",
    [
        ('type = "pid-nomoto"\nzeta = 0.0', "controller.zeta"),
        ('type = "pid-nomoto"\nswitching_factor = -1.0', "controller.switching_factor"),
        ('type = "pid-nomoto"\nbandwidth_radps = inf', "controller.bandwidth_radps"),
        ('type = "pid-nomoto"\nkp = 1.0', "controller.kp"),
        ('controller = "pid"', "[controller] must be one table"),
        ('[[controller]]\ntype = "pid"', "[controller] must be one table"),
    ],
)
def test_bad_pid_nomoto_and_controller_tables(table, msg, tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text(table if table.startswith(("controller", "[[")) else "[controller]\n" + table + "\n")
    err = check_refused(
        ["simulate", "--controller", str(f), "--scenario", "turn-90", "--rudder", "fast", "--out", str(tmp_path / "o")],
        capsys,
    )
    assert msg in err
