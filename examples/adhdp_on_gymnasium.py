"""Train the plant-agnostic ADHDP agent online on a Gymnasium environment.

Run: ``python examples/adhdp_on_gymnasium.py`` (needs the ``gym`` extra).
"""

import gymnasium as gym

import adpilot.envs  # noqa: F401  (registers adpilot/HeadingControl-v0)
from adpilot.control.adhdp import ADHDPConfig, Schedule
from adpilot.envs import train_on_env

env = gym.make("adpilot/HeadingControl-v0", scenario="turn-90-long", rudder="fast")
cfg = ADHDPConfig(exploration_std=Schedule(0.2, 0.02, 600.0))
for s in train_on_env(env, cfg, n_trials=5, max_steps=600, seed=0):
    print(f"trial {s.trial}: {s.steps} steps, mean utility {s.mean_utility:.4f}, diverged {s.diverged}")
