"""adpilot sweep: the file contract, executors, the SQLite store, kill-and-resume, no orphans."""

import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from adpilot.cli import main
from adpilot.experiments.store import RunStore
from adpilot.experiments.sweep import load_sweep, plan_from_mapping, run_sweep, summarise
from tests.procs import children, gone, kill_once_stored, stored

SMALL = """
[sweep]
seeds = 3
name = "small"
[base]
controller = "pid-fast"
scenario = "turn-90"
rudder = "fast"
[grid]
"ship.speed_mps" = [6.0, 9.0]
"controller.kp" = [1.0, 2.0]
"""


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def _rows(db: Path) -> list[tuple]:
    con = sqlite3.connect(db)
    try:
        return sorted(
            con.execute(
                "SELECT r.run_key, r.seed, r.status, r.params_json, l.leg, l.iae_rad_s, l.settling_time_s, "
                "l.rudder_travel_deg FROM runs r JOIN legs l USING (run_key)"
            ).fetchall()
        )
    finally:
        con.close()


def test_plan_is_the_cartesian_product_times_seeds(tmp_path):
    plan = load_sweep(_write(tmp_path, SMALL))
    assert plan.n_runs == 2 * 2 * 3 and plan.grid_keys == ("ship.speed_mps", "controller.kp")
    assert [p.params for p in plan.points] == [
        {"ship.speed_mps": 6.0, "controller.kp": 1.0},
        {"ship.speed_mps": 6.0, "controller.kp": 2.0},
        {"ship.speed_mps": 9.0, "controller.kp": 1.0},
        {"ship.speed_mps": 9.0, "controller.kp": 2.0},
    ]
    p = plan.points[3].spec
    assert p.ship.speed_mps == 9.0 and p.controller["kp"] == 2.0 and p.rudder.name == "fast"
    keys = [s.key() for _, s in plan.runs()]
    assert len(set(keys)) == plan.n_runs  # one key per run
    # tables in [base] merge onto the defaults; a list of seeds is taken as given
    plan2 = plan_from_mapping(
        {"sweep": {"seeds": [5, 9]}, "base": {"controller": "rbf", "ship": {"speed_mps": 7.0}}, "grid": {}}
    )
    assert plan2.seeds == (5, 9) and plan2.points[0].spec.ship.speed_mps == 7.0
    assert plan2.points[0].spec.ship.length_m == 180.0


def test_serial_pool_and_rerun_give_the_same_store(tmp_path):
    plan = load_sweep(_write(tmp_path, SMALL))
    s1 = run_sweep(plan, tmp_path / "a", workers=1, quiet=True)
    s2 = run_sweep(plan, tmp_path / "b", workers=2, quiet=True)
    assert s1["ran"] == s2["ran"] == 12 and s1["status"] == {"ok": 12}
    assert _rows(tmp_path / "a" / "runs.sqlite") == _rows(tmp_path / "b" / "runs.sqlite")
    again = run_sweep(plan, tmp_path / "a", workers=2, quiet=True)
    assert again["ran"] == 0 and again["cached"] == 12 and again["stored_total"] == 12


