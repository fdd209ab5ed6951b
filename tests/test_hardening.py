"""A corpus of bad inputs over every command and every input file type (issue: hardening).

Every case must end with exit status 2 and one line on stderr that names the field, the value
and what is allowed, with no traceback and no output claiming success. Valid edge cases (unicode
and space paths, the largest seed) must still work.
"""

from __future__ import annotations

import io
import json
import math
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from adpilot.cli import main
from adpilot.control import make_controller
from adpilot.control.saved import save_controller
from adpilot.plant.actuator import rudder_preset
from adpilot.plant.ship import PAPER_SHIP, ShipModel

GOOD_SHIP = {**PAPER_SHIP.to_dict(), "radius_of_gyration_m": 45.0}  # every field, the optional ones too
BAD_NUMBERS = ["0.0", "-1.0", "nan", "inf", "-inf", "1e300", "5e-324", '"big"', "true", "[1.0, 2.0]", "{ a = 1 }"]
VALID_ANYWAY = {("xg_m", "0.0"), ("xg_m", "-1.0"), ("xg_m", "5e-324")}
RESULT_FILES = ("metrics.json", "controller.toml", "summary.json", "table2.csv", "tune.json")


def _toml_table(name: str, d: dict) -> str:
    def val(v):
        if isinstance(v, str) and not v.startswith(('"', "[", "{")) and v not in ("true", "false"):
            return v
        if isinstance(v, str):
            return v
        return repr(float(v)) if isinstance(v, float) else str(v)

    return f"[{name}]\n" + "".join(f"{k} = {val(v)}\n" for k, v in d.items())


def check_refused(argv: list[str], capsys, out: Path | None = None) -> str:
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == 2, (argv, rc, cap.err)
    err = cap.err
    assert err.count("\n") == 1, err
    assert err.startswith("adpilot: error:"), err
    assert "Traceback" not in err and "internal error" not in err
    assert len(err) < 700, err
    assert "wrote" not in cap.out and "trained" not in cap.out and "reproduced" not in cap.out
    if out is not None:
        for f in RESULT_FILES:
            assert not (out / f).exists(), f
    return err


# --------------------------------------------------------------------------------------------
# input files
# --------------------------------------------------------------------------------------------

SHIP_CASES = [(k, v) for k in GOOD_SHIP for v in BAD_NUMBERS if (k, v) not in VALID_ANYWAY]
COMMANDS_WITH_PARTICULARS = [
    ["ship"],
    ["simulate", "--controller", "pid-fast", "--scenario", "turn-90", "--rudder", "fast"],
    ["bound"],
    ["tune", "--scenario", "turn-90", "--rudder", "fast"],
    ["train", "--controller", "adhdp", "--scenario", "turn-90", "--rudder", "fast"],
]


def _out_for(cmd: list[str], tmp_path: Path) -> list[str]:
    if cmd[0] == "ship":
        return []
    if cmd[0] == "train":
        return ["--out", str(tmp_path / "c.npz")]
    return ["--out", str(tmp_path / "out")]


@pytest.mark.parametrize("i,field,value", [(i, k, v) for i, (k, v) in enumerate(SHIP_CASES)])
def test_bad_particulars_value(i, field, value, tmp_path, capsys):
    d = {**GOOD_SHIP, field: value}
    p = tmp_path / "ship.toml"
    p.write_text(_toml_table("ship", d))
    cmd = COMMANDS_WITH_PARTICULARS[i % len(COMMANDS_WITH_PARTICULARS)]
    err = check_refused([*cmd, "--particulars", str(p), *_out_for(cmd, tmp_path)], capsys, tmp_path / "out")
    assert f"ship.{field}" in err or "particulars" in err


def _deep(n: int) -> str:
    return "[ship]\nlength_m = " + "[" * n + "1" + "]" * n + "\n"


