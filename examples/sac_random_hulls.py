"""SB3 SAC on the ``learned`` policy's own task (its learning baseline): same hulls, observation, score.

Trains SAC (stable-baselines3, the ``sb3`` extra) on ``adpilot/RandomHulls-v0`` (the training
distribution's hulls, one course change per episode, the agent seeing what the ``learned`` policy
sees: the error over the step, the yaw rate in ship time, the applied effort, the online estimate),
then scores it, the shipped ``learned`` policy and its frozen copy on the trainer's validation
episodes with the trainer's score (mean of ln(settling ÷ L/U) plus the overshoot penalty; lower is
better). Prints one JSON line and writes it to ``--out``::

    python examples/sac_random_hulls.py --steps 100000 --seed 0 --out sac.json
    python examples/sac_random_hulls.py --quick          # a smoke run (2 000 steps, 4 episodes)

``--table`` makes the SAC rows of ``docs/learned.md``'s table from such files, as a CSV at ``--out``
and as Markdown on standard output (one row per file, in the order given)::

    python examples/sac_random_hulls.py --table docs/data/sac-random-hulls-seed*.json \\
        --out docs/data/sac-random-hulls.csv
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import time

import numpy as np

#: The columns of ``--table``'s CSV.
TABLE_COLUMNS = ("agent", "seed", "training_min", "transitions_per_s", "transitions", "validation_score",
                 "geomean_settling_ship_times", "settled_pct")  # fmt: skip


def table_rows(paths: list[str]) -> list[dict]:
    """One row per SAC result file (see module docstring), numbers as the files hold them."""
    rows = []
    for p in paths:
        with open(p, encoding="utf-8") as f:
            d = json.load(f)
        rows.append(
            {
                "agent": f"SAC, seed {d['seed']}",
                "seed": d["seed"],
                "training_min": d["sac_wall_s"] / 60.0,
                "transitions_per_s": d["sac_transitions_per_s"],
                "transitions": d["steps"],
                "validation_score": d["sac"]["score"],
                "geomean_settling_ship_times": d["sac"]["geomean_settling"],
                "settled_pct": 100.0 * d["sac"]["settled"],
            }
        )
    return rows


def table(paths: list[str], out: str | None) -> int:
    rows = table_rows(paths)
    if out:
        buf = io.StringIO()
        w = csv.DictWriter(buf, TABLE_COLUMNS, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
        with open(out, "w", encoding="utf-8") as f:
            f.write(buf.getvalue())
    for line in table_markdown(rows):
        print(line)
    return 0


def table_markdown(rows: list[dict]) -> list[str]:
    """The Markdown rows of ``rows`` (as ``docs/learned.md`` has them)."""
    out = []
    for r in rows:
        n = f"{r['transitions']:,}".replace(",", " ")
        out.append(f"| {r['agent']} | {r['training_min']:.2g} min ({r['transitions_per_s']:.0f} transitions/s) | "
                   f"{n} | {r['validation_score']:.2f} | {r['geomean_settling_ship_times']:.2f} | "
                   f"{r['settled_pct']:.0f} % |")  # fmt: skip
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--episodes", type=int, default=128, help="validation episodes (the trainer's)")
    ap.add_argument("--out", default=None)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--table", nargs="+", metavar="JSON", help="make the SAC table from these result files")
    a = ap.parse_args()
    if a.table:
        return table(a.table, a.out)
    if a.quick:
        a.steps, a.episodes = 2000, 4
    try:
        from stable_baselines3 import SAC
    except ImportError:
        print("needs stable-baselines3: pip install -e '.[sb3]'")
        return 2
    from adpilot.control.learned import physical_estimate, policy_effort
    from adpilot.control.registry import CONTROLLER_PRESETS
    from adpilot.envs.random_hulls import RandomHullsEnv, evaluate
    from adpilot.experiments.policy_search import SearchConfig, validation_batch
    from adpilot.sim.batched import HullDistribution

    env = RandomHullsEnv()
    model = SAC("MlpPolicy", env, gamma=0.99, train_freq=4, learning_starts=1000, seed=a.seed, verbose=0)
    t0 = time.perf_counter()
    model.learn(total_timesteps=a.steps)
    wall = time.perf_counter() - t0
    cfg = SearchConfig(validation_episodes=a.episodes)
    val = validation_batch(cfg, HullDistribution())
    v1 = val
    v1.steps = v1.steps[:, :1]  # one course change per episode, as the env
    sac = evaluate(lambda o: model.predict(o, deterministic=True)[0], RandomHullsEnv(episodes=v1), a.episodes)
    params = np.array(CONTROLLER_PRESETS["learned"][1]["params"])
    ev = RandomHullsEnv(episodes=v1)

    def learned(obs):
        a_, b_, c_ = physical_estimate(ev.theta, np.float64(ev.tau))
        step = max(abs(ev.step_rad), math.radians(1.0))
        u = policy_effort(np.float64(obs[0] * step), np.float64(ev.x[1]), np.float64(ev.u_now), a_, b_, c_,
                          np.float64(ev.tau), np.float64(2 * ev.amax / ev.rate), params, np.float64(step))  # fmt: skip
        return [float(u)]

    lrn = evaluate(learned, ev, a.episodes)
    row = {"steps": a.steps, "seed": a.seed, "sac_wall_s": wall, "sac_transitions_per_s": a.steps / wall,
           "sac": sac, "learned": lrn}  # fmt: skip
    print(json.dumps(row))
    if a.out:
        with open(a.out, "w", encoding="utf-8") as f:
            json.dump(row, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
