"""No benchmark run settles faster than its cell's bound: the count on the leaderboard, checked on
stored benchmark runs (the quick benchmark's in CI: ``ADPILOT_BENCH_DIR``), and shown to catch one."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import pytest

from adpilot.experiments import benchmark as bm
from adpilot.experiments.benchmark import BenchCell, benchmark
from adpilot.report.leaderboard import cell_rows


def _legs(t):
    return [{"settling_time_s": t, "overshoot_cmd_pct": 0.0, "iae_rad_s": 1.0, "rudder_travel_deg": 1.0}]


def test_a_run_faster_than_its_bound_is_counted():
    cells = [BenchCell("paper", "stbd-10"), BenchCell("usv-6", "stbd-10")]
    plan = bm.benchmark_plan(cells, ("pid-tuned",), 2, {})
    bounds = {"paper:10": 20.0, "usv-6:10": 3.0}
    res_usv = cells[1].bound_resolution_s()
    assert cells[0].bound_resolution_s() == pytest.approx(0.25) and res_usv == pytest.approx(0.25 * 0.12)

    def run(ship, t, status="ok"):
        return {"params": {"controller": "pid-tuned", "ship": ship, "manoeuvre": "stbd-10"}, "status": status,
                "legs": _legs(t), "events": []}  # fmt: skip

    runs = [run("paper", 19.8), run("paper", 19.7), run("usv-6", 3.0 - 2 * res_usv), run("usv-6", 1.0, "diverged")]
    paper, usv = cell_rows(plan, runs, bounds, cells)
    assert paper["runs_below_bound"] == 1  # 19.8 s is within the grid step (0.25 s), 19.7 s is not
    assert usv["runs_below_bound"] == 1  # the diverged run does not count as settled


def _leaderboard(out: Path) -> list[dict[str, str]]:
    with (out / "leaderboard.csv").open() as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    """The quick benchmark CI ran (``ADPILOT_BENCH_DIR``), else a small one: three cells, every default
    controller but ``pid-cell`` (its tuning is 40 % of this benchmark; CI's check of the quick benchmark
    has it, and its tuned runs are checked against their bound in ``test_benchmark.py``)."""
    given = os.environ.get("ADPILOT_BENCH_DIR")
    if given:
        return Path(given), set(bm.DEFAULT_CONTROLLERS)
    out = tmp_path_factory.mktemp("bench")
    cells = [BenchCell("paper", "stbd-10"), BenchCell("unstable", "port-90"), BenchCell("usv-6", "river-stbd")]
    controllers = tuple(c for c in bm.DEFAULT_CONTROLLERS if c != "pid-cell")
    benchmark(out, cells=cells, seeds=1, workers=2, quiet=True, controllers=controllers)
    return out, set(controllers)


def test_no_stored_run_settles_faster_than_its_cells_bound(stored):
    stored, controllers = stored
    rows = _leaderboard(stored)
    assert rows and {r["controller"] for r in rows} >= controllers
    below = [(r["controller"], r["cell"], r["runs_below_bound"]) for r in rows if int(r["runs_below_bound"] or 0)]
    assert below == []


def test_a_river_whose_legs_sum_below_its_bound_is_counted():
    cell = BenchCell("paper", "river-stbd")
    plan = bm.benchmark_plan([cell], ("pid-tuned",), 2, {})
    n = len(cell.bound_steps_deg())
    bounds = {"paper:90": 50.0}

    def run(*ts):
        legs = [_legs(t)[0] for t in ts]
        return {"params": {"controller": "pid-tuned", "ship": "paper", "manoeuvre": "river-stbd"}, "status": "ok",
                "legs": legs, "events": []}  # fmt: skip

    # the first leg at its bound, later legs 0.2 s faster each (within the resolution of the sum), and 1 s faster
    (row,) = cell_rows(plan, [run(50.0, *[49.8] * (n - 1)), run(50.0, *[49.0] * (n - 1))], bounds, [cell])
    assert n == 3 and row["runs_below_bound"] == 1