SHIP_FILES = {
    "empty": "",
    "no-table": "length_m = 1.0\n",
    "misspelt-table": _toml_table("shp", GOOD_SHIP),
    "extra-table": _toml_table("ship", GOOD_SHIP) + "[more]\nx = 1\n",
    "unknown-key": _toml_table("ship", {**GOOD_SHIP, "lenght_m": 180.0}),
    "missing-key": _toml_table("ship", {k: v for k, v in GOOD_SHIP.items() if k != "speed_mps"}),
    "not-toml": "[ship\nlength_m = 1",
    "nested-5000": _deep(5000),
    "all-1e300": _toml_table("ship", {k: 1e300 for k in GOOD_SHIP}),
    "displacement-contradicts": _toml_table("ship", {**GOOD_SHIP, "displacement_m3": 5000.0}),
    "speed-1e-300": _toml_table("ship", {**GOOD_SHIP, "speed_mps": 1e-300}),
    "subnormal-length": _toml_table("ship", {**GOOD_SHIP, "length_m": 5e-324}),
    "ship-a-number": "ship = 3\n",
}


@pytest.mark.parametrize("name", sorted(SHIP_FILES))
@pytest.mark.parametrize("cmd", [0, 1, 2])
def test_bad_particulars_file(name, cmd, tmp_path, capsys):
    p = tmp_path / "ship.toml"
    p.write_text(SHIP_FILES[name])
    c = COMMANDS_WITH_PARTICULARS[cmd]
    check_refused([*c, "--particulars", str(p), *_out_for(c, tmp_path)], capsys, tmp_path / "out")


@pytest.mark.parametrize(
    "make",
    ["binary", "not-utf8", "directory", "dev-zero", "too-big", "empty-path", "missing", "space-only"],
)
def test_particulars_unreadable(make, tmp_path, capsys):
    p = tmp_path / "ship.toml"
    if make == "binary":
        p.write_bytes(bytes(range(256)) * 10)
    elif make == "not-utf8":
        p.write_bytes(b"[ship]\nlength_m = 1.0 # \xff\xfe\n")
    elif make == "directory":
        p = tmp_path
    elif make == "dev-zero":
        p = Path("/dev/zero")
    elif make == "too-big":
        p.write_text("# x\n" * 400_000)
    elif make == "empty-path":
        p = ""
    elif make == "missing":
        p = tmp_path / "nope.toml"
    else:
        p = "   "
    check_refused(["ship", "--particulars", str(p)], capsys)


SCENARIO_OK = {"name": '"s"', "duration_s": "100.0"}


def _scenario(top: dict, setpoints: list[dict] | None, table: str = "scenario") -> str:
    text = f"[{table}]\n" + "".join(f"{k} = {v}\n" for k, v in top.items())
    for sp in setpoints or []:
        text += f"[[{table}.setpoint]]\n" + "".join(f"{k} = {v}\n" for k, v in sp.items())
    return text


SP0 = {"t_s": "0.0", "heading_deg": "90.0"}
SCENARIO_FILES = {
    "duration-0": _scenario({**SCENARIO_OK, "duration_s": "0.0"}, [SP0]),
    "duration-neg": _scenario({**SCENARIO_OK, "duration_s": "-1.0"}, [SP0]),
    "duration-nan": _scenario({**SCENARIO_OK, "duration_s": "nan"}, [SP0]),
    "duration-inf": _scenario({**SCENARIO_OK, "duration_s": "inf"}, [SP0]),
    "duration-1e7": _scenario({**SCENARIO_OK, "duration_s": "1e7"}, [SP0]),
    "duration-str": _scenario({**SCENARIO_OK, "duration_s": '"long"'}, [SP0]),
    "duration-missing": _scenario({"name": '"s"'}, [SP0]),
    "no-setpoints": _scenario(SCENARIO_OK, None),
    "setpoint-not-at-0": _scenario(SCENARIO_OK, [{"t_s": "5.0", "heading_deg": "90.0"}]),
    "decreasing": _scenario(
        SCENARIO_OK, [SP0, {"t_s": "50.0", "heading_deg": "0.0"}, {"t_s": "40.0", "heading_deg": "1.0"}]
    ),
    "duplicate-time": _scenario(SCENARIO_OK, [SP0, {"t_s": "0.0", "heading_deg": "0.0"}]),
    "closer-than-dt": _scenario(SCENARIO_OK, [SP0, {"t_s": "0.001", "heading_deg": "0.0"}]),
    "after-end": _scenario(SCENARIO_OK, [SP0, {"t_s": "100.0", "heading_deg": "0.0"}]),
    "heading-nan": _scenario(SCENARIO_OK, [{"t_s": "0.0", "heading_deg": "nan"}]),
    "heading-huge": _scenario(SCENARIO_OK, [{"t_s": "0.0", "heading_deg": "1e300"}]),
    "heading-400": _scenario(SCENARIO_OK, [{"t_s": "0.0", "heading_deg": "400.0"}]),
    "heading-str": _scenario(SCENARIO_OK, [{"t_s": "0.0", "heading_deg": '"east"'}]),
    "heading-missing": _scenario(SCENARIO_OK, [{"t_s": "0.0"}]),
    "t-str": _scenario(SCENARIO_OK, [{"t_s": '"now"', "heading_deg": "90.0"}]),
    "setpoint-extra-key": _scenario(SCENARIO_OK, [{**SP0, "speed": "1.0"}]),
    "name-empty": _scenario({**SCENARIO_OK, "name": '""'}, [SP0]),
    "name-number": _scenario({**SCENARIO_OK, "name": "3"}, [SP0]),
    "initial-nan": _scenario({**SCENARIO_OK, "initial_heading_deg": "nan"}, [SP0]),
    "initial-1e9": _scenario({**SCENARIO_OK, "initial_heading_deg": "1e9"}, [SP0]),
    "unknown-key": _scenario({**SCENARIO_OK, "durration_s": "1.0"}, [SP0]),
    "misspelt-table": _scenario(SCENARIO_OK, [SP0], table="scenaro"),
    "setpoint-a-number": "[scenario]\nduration_s = 10.0\nsetpoint = 3\n",
    "not-toml": "[scenario\n",
}
COMMANDS_WITH_SCENARIO = [
    ["simulate", "--controller", "pid-fast", "--rudder", "fast"],
    ["tune", "--rudder", "fast"],
    ["train", "--controller", "adhdp", "--rudder", "fast"],
]


