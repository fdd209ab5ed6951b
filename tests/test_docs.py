"""The README and docs/: short, no history, every command real, every quoted number the one in its CSV."""

from __future__ import annotations

import csv
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
DOCS = sorted((ROOT / "docs").glob("*.md"))


def test_the_readme_is_short():
    assert README.count("\n") <= 250


@pytest.mark.parametrize("path", [ROOT / "README.md", *DOCS], ids=lambda p: p.name)
def test_no_issue_numbers_in_the_readme_or_the_docs(path):
    text = path.read_text(encoding="utf-8")
    assert not re.findall(r"(?i)\bissues?[ -]?\d+", text)


def test_every_doc_the_readme_names_exists():
    for name in set(re.findall(r"`((?:docs/)?[\w./-]+\.(?:md|py|png))`", README)):
        if name.startswith(("docs/", "examples/", "CHANGELOG")):
            assert (ROOT / name).exists(), name
    for img in re.findall(r"\]\(([^)]+\.png)\)", README):
        assert (ROOT / img).is_file(), img


def _sh_commands(text: str) -> list[str]:
    out = []
    for block in re.findall(r"```sh\n(.*?)```", text, flags=re.S):
        joined = block.replace("\\\n", " ")
        for line in joined.splitlines():
            line = line.split("  #", 1)[0].strip()
            if line:
                out.append(line)
    return out


def test_every_readme_command_is_a_real_command():
    """``make`` targets exist; every ``adpilot`` line parses with the real parser (its flags, its values)."""
    from adpilot.cli import build_parser

    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    cmds = _sh_commands(README)
    assert len(cmds) >= 8
    for cmd in cmds:
        words = shlex.split(cmd)
        while words and "=" in words[0] and not words[0].startswith("-"):
            words = words[1:]  # PYTHONPATH=examples ...
        if words[0] == "make":
            assert re.search(rf"^{re.escape(words[1])}:", makefile, flags=re.M), cmd
            continue
        assert words[0] == "adpilot", cmd
        build_parser().parse_args(words[1:])  # argparse exits (a SystemExit) on an unknown flag


@pytest.mark.slow
def test_the_readme_one_run_commands_run(tmp_path, monkeypatch):
    """The section "One run": the simulation in ss5, the limit and the bound, for real."""
    from adpilot.cli import main

    monkeypatch.chdir(tmp_path)
    cmds = [c for c in _sh_commands(README) if c.startswith(("adpilot simulate", "adpilot limit", "adpilot bound"))]
    assert len(cmds) == 3
    for cmd in cmds:
        assert main(shlex.split(cmd)[1:]) == 0, cmd
    assert (tmp_path / "run" / "metrics.json").is_file() and (tmp_path / "bound" / "summary.json").is_file()
    # "no controller can reach 90° before 50.7 s": the bound just computed
    import json

    times = json.loads((tmp_path / "bound" / "summary.json").read_text())["times_s"]
    assert f"no controller can reach 90° before {times['first-reach']:.1f} s" in README
    # "a PID tuned by `adpilot tune` settles within 2 % of the time-optimal bound": the shipped pid-tuned
    from adpilot.metrics import leg_metrics
    from adpilot.sim import RunSpec, run

    settle = leg_metrics(run(RunSpec.create("pid-tuned", scenario="turn-90-long", rudder="fast")))[0]["settling_time_s"]
    assert "settles within 2 % of the time-optimal bound" in README
    assert 1.0 <= settle / times["settle-in-band"] <= 1.02


def test_the_readme_reproduction_numbers_are_the_codes():
    """ "every Table 2 PID number within 2.4 %" (the largest deviation, rounded up to 0.1 %), "over 20
    seeds" (reproduce's default), "a fleet of 15 hulls" (the benchmark's)."""
    import inspect
    import math

    from adpilot.control import make_controller
    from adpilot.experiments.benchmark import BENCH_FLEET
    from adpilot.experiments.reproduce import reproduce
    from adpilot.metrics import leg_metrics
    from adpilot.published import PAPER_TABLE2
    from adpilot.sim.scenarios import SCENARIOS
    from adpilot.simulate import simulate

    m = leg_metrics(simulate(make_controller("pid-paper"), SCENARIOS["turn-90"], seed=0))[0]
    worst = max(abs(m[k] / v - 1.0) for k, v in PAPER_TABLE2["pid"].items())
    assert f"every Table 2 PID number within {math.ceil(1000 * worst) / 10:.1f} %" in README
    seeds = inspect.signature(reproduce).parameters["seeds"].default
    assert f"over {seeds} seeds" in README
    assert f"On a fleet of {len(BENCH_FLEET)} hulls" in README
    from adpilot.plant.actuator import rudder_preset
    from adpilot.plant.ship.fleet import FLEET

    lengths = [p.length_m for p in FLEET.values()]
    assert f"linear hulls from {min(lengths):g} m to\n{max(lengths):g} m" in README
    assert f"({min(lengths):g} m to {max(lengths):g} m, two nonlinear)" in README
    fast = rudder_preset("fast")
    angle, rate = math.degrees(fast.max_angle_rad), math.degrees(fast.max_rate_radps)
    assert f"a real one (±{angle:.0f}°, {rate:.0f} °/s)" in README


