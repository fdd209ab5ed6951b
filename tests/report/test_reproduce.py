import csv
import json

import pytest

from adpilot.cli import main
from adpilot.experiments.paper import PAPER_TABLE2
from adpilot.report.reproduce import TABLE_COLUMNS


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    assert main(["reproduce", "--out", str(out), "--quick", "--quiet"]) == 0
    return out


def read_table(out):
    with open(out / "table2.csv") as fh:
        return list(csv.DictReader(fh))


def test_files_and_columns(quick):
    for name in ("table2.csv", "table2.md", "report.md", "bounds.json", "summary.json"):
        assert (quick / name).stat().st_size > 0, name
    for fig in ("fig5", "fig6", "fig7"):
        for stem in (fig, f"{fig}_realistic"):
            assert (quick / f"{stem}.png").read_bytes()[:4] == b"\x89PNG", stem
            with open(quick / f"{stem}.csv") as fh:
                head = next(csv.reader(fh))
            assert any(h.endswith("_rudder_median_deg") for h in head), stem  # the rudder traces
            assert any(h.endswith("_heading_p90_deg") for h in head), stem
    rows = read_table(quick)
    assert tuple(rows[0]) == TABLE_COLUMNS
    modes = {r["mode"] for r in rows}
    assert modes == {"paper", "realistic"}
    pid = [r for r in rows if r["mode"] == "paper" and r["scenario"] == "turn-90" and r["controller"] == "pid-paper"]
    filled = {r["metric"]: float(r["paper_value"]) for r in pid if r["paper_value"]}
    assert filled == PAPER_TABLE2["pid"]
    for r in pid:
        if r["metric"] in filled:
            assert float(r["median"]) == pytest.approx(filled[r["metric"]], rel=0.03)
        assert int(r["n_seeds"]) == 3
    with open(quick / "fig5.csv") as fh:
        head = next(csv.reader(fh))
    assert head[:2] == ["t_s", "reference_deg"] and "pid-paper_heading_median_deg" in head


def test_resume_uses_the_store_and_gives_identical_tables(quick, capsys):
    import sqlite3

    before = (quick / "table2.csv").read_text()
    con = sqlite3.connect(quick / "runs.sqlite")
    n = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    victim = con.execute("SELECT run_key FROM traces LIMIT 1").fetchone()[0]
    with con:
        con.execute("UPDATE traces SET npz = ? WHERE run_key = ?", (b"garbage", victim))  # damaged: recomputed
    con.close()
    assert main(["reproduce", "--out", str(quick), "--quick", "--jobs", "1"]) == 0
    err = capsys.readouterr().err
    assert f"reproduce: {n} runs (" in err and f"{n} stored, 0 to run" in err
    assert "1 damaged stored run(s) will be recomputed" in err
    assert f"{n - 1} stored, 1 to run" in err
    assert (quick / "table2.csv").read_text() == before
    assert json.loads((quick / "summary.json").read_text())["seeds"] == 3


def test_every_paper_comparison_and_variant_is_present(quick):
    rows = read_table(quick)
    have = {(r["mode"], r["scenario"], r["controller"]) for r in rows}
    for mode, s1, s2 in (("paper", "turn-90", "narrow-river"), ("realistic", "turn-90-long", "narrow-river-long")):
        for sc in (s1, s2):
            for c in ("parallel", "parallel-paper", "adhdp", "adhdp-paper"):
                assert (mode, sc, c) in have, (mode, sc, c)
    assert ("paper", "turn-90", "pid-paper") in have and ("realistic", "turn-90-long", "pid-tuned") in have
    bound = {
        r["metric"]: float(r["median"]) for r in rows if r["controller"] == "bound" and r["scenario"] == "turn-90-long"
    }
    assert bound["rise_time_s"] == pytest.approx(50.7, abs=0.5)
    assert bound["reach_and_stop_s"] == pytest.approx(91.5, abs=0.5)
    ratio = [r for r in rows if r["metric"] == "settling_ratio_to_bound" and r["controller"] == "pid-tuned"]
    assert ratio and all(float(r["median"]) >= 1.0 for r in ratio if r["median"])  # nobody beats the bound
    parallel_delay = next(
        r
        for r in rows
        if r["mode"] == "paper"
        and r["scenario"] == "turn-90"
        and r["controller"] == "parallel"
        and r["metric"] == "delay_time_s"
    )
    assert float(parallel_delay["paper_value"]) == 7.5535


def test_report_has_a_verdict_per_claim_and_mode(quick):
    from adpilot.experiments.paper import trained_controllers

    text = (quick / "report.md").read_text()
    # realistic mode has one more claim when the package ships the ADHDP trained from random weights
    expected = {"## Paper mode": 6, "## Realistic mode": 6 + bool(trained_controllers())}
    for mode in ("## Paper mode", "## Realistic mode"):
        section = text.split(mode)[1].split("## ")[0]
        claims = [
            line
            for line in section.splitlines()
            if line.startswith("| ")
            and "verdict" not in line
            and line.rstrip().endswith(("| holds |", "| holds in part |", "| does not hold |"))
        ]
        assert len(claims) == expected[mode], section