@pytest.mark.parametrize("name", sorted(SCENARIO_FILES))
@pytest.mark.parametrize("cmd", range(len(COMMANDS_WITH_SCENARIO)))
def test_bad_scenario_file(name, cmd, tmp_path, capsys):
    p = tmp_path / "sc.toml"
    p.write_text(SCENARIO_FILES[name])
    c = COMMANDS_WITH_SCENARIO[cmd]
    check_refused([*c, "--scenario", str(p), *_out_for(c, tmp_path)], capsys, tmp_path / "out")


PRESETS = {
    "type-missing": "[controller]\nkp = 1.0\n",
    "type-unknown": '[controller]\ntype = "pidd"\n',
    "type-number": "[controller]\ntype = 3\n",
    "misspelt-table": '[controler]\ntype = "pid"\n',
    "extra-table": '[controller]\ntype = "pid"\n[extra]\na = 1\n',
    "kp-neg": '[controller]\ntype = "pid"\nkp = -1.0\n',
    "kp-str": '[controller]\ntype = "pid"\nkp = "a"\n',
    "kp-nan": '[controller]\ntype = "pid"\nkp = nan\n',
    "kp-bool": '[controller]\ntype = "pid"\nkp = true\n',
    "derivative-on": '[controller]\ntype = "pid"\nderivative_on = "x"\n',
    "filter-0": '[controller]\ntype = "pid"\nfilter_coefficient = 0.0\n',
    "filter-inf-on-error": '[controller]\ntype = "pid"\nderivative_on = "error"\nfilter_coefficient = inf\n',
    "anti-windup-number": '[controller]\ntype = "pid"\nanti_windup = 1\n',
    "pid-unknown-key": '[controller]\ntype = "pid"\nkpp = 1.0\n',
    "pid-name-number": '[controller]\ntype = "pid"\nname = 5\n',
    "period-0": '[controller]\ntype = "pid"\ncontrol_period_s = 0.0\n',
    "period-neg": '[controller]\ntype = "pid"\ncontrol_period_s = -1.0\n',
    "period-nan": '[controller]\ntype = "pid"\ncontrol_period_s = nan\n',
    "period-1e9": '[controller]\ntype = "pid"\ncontrol_period_s = 1e9\n',
    "period-str": '[controller]\ntype = "pid"\ncontrol_period_s = "fast"\n',
    "period-not-multiple": '[controller]\ntype = "pid"\ncontrol_period_s = 0.015\n',
    "wss-0": '[controller]\ntype = "adhdp"\nwarm_start_samples = 0\n',
    "wss-neg": '[controller]\ntype = "adhdp"\nwarm_start_samples = -1\n',
    "wss-float": '[controller]\ntype = "adhdp"\nwarm_start_samples = 1.5\n',
    "wss-str": '[controller]\ntype = "adhdp"\nwarm_start_samples = "many"\n',
    "wss-huge": '[controller]\ntype = "adhdp"\nwarm_start_samples = 10000000000\n',
    "input-scale-1": '[controller]\ntype = "adhdp"\ninput_scale = [1.0]\n',
    "input-scale-3": '[controller]\ntype = "adhdp"\ninput_scale = [1.0, 2.0, 3.0]\n',
    "input-scale-str": '[controller]\ntype = "adhdp"\ninput_scale = "x"\n',
    "input-scale-neg": '[controller]\ntype = "adhdp"\ninput_scale = [1.0, -2.0]\n',
    "warm-start": '[controller]\ntype = "adhdp"\nwarm_start = "hot"\n',
    "agent-number": '[controller]\ntype = "adhdp"\nagent = 5\n',
    "hidden-0": '[controller]\ntype = "adhdp"\n[controller.agent]\ncritic_hidden = [0]\n',
    "hidden-huge": '[controller]\ntype = "adhdp"\n[controller.agent]\ncritic_hidden = [1000000]\n',
    "hidden-number": '[controller]\ntype = "adhdp"\n[controller.agent]\nactor_hidden = 6\n',
    "hidden-deep": '[controller]\ntype = "adhdp"\n[controller.agent]\nactor_hidden = [2, 2, 2, 2, 2, 2]\n',
    "alpha-2": '[controller]\ntype = "adhdp"\n[controller.agent]\nalpha = 2.0\n',
    "lr-number": '[controller]\ntype = "adhdp"\n[controller.agent]\ncritic_lr = 5\n',
    "lr-neg": '[controller]\ntype = "adhdp"\n[controller.agent.critic_lr]\ninitial = -1.0\n',
    "lr-unknown": '[controller]\ntype = "adhdp"\n[controller.agent.critic_lr]\nstart = 1.0\n',
    "critic-update": '[controller]\ntype = "adhdp"\n[controller.agent]\ncritic_update = "backward"\n',
    "bias-str": '[controller]\ntype = "adhdp"\n[controller.agent]\ncritic_bias = "yes"\n',
    "agent-unknown": '[controller]\ntype = "adhdp"\n[controller.agent]\ngamma = 0.9\n',
    "actor-number": '[controller]\ntype = "parallel"\nactor = 5\n',
    "adaptive-str": '[controller]\ntype = "parallel"\nadaptive = "x"\n',
    "adaptive-type": '[controller]\ntype = "parallel"\n[controller.adaptive]\ntype = "pid"\n',
    "selection": '[controller]\ntype = "parallel"\nselection = "best"\n',
    "selection-number": '[controller]\ntype = "parallel"\nselection = 5\n',
    "parallel-unknown": '[controller]\ntype = "parallel"\nmode = 1\n',
    "rbf-k-1": '[controller]\ntype = "rbf"\nk = [1.0]\n',
    "rbf-k-neg": '[controller]\ntype = "rbf"\nk = [-1.0, 1.0]\n',
    "rbf-k-str": '[controller]\ntype = "rbf"\nk = ["a", "b"]\n',
    "rbf-g-0": '[controller]\ntype = "rbf"\ng = 0.0\n',
    "rbf-g-wrong-sign": '[controller]\ntype = "rbf"\ng = 0.004\n',
    "rbf-g-str": '[controller]\ntype = "rbf"\ng = "x"\n',
    "rbf-centres-huge": '[controller]\ntype = "rbf"\nn_centres = 1000\n',
    "rbf-centres-float": '[controller]\ntype = "rbf"\nn_centres = 2.5\n',
    "rbf-phi-nan": '[controller]\ntype = "rbf"\nphi = nan\n',
}


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_bad_controller_preset(name, tmp_path, capsys):
    p = tmp_path / "preset.toml"
    p.write_text(PRESETS[name])
    argv = ["simulate", "--controller", str(p), "--scenario", "turn-90", "--rudder", "unlimited"]
    check_refused([*argv, "--out", str(tmp_path / "out")], capsys, tmp_path / "out")


