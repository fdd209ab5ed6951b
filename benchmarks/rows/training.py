"""The training row: the learned policy's batched trainer against the reference trainer and SB3."""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time

import numpy as np

from .common import row

#: the training row has no baseline run: its "baseline" column is the target, and says so
TARGET_NOT_MEASURED = "the 15 min target, not a measurement"


def bench_training(fast: bool) -> None:
    """Training throughput: the batched trainer against the reference-engine trainer and SB3 SAC."""
    from adpilot.control.learned import START
    from adpilot.experiments.policy_search import SearchConfig, train_policy
    from adpilot.sim.batched import HullDistribution, rollout, sample_batch

    batch = sample_batch(np.random.SeedSequence(7), 64, HullDistribution(), 2, 10.0)
    params = np.tile(np.array(START), (32, 1))
    t0 = time.perf_counter()
    out = rollout(params, batch)
    t_b = time.perf_counter() - t0
    tps = out["transitions"] / t_b
    # the reference-engine trainer: ADHDP from random weights on the fleet curriculum,
    # 2 legs × 150 s at 0.5 s = 600 transitions per episode
    eps = 2 if fast else 4
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "adpilot", "train", "--controller", "adhdp-rl", "--rudder", "fast",
                        "--curriculum", "--episodes", str(eps), "--dt", "0.05", "--out", f"{d}/rl.npz", "--quiet"],
                       check=True, capture_output=True, text=True)  # fmt: skip
        t_ref = time.perf_counter() - t0
    ref_tps = eps * 600 / t_ref
    # the rows' times are per million transitions (control periods)
    row(f"training, per 10⁶ transitions: the batched trainer, 32 policies × 64 random hulls ({tps:,.0f}/s)",
        1e6 / tps, 1e6 / ref_tps, f"the reference-engine ADHDP trainer, {ref_tps:,.0f}/s")  # fmt: skip
    try:
        from stable_baselines3 import SAC

        from adpilot.envs.random_hulls import RandomHullsEnv

        env = RandomHullsEnv()  # the same task: random hulls of the training distribution
        model = SAC("MlpPolicy", env, gamma=0.99, train_freq=4, learning_starts=200, seed=0, verbose=0)
        n = 1000 if fast else 3000
        t0 = time.perf_counter()
        model.learn(total_timesteps=n)
        sac_tps = n / (time.perf_counter() - t0)
        row("  the same, against SB3 SAC (train_freq 4) on adpilot/RandomHulls-v0, the same hulls",
            1e6 / tps, 1e6 / sac_tps, f"SB3 SAC, {sac_tps:,.0f}/s")  # fmt: skip
    except ImportError:
        print("  (SB3 SAC not installed: pip install -e '.[sb3]' for its row)", file=sys.stderr)
    gens = 3 if fast else SearchConfig().generations
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        train_policy(f"{d}/p.json", SearchConfig(generations=gens))
        wall = time.perf_counter() - t0
    if fast:
        full = wall / gens * SearchConfig().generations
        row(f"  the shipped policy's whole training, extrapolated from {gens} generations", full, 900.0,
            TARGET_NOT_MEASURED, "≤ 15 min", full <= 900)  # fmt: skip
    else:
        row("  the shipped policy's whole training (`adpilot train-policy`, defaults)", wall, 900.0,
            TARGET_NOT_MEASURED, "≤ 15 min", wall <= 900)  # fmt: skip
