"""Nothing already computed is lost: damaged run files, killed processes, file modes, bound tails."""

from __future__ import annotations

import math
import os
import signal
import stat
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from adpilot.io import atomic_write_text, clean_stale_tmp

from .procs import children, gone, stored


def test_atomic_write_respects_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "a.txt", "x")
        assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == 0o644
        os.umask(0o077)
        atomic_write_text(tmp_path / "b.txt", "x")
        assert stat.S_IMODE((tmp_path / "b.txt").stat().st_mode) == 0o600
    finally:
        os.umask(old)


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_temporaries_of_killed_writers_are_removed(tmp_path):
    dead = tmp_path / f".a.txt.{_dead_pid()}.abc123.tmp"
    alive = tmp_path / f".a.txt.{os.getppid()}.def456.tmp"
    other = tmp_path / "notes.tmp"
    for p in (dead, alive, other):
        p.write_text("half")
    atomic_write_text(tmp_path / "a.txt", "whole")
    assert not dead.exists() and alive.exists() and other.exists()
    assert (tmp_path / "a.txt").read_text() == "whole"
    assert clean_stale_tmp(tmp_path) == []


def test_damaged_stored_runs_are_recomputed_not_trusted(tmp_path, capsys, paper_bounds):
    import sqlite3

    from adpilot.experiments.paper import Cell
    from adpilot.experiments.reproduce import load_results, reproduce

    cells = [Cell("paper", "turn-90", "pid-paper", "pid-paper", "unlimited")]
    reproduce(paper_bounds(tmp_path), seeds=3, cells=cells, quiet=True)
    from adpilot.experiments.reproduce import paper_plan

    plan = paper_plan(3, cells)
    first, _ = load_results(plan, tmp_path)
    con = sqlite3.connect(tmp_path / "runs.sqlite")
    keys = [k for (k,) in con.execute("SELECT run_key FROM traces ORDER BY run_key")]
    blob = con.execute("SELECT npz FROM traces WHERE run_key = ?", (keys[0],)).fetchone()[0]
    with con:
        con.execute("UPDATE traces SET npz = ? WHERE run_key = ?", (blob[:100], keys[0]))  # truncated
        raw = bytearray(con.execute("SELECT npz FROM traces WHERE run_key = ?", (keys[1],)).fetchone()[0])
        raw[len(raw) // 2] ^= 0xFF  # a flipped byte in the compressed data
        con.execute("UPDATE traces SET npz = ? WHERE run_key = ?", (bytes(raw), keys[1]))
    con.close()
    capsys.readouterr()
    reproduce(tmp_path, seeds=3, cells=cells)
    err = capsys.readouterr().err
    assert "2 damaged stored run(s) will be recomputed" in err
    again, damaged = load_results(plan, tmp_path)
    assert damaged == []
    for a, b in zip(first[("paper", "turn-90", "pid-paper")], again[("paper", "turn-90", "pid-paper")], strict=True):
        np.testing.assert_array_equal(a["heading"], b["heading"])
        assert a["legs"][0]["settling_time_s"] == b["legs"][0]["settling_time_s"]
    reproduce(tmp_path, seeds=3, cells=cells)
    assert "3 stored, 0 to run" in capsys.readouterr().err


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc")
def test_killing_reproduce_leaves_no_orphaned_workers(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-m", "adpilot.cli", "reproduce", "--out", str(tmp_path / "r"), "--jobs", "2", "--quiet"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        workers: list[int] = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            workers = [c for c in children(proc.pid) if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()]
            if (
                len(workers) >= 2
                and (tmp_path / "r" / "runs.sqlite").exists()
                and stored(tmp_path / "r" / "runs.sqlite") > 0
            ):
                break
            time.sleep(0.2)
        assert len(workers) >= 2, "the pool did not start"
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and not all(gone(w) for w in workers):
            time.sleep(0.2)
        assert all(gone(w) for w in workers), "pool workers outlived their parent"
    finally:
        if proc.poll() is None:
            proc.kill()
    # what was finished before the kill is kept and is reused by the next run
    assert stored(tmp_path / "r" / "runs.sqlite") >= 1


def test_settle_bound_does_not_depend_on_the_tail_on_a_slow_ship():
    from adpilot.experiments.bound import _problem, min_time_settle_in_band
    from adpilot.plant.ship import PAPER_SHIP, ShipModel

    ship = ShipModel(replace(PAPER_SHIP, speed_mps=4.5))
    args = (ship.A, ship.B, 0.0, math.pi / 2, math.radians(35.0), math.radians(7.0))
    h = 0.5  # twice the default grid (3× cheaper): 113.17 s, against 113.29 s on the default grid
    auto = min_time_settle_in_band(*args, grid_s=h)
    assert auto.tail_converged and auto.tail_s >= 120.0
    assert auto.time_s == pytest.approx(113.3, abs=0.5)  # a 60 s tail gave 146.9 s
    # a tail four times longer cannot do a grid step better (an independent LP at T − h)
    p = _problem(*args, h)
    assert not p.feasible(auto.time_s - h, "settle-in-band", 0.02, 4 * auto.tail_s)[0]
    assert p.feasible(auto.time_s + 0.01, "settle-in-band", 0.02, 4 * auto.tail_s)[0]
