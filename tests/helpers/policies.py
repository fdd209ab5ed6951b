"""Plain callables used as policies by the tests (importable as ``tests.helpers.policies``)."""

import numpy as np

CALLS: list[np.ndarray] = []


def pd(obs):
    """A PD law on the normalised observation (rudder sign −1 ships)."""
    return -float(np.clip(6.0 * obs[0] + 0.8 * obs[1], -1.0, 1.0))


def recording(obs):
    CALLS.append(np.array(obs))
    return 0.1


def not_a_number(obs):
    return "left"


VALUE = 3


def nan_near_target(obs):
    """Steers like :func:`pd` until the error is below 10°, then returns NaN (a policy that fails mid-run)."""
    return float("nan") if abs(obs[0]) < 10.0 / 180.0 else pd(obs)


def hard_over(obs):
    """Full rudder whatever the heading: the ship turns in circles for ever."""
    return 1.0
