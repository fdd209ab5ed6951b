"""Bad input files (particulars, scenarios, controller presets) over every command that reads them.

Every case ends with exit status 2 and one line on stderr naming the field, the value and what is
allowed, with no traceback and no output claiming success (:func:`tests.hardening.common.check_refused`).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.hardening.common import BAD_NUMBERS, GOOD_SHIP, VALID_ANYWAY, check_refused, toml_table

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
    p.write_text(toml_table("ship", d))
    cmd = COMMANDS_WITH_PARTICULARS[i % len(COMMANDS_WITH_PARTICULARS)]
    err = check_refused([*cmd, "--particulars", str(p), *_out_for(cmd, tmp_path)], capsys, tmp_path / "out")
    assert f"ship.{field}" in err or "particulars" in err


def _deep(n: int) -> str:
    return "[ship]\nlength_m = " + "[" * n + "1" + "]" * n + "\n"


SHIP_FILES = {
    "empty": "",
    "no-table": "length_m = 1.0\n",
    "misspelt-table": toml_table("shp", GOOD_SHIP),
    "extra-table": toml_table("ship", GOOD_SHIP) + "[more]\nx = 1\n",
    "unknown-key": toml_table("ship", {**GOOD_SHIP, "lenght_m": 180.0}),
    "missing-key": toml_table("ship", {k: v for k, v in GOOD_SHIP.items() if k != "speed_mps"}),
    "not-toml": "[ship\nlength_m = 1",
    "nested-5000": _deep(5000),
    "all-1e300": toml_table("ship", {k: 1e300 for k in GOOD_SHIP}),
    "displacement-contradicts": toml_table("ship", {**GOOD_SHIP, "displacement_m3": 5000.0}),
    "speed-1e-300": toml_table("ship", {**GOOD_SHIP, "speed_mps": 1e-300}),
    "subnormal-length": toml_table("ship", {**GOOD_SHIP, "length_m": 5e-324}),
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
