"""Train the plant-agnostic ADHDP agent online on any Gymnasium environment with Box spaces.

Signature::

    train_on_env(env, config=None, *, n_trials=10, max_steps=1000, seed=0) -> list[TrialStats]

- the observation (flattened, float) is the agent's state x;
- the actor's output u ∈ (−1, 1)^m is mapped affinely onto the action box
  a = low + (u + 1)(high − low)/2 (bounded boxes only);
- the utility is γ = −reward; ``terminated`` is failure: the critic's target is then γ alone
  (no bootstrap);
- each trial is an episode (``env.reset``); the agent keeps learning across trials.

The environment is seeded with ``seed`` for the first reset; the agent's generator comes from
``SeedSequence(seed)``, so results are reproducible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from ..control.adhdp import ADHDPAgent, ADHDPConfig
from ..errors import ConfigError

__all__ = ["TrialStats", "train_on_env"]


@dataclass(frozen=True)
class TrialStats:
    """Statistics of one trial (episode).

    Attributes
    ----------
    trial : int
    steps : int
    total_reward : float
    mean_utility : float
        Mean γ = −reward per step.
    terminated : bool
        The episode ended in failure (``terminated``).
    diverged : bool
        The agent detected divergence (learning stopped).
    """

    trial: int
    steps: int
    total_reward: float
    mean_utility: float
    terminated: bool
    diverged: bool


def train_on_env(
    env,
    config: ADHDPConfig | None = None,
    *,
    n_trials: int = 10,
    max_steps: int = 1000,
    seed: int = 0,
    agent: ADHDPAgent | None = None,
) -> list[TrialStats]:
    """Train an ADHDP agent online on ``env``; return per-trial statistics (see module docstring)."""
    if not isinstance(env.observation_space, spaces.Box) or not isinstance(env.action_space, spaces.Box):
        raise ConfigError("env", type(env).__name__, "needs Box observation and action spaces")
    low = np.asarray(env.action_space.low, dtype=float).reshape(-1)
    high = np.asarray(env.action_space.high, dtype=float).reshape(-1)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        raise ConfigError("env.action_space", (low.tolist(), high.tolist()), "must be a bounded Box")
    n_x = int(np.prod(env.observation_space.shape))
    n_u = low.size
    if agent is None:
        agent = ADHDPAgent(config or ADHDPConfig(), n_x, n_u)
        agent.reset(np.random.default_rng(np.random.SeedSequence(seed)))

    def to_action(u: np.ndarray) -> np.ndarray:
        a = low + (u + 1.0) * 0.5 * (high - low)
        return a.astype(env.action_space.dtype).reshape(env.action_space.shape)

    stats = []
    for trial in range(n_trials):
        obs, _ = env.reset(seed=seed if trial == 0 else None)
        x = np.asarray(obs, dtype=float).reshape(-1)
        agent.begin_episode()
        total, steps, term = 0.0, 0, False
        for _ in range(max_steps):
            u = agent.act(x)
            obs, reward, terminated, truncated, _ = env.step(to_action(u))
            x_next = np.asarray(obs, dtype=float).reshape(-1)
            agent.learn(x, u, -float(reward), x_next, terminal=bool(terminated))
            total += float(reward)
            steps += 1
            x = x_next
            if terminated or truncated:
                term = bool(terminated)
                break
        stats.append(
            TrialStats(trial, steps, total, -total / max(steps, 1) if steps else math.nan, term, agent.diverged)
        )
    return stats
