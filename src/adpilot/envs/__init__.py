"""Gymnasium integration (optional extra ``gym``).

Importing this package registers ``adpilot/HeadingControl-v0``::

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

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="adpilot.envs.heading:HeadingControlEnv")
