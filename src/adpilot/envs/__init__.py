"""Gymnasium integration (optional extra ``gym``).

Importing this package registers ``adpilot/HeadingControl-v0`` (the paper's task) and
``adpilot/HeadingControl-v1`` (realistic defaults for reinforcement learning)::

    import gymnasium as gym
    import adpilot.envs  # noqa: F401
    env = gym.make("adpilot/HeadingControl-v0", scenario="turn-90-long", rudder="fast")

and provides :func:`~adpilot.envs.agent.train_on_env`, which trains the plant-agnostic ADHDP agent
online on any Gymnasium environment with Box spaces.
"""

from __future__ import annotations

import gymnasium as gym

from .agent import TrialStats, train_on_env
from .heading import HeadingControlEnv

__all__ = ["HeadingControlEnv", "TrialStats", "train_on_env"]

ENV_ID = "adpilot/HeadingControl-v0"
#: Realistic defaults for reinforcement learning: the fast rudder, the normalised observation (with the
#: applied rudder and ∫e), random course changes of 5–180° from a random heading, 300 s episodes of
#: 600 steps, the |e| reward.
ENV_ID_V1 = "adpilot/HeadingControl-v1"
V1_KWARGS = {
    "rudder": "fast",
    "observation": "normalised",
    "include_integral": True,
    "reward": "abs-error",
    "random_setpoints": True,
    "legs": 1,
    "duration_s": 300.0,
    "dt": 0.05,
    "control_period_s": 0.5,
}

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="adpilot.envs.heading:HeadingControlEnv")
if ENV_ID_V1 not in gym.registry:
    gym.register(
        id=ENV_ID_V1, entry_point="adpilot.envs.heading:HeadingControlEnv", kwargs=V1_KWARGS, max_episode_steps=600
    )

#: The ``learned`` policy's training task: a random hull of the training distribution and one
#: course change per episode, the agent seeing what the ``learned`` policy sees (:mod:`.random_hulls`).
ENV_ID_HULLS = "adpilot/RandomHulls-v0"
if ENV_ID_HULLS not in gym.registry:
    gym.register(id=ENV_ID_HULLS, entry_point="adpilot.envs.random_hulls:RandomHullsEnv", max_episode_steps=100_000)
