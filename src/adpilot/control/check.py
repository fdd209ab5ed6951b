"""``check_controller``: a conformance checker for the controller protocol (like Gymnasium's ``check_env``).

It checks, for any controller built by a factory:

- ``reset(rng)`` is deterministic: two controllers reset with equal generators act identically;
- ``act`` returns a finite float for ordinary observations, and ``learn`` a dict of floats;
- the sign convention: a positive heading error (target to starboard) gives a command of the sign
  of ``rudder_sign`` once the controller has settled on an answer (checked for non-learning
  controllers and warm-started ones, where the direction is known);
- ``state_dict``/``load_state_dict`` round-trips to identical actions;
- ``config()`` is a TOML-serialisable mapping that names the controller's ``type``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..errors import ConfigError
from ..io import dumps_toml
from .base import Controller, Observation, utility_eq28

__all__ = ["check_controller"]


def _obs(t: float, e: float, edot: float) -> Observation:
    return Observation(t, 0.0, -edot, 0.0, e, 0.0, e, edot)


def _episode(c: Controller, n: int = 20) -> list[float]:
    out = []
    prev = None
    for k in range(n):
        e = 0.5 * math.cos(0.3 * k)
        ed = -0.01 * math.sin(0.3 * k)
        o = _obs(k * c.context.control_period_s, e, ed)
        if prev is not None:
            d = c.learn(prev, out[-1], utility_eq28(e, ed), o)
            if not isinstance(d, dict) or not all(isinstance(v, float) for v in d.values()):
                raise AssertionError(f"{c.name}: learn() must return a dict of floats, got {d!r}")
        u = c.act(o)
        if not isinstance(u, float) or not math.isfinite(u):
            raise AssertionError(f"{c.name}: act() must return a finite float, got {u!r}")
        out.append(u)
        prev = o
    return out


def check_controller(factory: Callable[[], Controller], *, check_sign: bool = True) -> None:
    """Raise ``AssertionError`` if a controller built by ``factory`` breaks the protocol."""
    a, b = factory(), factory()
    a.reset(np.random.default_rng(123))
    b.reset(np.random.default_rng(123))
    ua, ub = _episode(a), _episode(b)
    if ua != ub:
        raise AssertionError(f"{a.name}: reset(rng) with equal generators must give identical actions")
    cfg = a.config()
    if not isinstance(cfg, dict) or "type" not in cfg:
        raise AssertionError(f"{a.name}: config() must be a mapping with a 'type'")
    try:
        dumps_toml({"controller": cfg})
    except TypeError as exc:
        raise AssertionError(f"{a.name}: config() is not TOML-serialisable ({exc})") from None
    if check_sign:
        c = factory()
        c.reset(np.random.default_rng(0))
        u = c.act(_obs(0.0, 0.3, 0.0))
        if u * c.context.rudder_sign <= 0:
            raise AssertionError(f"{c.name}: a positive error must give a rudder of sign {c.context.rudder_sign:+g}")
    state = a.state_dict()
    d = factory()
    d.reset(np.random.default_rng(999))
    try:
        d.load_state_dict({k: np.array(v) for k, v in state.items()})
    except ConfigError as exc:
        raise AssertionError(f"{a.name}: load_state_dict(state_dict()) failed: {exc}") from None
    a.begin_episode(np.random.default_rng(7))  # the same exploration generator for both
    d.begin_episode(np.random.default_rng(7))
    if _episode(a, 5) != _episode(d, 5):
        raise AssertionError(f"{a.name}: a restored state_dict must give identical actions")
