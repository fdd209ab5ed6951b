import csv
import json

import pytest

from adpilot.cli import main
from adpilot.report.reproduce import PAPER_TABLE2, TABLE_COLUMNS


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    assert main(["reproduce", "--out", str(out), "--quick", "--quiet"]) == 0
    return out


def read_table(out):
    with open(out / "table2.csv") as fh:
        return list(csv.DictReader(fh))


def test_files_and_columns(quick):
    for name in (
        "table2.csv",
        "table2.md",
        "fig5.png",
        "fig5.csv",
        "fig6.png",
        "fig6.csv",
        "fig5_realistic.png",
        "fig6_realistic.png",
        "summary.json",
    ):
        assert (quick / name).stat().st_size > 0, name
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


def test_resume_uses_cache_and_gives_identical_tables(quick, capsys):
    before = (quick / "table2.csv").read_text()
    runs = sorted((quick / "runs").rglob("*.npz"))
    victim = runs[0]
    victim.write_bytes(b"garbage")  # a damaged cache entry is recomputed, not trusted
    assert main(["reproduce", "--out", str(quick), "--quick", "--jobs", "1"]) == 0
    err = capsys.readouterr().err
    assert f"{len(runs)} runs: {len(runs) - 1} cached, 1 to simulate" in err
    assert (quick / "table2.csv").read_text() == before
    assert json.loads((quick / "summary.json").read_text())["seeds"] == 3
