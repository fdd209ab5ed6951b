"""adpilot benchmark: the cells, the cached bounds and tunes, the leaderboard's numbers, resume, errors."""

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from adpilot.cli import main
from adpilot.experiments import benchmark as bm
from adpilot.experiments.benchmark import MANOEUVRES, BenchCell, bench_bounds, benchmark, default_cells
from adpilot.experiments.bound import min_time_settle_in_band
from adpilot.experiments.cells import NONLINEAR_FLEET
from adpilot.metrics import leg_metrics
from adpilot.plant.ship import ShipModel
from adpilot.plant.ship.fleet import FLEET
from adpilot.sim import RunSpec, run
from tests.procs import kill_once_stored, stored


def test_the_cells_are_every_ship_times_every_manoeuvre():
    cells = default_cells()
    assert len(cells) == (len(FLEET) + len(NONLINEAR_FLEET)) * len(MANOEUVRES) == 120
    # a nonlinear hull's bounds are keyed by the signed step (port and starboard differ)
    mmg = BenchCell("kvlcc2-mmg", "river-port")
    assert mmg.hull.nonlinear and mmg.bound_steps_deg() == [-90.0, 90.0, -90.0] and mmg.steps_deg() == [90.0] * 3
    assert mmg.hull.rudder == "solas" and mmg.hull.factor == pytest.approx(320.0 / (15.5 * 1852 / 3600) / 20)
    river = BenchCell("paper", "river-port")
    assert river.steps_deg() == [90.0, 90.0, 90.0] and river.windows_s() == [200.0, 200.0, 200.0]
    assert BenchCell("slow", "port-10").steps_deg() == [10.0]
    assert [c.name for c in default_cells(quick=True)][:2] == ["paper/stbd-10", "paper/port-90"]
    # a hull of the scale fleet runs in its own time: windows × (L/U)/20 s
    usv = BenchCell("usv-6", "river-port")
    assert usv.windows_s() == pytest.approx([200.0 * 0.12] * 3)
    assert usv.hull.rudder == "small-craft" and usv.hull.time_scale == "ship"
    spec = usv.spec("mpc")
    assert spec.dt_s == pytest.approx(0.05 * 0.12) and spec.controller["horizon_s"] == pytest.approx(18.0)


def test_ships_from_files_get_their_own_time_and_rudder_class(tmp_path):
    big = tmp_path / "vlcc.toml"
    p = FLEET["kvlcc2"]
    big.write_text("[ship]\n" + "\n".join(f"{k} = {v!r}" for k, v in p.to_dict().items() if k not in ("xg_m",)) + "\n")
    ships = bm.parse_ships(f"paper,{big}")
    assert [s.name for s in ships] == ["paper", "vlcc"]
    assert ships[0].rudder == "fast" and ships[0].time_scale == "as-given" and ships[0].size_class == "medium"
    assert ships[1].rudder == "solas" and ships[1].time_scale == "ship" and ships[1].size_class == "large"
    assert bm.parse_ships("usv-6", rudder="fast")[0].rudder == "fast"
    from adpilot.errors import ConfigError

    for bad, msg in (("nope", "unknown ship"), ("paper,,fast", "comma-separated"), ("paper,paper", "")):
        if bad == "paper,paper":
            assert len(bm.parse_ships(bad)) == 1  # duplicates collapse
            continue
        with pytest.raises(ConfigError, match=msg):
            bm.parse_ships(bad)
    with pytest.raises(ConfigError, match="--rudder"):
        bm.parse_ships("paper", rudder="quick")


def test_calm_water_cells_have_no_noise_and_their_own_tunes():
    calm = bm.parse_ships("usv-6,paper", disturbance="none")
    assert all(s.disturbance == "none" for s in calm)
    spec = BenchCell("usv-6", "stbd-10", calm[0]).spec("mpc", 3)
    assert spec.disturbance.is_zero
    noisy = BenchCell("usv-6", "stbd-10").spec("mpc", 3)
    # the default noise, rescaled to the USV's time (σ_r × s^-1.5)
    assert noisy.disturbance.yaw_rate_radps_per_sqrt_s == pytest.approx(5e-5 * 0.12**-1.5)
    assert bm._tune_key(calm[1], 10.0) != bm._tune_key(bm.bench_ship("paper"), 10.0)


