"""RunSpec: validation, round trips, the controller built from the spec's own rudder and ship, config reloads."""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from adpilot.cli import main
from adpilot.control.registry import CONTROLLER_PRESETS
from adpilot.errors import ConfigError
from adpilot.io import dumps_toml, load_toml
from adpilot.sim import RunSpec, run
from adpilot.sim.scenarios import SCENARIOS


@pytest.mark.parametrize("preset", sorted(CONTROLLER_PRESETS))
@pytest.mark.parametrize("rudder", ["unlimited", "fast", "solas"])
def test_to_dict_from_dict_round_trips_through_toml(preset, rudder, tmp_path):
    if preset == "adhdp-rl" and rudder == "unlimited":  # its rudder-rate action needs a rate limit
        with pytest.raises(ConfigError, match="rate limits"):
            RunSpec.create(preset, scenario="narrow-river-long", rudder=rudder)
        return
    sea = {"disturbance": "ss3"} if preset == "lqg" else {}  # designed for a sea state
    spec = RunSpec.create(preset, scenario="narrow-river-long", rudder=rudder, seed=2**63 - 1, **sea)
    f = tmp_path / "c.toml"
    f.write_text(dumps_toml(spec.to_dict()))
    back = RunSpec.from_dict(load_toml(f, "config"))
    assert back == spec and back.key() == spec.key()
    # the context comes from the spec's rudder and ship, not from a second path
    ctrl = back.build_controller()
    assert ctrl.context.max_rudder_rad == spec.rudder.max_angle_rad
    assert ctrl.context.rudder_sign == spec.plant().rudder_sign


def test_overrides_and_their_errors():
    s = RunSpec.create("parallel", **{"ship.speed_mps": 4.5, "controller.adaptive.phi": 2e-5, "seed": 3})
    assert s.ship.speed_mps == 4.5 and s.controller["adaptive"]["phi"] == 2e-5 and s.seed == 3
    assert s.replace(seed=4).seed == 4 and s.with_seed(5).key() != s.key()
    bad = {
        "ship.speed_mps": (-1.0, "speed_mps"),
        "shp.speed_mps": (9.0, "shp.speed_mps"),
        "controller.adaptive.phy": (1.0, "phy"),
        "controller.kp": ("x", "controller"),
        "simulation.dt_s": (0.0, "simulation.dt_s"),
        "simulation.integrator": ("euler", "simulation.integrator"),
        "rudder.max_angle_deg": (-5.0, "max_angle_deg"),
        "seed": (-1, "seed"),
        "controller.name.x": (1, "controller.name.x"),
    }
    for key, (value, needle) in bad.items():
        with pytest.raises(ConfigError) as ei:
            RunSpec.create("parallel", **{key: value})
        msg = str(ei.value)
        assert needle in msg and "\n" not in msg, (key, msg)


def test_unknown_top_level_keys_and_missing_controller():
    with pytest.raises(ConfigError, match="unknown key of a run"):
        RunSpec.from_dict({"controller": "pid-fast", "rudderr": "fast"})
    with pytest.raises(ConfigError, match="controller"):
        RunSpec.from_dict({"scenario": "turn-90"})


