"""The ADHDP agent's options: :class:`ADHDPConfig`, its learning-rate :class:`Schedule`, their limits.

Every deviation of :mod:`adpilot.control.adhdp` from the paper is a named option here with a
documented default; :func:`schedule_at` is the pure schedule both engines run (the compiled kernel
compiles this very function).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..config import config_from_mapping, config_to_dict
from ..errors import ConfigError, check_finite_positive, check_in_range, check_int, check_nonnegative

__all__ = ["ADHDPConfig", "Schedule", "schedule_at"]

CRITIC_FORMS = ("paper", "td")
#: Limits on the network sizes a configuration may ask for (documented in docs/files.md).
MAX_HIDDEN_LAYERS = 4
MAX_HIDDEN_UNITS = 256
ACTOR_OBJECTIVES = ("half-q-squared", "q")
OPTIMIZERS = ("sgd", "adam")
#: Largest replay buffer a configuration may ask for (transitions).
MAX_REPLAY = 1_000_000


@dataclass(frozen=True)
class Schedule:
    """A learning rate decaying exponentially in time from ``initial`` toward ``final``.

    lr(t) = final + (initial − final)·exp(−t/time_constant); ``time_constant = inf`` is constant.
    Time is in seconds for a plant with a control period, or in steps (period 1).
    """

    initial: float = 0.01
    final: float = 0.001
    time_constant: float = math.inf

    def __post_init__(self) -> None:
        check_nonnegative("schedule.initial", self.initial)
        check_nonnegative("schedule.final", self.final)
        tc = self.time_constant
        if isinstance(tc, bool) or not (isinstance(tc, (int, float)) and tc > 0):
            raise ConfigError("schedule.time_constant", self.time_constant, "must be > 0 (inf for constant)")

    def at(self, t: float) -> float:
        """Learning rate at time ``t``."""
        return schedule_at(self.initial, self.final, self.time_constant, t)


def schedule_at(initial: float, final: float, time_constant: float, t: float) -> float:
    """Final + (initial − final)·exp(−t/time_constant); ``initial`` if the time constant is infinite."""
    if math.isinf(time_constant):
        return initial
    return final + (initial - final) * math.exp(-t / time_constant)


@dataclass(frozen=True)
class ADHDPConfig:
    """Options of the ADHDP agent.

    Parameters
    ----------
    critic_hidden, actor_hidden : tuple of int
        Hidden layer sizes (paper: one hidden layer each; sizes not given; Si & Wang use 6).
    init_range : float
        Initial weights uniform in ±init_range.
    critic_bias : bool
        Biases in the critic. Paper: none. Default True: a bias-free critic is an odd function of
        its input and cannot represent a cost ≥ 0.
    actor_bias : bool
        Biases in the actor. Paper: none (default False): an odd actor gives u(0) = 0.
    alpha : float
        Discount α in (0, 1] (eq 2).
    critic_lr, actor_lr : Schedule
        Learning-rate schedules l_c(t), l_a(t) (eqs 8, 15; "decreases to a very small value").
    critic_update : {"paper", "td"}
        Critic update form (module docstring).
    actor_objective : {"half-q-squared", "q"}
        Actor objective (module docstring).
    critic_cycles, actor_cycles : int
        Internal training cycles per step (Si & Wang 2001: N_c, N_a); 1 = one gradient step.
    critic_threshold, actor_threshold : float
        Stop the cycles when |e_c| < critic_threshold, or E_a < actor_threshold.
    grad_clip : float
        Clip each update's gradient to this global norm; 0 = off (paper).
    weight_max_norm : float
        After each update rescale any weight matrix whose Frobenius norm exceeds this; 0 = off.
    exploration_std : Schedule
        Std of Gaussian noise added to the actor's output (then clipped to (−1, 1)); the
        ``initial`` of the default schedule is 0 (none, paper).
    q_limit, weight_limit : float
        |Q| or any |w| beyond these (or non-finite) is divergence.
    replay_size : int
        Transitions kept for experience replay; 0 = learn from the present transition only (paper).
    batch_size : int
        Transitions per minibatch (replay).
    updates_per_step : int
        Minibatch updates per control step (replay).
    learning_starts : int
        Stored transitions before the first update (replay).
    n_step : int
        Steps summed in each return G = Σ_{i<n} α^i γ(t+i) (replay; 1 = TD(0)).
    target_tau : float
        Polyak rate of the target networks, w' ← (1 − τ)w' + τw after each update (replay);
        0 = no target networks.
    utility_scale : float
        The utility is divided by this before learning (normalisation: Q of order 1/(1 − α)).
    optimizer : {"sgd", "adam"}
        Gradient descent (paper) or Adam (β = 0.9, 0.999) with the learning rates as step sizes;
        Adam needs replay.
    twin_critic : bool
        Two critics; the target takes the larger (more pessimistic) cost of the two (Fujimoto et al.
        2018, clipped double Q, for a cost instead of a reward). Replay only.
    policy_delay : int
        Update the actor (and its target) every this many critic updates (TD3). Replay only.
    target_noise : float
        Std of the Gaussian noise, clipped to ±2.5 std, added to the target actor's action (target
        policy smoothing, TD3); 0 = off. Replay only.
    """

    critic_hidden: tuple[int, ...] = (6,)
    actor_hidden: tuple[int, ...] = (6,)
    init_range: float = 0.3
    critic_bias: bool = True
    actor_bias: bool = False
    alpha: float = 0.95
    critic_lr: Schedule = field(default_factory=lambda: Schedule(0.05, 0.005, 100.0))
    actor_lr: Schedule = field(default_factory=lambda: Schedule(0.001, 0.0001, 100.0))
    critic_update: str = "td"
    actor_objective: str = "q"
    critic_cycles: int = 1
    actor_cycles: int = 1
    critic_threshold: float = 0.0
    actor_threshold: float = 0.0
    grad_clip: float = 0.0
    weight_max_norm: float = 0.0
    exploration_std: Schedule = field(default_factory=lambda: Schedule(0.0, 0.0))
    q_limit: float = 1e6
    weight_limit: float = 1e6
    replay_size: int = 0
    batch_size: int = 64
    updates_per_step: int = 1
    learning_starts: int = 256
    n_step: int = 1
    target_tau: float = 0.0
    utility_scale: float = 1.0
    optimizer: str = "sgd"
    twin_critic: bool = False
    policy_delay: int = 1
    target_noise: float = 0.0

    def __post_init__(self) -> None:
        p = "adhdp."
        for name in ("critic_hidden", "actor_hidden"):
            v = getattr(self, name)
            if (
                not isinstance(v, tuple)
                or not v
                or len(v) > MAX_HIDDEN_LAYERS
                or any(isinstance(h, bool) or not isinstance(h, int) or not 1 <= h <= MAX_HIDDEN_UNITS for h in v)
            ):
                raise ConfigError(
                    p + name,
                    v,
                    f"must be a list of 1 to {MAX_HIDDEN_LAYERS} layer sizes, "
                    f"each an integer in [1, {MAX_HIDDEN_UNITS}]",
                )
        check_finite_positive(p + "init_range", self.init_range)
        check_in_range(p + "alpha", self.alpha, 0.0, 1.0, lo_open=True)
        if self.critic_update not in CRITIC_FORMS:
            raise ConfigError(p + "critic_update", self.critic_update, f"must be one of {list(CRITIC_FORMS)}")
        if self.actor_objective not in ACTOR_OBJECTIVES:
            raise ConfigError(p + "actor_objective", self.actor_objective, f"must be one of {list(ACTOR_OBJECTIVES)}")
        check_int(p + "critic_cycles", self.critic_cycles, 1)
        check_int(p + "actor_cycles", self.actor_cycles, 1)
        for name in ("critic_threshold", "actor_threshold", "grad_clip", "weight_max_norm"):
            check_nonnegative(p + name, getattr(self, name))
        check_finite_positive(p + "q_limit", self.q_limit)
        check_finite_positive(p + "weight_limit", self.weight_limit)
        for name in ("critic_bias", "actor_bias"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(p + name, getattr(self, name), "must be true or false")
        check_int(p + "replay_size", self.replay_size, 0, MAX_REPLAY)
        check_int(p + "batch_size", self.batch_size, 1, 4096)
        check_int(p + "updates_per_step", self.updates_per_step, 1, 64)
        check_int(p + "learning_starts", self.learning_starts, 0, MAX_REPLAY)
        check_int(p + "n_step", self.n_step, 1, 1000)
        check_in_range(p + "target_tau", self.target_tau, 0.0, 1.0)
        check_finite_positive(p + "utility_scale", self.utility_scale)
        if self.optimizer not in OPTIMIZERS:
            raise ConfigError(p + "optimizer", self.optimizer, f"must be one of {list(OPTIMIZERS)}")
        if not isinstance(self.twin_critic, bool):
            raise ConfigError(p + "twin_critic", self.twin_critic, "must be true or false")
        check_int(p + "policy_delay", self.policy_delay, 1, 100)
        check_in_range(p + "target_noise", self.target_noise, 0.0, 1.0)
        if self.replay_size == 0:
            for name, off in (
                ("n_step", 1),
                ("target_tau", 0.0),
                ("optimizer", "sgd"),
                ("twin_critic", False),
                ("policy_delay", 1),
                ("target_noise", 0.0),
            ):
                if getattr(self, name) != off:
                    raise ConfigError(p + name, getattr(self, name), "needs experience replay (replay_size > 0)")
        elif self.critic_update != "td":
            raise ConfigError(p + "critic_update", self.critic_update, "replay needs the forward form 'td'")

    @property
    def replay(self) -> bool:
        """True if the agent learns from a replay buffer."""
        return self.replay_size > 0

    def to_dict(self) -> dict[str, Any]:
        """TOML/JSON-ready mapping."""
        return config_to_dict(self)

    @classmethod
    def from_dict(cls, data: Any, where: str = "adhdp") -> ADHDPConfig:
        """Build from a mapping (unknown keys rejected)."""
        if isinstance(data, dict):
            data = dict(data)
            # files written before the period moved to the agent's constructor (saved format 2)
            # carry the copy of the control period that the heading controller always overwrote
            data.pop("period", None)
            for k in ("critic_lr", "actor_lr", "exploration_std"):
                if k in data and isinstance(data[k], dict):
                    data[k] = config_from_mapping(Schedule, data[k], f"{where}.{k}")
        return config_from_mapping(cls, data, where)
