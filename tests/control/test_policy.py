"""The policy wrapper: a callable or an SB3 model runs through RunSpec/simulate on equal terms."""

import math
from pathlib import Path

import numpy as np
import pytest

from adpilot.control.base import Observation
from adpilot.control.observation import ObservationSpec, observation_vector
from adpilot.errors import ConfigError
from adpilot.sim import RunSpec, run
from tests.helpers import policies

T30 = {"name": "t30", "duration_s": 60.0, "setpoint": [{"t_s": 0.0, "heading_deg": 30.0}]}


def test_observation_vector_normalised_layout():
    spec = ObservationSpec("normalised", include_integral=True, include_sway=True)
    v = observation_vector(spec, math.pi / 2, 0.01, math.radians(17.5), 15.0, 0.4, math.radians(35.0))
    np.testing.assert_allclose(v, [0.5, 0.5, 0.5, 0.5, 0.4], rtol=1e-6)
    assert v.dtype == np.float32 and spec.size == 5
    big = observation_vector(spec, 0.0, 10.0, 0.0, 1e6, 0.0, 1.0)
    assert big[1] == 5.0 and big[3] == 5.0  # clipped
    assert observation_vector(ObservationSpec("paper"), 0.2, -3.0, 0.0, 0.0, 0.0, 1.0).tolist() == pytest.approx(
        [0.2, -2.0]
    )


def test_callable_sees_the_documented_observation_and_its_action_is_scaled():
    policies.CALLS.clear()
    spec = RunSpec.create("callable:tests.helpers.policies:recording", scenario=T30, rudder="fast", dt_s=0.05)
    res = run(spec, "python")
    first = policies.CALLS[0]
    np.testing.assert_allclose(first, [math.radians(30) / math.pi, 0.0, 0.0, 0.0], atol=1e-7)
    # second instant: the rudder reached 0.1 × 35° (rate 7 °/s: 3.5° in 0.5 s), the integral is e·T
    second = policies.CALLS[1]
    assert second[2] == pytest.approx(3.5 / 35.0, rel=1e-5)
    assert second[3] == pytest.approx(math.radians(30) * 0.5 / 30.0, rel=1e-3)
    assert np.degrees(res.rudder_cmd[0]) == pytest.approx(3.5)


def test_a_pd_callable_turns_the_ship_the_right_way():
    spec = RunSpec.create("callable:tests.helpers.policies:pd", scenario=T30, rudder="fast", dt_s=0.05)
    res = run(spec)  # compiled requested: the policy runs in Python, its plant stepped by the kernel, no notice
    assert res.engine == "compiled"
    ref = run(spec, "python")
    assert ref.engine == "python"
    np.testing.assert_array_equal(res.states, ref.states)  # the kernel's inner loop is the reference's arithmetic
    assert np.degrees(res.states[-1, 2]) == pytest.approx(30.0, abs=3.0)


@pytest.mark.parametrize(
    "ref, msg",
    [
        ("callable:no_such_module_xyz:f", "cannot import"),
        ("callable:tests.helpers.policies:missing", "no callable"),
        ("callable:tests.helpers.policies:VALUE", "no callable"),
        ("callable:justonepart", "module:function"),
    ],
)
def test_bad_callables_are_one_line_errors(ref, msg):
    with pytest.raises(ConfigError, match=msg) as e:
        RunSpec.create(ref, rudder="fast")
    assert "\n" not in str(e.value)


def test_a_callable_that_returns_garbage_is_named():
    spec = RunSpec.create("callable:tests.helpers.policies:not_a_number", scenario=T30, rudder="fast", dt_s=0.05)
    with pytest.raises(ConfigError, match="not a number"):
        run(spec, "python")


def test_policy_table_needs_exactly_one_source():
    with pytest.raises(ConfigError, match="exactly one"):
        RunSpec.create({"type": "policy"}, rudder="fast")
    with pytest.raises(ConfigError, match="unknown key"):
        RunSpec.create({"type": "policy", "callable": "tests.helpers.policies:pd", "gain": 2}, rudder="fast")


@pytest.fixture(scope="module")
def sac_zip(tmp_path_factory) -> Path:
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym
    from stable_baselines3 import SAC

    import adpilot.envs  # noqa: F401

    env = gym.make("adpilot/HeadingControl-v1")
    model = SAC("MlpPolicy", env, learning_starts=50, seed=0, device="cpu", policy_kwargs={"net_arch": [16, 16]})
    model.learn(total_timesteps=80)
    path = tmp_path_factory.mktemp("sb3") / "sac.zip"
    model.save(path)
    return path


@pytest.mark.slow
def test_sb3_model_acts_as_its_own_predict(sac_zip):
    from stable_baselines3 import SAC

    spec = RunSpec.create(f"sb3:{sac_zip}", scenario=T30, rudder="fast", dt_s=0.05)
    assert spec.to_dict()["controller"]["sb3_sha256"]
    c = spec.build_controller()
    model = SAC.load(sac_zip, device="cpu")
    obs = Observation(0.0, 0.0, 0.001, 0.0, 0.5, 0.0, 0.5, -0.001)
    x = c.observe(obs)
    want = float(model.predict(x, deterministic=True)[0][0]) * math.radians(35.0)
    assert c.act(obs) == pytest.approx(want, rel=1e-6)


def test_a_changed_sb3_file_is_refused(sac_zip, tmp_path):
    import shutil

    copy = tmp_path / "m.zip"
    shutil.copy(sac_zip, copy)
    d = RunSpec.create(f"sb3:{copy}", rudder="fast").to_dict()
    with copy.open("ab") as f:
        f.write(b"x")
    with pytest.raises(ConfigError, match="changed"):
        RunSpec.from_dict(d)


def test_a_damaged_sb3_file_is_a_clear_error(tmp_path):
    pytest.importorskip("stable_baselines3")
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="not a loadable SAC model"):
        RunSpec.create(f"sb3:{bad}", rudder="fast")


@pytest.mark.slow
def test_a_callable_policy_runs_through_reproduce(tmp_path, paper_bounds):
    import csv

    from adpilot.experiments.paper import default_cells
    from adpilot.experiments.reproduce import reproduce

    extra = ("callable:tests.helpers.policies:pd",)
    # its own cells and the tuned PID's beside them (the other cells are the reproduction's own tests')
    cells = [c for c in default_cells(extra) if c.label in (extra[0], "pid-tuned")]
    assert len(cells) == 4
    reproduce(paper_bounds(tmp_path), quick=True, quiet=True, workers=1, extra_controllers=extra, cells=cells)
    with (tmp_path / "table2.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["controller"] == "callable:tests.helpers.policies:pd"]
    assert rows and {r["mode"] for r in rows} == {"realistic"}
    settling = [r for r in rows if r["metric"] == "settling_time_s" and r["n_valid"] not in ("", "0")]
    assert settling  # it settles on at least one leg: a real controller, scored like the others