def test_leaderboard_counts_failed_and_diverged_runs_and_groups_size_classes(tmp_path):
    from adpilot.report.leaderboard import cell_rows, controller_lines

    cells = [BenchCell("paper", "stbd-10"), BenchCell("usv-6", "stbd-10")]
    plan = bm.benchmark_plan(cells, ("pid-tuned",), 3, {})
    legs = [{"settling_time_s": 30.0, "overshoot_cmd_pct": 1.0, "iae_rad_s": 1.0, "rudder_travel_deg": 10.0}]
    runs = [
        {
            "params": {"controller": "pid-tuned", "ship": "paper", "manoeuvre": "stbd-10"},
            "status": "ok",
            "legs": legs,
            "events": [],
        },
        {
            "params": {"controller": "pid-tuned", "ship": "paper", "manoeuvre": "stbd-10"},
            "status": "ok",
            "legs": legs,
            "events": ["controller-failure at t = 1.000 s: MPC QP failed (in 1 of 600 control periods)"],
        },
        {
            "params": {"controller": "pid-tuned", "ship": "paper", "manoeuvre": "stbd-10"},
            "status": "failed",
            "legs": [],
            "events": [],
        },
    ] + [
        {
            "params": {"controller": "pid-tuned", "ship": "usv-6", "manoeuvre": "stbd-10"},
            "status": "diverged",
            "legs": legs,
            "events": ["diverged at t = 2.000 s: lost the heading"],
        }
    ] * 3
    bounds = {"paper:10": 20.0, "usv-6:10": 3.0}
    rows = cell_rows(plan, runs, bounds, cells)
    paper, usv = rows
    assert (paper["runs_failed"], paper["runs_diverged"], paper["runs_controller_failure"]) == (1, 0, 1)
    assert paper["settling_ratio_median"] == pytest.approx(1.5) and paper["_outcome"] == ""
    assert usv["runs_diverged"] == 3 and usv["_outcome"] == "diverged" and math.isinf(usv["settling_ratio_median"])
    (line,) = controller_lines(rows)
    assert (line["runs"], line["runs_failed"], line["runs_diverged"], line["runs_controller_failure"]) == (6, 1, 3, 1)
    (small,) = controller_lines(rows, "small")
    assert small["cells"] == 1 and small["worst_cell"] == "usv-6/stbd-10"


def test_bounds_are_computed_once_and_a_damaged_cache_is_rebuilt(tmp_path, monkeypatch):
    cells = [BenchCell("paper", "stbd-30"), BenchCell("paper", "port-30")]
    b = bench_bounds(tmp_path, cells, quiet=True)
    assert list(b) == ["paper:30"]  # one LP for both directions
    assert b["paper:30"] == pytest.approx(32.4, abs=0.3)  # docs/baselines.md-style value for 30°

    def boom(item):
        raise AssertionError("recomputed")

    monkeypatch.setattr(bm, "_compute_bound", boom)
    assert bench_bounds(tmp_path, cells, quiet=True) == b
    (tmp_path / "bounds.json").write_text("{not json")
    monkeypatch.undo()
    assert bench_bounds(tmp_path, cells, quiet=True) == b