@pytest.mark.slow
def test_simulate_config_reruns_a_run_bit_identically(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert (
        main(
            [
                "simulate",
                "--controller",
                "parallel",
                "--scenario",
                "narrow-river",
                "--rudder",
                "fast",
                "--seed",
                "9",
                "--max-rate-degps",
                "4.5",
                "--dt",
                "0.05",
                "--out",
                str(a),
            ]
        )
        == 0
    )
    assert main(["simulate", "--config", str(a / "config.toml"), "--out", str(b)]) == 0
    assert (a / "trace.csv").read_bytes() == (b / "trace.csv").read_bytes()
    assert (a / "metrics.json").read_text() == (b / "metrics.json").read_text()
    # --seed overrides the file's; other run flags cannot be combined with it
    assert main(["simulate", "--config", str(a / "config.toml"), "--seed", "10", "--out", str(tmp_path / "c")]) == 0
    assert (tmp_path / "c" / "trace.csv").read_bytes() != (a / "trace.csv").read_bytes()
    capsys.readouterr()
    assert main(["simulate", "--config", str(a / "config.toml"), "--rudder", "fast", "--out", str(tmp_path / "d")]) == 2
    assert "cannot be combined with --config" in capsys.readouterr().err


@pytest.mark.slow
def test_a_saved_controllers_config_reloads_and_reproduces(tmp_path):
    from adpilot.control.saved import save_controller

    spec = RunSpec.create("adhdp", scenario="turn-90", rudder="fast")
    c = spec.build_controller()
    c.reset(np.random.default_rng(1))
    f = tmp_path / "c.npz"
    save_controller(c, f, ship=spec.plant(), rudder=spec.rudder)
    a, b = tmp_path / "a", tmp_path / "b"
    argv = ["simulate", "--controller", str(f), "--scenario", "turn-90", "--rudder", "fast", "--out", str(a)]
    assert main(argv) == 0
    text = (a / "config.toml").read_text()
    assert "saved = " in text and "sha256" in text
    assert main(["simulate", "--config", str(a / "config.toml"), "--out", str(b)]) == 0
    assert (a / "trace.csv").read_bytes() == (b / "trace.csv").read_bytes()
    f.write_bytes(f.read_bytes()[:-10] + b"0123456789")  # the file changed since the run was specified
    assert main(["simulate", "--config", str(a / "config.toml"), "--out", str(tmp_path / "c")]) == 2


@pytest.mark.slow
def test_without_numba_the_reference_engine_runs_with_a_one_line_notice(tmp_path):
    out = tmp_path / "o"
    p = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from adpilot.cli import main; sys.exit(main())",
            "simulate",
            "--controller",
            "pid-fast",
            "--scenario",
            "turn-90",
            "--rudder",
            "fast",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "ADPILOT_NO_NUMBA": "1"},
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    notices = [line for line in p.stderr.splitlines() if line.startswith("adpilot: notice:")]
    assert len(notices) == 1 and "reference engine" in notices[0]
    assert "(python engine)" in p.stdout
    ref = run(RunSpec.create("pid-fast", scenario="turn-90", rudder="fast"), "compiled")
    trace = np.loadtxt(out / "trace.csv", delimiter=",", skiprows=1)
    assert np.max(np.abs(trace[:, 1] - np.degrees(ref.heading))) < 1e-9


def test_the_simulator_refuses_a_controller_built_for_another_rudder():
    from adpilot.control import make_controller
    from adpilot.plant.actuator import rudder_preset
    from adpilot.simulate import simulate

    ctrl = make_controller("pid-fast", rudder=rudder_preset("unlimited"))
    with pytest.raises(ConfigError, match="one RunSpec"):
        simulate(ctrl, SCENARIOS["turn-90"], rudder=rudder_preset("fast"))
    assert math.isinf(ctrl.context.max_rudder_rad)


@pytest.mark.slow
def test_every_benchmark_cells_spec_survives_its_round_trip():
    """``from_dict(to_dict())`` gives the same spec and key for every cell kind (ship time, nonlinear, sea)."""
    from adpilot.experiments.benchmark import ADAPTIVE_FROM_LINEARISATION, default_cells, sea_cells
    from adpilot.experiments.cells import HELD_OUT, bench_ship

    ships = [bench_ship(n) for n in ("paper", "usv-6", "kvlcc2", "kvlcc2-mmg", "mariner-nl", sorted(HELD_OUT)[0])]
    cells = default_cells(False, ships) + sea_cells(False, ships)
    kinds = set()
    for cell in cells:
        ctrls = ["pid-tuned", "learned", ADAPTIVE_FROM_LINEARISATION if cell.hull.nonlinear else "mpc-adaptive"]
        for ctrl in ctrls:
            spec = cell.spec(ctrl)
            back = RunSpec.from_dict(spec.to_dict())
            assert back.key() == spec.key() and back.time_scale_factor == spec.time_scale_factor, (cell.name, ctrl)
            assert back.replace(seed=3).key() == spec.with_seed(3).key()
        kinds.add((cell.hull.time_scale, cell.hull.nonlinear, cell.sea is not None))
    assert {("ship", False, False), ("as-given", False, False), ("ship", True, False), ("ship", True, True)} <= kinds
