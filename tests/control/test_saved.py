import json

import numpy as np
import pytest

from adpilot.cli import main
from adpilot.control import make_controller
from adpilot.control.saved import load_controller, save_controller
from adpilot.errors import ConfigError
from adpilot.plant.actuator import rudder_preset
from adpilot.plant.ship import ShipModel
from adpilot.sim.scenarios import SCENARIOS
from adpilot.simulate import simulate


@pytest.mark.parametrize(
    "spec,rudder",
    [("adhdp", "unlimited"), ("parallel", "fast"), ("rbf", "fast"), ("pid-fast", "fast"), ("adhdp-paper", "unlimited")],
)
@pytest.mark.slow
def test_round_trip_identical_actions(tmp_path, spec, rudder):
    R = rudder_preset(rudder)
    c = make_controller(spec, rudder=R)
    simulate(c, SCENARIOS["turn-90"], rudder=R, seed=1)  # learn something first
    path = tmp_path / "c.npz"
    save_controller(c, path, ship=ShipModel(), rudder=R)
    c2 = load_controller(path)
    a = simulate(c, SCENARIOS["narrow-river"], rudder=R, seed=2, reset_controller=False)
    b = simulate(c2, SCENARIOS["narrow-river"], rudder=R, seed=2, reset_controller=False)
    np.testing.assert_array_equal(a.rudder_cmd, b.rudder_cmd)


def _saved(tmp_path):
    c = make_controller("adhdp")
    c.reset(np.random.default_rng(0))
    path = tmp_path / "c.npz"
    save_controller(c, path, ship=ShipModel(), rudder=rudder_preset("unlimited"))
    return path


def _rewrite(path, **changes):
    with np.load(path, allow_pickle=False) as z:
        d = {k: np.array(z[k]) for k in z.files}
    d.update(changes)
    np.savez(path, **d)


def test_tampered_weights_are_rejected(tmp_path):
    path = _saved(tmp_path)
    with np.load(path) as z:
        w = np.array(z["agent.actor.W0"])
    _rewrite(path, **{"agent.actor.W0": w + 1e-9})
    with pytest.raises(ConfigError, match="checksum"):
        load_controller(path)


def test_wrong_shape_is_rejected(tmp_path):
    path = _saved(tmp_path)
    with np.load(path) as z:
        meta = json.loads(str(z["__meta__"]))
    meta["arrays"]["agent.actor.W0"] = [7, 2]
    _rewrite(path, **{"agent.actor.W0": np.zeros((7, 2)), "__meta__": np.array(json.dumps(meta))})
    with pytest.raises(ConfigError, match="shape"):
        load_controller(path)


def test_missing_array_and_bad_version_and_garbage(tmp_path):
    path = _saved(tmp_path)
    with np.load(path) as z:
        d = {k: np.array(z[k]) for k in z.files if k != "agent.critic.W1"}
    np.savez(path, **d)
    with pytest.raises(ConfigError, match="arrays"):
        load_controller(path)
    path = _saved(tmp_path)
    with np.load(path) as z:
        meta = json.loads(str(z["__meta__"]))
    meta["format_version"] = 99
    _rewrite(path, __meta__=np.array(json.dumps(meta)))
    with pytest.raises(ConfigError, match="format_version"):
        load_controller(path)
    (tmp_path / "g.npz").write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="not a valid"):
        load_controller(tmp_path / "g.npz")


def test_no_pickle_in_the_file(tmp_path):
    path = _saved(tmp_path)
    with np.load(path, allow_pickle=False) as z:
        assert all(z[k].dtype != object for k in z.files)


def test_train_cli_saves_resumes_and_simulate_accepts(tmp_path, capsys):
    out = tmp_path / "tr.npz"
    args = [
        "train",
        "--controller",
        "adhdp",
        "--scenario",
        "turn-90",
        "--rudder",
        "unlimited",
        "--seed",
        "3",
        "--quiet",
        "--out",
        str(out),
    ]
    assert main([*args, "--episodes", "2"]) == 0
    c2 = load_controller(out)
    assert [h["episode"] for h in c2.training_history] == [0, 1]
    assert main([*args, "--episodes", "3", "--resume"]) == 0
    c3 = load_controller(out)
    assert [h["episode"] for h in c3.training_history] == [0, 1, 2]
    # resuming gives the same weights as running 3 episodes in one go
    out2 = tmp_path / "tr2.npz"
    assert main([*args[:-1], str(out2), "--episodes", "3"]) == 0
    s3, s3b = c3.state_dict(), load_controller(out2).state_dict()
    for k in s3:
        np.testing.assert_array_equal(s3[k], s3b[k])
    run = tmp_path / "run"
    assert (
        main(
            ["simulate", "--controller", str(out), "--scenario", "turn-90", "--rudder", "unlimited", "--out", str(run)]
        )
        == 0
    )
    assert (run / "metrics.json").exists()
    capsys.readouterr()
    assert (
        main(
            [
                "train",
                "--controller",
                "pid-fast",
                "--scenario",
                "turn-90",
                "--rudder",
                "fast",
                "--out",
                str(tmp_path / "p.npz"),
            ]
        )
        == 2
    )
    assert (
        main(
            [
                "train",
                "--controller",
                "adhdp",
                "--scenario",
                "turn-90",
                "--rudder",
                "fast",
                "--out",
                str(tmp_path / "p.json"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "not a learning controller" in err and ".npz" in err