def _table_rows(text: str, header_start: str) -> list[list[str]]:
    lines = text.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith(header_start))
    rows = []
    for line in lines[i + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split("|")])
    return rows


def test_the_readme_results_table_is_its_csv():
    """Every number of the README's fleet table is `docs/data/benchmark-controllers.csv`'s (size class all)."""
    data = {r["controller"]: r for r in csv.DictReader((ROOT / "docs/data/benchmark-controllers.csv").open())
            if r["size_class"] == "all"}  # fmt: skip
    rows = _table_rows(README, "| controller | knows the ship |")
    assert len(rows) >= 5
    for name, _knows, geo, worst, good in rows:
        r = data[name.split("`")[1]]
        assert geo == f"{float(r['geomean_ratio']):.3f}", name
        w = float(r["worst_ratio"])
        assert worst == ("never settles" if w == float("inf") else f"{w:.2f}"), name
        assert good == f"{round(100 * float(r['good_share']))} %", name


def _patterns(text: str) -> list[re.Pattern]:
    pats = []
    for tok in re.findall(r"`([\w.{},*-]+(?:\.(?:csv|json)|\*))`", text):
        rx = re.escape(tok).replace(r"\*", ".*")
        rx = re.sub(r"\\\{(\d)\\\.\\\.(\d)\\\}", r"[\1-\2]", rx)
        rx = re.sub(r"\\\{([^}]*)\\\}", lambda m: "(" + m.group(1).replace(",", "|").replace("\\", "") + ")", rx)
        pats.append(re.compile(rx + "$"))
    return pats


def test_every_data_file_has_its_command_in_docs_data_md():
    pats = _patterns((ROOT / "docs" / "data.md").read_text(encoding="utf-8"))
    missing = [f.name for f in sorted((ROOT / "docs" / "data").iterdir()) if not any(p.match(f.name) for p in pats)]
    assert not missing


def test_the_readme_sea_numbers_are_the_keeping_csvs():
    """The course-keeping mode's J ÷ J* range (geometric means over the linear keeping cells), with and without it."""
    import math

    rows = list(csv.DictReader((ROOT / "docs/data/keeping-mode.csv").open()))

    def geo(c, mode):
        xs = [float(r["J_over_J_star"]) for r in rows if r["controller"] == c and r["keeping"] == mode
              and r["manoeuvre"] == "keep" and r["ship"] in ("paper", "kvlcc2", "ulcv-400")]  # fmt: skip
        return math.exp(sum(map(math.log, xs)) / len(xs))

    names = ("pid-nomoto", "mpc", "mpc-adaptive", "learned")
    on = [geo(c, "lq") for c in names]
    off = [geo(c, "off") for c in names]
    assert f"at {min(on):.2f}–{max(on):.2f}× the LQG limit J*" in README
    assert f"{min(off):.2f}–{max(off):.2f}×" in README


def test_the_sac_table_in_learned_md_is_made_from_its_result_files(tmp_path):
    """docs/learned.md's SAC rows and docs/data/sac-random-hulls.csv are what ``--table`` makes of the
    five result files; its ``learned`` rows are the files' own evaluation of the shipped policy."""
    import importlib.util
    import json

    spec = importlib.util.spec_from_file_location("sac_example", ROOT / "examples" / "sac_random_hulls.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    files = [str(ROOT / "docs" / "data" / f"sac-random-hulls-seed{i}.json") for i in range(5)]
    doc = (ROOT / "docs" / "learned.md").read_text(encoding="utf-8")
    rows = [line for line in doc.splitlines() if line.startswith("| SAC, seed")]
    assert rows == mod.table_markdown(mod.table_rows(files))
    out = tmp_path / "sac.csv"
    assert mod.table(files, str(out)) == 0
    assert out.read_text() == (ROOT / "docs" / "data" / "sac-random-hulls.csv").read_text()
    d = json.loads(Path(files[0]).read_text())
    lines = doc.splitlines()
    after = lines[lines.index(rows[-1]) + 1 :][:2]  # the table's two rows under the SAC ones
    for label, key in (("`learned` (shipped, format 2)", "learned"), ("`learned`, format 1", "learned_format_1")):
        (line,) = [x for x in after if x.startswith(f"| {label} |")]
        cells = [c.strip().strip("*") for c in line.strip("|").split("|")]
        assert cells[3] == f"{d[key]['score']:.2f}" and cells[4] == f"{d[key]['geomean_settling']:.2f}", line
        assert cells[5] == f"{100 * d[key]['settled']:.0f} %", line
