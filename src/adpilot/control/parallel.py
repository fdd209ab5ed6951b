"""The parallel action-network ADHDP (paper Section 3, Fig. 4).

The action network of an ADHDP controller and an adaptive RBF controller both receive [e, ė] and
each proposes a rudder command; a named selection rule picks the applied one. The critic learns
from the applied (selected, and actuator-limited) rudder, not from the actor's own output.

Selection rules (:data:`SELECTION_RULES`):

``"lesser"`` (default, the paper)
    The command of smaller magnitude. The paper's "the litter between the adaptive control and
    action network outputs is selected" read as "the lesser": the only reading that does not
    depend on the sign convention.
``"lesser-reducing"``
    Among the commands that turn the ship toward reducing the error, the smaller; if neither
    does, the lesser. A design choice beyond the paper.
``"larger"``, ``"mean"``
    The larger magnitude; the average.
``"signed-min"``, ``"signed-max"``
    min/max by value: depend on the sign convention and break left/right symmetry (for
    comparison only).
``"actor"``, ``"adaptive"``
    Always one of them (ablations).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import ConfigError
from .adhdp_heading import ADHDPController
from .base import ControlContext, Controller, Observation, require_rng
from .rbf_adaptive import RBFAdaptiveController

__all__ = ["SELECTION_RULES", "ParallelController", "select_rudder", "select_rudder_code"]

SELECTION_RULES = ("lesser", "lesser-reducing", "larger", "mean", "signed-min", "signed-max", "actor", "adaptive")


def select_rudder_code(
    u_actor: float, u_adaptive: float, error: float, rudder_sign: float, rule: int
) -> tuple[float, int]:
    """:func:`select_rudder` with the rule given by its index in :data:`SELECTION_RULES` (compiled engine)."""
    if rule == 0:  # lesser
        return (u_actor, 0) if abs(u_actor) <= abs(u_adaptive) else (u_adaptive, 1)
    if rule == 1:  # lesser-reducing
        want = math.copysign(1.0, error) * rudder_sign  # the rudder sign that reduces the error
        ok_a = u_actor * want > 0
        ok_r = u_adaptive * want > 0
        if ok_a and not ok_r:
            return u_actor, 0
        if ok_r and not ok_a:
            return u_adaptive, 1
        return (u_actor, 0) if abs(u_actor) <= abs(u_adaptive) else (u_adaptive, 1)
    if rule == 2:  # larger
        return (u_actor, 0) if abs(u_actor) >= abs(u_adaptive) else (u_adaptive, 1)
    if rule == 3:  # mean
        return 0.5 * (u_actor + u_adaptive), 2
    if rule == 4:  # signed-min
        return (u_actor, 0) if u_actor <= u_adaptive else (u_adaptive, 1)
    if rule == 5:  # signed-max
        return (u_actor, 0) if u_actor >= u_adaptive else (u_adaptive, 1)
    if rule == 6:  # actor
        return u_actor, 0
    return u_adaptive, 1  # adaptive


def select_rudder(u_actor: float, u_adaptive: float, error: float, rudder_sign: float, rule: str) -> tuple[float, int]:
    """Apply a selection rule. Returns ``(rudder, source)`` with source 0 = actor, 1 = adaptive, 2 = both."""
    if rule not in SELECTION_RULES:
        raise ConfigError("controller.selection", rule, f"must be one of {list(SELECTION_RULES)}")
    return select_rudder_code(u_actor, u_adaptive, error, rudder_sign, SELECTION_RULES.index(rule))


class ParallelController(Controller):
    """ADHDP action network ∥ adaptive RBF controller, with a selection rule (Fig. 4)."""

    family = "parallel"

    def __init__(
        self,
        actor: ADHDPController,
        adaptive: RBFAdaptiveController,
        context: ControlContext,
        selection: str = "lesser",
        name: str = "parallel",
    ) -> None:
        super().__init__(context)
        if selection not in SELECTION_RULES:
            raise ConfigError("controller.selection", selection, f"must be one of {list(SELECTION_RULES)}")
        self.actor = actor
        self.adaptive = adaptive
        self.selection = selection
        self.name = name
        self.reset_on_simulate = True
        self.last_source = -1

    def reset(self, rng: np.random.Generator | None = None) -> None:  # noqa: D102
        a, b = require_rng(rng, self.name).spawn(2)
        self.actor.reset(a)
        self.adaptive.reset(b)

    def begin_episode(self, rng: np.random.Generator | None = None) -> None:  # noqa: D102
        a, b = rng.spawn(2) if rng is not None else (None, None)
        self.actor.begin_episode(a)
        self.adaptive.begin_episode(b)

    def act(self, obs: Observation) -> float:  # noqa: D102
        ua = self.actor.act(obs)
        ur = self.adaptive.act(obs)
        u, self.last_source = select_rudder(ua, ur, obs.error, self.context.rudder_sign, self.selection)
        return u

    def learn(self, prev_obs: Observation, applied_rudder: float, utility: float, obs: Observation) -> dict:  # noqa: D102
        d = dict(self.actor.learn(prev_obs, applied_rudder, utility, obs))
        self.adaptive.learn(prev_obs, applied_rudder, utility, obs)
        d["source"] = float(self.last_source)
        return d

    @property
    def diverged(self) -> bool:
        """True once the ADHDP part detected divergence."""
        return self.actor.diverged

    def config(self) -> dict[str, Any]:  # noqa: D102
        return {
            "type": self.family,
            "name": self.name,
            "selection": self.selection,
            "control_period_s": self.context.control_period_s,
            "actor": self.actor.config(),
            "adaptive": self.adaptive.config(),
        }

    def state_dict(self) -> dict[str, np.ndarray]:  # noqa: D102
        d = {f"actor.{k}": v for k, v in self.actor.state_dict().items()}
        d.update({f"adaptive.{k}": v for k, v in self.adaptive.state_dict().items()})
        return d

    def expected_shapes(self) -> dict[str, tuple[int, ...]]:
        """Shapes of :meth:`state_dict`."""
        d = {f"actor.{k}": v for k, v in self.actor.expected_shapes().items()}
        d.update({f"adaptive.{k}": v for k, v in self.adaptive.expected_shapes().items()})
        return d

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:  # noqa: D102
        bad = [k for k in state if not k.startswith(("actor.", "adaptive."))]
        if bad:
            raise ConfigError("state", bad, "unexpected arrays for a parallel controller")
        self.actor.load_state_dict({k[6:]: v for k, v in state.items() if k.startswith("actor.")})
        self.adaptive.load_state_dict({k[9:]: v for k, v in state.items() if k.startswith("adaptive.")})