def test_stored_numbers_are_the_runs_and_the_summary_is_their_statistics(tmp_path):
    from adpilot.metrics import leg_metrics
    from adpilot.sim import run

    plan = load_sweep(_write(tmp_path, SMALL))
    run_sweep(plan, tmp_path, workers=1, quiet=True)
    point = plan.points[2]
    legs = [leg_metrics(run(point.spec.with_seed(s)))[0] for s in plan.seeds]
    direct = [leg["iae_rad_s"] for leg in legs]
    with RunStore(tmp_path / "runs.sqlite") as st:
        stored = {r["seed"]: r for r in st.runs() if r["point"] == 2}
        for s, v, leg in zip(plan.seeds, direct, legs, strict=True):
            assert stored[s]["legs"][0]["iae_rad_s"] == v
            # the steering criterion is stored too (the benchmark divides it by J*)
            assert stored[s]["legs"][0]["steering_cost"] == pytest.approx(leg["steering_cost"], rel=1e-15, nan_ok=True)
            spec_back = json.loads(stored[s]["spec_json"])
            assert spec_back["ship"]["speed_mps"] == 9.0 and spec_back["seed"] == s
    summarise(plan, tmp_path)
    import csv

    with open(tmp_path / "summary.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["point"] == "2" and r["metric"] == "iae_rad_s"]
    assert len(rows) == 1
    r = rows[0]
    assert float(r["median"]) == pytest.approx(np.median(direct), rel=1e-12)
    assert float(r["p10"]) == pytest.approx(np.percentile(direct, 10), rel=1e-12)
    assert float(r["p90"]) == pytest.approx(np.percentile(direct, 90), rel=1e-12)
    assert r["n_valid"] == "3" and float(r["ship.speed_mps"]) == 9.0
    assert (tmp_path / "sweep_ship_speed_mps.png").stat().st_size > 10_000
    assert (tmp_path / "sweep_controller_kp.csv").exists()


def test_failed_and_diverged_runs_are_recorded_and_do_not_stop_the_sweep(tmp_path, monkeypatch):
    text = """
    [sweep]
    seeds = 2
    [base]
    scenario = "turn-90"
    [grid]
    controller = ["adhdp-paper", "pid-fast", "rbf"]
    """
    plan = load_sweep(_write(tmp_path, text))
    import adpilot.sim as sim

    real = sim.run

    def flaky(spec, engine="compiled", **kw):
        if spec.controller.get("name") == "rbf" and spec.seed == 1:
            raise RuntimeError("boom")
        return real(spec, engine, **kw)

    monkeypatch.setattr(sim, "run", flaky)
    s = run_sweep(plan, tmp_path, workers=1, quiet=True)
    assert s["status"] == {"diverged": 2, "ok": 3, "failed": 1}
    con = sqlite3.connect(tmp_path / "runs.sqlite")
    rows = con.execute("SELECT status, reason FROM runs ORDER BY point, seed").fetchall()
    assert rows[0][0] == "diverged" and rows[0][1].startswith("diverged at t =")
    assert ("failed", "RuntimeError: boom") in rows
    # a failed run has no legs; it is retried by nothing (the store says why it failed)
    assert (
        con.execute(
            "SELECT COUNT(*) FROM legs WHERE run_key IN (SELECT run_key FROM runs WHERE status='failed')"
        ).fetchone()[0]
        == 0
    )


BAD = {
    "no-seeds": ("[base]\ncontroller = 'pid-fast'\n", "sweep.seeds"),
    "seeds-0": ("[sweep]\nseeds = 0\n[base]\ncontroller = 'pid-fast'\n", "sweep.seeds"),
    "seeds-neg-list": ("[sweep]\nseeds = [1, -2]\n[base]\ncontroller = 'pid-fast'\n", "sweep.seeds[1]"),
    "seeds-dup": ("[sweep]\nseeds = [1, 1]\n[base]\ncontroller = 'pid-fast'\n", "sweep.seeds"),
    "seeds-str": ("[sweep]\nseeds = 'many'\n[base]\ncontroller = 'pid-fast'\n", "sweep.seeds"),
    "sweep-typo": ("[sweep]\nseeds = 2\nseed = 3\n[base]\ncontroller = 'pid-fast'\n", "sweep.seed"),
    "no-base": ("[sweep]\nseeds = 2\n", "base"),
    "no-controller": ("[sweep]\nseeds = 2\n[base]\nscenario = 'turn-90'\n", "base.controller"),
    "base-typo": ("[sweep]\nseeds = 2\n[base]\ncontroler = 'pid-fast'\n", "base.controler"),
    "bad-table": ("[sweep]\nseeds = 2\n[base]\ncontroller = 'pid-fast'\n[grids]\n", "grids"),
    "grid-not-list": (
        "[sweep]\nseeds = 2\n[base]\ncontroller = 'pid-fast'\n[grid]\n'ship.speed_mps' = 9.0\n",
        "grid.ship.speed_mps",
    ),
    "grid-empty": (
        "[sweep]\nseeds = 2\n[base]\ncontroller = 'pid-fast'\n[grid]\n'ship.speed_mps' = []\n",
        "grid.ship.speed_mps",
    ),
    "grid-unquoted": (
        "[sweep]\nseeds = 2\n[base]\ncontroller = 'pid-fast'\n[grid]\nship.speed_mps = [9.0]\n",
        "grid.ship",
    ),
    "grid-unknown-root": (
        "[sweep]\nseeds = 2\n[base]\ncontroller = 'pid-fast'\n[grid]\n'shp.speed_mps' = [9.0]\n",
        "grid.shp.speed_mps",
    ),
    "grid-unknown-leaf": (
        "[sweep]\nseeds = 2\n[base]\ncontroller = 'pid-fast'\n[grid]\n'ship.sped_mps' = [9.0]\n",
        "ship.sped_mps",
    ),
    "grid-bad-value": (
        "[sweep]\nseeds = 2\n[base]\ncontroller = 'pid-fast'\n[grid]\n'ship.speed_mps' = [9.0, -1.0]\n",
        "grid point 1",
    ),
    "grid-bad-type": (
        "[sweep]\nseeds = 2\n[base]\ncontroller = 'pid-fast'\n[grid]\n'controller.kp' = ['big']\n",
        "controller.kp",
    ),
    "grid-through-scalar": (
        "[sweep]\nseeds = 2\n[base]\ncontroller = 'pid-fast'\n[grid]\n'controller.kp.x' = [1]\n",
        "controller.kp.x",
    ),
    "grid-seed": ("[sweep]\nseeds = 2\n[base]\ncontroller = 'pid-fast'\n[grid]\nseed = [1, 2]\n", "grid.seed"),
    "grid-bad-controller": (
        "[sweep]\nseeds = 2\n[base]\ncontroller = 'pid-fast'\n[grid]\ncontroller = ['pid-fats']\n",
        "controller",
    ),
    "too-many": (
        "[sweep]\nseeds = 100000\n[base]\ncontroller = 'pid-fast'\n[grid]\n'controller.kp' = ["
        + ", ".join(["1.0"] * 11)
        + "]\n",
        "at most",
    ),
    "not-toml": ("[sweep\nseeds = 2\n", "sweep file"),
    "band": ("[sweep]\nseeds = 2\nsettling_band = 2\n[base]\ncontroller = 'pid-fast'\n", "sweep.settling_band"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_sweep_files_get_one_line_errors(case, tmp_path, capsys):
    text, needle = BAD[case]
    f = tmp_path / "bad.toml"
    f.write_text(text)
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("adpilot: error:") and "\n" not in err and "Traceback" not in err
    assert needle in err, err
    assert not (tmp_path / "o" / "runs.sqlite").exists()


@pytest.mark.parametrize("argv", [["--dask", "udp:/x"], ["--workers", "0"], ["--engine", "fortran"]])
def test_bad_sweep_flags(argv, tmp_path, capsys):
    f = _write(tmp_path, SMALL)
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("adpilot: error:") and "\n" not in err


def test_a_damaged_store_is_refused_with_one_line(tmp_path, capsys):
    f = _write(tmp_path, SMALL)
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "runs.sqlite").write_bytes(b"this is not sqlite" * 100)
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "runs.sqlite" in err and "\n" not in err


# -- real processes --------------------------------------------------------------------------------

SLOW = """
[sweep]
seeds = 5
name = "slow"
[base]
controller = "adhdp-paper"
scenario = "turn-90"
[grid]
"controller.agent.alpha" = [0.9, 0.95]
"""
N_SLOW = 10  # 2 points × 5 seeds: 3 stored at the kill leaves 7 to run


def _adpilot(*args: str) -> list[str]:
    return [sys.executable, "-c", "import sys; from adpilot.cli import main; sys.exit(main())", *args]


def _wait_for(pred, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > timeout:
            raise AssertionError("timed out")
        time.sleep(0.1)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    d = tmp_path_factory.mktemp("whole")
    f = _write(d, SLOW)
    assert main(["sweep", str(f), "--out", str(d / "o"), "--workers", "2", "--engine", "python", "--quiet"]) == 0
    return _rows(d / "o" / "runs.sqlite")


@pytest.mark.parametrize("workers", ["1", "2"])
def test_sigkill_mid_sweep_then_resume_stores_every_run_once(tmp_path, workers, uninterrupted):
    f = _write(tmp_path, SLOW)
    out = tmp_path / "killed"
    db = out / "runs.sqlite"
    cmd = _adpilot("sweep", str(f), "--out", str(out), "--workers", workers, "--engine", "python", "--quiet")
    partial = kill_once_stored(cmd, db, 3)
    assert 3 <= partial < N_SLOW
    done = subprocess.run(
        _adpilot("sweep", str(f), "--out", str(out), "--workers", workers, "--engine", "python", "--quiet"),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    assert f"({partial} already stored, {N_SLOW - partial} run" in done.stdout
    a = _rows(db)
    assert len({r[0] for r in a}) == N_SLOW and a == uninterrupted  # every run exactly once, the same numbers


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc")
@pytest.mark.parametrize("executor", [["--workers", "2"], ["--dask", "local", "--workers", "2"]], ids=["pool", "dask"])
def test_killing_the_parent_leaves_no_orphaned_worker(tmp_path, executor):
    f = _write(tmp_path, SLOW.replace("seeds = 5", "seeds = 200"))
    proc = subprocess.Popen(
        _adpilot("sweep", str(f), "--out", str(tmp_path / "o"), *executor, "--engine", "python", "--quiet"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        _wait_for(lambda: stored(tmp_path / "o" / "runs.sqlite") >= 1)
        kids = children(proc.pid)
        kids += [g for k in kids for g in children(k)]
        assert len(kids) >= 2
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
        _wait_for(lambda: all(gone(k) for k in kids), timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()


def test_a_local_dask_cluster_gives_the_same_results_as_the_pool(tmp_path):
    pytest.importorskip("distributed")
    plan = load_sweep(_write(tmp_path, SMALL))
    run_sweep(plan, tmp_path / "pool", workers=2, quiet=True)
    s = run_sweep(plan, tmp_path / "dask", workers=2, dask="local", quiet=True)
    assert s["ran"] == 12
    assert _rows(tmp_path / "pool" / "runs.sqlite") == _rows(tmp_path / "dask" / "runs.sqlite")
    assert math.isfinite(s["elapsed_s"])
    assert os.path.getsize(tmp_path / "dask" / "runs.sqlite") > 0