@pytest.mark.parametrize("name", ["kp-neg", "type-unknown", "misspelt-table", "period-nan"])
def test_bad_preset_in_tune_and_reproduce(name, tmp_path, capsys):
    p = tmp_path / "preset.toml"
    p.write_text(PRESETS[name])
    check_refused(
        ["tune", "--scenario", "turn-90", "--rudder", "fast", "--start", str(p), "--out", str(tmp_path / "o")], capsys
    )
    check_refused(["reproduce", "--controller", str(p), "--out", str(tmp_path / "r")], capsys)


# --------------------------------------------------------------------------------------------
# saved controllers: damaged and tampered files
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def saved_bytes(tmp_path_factory) -> bytes:
    d = tmp_path_factory.mktemp("saved")
    ship = ShipModel()
    rud = rudder_preset("unlimited")
    c = make_controller("parallel", ship=ship, rudder=rud)
    c.reset(np.random.default_rng(0))
    save_controller(c, d / "c.npz", ship=ship, rudder=rud)
    return (d / "c.npz").read_bytes()


def _members(raw: bytes) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(raw)) as z:
        return {n: z.read(n) for n in z.namelist()}


def _rezip(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for n, b in members.items():
            z.writestr(n, b)
    return buf.getvalue()


def _npy(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=False)
    return buf.getvalue()


def _meta_edit(raw: bytes, edit) -> bytes:
    m = _members(raw)
    meta = json.loads(str(np.load(io.BytesIO(m["__meta__.npy"]))))
    edit(meta)
    m["__meta__.npy"] = _npy(np.array(json.dumps(meta)))
    return _rezip(m)


def _array_edit(raw: bytes, name: str, value) -> bytes:
    m = _members(raw)
    if value is None:
        del m[name]
    else:
        m[name] = _npy(value)
    return _rezip(m)


def _damaged(raw: bytes) -> dict[str, bytes]:
    cases: dict[str, bytes] = {}
    for n in (0, 1, 10, 100, len(raw) // 2, len(raw) - 22, len(raw) - 1):
        cases[f"truncated-{n}"] = raw[:n]
    with zipfile.ZipFile(io.BytesIO(raw)) as z:
        info = z.getinfo("__meta__.npy")
    n_name = int.from_bytes(raw[info.header_offset + 26 : info.header_offset + 28], "little")
    n_extra = int.from_bytes(raw[info.header_offset + 28 : info.header_offset + 30], "little")
    start = info.header_offset + 30 + n_name + n_extra  # the metadata member's bytes
    for k, off in enumerate(np.linspace(start + 10, start + info.compress_size - 1, 12).astype(int)):
        b = bytearray(raw)
        b[off] ^= 0x5A
        cases[f"flipped-meta-{k}"] = bytes(b)
    cases["text"] = b"this is not a controller\n"
    cases["zip-without-meta"] = _rezip({"x.npy": _npy(np.zeros(3))})
    cases["meta-not-json"] = _rezip({**_members(raw), "__meta__.npy": _npy(np.array("{not json"))})
    cases["meta-a-list"] = _rezip({**_members(raw), "__meta__.npy": _npy(np.array("[1, 2]"))})

    def setter(key, value):
        return lambda m: m.__setitem__(key, value)

    for key, value in [
        ("format", "something-else"),
        ("format_version", 1),
        ("format_version", "2"),
        ("arrays", [1, 2]),
        ("config", "parallel"),
        ("history", {"a": 1}),
        ("ship", 5),
        ("rudder", "fast"),
        ("sha256", 12),
    ]:
        cases[f"meta-{key}-{value!r}"] = _meta_edit(raw, setter(key, value))
    cases["meta-deleted-sha"] = _meta_edit(raw, lambda m: m.pop("sha256"))
    cases["meta-extra-field"] = _meta_edit(raw, setter("comment", "hello"))
    # tampering that would change behaviour
    cases["tampered-rudder"] = _meta_edit(raw, lambda m: m["rudder"].__setitem__("max_angle_rad", 0.1))
    cases["tampered-ship"] = _meta_edit(raw, lambda m: m["ship"].__setitem__("speed_mps", 4.5))
    cases["tampered-config"] = _meta_edit(raw, lambda m: m["config"].__setitem__("selection", "larger"))
    cases["tampered-history"] = _meta_edit(raw, setter("history", [{"episode": 0}]))
    name = next(n for n in _members(raw) if n.startswith("actor.agent.actor.W0"))
    w = np.load(io.BytesIO(_members(raw)[name]))
    cases["complex-weights"] = _array_edit(raw, name, w.astype(complex))
    cases["int-weights"] = _array_edit(raw, name, w.astype(np.int64))
    cases["nan-weights"] = _array_edit(raw, name, np.full_like(w, np.nan))
    cases["scaled-weights"] = _array_edit(raw, name, w * 2.0)
    cases["wrong-shape"] = _array_edit(raw, name, np.zeros((w.shape[0] + 1, w.shape[1])))
    cases["missing-array"] = _array_edit(raw, name, None)
    cases["extra-array"] = _rezip({**_members(raw), "extra.npy": _npy(np.zeros(2))})
    cases["object-array"] = _array_edit(raw, name, np.array(["a", "b"]))
    return cases


DAMAGED_NAMES = [
    *(f"truncated-{k}" for k in range(7)),
    *(f"flipped-meta-{k}" for k in range(12)),
]


def test_damaged_and_tampered_controllers_are_refused(saved_bytes, tmp_path, capsys):
    cases = _damaged(saved_bytes)
    assert len(cases) >= 45
    commands = [
        lambda f: ["simulate", "--controller", str(f), "--scenario", "turn-90", "--rudder", "unlimited"],
        lambda f: ["reproduce", "--controller", str(f)],
        lambda f: ["train", "--controller", "parallel", "--scenario", "turn-90", "--rudder", "unlimited", "--resume"],
    ]
    n = 0
    for i, (name, data) in enumerate(sorted(cases.items())):
        f = tmp_path / f"{i}.npz"
        f.write_bytes(data)
        cmd = commands[i % 3](f)
        if cmd[0] == "train":
            argv = [*cmd, "--out", str(f)]
        else:
            argv = [*cmd, "--out", str(tmp_path / f"out{i}")]
        err = check_refused(argv, capsys, tmp_path / f"out{i}")
        assert "controller" in err, (name, err)
        if name.startswith("tampered"):
            assert "checksum" in err, (name, err)
        n += 1
        # a refused --resume never overwrites the file
        assert f.read_bytes() == data
    assert n == len(cases)


def test_saved_controller_for_another_rudder_or_ship(saved_bytes, tmp_path, capsys):
    f = tmp_path / "c.npz"
    f.write_bytes(saved_bytes)
    err = check_refused(
        ["simulate", "--controller", str(f), "--scenario", "turn-90", "--rudder", "fast", "--out", str(tmp_path / "o")],
        capsys,
    )
    assert "--rudder" in err and "'fast'" in err and "'unlimited'" in err
    ship = tmp_path / "s.toml"
    ship.write_text(_toml_table("ship", {**GOOD_SHIP, "speed_mps": 4.5}))
    err = check_refused(
        [
            "simulate",
            "--controller",
            str(f),
            "--scenario",
            "turn-90",
            "--rudder",
            "unlimited",
            "--particulars",
            str(ship),
            "--out",
            str(tmp_path / "o"),
        ],
        capsys,
    )
    assert "speed_mps = 4.5" in err and "speed_mps = 9;" in err
    err = check_refused(
        [
            "train",
            "--controller",
            "adhdp",
            "--scenario",
            "turn-90",
            "--rudder",
            "unlimited",
            "--resume",
            "--out",
            str(f),
        ],
        capsys,
    )
    assert "--controller" in err
    err = check_refused(
        ["train", "--controller", "parallel", "--scenario", "turn-90", "--rudder", "fast", "--resume", "--out", str(f)],
        capsys,
    )
    assert "--rudder" in err


# --------------------------------------------------------------------------------------------
# command-line flags
# --------------------------------------------------------------------------------------------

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
    ship.write_text(_toml_table("ship", GOOD_SHIP))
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


# --------------------------------------------------------------------------------------------
# hulls far from the fleet, ship time scales, too-coarse steps (issue 16)
# --------------------------------------------------------------------------------------------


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
    p.write_text(_toml_table("ship", d))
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
    bad.write_text(_toml_table("ship", d))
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
