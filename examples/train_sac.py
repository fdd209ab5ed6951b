"""Train SAC (stable-baselines3) on ``adpilot/HeadingControl-v1`` and save it for the leaderboard.

::

    pip install 'adpilot[sb3]'
    python examples/train_sac.py --steps 20000 --out runs/sac          # writes runs/sac/model.zip
    adpilot benchmark --out bench --controllers pid-tuned,mpc,sb3:runs/sac/model.zip

The environment: the fast rudder, the normalised observation with the applied rudder and ∫e, random
course changes of 5–180° from a random heading, 300 s episodes (600 steps of 0.5 s), the |e| reward,
and (``--random-ships``, the default) a random ship of the benchmark fleet per episode. Everything is
seeded (``--seed``). The saved model is a stable-baselines3 ``.zip``; ``adpilot`` loads it through
stable-baselines3's own loader (which unpickles parts of it: load only your own files).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20_000, help="environment steps (default 20000, ~33 episodes)")
    p.add_argument("--out", type=Path, required=True, help="folder for model.zip")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--reward", default="abs-error", choices=["eq28", "abs-error", "band"])
    p.add_argument("--no-random-ships", dest="random_ships", action="store_false")
    args = p.parse_args(argv)
    if args.steps < 1:
        print(f"train_sac: error: --steps = {args.steps}: must be >= 1", file=sys.stderr)
        return 2
    try:
        import gymnasium as gym
        from stable_baselines3 import SAC
    except ImportError:
        print("train_sac: error: needs stable-baselines3: pip install 'adpilot[sb3]'", file=sys.stderr)
        return 2
    import adpilot.envs  # noqa: F401  (registers the environments)

    env = gym.make("adpilot/HeadingControl-v1", reward=args.reward, random_ships=args.random_ships)
    model = SAC("MlpPolicy", env, seed=args.seed, device="cpu", gamma=0.99, learning_starts=1000, verbose=0)
    t0 = time.monotonic()
    model.learn(total_timesteps=args.steps, progress_bar=False)
    args.out.mkdir(parents=True, exist_ok=True)
    model.save(args.out / "model.zip")
    print(f"trained SAC for {args.steps} steps in {time.monotonic() - t0:.0f} s; saved {args.out / 'model.zip'}")
    print(
        f"put it on the leaderboard: adpilot benchmark --out bench --controllers pid-tuned,sb3:{args.out / 'model.zip'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