def test_saved_controller_joins_the_reproduction(tmp_path, paper_bounds):
    from adpilot.control import make_controller
    from adpilot.control.saved import save_controller
    from adpilot.experiments.paper import Cell as Job
    from adpilot.experiments.reproduce import reproduce
    from adpilot.plant.actuator import rudder_preset
    from adpilot.plant.ship import ShipModel

    f = tmp_path / "mine.npz"
    import numpy as np

    ctrl = make_controller("adhdp", rudder=rudder_preset("fast"))
    ctrl.reset(np.random.default_rng(0))
    save_controller(ctrl, f, ship=ShipModel(), rudder=rudder_preset("fast"))
    jobs = [Job("realistic", "turn-90-long", "pid-fast", "pid-fast", "fast")]
    for d in "abc":
        paper_bounds(tmp_path / d)
    s1 = reproduce(
        tmp_path / "a",
        seeds=2,
        quiet=True,
        cells=[*jobs, Job("realistic", "turn-90-long", "mine (saved)", str(f), "fast")],
    )
    rows = read_table(tmp_path / "a")
    assert any(r["controller"] == "mine (saved)" for r in rows)
    # results do not depend on the number of worker processes
    reproduce(tmp_path / "b", seeds=2, quiet=True, workers=2, cells=jobs)
    reproduce(tmp_path / "c", seeds=2, quiet=True, workers=1, cells=jobs)
    assert (tmp_path / "b" / "table2.csv").read_text() == (tmp_path / "c" / "table2.csv").read_text()
    assert s1["seeds"] == 2


def test_extra_controllers_from_files_and_bad_ones(tmp_path, capsys):
    p = tmp_path / "my pid.toml"
    p.write_text('[controller]\ntype = "pid"\nname = "mine"\nkp = 2.0\nkd = 40.0\ncontrol_period_s = 0.05\n')
    from adpilot.experiments.paper import default_cells

    jobs = [j for j in default_cells((str(p),)) if "preset" in j.label]
    assert {j.scenario for j in jobs} == {"turn-90-long", "narrow-river-long"}
    assert main(["reproduce", "--out", str(tmp_path / "o"), "--quick", "--controller", str(tmp_path / "nope.npz")]) == 2
    assert "file not found" in capsys.readouterr().err


def test_config_error_survives_pickling():
    import pickle

    from adpilot.errors import ConfigError

    e = pickle.loads(pickle.dumps(ConfigError("a.b", 3, "must be > 4")))
    assert str(e) == "a.b = 3: must be > 4" and e.field == "a.b"


#: How closely a number computed on another x86 machine must agree with the pinned one (relative).
PINNED_ACROSS_MACHINES = 1e-9


def test_the_reproduction_numbers_did_not_change(quick):
    """Every number of the quick reproduction equals the one the project gave before the scale fleet.

    ``data/table2-quick-before-scale-fleet.csv`` is ``adpilot reproduce --quick``'s table2.csv from the
    commit before the ship time scales, the physical-range checks and the new fleet (0e29099): the
    paper's presets keep the paper's numbers, in both modes.
    """
    import math
    from pathlib import Path

    with open(Path(__file__).parent / "data" / "table2-quick-before-scale-fleet.csv") as fh:
        before = {(r["mode"], r["scenario"], r["leg"], r["controller"], r["metric"]): r for r in csv.DictReader(fh)}
    from adpilot.metrics import COURSE_KEEPING_NAMES

    now = {(r["mode"], r["scenario"], r["leg"], r["controller"], r["metric"]): r for r in read_table(quick)}
    # the sea added the course-keeping metrics, the learned policy its two rows
    added = {"learned", "learned-frozen"}
    assert {k for k in now if k[4] not in COURSE_KEEPING_NAMES and k[3] not in added} == set(before)
    assert {k[3] for k in now} >= added
    for k, r in before.items():
        for f in ("median", "p10", "p90", "n_valid", "n_seeds"):
            a, b = r[f], now[k][f]
            if a == b:
                continue
            # across machines to 1e-9 (docs/architecture.md, "What is pinned"): the warm-start kernel's
            # sums are reassociated by the CPU's vector width (tested with NUMBA_CPU_NAME=generic in CI)
            assert math.isclose(float(a), float(b), rel_tol=PINNED_ACROSS_MACHINES), (k, f, a, b)


def test_the_reproduction_is_bit_identical_for_another_vector_width(quick, tmp_path, paper_bounds):
    """The kernels compiled for the generic x86-64 CPU (SSE2: half the AVX2 vector width, no FMA) give the
    same table bit for bit: no kernel's sums depend on the vector width (docs/architecture.md)."""
    import os
    import subprocess
    import sys

    from tests.conftest import wait_for_generic_kernels

    out = paper_bounds(tmp_path / "generic")  # the bounds are LPs (SciPy), not kernels
    wait_for_generic_kernels()  # compiled since the session's start beside the other tests
    env = {**os.environ, "NUMBA_CPU_NAME": "generic"}
    cmd = [sys.executable, "-m", "adpilot", "reproduce", "--out", str(out), "--quick", "--quiet"]
    subprocess.run(cmd, env=env, check=True, timeout=600)
    assert (out / "table2.csv").read_bytes() == (quick / "table2.csv").read_bytes()
