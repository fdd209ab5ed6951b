"""Bad command-line flags over every command; valid edge cases still work; a real process prints no traceback.

Every case ends with exit status 2 and one line on stderr naming the field, the value and what is
allowed, with no traceback and no output claiming success (:func:`tests.hardening.common.check_refused`).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from adpilot.cli import main
from tests.hardening.common import GOOD_SHIP, check_refused, toml_table
from tests.hardening.test_input_files import PRESETS, SCENARIO_FILES, SHIP_CASES, SHIP_FILES

SIM = ["simulate", "--controller", "pid-fast", "--scenario", "turn-90-long", "--rudder", "fast"]
TUNE = ["tune", "--scenario", "turn-90-long", "--rudder", "fast"]
TRAIN = ["train", "--controller", "adhdp", "--scenario", "turn-90", "--rudder", "unlimited"]
BOUND = ["bound"]
FLAG_CASES: list[tuple[list[str], str]] = [
    (["ship", "--particulars", ""], "--particulars"),
    (["ship", "--json", "--particulars"], "--particulars"),
    (["ship", "--bogus"], "unrecognized"),
    ([], "required"),
    (["shipp"], "invalid choice"),
    ([*SIM, "--out", ""], "--out"),
    ([*SIM], "--out"),
    ([*SIM[:-2], "--rudder", "slow", "--out", "o"], "--rudder"),
    ([*SIM, "--seed", "-1", "--out", "o"], "--seed"),
    ([*SIM, "--seed", "1.5", "--out", "o"], "--seed"),
    ([*SIM, "--seed", str(2**64), "--out", "o"], "--seed"),
    ([*SIM, "--seed", "abc", "--out", "o"], "--seed"),
    ([*SIM, "--controller", "", "--out", "o"], "--controller"),
    ([*SIM, "--controller", "pid-fats", "--out", "o"], "controller"),
    ([*SIM, "--scenario", "", "--out", "o"], "--scenario"),
    ([*SIM, "--scenario", "turn-91", "--out", "o"], "scenario"),
    ([*SIM, "--disturbance", "storm", "--out", "o"], "disturbance"),
    ([*SIM, "--settling-band", "0", "--out", "o"], "--settling-band"),
    ([*SIM, "--settling-band", "1.5", "--out", "o"], "--settling-band"),
    ([*SIM, "--settling-band", "nan", "--out", "o"], "--settling-band"),
    ([*SIM, "--settling-band", "-0.02", "--out", "o"], "--settling-band"),
]
for flag in ("--dt", "--control-period"):
    for v in ("0", "-0.01", "nan", "inf", "-inf", "1e-9", "1000", "1e300", "abc", "0.013"):
        FLAG_CASES.append(([*SIM, flag, v, "--out", "o"], "dt" if (flag, v) == ("--dt", "0.013") else flag))
for flag in ("--max-angle-deg", "--max-rate-degps", "--servo-tau-s"):
    for v in ("0", "-5", "nan", "1e300", "-inf", "x"):
        if flag == "--servo-tau-s" and v == "0":
            continue
        FLAG_CASES.append(([*SIM, flag, v, "--out", "o"], flag))
for flag, vals in {
    "--from-deg": ("nan", "inf", "-inf", "1e300", "-1e300", "400", "x"),
    "--to-deg": ("nan", "inf", "-inf", "1e300", "0", "-400", "x"),
    "--band": ("0", "1", "-0.1", "nan", "inf"),
    "--grid-s": ("0", "-1", "nan", "100", "1e-9"),
    "--tail-s": ("0", "-1", "nan", "inf", "1e9"),
    "--max-angle-deg": ("0", "-35", "nan", "1e300", "inf"),
    "--max-rate-degps": ("0", "-7", "nan", "1e300"),
}.items():
    for v in vals:
        FLAG_CASES.append(([*BOUND, flag, v, "--out", "o"], flag if flag != "--max-angle-deg" or v != "inf" else "--"))
FLAG_CASES += [
    ([*BOUND, "--rudder", "unlimited", "--out", "o"], "--rudder"),
    ([*BOUND, "--out", ""], "--out"),
]
for flag, vals in {
    "--kp-bounds": ("-1,5", "5,1", "0,1", "1", "1,2,3", "a,b", "nan,1", "1,inf"),
    "--ki-bounds": ("-1,1", "1,0", "0,inf", "x"),
    "--kd-bounds": ("0,1", "-1,5", "10,1", "1,nan"),
    "--w-iae": ("nan", "inf", "-1", "x"),
    "--w-effort": ("nan", "inf", "-1"),
    "--max-overshoot-pct": ("-1", "nan"),
    "--max-rudder-travel-deg": ("0", "-1", "nan"),
    "--control-period": ("0", "-1", "nan", "0.013", "1e9"),
    "--dt": ("0", "-1", "nan", "1e-9", "1000"),
    "--filter-coefficient": ("0", "-1", "nan"),
    "--seeds": ("0", "-1", "1000000"),
    "--maxiter": ("0", "1e3", "100000000"),
    "--popsize": ("0", "-3"),
    "--objective": ("fastest",),
    "--derivative-on": ("both",),
    "--anti-windup": ("clamp",),
    "--start": ("rbf", "nope", ""),
    "--fit-targets": ("", "missing.toml"),
    "--name": ("",),
}.items():
    for v in vals:
        FLAG_CASES.append(([*TUNE, flag, v, "--out", "o"], flag if flag not in ("--start", "--fit-targets") else ""))
FLAG_CASES += [
    ([*TUNE, "--filter-coefficient", "inf", "--derivative-on", "error", "--out", "o"], "--filter-coefficient"),
    ([*TUNE, "--objective", "iae", "--fit-targets", "paper-pid", "--out", "o"], "--objective"),
    ([*TRAIN, "--out", "c.txt"], "--out"),
    ([*TRAIN, "--out", ""], "--out"),
    ([*TRAIN, "--episodes", "0", "--out", "c.npz"], "--episodes"),
    ([*TRAIN, "--episodes", "-5", "--out", "c.npz"], "--episodes"),
    ([*TRAIN, "--episodes", "1e9", "--out", "c.npz"], "--episodes"),
    ([*TRAIN[:2], "pid-fast", *TRAIN[3:], "--out", "c.npz"], "learning controller"),
    ([*TRAIN, "--disturbance", "x", "--out", "c.npz"], "disturbance"),
    (["reproduce", "--out", ""], "--out"),
    (["reproduce", "--out", "r", "--seeds", "0"], "--seeds"),
    (["reproduce", "--out", "r", "--seeds", "-3"], "--seeds"),
    (["reproduce", "--out", "r", "--seeds", "100000"], "--seeds"),
    (["reproduce", "--out", "r", "--jobs", "0"], "--jobs"),
    (["reproduce", "--out", "r", "--jobs", "100000"], "--jobs"),
    (["reproduce", "--out", "r", "--controller", "missing.npz"], "controller"),
    (["reproduce", "--out", "r", "--controller", ""], "--controller"),
    (["reproduce", "--out", "r", "--controller", "pid-fats"], "controller"),
]


@pytest.mark.parametrize("k", range(len(FLAG_CASES)))
def test_bad_flag(k, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv, fragment = FLAG_CASES[k]
    err = check_refused(argv, capsys, tmp_path / "o")
    assert fragment in err, (argv, err)


def test_corpus_size():
    n_files = len(SHIP_CASES) + 3 * len(SHIP_FILES) + 8 + 3 * len(SCENARIO_FILES) + len(PRESETS) + 8 + 45
    assert n_files + len(FLAG_CASES) >= 300


def test_messages_name_the_flag_the_user_typed(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    err = check_refused([*TUNE, "--kd-bounds", "10,1", "--out", "o"], capsys)
    assert "--kd-bounds = [10.0, 1.0]" in err and "kd_bounds" not in err
    err = check_refused([*SIM, "--settling-band", "2", "--out", "o"], capsys)
    assert "--settling-band = 2.0" in err
    err = check_refused([*BOUND, "--to-deg", "-inf", "--out", "o"], capsys)
    assert err.startswith("adpilot: error: --to-deg = -inf")
    err = check_refused([*TUNE, "--dt", "0.013", "--control-period", "0.05", "--out", "o"], capsys)
    assert "--control-period = 0.05" in err and "multiple of dt" in err


def test_huge_values_are_cut(tmp_path, capsys):
    p = tmp_path / "preset.toml"
    p.write_text('[controller]\ntype = "pid"\nkp = "' + "x" * 100_000 + '"\n')
    err = check_refused(
        ["simulate", "--controller", str(p), "--scenario", "turn-90", "--rudder", "fast", "--out", str(tmp_path / "o")],
        capsys,
    )
    assert " ... " in err and len(err) < 400


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    flag=st.sampled_from(["--dt", "--control-period", "--settling-band", "--max-angle-deg", "--servo-tau-s"]),
    value=st.one_of(
        st.floats(allow_nan=True, allow_infinity=True).filter(lambda x: not (1e-4 <= abs(x) <= 1.0)),
        st.text(alphabet="abcxyz-_,./ ", min_size=1, max_size=12),
    ),
)
def test_random_bad_values_never_traceback(flag, value, capsys, tmp_path_factory):
    out = tmp_path_factory.mktemp("h")
    v = repr(value) if isinstance(value, float) else value
    if isinstance(value, float) and flag in ("--max-angle-deg", "--servo-tau-s") and 0 < value <= 90:
        return
    if isinstance(value, float) and flag == "--max-angle-deg" and value == math.inf:
        return
    if isinstance(value, float) and flag == "--servo-tau-s" and 0 <= value <= 100:
        return
    if isinstance(value, float) and flag == "--settling-band" and 0 < value < 1:
        return
    if isinstance(value, float) and flag == "--control-period" and 1e-3 <= value <= 60:
        return  # inside the allowed range (a valid period if it is a multiple of dt): not a bad value
    rc = main([*SIM, flag, v, "--out", str(out / "o")])
    cap = capsys.readouterr()
    assert rc == 2, (flag, v, cap.err)
    assert cap.err.count("\n") == 1 and "Traceback" not in cap.err


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(min_size=0, max_size=400))
def test_random_bytes_as_any_input_file(data, capsys, tmp_path_factory):
    d = tmp_path_factory.mktemp("b")
    f = d / "x.toml"
    f.write_bytes(data)
    g = d / "x.npz"
    g.write_bytes(data)
    for argv in (
        ["ship", "--particulars", str(f)],
        [*SIM[:4], str(f), *SIM[5:], "--out", str(d / "o")],
        ["simulate", "--controller", str(f), "--scenario", "turn-90", "--rudder", "fast", "--out", str(d / "o")],
        ["simulate", "--controller", str(g), "--scenario", "turn-90", "--rudder", "fast", "--out", str(d / "o")],
    ):
        rc = main(argv)
        cap = capsys.readouterr()
        assert rc == 2 and cap.err.count("\n") == 1 and "Traceback" not in cap.err, (argv, cap.err)


# --------------------------------------------------------------------------------------------
# valid edge cases still work; a real process prints no traceback
# --------------------------------------------------------------------------------------------


def test_unicode_and_space_paths_and_big_seed(tmp_path, capsys):
    d = tmp_path / "résultats avec espaces ✓"
    ship = d / "navire é.toml"
    d.mkdir()
    ship.write_text(toml_table("ship", GOOD_SHIP))
    argv = [*SIM[:4], "turn-90", "--rudder", "fast", "--particulars", str(ship), "--seed", str(2**63 - 1)]
    assert main([*argv, "--out", str(d / "run 1")]) == 0
    m = json.loads((d / "run 1" / "metrics.json").read_text())
    assert m["seed"] == 2**63 - 1
    assert (d / "run 1" / "config.toml").exists()
    capsys.readouterr()


def test_real_process_exit_2_without_traceback(tmp_path):
    p = tmp_path / "ship.toml"
    p.write_text(SHIP_FILES["nested-5000"])
    for argv in (
        ["ship", "--particulars", str(p)],
        ["bound", "--to-deg", "-inf", "--out", str(tmp_path / "o")],
        ["tune", "--scenario", "turn-90", "--rudder", "fast", "--control-period", "0", "--out", str(tmp_path / "o")],
    ):
        r = subprocess.run([sys.executable, "-m", "adpilot.cli", *argv], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2, r.stderr
        assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
        assert r.stdout == ""