def test_the_per_cell_pid_is_tuned_once_and_is_feasible(tmp_path, monkeypatch):
    cells = [BenchCell("fast", "stbd-30")]
    tables = bm.cell_pid_tables(tmp_path, cells, quiet=True)
    doc = json.loads((tmp_path / "tuned" / "fast-30.json").read_text())
    assert doc["feasible"] and tables["fast:30"]["type"] == "pid"
    # its runs, like every controller's, settle no faster than the cell's time-optimal bound
    from adpilot.plant.actuator import RUDDER_PRESETS

    ship = bm.bench_ship("fast")
    model, lim = ShipModel(ship.particulars), RUDDER_PRESETS[ship.rudder]
    bound = min_time_settle_in_band(model.A, model.B, 0.0, math.radians(30), lim.max_angle_rad, lim.max_rate_radps)
    bound = bound.time_s
    for seed in (0, 1):
        m = leg_metrics(run(bm.bench_spec(tables["fast:30"], cells[0].scenario, ship, seed=seed)))[0]
        assert bound <= m["settling_time_s"] <= doc["cost_s"] * 1.5, (seed, bound, m["settling_time_s"])
    monkeypatch.setattr(bm, "_tune_one", lambda item: (_ for _ in ()).throw(AssertionError("retuned")))
    assert bm.cell_pid_tables(tmp_path, cells, quiet=True) == tables


def _leaderboard(out):
    with (out / "leaderboard.csv").open() as f:
        return {(r["controller"], r["cell"]): r for r in csv.DictReader(f)}


def test_leaderboard_numbers_match_an_independent_computation(tmp_path):
    cell = BenchCell("paper", "stbd-30")
    ctrls = ("mpc", "callable:tests.helpers.policies:pd")
    benchmark(tmp_path, controllers=ctrls, cells=[cell], seeds=1, workers=1, quiet=True)
    rows = _leaderboard(tmp_path)
    ship = ShipModel()
    bound = min_time_settle_in_band(ship.A, ship.B, 0.0, math.radians(30), math.radians(35), math.radians(7)).time_s
    spec = RunSpec.create("mpc", scenario=cell.scenario, rudder="fast", dt_s=0.05, seed=0)
    m = leg_metrics(run(spec, "python"))[0]
    r = rows[("mpc", "paper/stbd-30")]
    assert float(r["bound_s"]) == pytest.approx(bound)
    assert float(r["settling_ratio_median"]) == pytest.approx(m["settling_time_s"] / bound)
    assert float(r["overshoot_pct_median"]) == pytest.approx(m["overshoot_cmd_pct"])
    assert ("callable:pd", "paper/stbd-30") in rows  # a plain callable on the leaderboard
    md = (tmp_path / "leaderboard.md").read_text()
    assert "`mpc`" in md and "`callable:pd`" in md
    assert (tmp_path / "heatmap.png").stat().st_size > 10_000
    with (tmp_path / "controllers.csv").open() as f:
        lines = {r["controller"]: r for r in csv.DictReader(f) if r["size_class"] == "all"}
    assert float(lines["mpc"]["geomean_ratio"]) == pytest.approx(m["settling_time_s"] / bound)


