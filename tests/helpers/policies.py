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
