"""The policy search: it improves on its start, a killed run resumes bit for bit, bad options are one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from adpilot.cli import main
from adpilot.control.learned import PARAM_NAMES, START, load_policy_file
from adpilot.errors import ConfigError
from adpilot.experiments.policy_search import SearchConfig, train_policy, validation_batch
from adpilot.sim.batched import HullDistribution, rollout

SMALL = dict(population=6, elite=2, episodes=6, validation_episodes=6, eval_every=1, leg_ship_times=4.0)
DIST = HullDistribution(length_m=(20.0, 200.0), step_deg=(10.0, 90.0))


def _strip(state):
    s = dict(state)
    s.pop("wall_s")
    s["history"] = [{k: v for k, v in h.items() if k != "wall_s"} for h in s["history"]]
    return s


def test_resume_is_bit_for_bit(tmp_path):
    whole = train_policy(tmp_path / "a.json", SearchConfig(generations=3, **SMALL), DIST)
    train_policy(tmp_path / "b.json", SearchConfig(generations=1, **SMALL), DIST)
    resumed = train_policy(tmp_path / "b.json", SearchConfig(generations=3, **SMALL), DIST, resume=True)
    assert _strip(whole) == _strip(resumed)
    assert load_policy_file(tmp_path / "a.json")["params"] == load_policy_file(tmp_path / "b.json")["params"]


def test_the_kept_policy_is_no_worse_than_the_start_on_validation(tmp_path):
    cfg = SearchConfig(generations=3, **SMALL)
    state = train_policy(tmp_path / "p.json", cfg, DIST)
    val = validation_batch(cfg, DIST)
    scores = rollout(np.array([START, state["best_params"]]), val)["score"]
    assert scores[1] <= scores[0] + 1e-12
    assert state["best_validation"] == pytest.approx(scores[1], abs=1e-12)


def test_training_improves_on_its_start_by_a_margin(tmp_path):
    """Three generations of the small search beat the start by ≥ 5 % on the validation episodes (measured 9 %).

    Fails when the improvement step is broken (e.g. the best-validation update never taken: the kept
    policy is then the start).
    """
    cfg = SearchConfig(generations=3, **SMALL)
    state = train_policy(tmp_path / "p.json", cfg, DIST)
    val = validation_batch(cfg, DIST)
    scores = rollout(np.array([START, state["best_params"]]), val)["score"]
    assert scores[1] <= 0.95 * scores[0]
    assert state["best_generation"] >= 0 and state["best_params"] != list(START)
    assert load_policy_file(tmp_path / "p.json")["params"] == state["best_params"]


def test_the_shipped_policy_beats_the_start_on_its_own_validation_episodes():
    """The packaged policy, re-scored on the validation episodes its training file names.

    Its score is the recorded one to 1e-4 (across machines it moves by a few 1e-6: a settling time
    on a sampled grid can move by one sample where a crossing is marginal; docs/architecture.md),
    and at least 20 % better than the untrained start (measured 0.661 vs 0.972).
    """
    from importlib import resources

    data = json.loads(resources.files("adpilot.control").joinpath("presets", "learned.json").read_text())
    trained = data["trained"]
    cfg = SearchConfig(**trained["config"])
    dist = HullDistribution.from_mapping(trained["distribution"])
    s_start, s_shipped = rollout(np.array([START, data["params"]]), validation_batch(cfg, dist))["score"]
    assert s_shipped == pytest.approx(trained["best_validation"], rel=1e-4)
    assert s_shipped <= 0.8 * s_start


def test_resume_refuses_other_options_and_damage(tmp_path):
    train_policy(tmp_path / "p.json", SearchConfig(generations=1, **SMALL), DIST)
    with pytest.raises(ConfigError, match="other options"):
        train_policy(tmp_path / "p.json", SearchConfig(generations=2, **{**SMALL, "episodes": 7}), DIST, resume=True)
    (tmp_path / "p.search.json").write_text("{broken")
    with pytest.raises(ConfigError, match="cannot read the search state"):
        train_policy(tmp_path / "p.json", SearchConfig(generations=2, **SMALL), DIST, resume=True)


@pytest.mark.parametrize(
    ("argv", "word"),
    [
        (["--generations", "0"], "--generations"),
        (["--population", "x"], "--population"),
        (["--elite", "50"], "--elite"),
        (["--leg-ship-times", "0.5"], "--leg-ship-times"),
        (["--length-range-m", "5"], "--length-range-m"),
        (["--length-range-m", "50,10"], "low must be <= high"),
        (["--step-range-deg", "1,400"], "must lie within"),
        (["--distribution", "missing.toml"], "not found"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, word):
    rc = main(["train-policy", "--out", str(tmp_path / "p.json"), *argv])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert word in err and len(err.splitlines()) == 1 and "Traceback" not in err


def test_cli_out_must_be_json_and_a_run_writes_the_policy(tmp_path, capsys):
    assert main(["train-policy", "--out", str(tmp_path / "p.npz")]) == 2
    assert ".json" in capsys.readouterr().err
    out = tmp_path / "p.json"
    argv = [
        "train-policy",
        "--out",
        str(out),
        "--generations",
        "1",
        "--population",
        "3",
        "--episodes",
        "3",
        "--validation-episodes",
        "3",
        "--leg-ship-times",
        "3",
        "--quiet",
    ]
    assert main(argv) == 0
    data = json.loads(out.read_text())
    assert data["format"] == "adpilot-learned-policy" and len(data["params"]) == len(PARAM_NAMES)
    # the policy runs anywhere a controller name does
    assert (
        main(
            [
                "simulate",
                "--controller",
                str(out),
                "--scenario",
                "turn-90",
                "--rudder",
                "fast",
                "--out",
                str(tmp_path / "sim"),
            ]
        )
        == 0
    )


def test_the_curves_example_reads_the_search_states(tmp_path):
    import csv
    import subprocess
    import sys
    from pathlib import Path

    for seed in (0, 1):
        train_policy(tmp_path / f"s{seed}.json", SearchConfig(generations=2, seed=seed, **SMALL), DIST)
    script = Path(__file__).resolve().parents[2] / "examples" / "policy_curves.py"
    states = [str(tmp_path / f"s{s}.search.json") for s in (0, 1)]
    subprocess.run(
        [sys.executable, str(script), *states, "--out", str(tmp_path / "c")], check=True, capture_output=True
    )
    rows = list(csv.DictReader(open(tmp_path / "c" / "policy-curves.csv")))
    assert sorted({r["seed"] for r in rows}) == ["0", "1"] and len(rows) == 4  # eval_every 1, 2 generations
    state = json.loads((tmp_path / "s1.search.json").read_text())
    assert float(rows[-1]["validation_score"]) == pytest.approx(state["history"][-1]["validation"]["score"])
    assert (tmp_path / "c" / "policy-curves.png").stat().st_size > 10_000