def test_an_sb3_model_appears_on_the_leaderboard(tmp_path):
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym
    from stable_baselines3 import SAC

    import adpilot.envs  # noqa: F401

    model = SAC("MlpPolicy", gym.make("adpilot/HeadingControl-v1"), seed=0, device="cpu", learning_starts=10)
    model.learn(total_timesteps=20)
    model.save(tmp_path / "agent.zip")
    out = tmp_path / "bench"
    code = main(
        [
            "benchmark",
            "--out",
            str(out),
            "--controllers",
            f"pid-tuned,sb3:{tmp_path / 'agent.zip'}",
            "--quick",
            "--seeds",
            "1",
            "--seas",
            "none",
            "--workers",
            "1",
            "--quiet",
        ]
    )
    assert code == 0
    with (out / "controllers.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert sorted(r["controller"] for r in rows if r["size_class"] == "all") == ["pid-tuned", "sb3:agent"]
    assert {r["size_class"] for r in rows} == {"all", "small", "medium"}  # the quick fleet has the 6 m USV


@pytest.mark.parametrize(
    "value, msg",
    [("nope", "unknown controller"), ("mpc,,pid-tuned", "comma-separated"), ("mpc,mpc.toml", "")],
)
def test_bad_controller_lists_exit_2_with_one_line(tmp_path, capsys, value, msg):
    code = main(["benchmark", "--out", str(tmp_path / "o"), "--controllers", value, "--quick", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("adpilot: error:") and err.count("\n") == 1 and msg in err


def test_killed_benchmark_resumes_and_stores_every_run_once(tmp_path):
    out = tmp_path / "b"
    cmd = [
        sys.executable,
        "-m",
        "adpilot",
        "benchmark",
        "--out",
        str(out),
        "--quick",
        "--controllers",
        "mpc",
        "--seeds",
        "1",
        "--seas",
        "none",
        "--workers",
        "1",
        "--quiet",
    ]
    partial = kill_once_stored(cmd, out / "runs.sqlite", 3)
    total = 3 * 3  # 3 ships × 3 manoeuvres × 1 seed (no sea cells: a resume is the same code for them)
    assert 3 <= partial < total
    done = subprocess.run(cmd[:-1], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert stored(out / "runs.sqlite") == total and f"{partial} stored, {total - partial} to run" in done.stderr
    assert (out / "leaderboard.md").exists()


def test_leaderboard_aggregates_by_hand(tmp_path):
    # synthetic stored runs: no simulation, every number checked by hand
    from types import SimpleNamespace

    from adpilot.report.leaderboard import cell_rows, controller_lines, write_leaderboard

    cells = [BenchCell("paper", "stbd-10"), BenchCell("paper", "river-stbd")]
    bounds = {"paper:10": 20.0, "paper:90": 60.0}
    pts = [SimpleNamespace(params={"controller": "x", "ship": "paper", "manoeuvre": c.manoeuvre}) for c in cells]
    plan = SimpleNamespace(points=pts, seeds=(0, 1, 2))

    def leg(st, os_=1.0):
        return {"settling_time_s": st, "overshoot_cmd_pct": os_, "iae_rad_s": 1.0, "rudder_travel_deg": 10.0}

    def r(man, legs, status="ok"):
        return {"params": {"controller": "x", "ship": "paper", "manoeuvre": man}, "legs": legs, "status": status}

    stored = [
        r("stbd-10", [leg(22.0)]),
        r("stbd-10", [leg(24.0, 7.0)]),
        r("stbd-10", [leg(30.0)], status="diverged"),
        r("river-stbd", [leg(70.0), leg(math.nan), leg(60.0)]),
        r("river-stbd", [leg(70.0), leg(80.0), leg(math.nan)]),
        r("river-stbd", [leg(66.0), leg(66.0), leg(66.0)]),
    ]
    rows = cell_rows(plan, stored, bounds, cells)
    a, b = rows
    assert a["settling_ratio_median"] == pytest.approx(1.2)  # median of 1.1, 1.2, ∞ (diverged)
    assert a["overshoot_pct_median"] == pytest.approx(4.0)  # median of 1, 7 (the diverged run has none)
    assert a["settled_share"] == pytest.approx(2 / 3)
    assert math.isinf(b["settling_ratio_median"]) and not b["settled"]  # two of three never settle
    line = controller_lines(rows)[0]
    # the unsettled river cell counts as Σ windows / Σ bounds = 600 / 180
    assert line["geomean_ratio"] == pytest.approx(math.sqrt(1.2 * 600 / 180))
    assert math.isinf(line["worst_ratio"]) and line["worst_cell"] == "paper/river-stbd" and line["good_share"] == 0.5
    write_leaderboard(tmp_path, plan, stored, bounds, cells)
    csv_rows = _leaderboard(tmp_path)
    assert csv_rows[("x", "paper/river-stbd")]["settling_ratio_median"] == "inf"
    assert "∞" in (tmp_path / "leaderboard.md").read_text()


def test_on_a_nonlinear_hull_mpc_and_adaptive_mpc_are_given_the_linearisation():
    from adpilot.experiments.benchmark import benchmark_plan
    from adpilot.plant.ship.nonlinear import NonlinearShip, nonlinear_hull

    lin = NonlinearShip(nonlinear_hull("kvlcc2-mmg")).linearised
    plan = benchmark_plan(
        [BenchCell("kvlcc2-mmg", "stbd-10"), BenchCell("paper", "stbd-10")], ("mpc", "mpc-adaptive"), 1, {}
    )
    by = {(p.params["controller"], p.params["ship"]): p.spec for p in plan.points}
    for name in ("mpc", "mpc-adaptive"):
        ctrl = by[(name, "kvlcc2-mmg")].build_controller()
        assert np.allclose(ctrl.A, lin.A) and np.allclose(ctrl.B, lin.B), name
        assert by[(name, "kvlcc2-mmg")].controller["model"] == "known"
    assert by[("mpc-adaptive", "paper")].controller["model"] == "nominal"  # unchanged on the linear hulls


def test_held_out_hulls_run_in_their_own_time_with_their_class_rudder():
    from adpilot.errors import ConfigError
    from adpilot.experiments.cells import bench_ship
    from adpilot.plant.ship.fleet import HELD_OUT

    got = {n: (bench_ship(n).rudder, bench_ship(n).time_scale) for n in HELD_OUT}
    assert got == {
        "workboat-12": ("small-craft", "ship"),
        "coaster-90": ("fast", "ship"),
        "ferry-150": ("fast", "ship"),
        "bulker-250": ("solas", "ship"),
    }
    with pytest.raises(ConfigError, match="held-out"):
        bench_ship("no-such-hull")


def test_course_keeping_is_divided_by_its_cells_limit(tmp_path):
    # synthetic keep runs: J ÷ J* per run from the stored steering cost, ∞ for a failed run, and the
    # cell's J* that of experiments.keeping_limit for its hull, sea, instruments and step
    from types import SimpleNamespace

    from adpilot.experiments.cells import sea_cells
    from adpilot.experiments.keeping_limit import cell_limits, keeping_limit
    from adpilot.report.leaderboard import cell_rows, sea_lines

    keep = [c for c in sea_cells(quick=True) if c.keeping and c.sea == "ss3"]
    lim = cell_limits(keep)
    spec = keep[0].spec("pid-tuned")
    assert spec.sensors == "marine" and spec.heading_filter == "observer"
    direct = keeping_limit(spec.plant(), spec.disturbance, sensors="marine", period_s=spec.dt_s)
    assert lim[keep[0].name]["J"] == pytest.approx(direct["J"], rel=1e-12) and not direct["linearised"]
    j = lim[keep[0].name]["J"]
    pts = [SimpleNamespace(params={"controller": "x", "ship": keep[0].ship, "manoeuvre": keep[0].manoeuvre})]
    plan = SimpleNamespace(points=pts, seeds=(0, 1, 2))

    def r(cost, status="ok"):
        leg = {"t_start_s": 0.0, "t_end_s": 600.0, "iae_rad_s": 1.0, "rudder_travel_deg": 10.0,
               "heading_rms_deg": 0.1, "rudder_rate_rms_degps": 1.0, "rudder_reversals_per_min": 1.0,
               "steering_cost": cost}  # fmt: skip
        return {"params": pts[0].params, "legs": [leg], "status": status}

    stored = [r(2 * j), r(4 * j), r(3 * j, status="diverged")]
    row = cell_rows(plan, stored, {}, keep, lim)[0]
    assert row["keep_J_ratio_median"] == pytest.approx(4.0)  # of 2, 4 and ∞
    assert math.isinf(row["keep_J_ratio_worst"]) and row["keep_J_star"] == j
    line = next(d for d in sea_lines([row]) if d["controller"] == "x")
    assert line["keep_J_ratio_median"] == pytest.approx(4.0)
