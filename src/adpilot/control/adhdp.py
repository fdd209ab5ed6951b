r"""Action-dependent heuristic dynamic programming (ADHDP), paper Section 2 (eqs 2–16).

A plant-agnostic agent (:class:`ADHDPAgent`) with a critic Q(x, u) (eqs 3–6) and an action network
u(x) (eqs 9–13), both bipolar-sigmoid MLPs trained online by gradient descent every step.

Critic update forms (``critic_update``):

``"paper"``
    Eqs (7)–(8) exactly as printed: e_c(t) = αQ(t) − [Q(t−1) − γ(t)], Δw_c = −l_c e_c α ∂Q(t)/∂w_c,
    with Q(t−1) the value stored at the previous step. It moves Q(t) toward [Q(t−1) − γ(t)]/α: a
    backward recursion with gain 1/α > 1, which diverges (paper-reading.md §4; a test asserts it).
``"td"``
    The forward temporal difference: e_c = Q(x_{t−1}, u_{t−1}) − [γ(t) + αQ(x_t, u_t)], with the
    target held fixed during the step and the gradient through Q(t−1) (semi-gradient TD(0)). Q then
    estimates the discounted cost-to-go Σ α^k γ(t+k) of eq (2).

Actor objectives (``actor_objective``):

``"half-q-squared"``
    Eq (14): E_a = ½Q², Δw_a = −l_a Q ∂Q/∂u ∂u/∂w_a (eq 15). Once Q < 0 its direction reverses.
``"q"``
    Minimise Q itself (eq 16, u* = argmin Q): Δw_a = −l_a ∂Q/∂u ∂u/∂w_a.

Every deviation from the paper is a named option of :class:`ADHDPConfig` with a documented
default: biases, input scaling (in the heading controller), internal training cycles with error
thresholds (Si & Wang 2001), learning-rate schedules in seconds, exploration noise, gradient
clipping, weight normalisation, and the warm start of the actor. Divergence (non-finite or
exploding Q or weights) is detected: learning stops, the last finite weights are kept, and the
agent reports it (``diverged``), never silently.

Why one module of ~950 lines: the agent's online and replay updates, the pure batch functions they
call (critic and actor gradients, Adam, Polyak, n-step returns), the replay buffer and
``state_dict`` share one state layout (the arrays a saved controller holds); they change together.

Experience replay (``replay_size`` > 0, for training from random weights; all off by default, the
paper's agent learns from the present transition only): transitions go into a ring buffer as
n-step returns (``n_step``) of the utility divided by ``utility_scale``; every step
``updates_per_step`` minibatches of ``batch_size`` are drawn once ``learning_starts`` transitions
are stored; the critic regresses on y = G + α^n Q'(x', u'(x')) with target networks Q', u'
tracking the live ones by Polyak averaging (``target_tau``; 0 = the live networks give the target);
the optimiser is plain gradient descent (the paper's) or Adam (``optimizer``). The actor minimises
the critic's Q (or ½Q²) on the sampled states, its gradient through ∂Q/∂u as in eq (15).

The per-step math is in pure functions (:func:`critic_value`, :func:`critic_td_step`,
:func:`critic_paper_step`, :func:`actor_step`) on dicts of arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from ..config import config_from_mapping, config_to_dict
from ..errors import ConfigError, check_finite_positive, check_in_range, check_int, check_nonnegative
from .networks import Params, mlp_backward, mlp_forward, mlp_init

__all__ = [
    "ADHDPAgent",
    "ADHDPConfig",
    "Schedule",
    "UpdateOptions",
    "actor_step",
    "critic_paper_step",
    "critic_td_step",
    "critic_value",
    "schedule_at",
]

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


# ---------------------------------------------------------------------------------------------
# pure per-step math
# ---------------------------------------------------------------------------------------------


def critic_value(pc: Params, x: np.ndarray, u: np.ndarray) -> tuple[float, list[np.ndarray]]:
    """Q(x, u) (eqs 3–6) and the forward cache."""
    q, acts = mlp_forward(pc, np.concatenate([x, u]), "linear")
    return float(q[0]), acts


class UpdateOptions(NamedTuple):
    """How one network update runs (Si & Wang 2001 cycles, plus our stabilisers).

    Attributes
    ----------
    cycles : int
        Internal training cycles (N_c or N_a); 1 = one gradient step.
    threshold : float
        Stop the cycles when |e_c| < threshold (critic) or E_a < threshold (actor).
    clip : float
        Clip each gradient to this global norm; 0 = off.
    max_norm : float
        Rescale any weight array whose norm exceeds this after the step; 0 = off.
    """

    cycles: int = 1
    threshold: float = 0.0
    clip: float = 0.0
    max_norm: float = 0.0


def _clip(grads: Params, clip: float) -> Params:
    if clip <= 0.0:
        return grads
    norm = math.sqrt(sum(float(np.sum(g * g)) for g in grads.values()))
    if norm > clip:
        s = clip / norm
        return {k: g * s for k, g in grads.items()}
    return grads


def _apply(p: Params, grads: Params, lr: float, max_norm: float) -> Params:
    out = {k: p[k] - lr * grads[k] for k in p}
    if max_norm > 0.0:
        for k, w in out.items():
            n = float(np.linalg.norm(w))
            if n > max_norm:
                out[k] = w * (max_norm / n)
    return out


def _critic_regress(
    pc: Params, x: np.ndarray, u: np.ndarray, scale: float, target: float, lr: float, opts: UpdateOptions
) -> tuple[Params, float]:
    """Gradient descent on ½e_c², e_c = scale·Q(x, u) − target (fixed); both critic forms are this."""
    e_c = 0.0
    for _ in range(opts.cycles):
        q, acts = critic_value(pc, x, u)
        e_c = scale * q - target
        if abs(e_c) < opts.threshold:
            break
        grads, _ = mlp_backward(pc, acts, np.array([e_c * scale]), "linear")
        pc = _apply(pc, _clip(grads, opts.clip), lr, opts.max_norm)
    return pc, e_c


def critic_td_step(
    pc: Params, x_prev: np.ndarray, u_prev: np.ndarray, target: float, lr: float, opts: UpdateOptions
) -> tuple[Params, float]:
    """Forward-TD critic update toward a fixed ``target`` = γ(t) + αQ(t). Returns (params, e_c)."""
    return _critic_regress(pc, x_prev, u_prev, 1.0, target, lr, opts)


def critic_paper_step(
    pc: Params,
    x: np.ndarray,
    u: np.ndarray,
    q_prev: float,
    utility: float,
    alpha: float,
    lr: float,
    opts: UpdateOptions,
) -> tuple[Params, float]:
    """Eqs (7)–(8) as printed: e_c = αQ(t) − [Q(t−1) − γ(t)], Δw = −l_c e_c α ∂Q(t)/∂w."""
    return _critic_regress(pc, x, u, alpha, q_prev - utility, lr, opts)


def actor_step(
    pa: Params, pc: Params, x: np.ndarray, objective: str, lr: float, opts: UpdateOptions
) -> tuple[Params, float]:
    """Actor update through the critic (eqs 14–15 or argmin Q). Returns (params, E_a)."""
    n_u = 0
    e_a = 0.0
    for _ in range(opts.cycles):
        u, a_acts = mlp_forward(pa, x, "bipolar")
        n_u = u.size
        q, c_acts = critic_value(pc, x, u)
        _, dq_dinput = mlp_backward(pc, c_acts, np.array([1.0]), "linear")
        dq_du = dq_dinput[-n_u:]
        if objective == "half-q-squared":
            e_a = 0.5 * q * q
            dl_du = q * dq_du
        else:
            e_a = q
            dl_du = dq_du
        if e_a < opts.threshold:
            break
        grads, _ = mlp_backward(pa, a_acts, dl_du, "bipolar")
        pa = _apply(pa, _clip(grads, opts.clip), lr, opts.max_norm)
    return pa, e_a


def critic_batch_grads(pc: Params, xs: np.ndarray, us: np.ndarray, targets: np.ndarray) -> tuple[Params, float]:
    """Gradient of the mean ½(Q(x, u) − y)² over a minibatch (targets y held fixed), and that loss."""
    q, acts = mlp_forward(pc, np.concatenate([xs, us], axis=1), "linear")
    e = q[:, 0] - targets
    grads, _ = mlp_backward(pc, acts, (e / e.size)[:, None], "linear")
    return grads, 0.5 * float(np.mean(e * e))


def actor_batch_grads(pa: Params, pc: Params, xs: np.ndarray, objective: str) -> tuple[Params, float]:
    """Gradient of the actor objective (mean Q, or mean ½Q²) over states ``xs`` through ∂Q/∂u (eq 15)."""
    u, a_acts = mlp_forward(pa, xs, "bipolar")
    q, c_acts = mlp_forward(pc, np.concatenate([xs, u], axis=1), "linear")
    n = xs.shape[0]
    _, dq_dinput = mlp_backward(pc, c_acts, np.full((n, 1), 1.0 / n), "linear")
    dq_du = dq_dinput[:, -u.shape[1] :]
    if objective == "half-q-squared":
        return mlp_backward(pa, a_acts, q * dq_du, "bipolar")[0], 0.5 * float(np.mean(q * q))
    return mlp_backward(pa, a_acts, dq_du, "bipolar")[0], float(np.mean(q))


ADAM_BETAS = (0.9, 0.999)
ADAM_EPS = 1e-8


def adam_step(
    p: Params, grads: Params, m: Params, v: Params, t: int, lr: float, max_norm: float = 0.0
) -> tuple[Params, Params, Params]:
    """One Adam step (Kingma & Ba 2015) of step size ``lr`` at step count ``t`` ≥ 1; returns (p, m, v)."""
    b1, b2 = ADAM_BETAS
    m = {k: b1 * m[k] + (1 - b1) * grads[k] for k in p}
    v = {k: b2 * v[k] + (1 - b2) * grads[k] * grads[k] for k in p}
    c1, c2 = 1 - b1**t, 1 - b2**t
    step = {k: (m[k] / c1) / (np.sqrt(v[k] / c2) + ADAM_EPS) for k in p}
    return _apply(p, step, lr, max_norm), m, v


def polyak(target: Params, live: Params, tau: float) -> Params:
    """W' ← (1 − τ)w' + τw for every array."""
    return {k: (1.0 - tau) * target[k] + tau * live[k] for k in target}


def n_step_return(utilities: list[float], alpha: float) -> float:
    """Σ_i α^i γ_i of the given utilities (oldest first)."""
    g = 0.0
    for u in reversed(utilities):
        g = u + alpha * g
    return g


class ReplayBuffer:
    """Ring buffer of (x, u, G, x', discount) transitions; discount = α^k (0 at a failure)."""

    def __init__(self, capacity: int, n_state: int, n_action: int) -> None:
        self.capacity = capacity
        self.x = np.zeros((capacity, n_state))
        self.u = np.zeros((capacity, n_action))
        self.g = np.zeros(capacity)
        self.x1 = np.zeros((capacity, n_state))
        self.disc = np.zeros(capacity)
        self.count = 0  # transitions ever stored
        self.size = 0

    def push(self, x: np.ndarray, u: np.ndarray, g: float, x1: np.ndarray, disc: float) -> None:
        """Store one transition (the oldest is overwritten when full)."""
        i = self.count % self.capacity
        self.x[i], self.u[i], self.g[i], self.x1[i], self.disc[i] = x, u, g, x1, disc
        self.count += 1
        self.size = min(self.size + 1, self.capacity)

    def sample(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
        """``n`` transitions drawn uniformly with replacement."""
        idx = rng.integers(0, self.size, n)
        return self.x[idx], self.u[idx], self.g[idx], self.x1[idx], self.disc[idx]

    def arrays(self) -> dict[str, np.ndarray]:
        """The stored rows, oldest first, as arrays (for saving)."""
        if self.size < self.capacity:
            order = np.arange(self.size)
        else:
            order = (np.arange(self.capacity) + self.count) % self.capacity
        return {
            "x": self.x[order].copy(),
            "u": self.u[order].copy(),
            "g": self.g[order].copy(),
            "x1": self.x1[order].copy(),
            "disc": self.disc[order].copy(),
            "count": np.array(float(self.count)),
        }

    def load(self, d: dict[str, np.ndarray]) -> None:
        """Restore from :meth:`arrays` (the buffer keeps its capacity)."""
        n = d["g"].shape[0]
        if n > self.capacity:
            raise ConfigError("state.replay", n, f"holds more transitions than replay_size {self.capacity}")
        for name, shape in (("x", self.x.shape[1:]), ("u", self.u.shape[1:]), ("x1", self.x1.shape[1:])):
            if d[name].shape != (n, *shape):
                raise ConfigError(f"state.replay.{name}", d[name].shape, f"must have shape {(n, *shape)}")
        if d["disc"].shape != (n,):
            raise ConfigError("state.replay.disc", d["disc"].shape, f"must have shape {(n,)}")
        count = float(d["count"])
        if count < n or count != int(count):
            raise ConfigError("state.replay.count", count, f"must be an integer ≥ {n}")
        self.count = int(count)
        self.size = n
        # stored oldest first: put row j where push would have put it
        start = (self.count - n) % self.capacity
        idx = (start + np.arange(n)) % self.capacity
        self.x[idx], self.u[idx], self.g[idx], self.x1[idx], self.disc[idx] = d["x"], d["u"], d["g"], d["x1"], d["disc"]


def _finite_and_bounded(p: Params, limit: float) -> bool:
    return all(np.all(np.isfinite(w)) and float(np.max(np.abs(w))) <= limit for w in p.values())


# ---------------------------------------------------------------------------------------------
# the agent
# ---------------------------------------------------------------------------------------------


class ADHDPAgent:
    """ADHDP agent for any state and action dimension and any utility.

    Call :meth:`act` with a state to get an action in (−1, 1)^m, and :meth:`learn` with each
    transition (x(t−1), u(t−1), γ(t), x(t)). The agent owns one generator (exploration), given at
    :meth:`reset`. ``period`` is the time one step advances the schedules (the control period in s
    for a plant; 1 to count steps): it belongs to the loop, not to the configuration.
    """

    def __init__(self, config: ADHDPConfig, n_state: int, n_action: int, period: float = 1.0) -> None:
        self.cfg = config
        self.period = check_finite_positive("period", period)
        self.n_state = int(n_state)
        self.n_action = int(n_action)
        self.critic: Params = {}
        self.actor: Params = {}
        self.rng: np.random.Generator | None = None  # given at reset (or begin_episode): never a hidden default
        self.diverged = False
        self.diverged_reason = ""
        self.time = 0.0
        self._q_prev: float | None = None
        #: Optional replacement of the warm start's Adam loop (the compiled engine sets its kernel,
        #: pinned to this loop by a test); ``None`` runs the readable NumPy loop below.
        self.fit_backend = None
        # replay (cfg.replay): the buffer, target networks, Adam moments, pending n-step transitions
        self.buffer: ReplayBuffer | None = None
        self.critic_target: Params = {}
        self.critic2: Params = {}
        self.critic2_target: Params = {}
        self.actor_target: Params = {}
        self.adam: dict[str, Params] = {}
        self.updates = 0
        self._pending: list[tuple[np.ndarray, np.ndarray, float]] = []
        self._last_x: np.ndarray | None = None

    # -- life cycle ------------------------------------------------------------------------------
    def reset(self, rng: np.random.Generator) -> None:
        """Random initial weights from ``rng`` (which is kept for exploration), time 0."""
        c = self.cfg
        self.rng = rng
        self.critic = mlp_init(
            rng, (self.n_state + self.n_action, *c.critic_hidden, 1), bias=c.critic_bias, init_range=c.init_range
        )
        self.actor = mlp_init(
            rng, (self.n_state, *c.actor_hidden, self.n_action), bias=c.actor_bias, init_range=c.init_range
        )
        if c.replay and c.twin_critic:  # drawn after the others: configurations without it keep their weights
            self.critic2 = mlp_init(
                rng, (self.n_state + self.n_action, *c.critic_hidden, 1), bias=c.critic_bias, init_range=c.init_range
            )
        self.diverged = False
        self.diverged_reason = ""
        self.time = 0.0
        self._reset_replay()
        self.begin_episode()

    def _reset_replay(self) -> None:
        c = self.cfg
        self._pending = []
        self._last_x = None
        self.updates = 0
        if not c.replay:
            return
        self.buffer = ReplayBuffer(c.replay_size, self.n_state, self.n_action)
        self.critic_target = {k: v.copy() for k, v in self.critic.items()}
        self.actor_target = {k: v.copy() for k, v in self.actor.items()}
        self.critic2_target = {k: v.copy() for k, v in self.critic2.items()}
        self.adam = {
            f"{net}.{mom}": {k: np.zeros_like(v) for k, v in getattr(self, net).items()}
            for net in self._trained_nets()
            for mom in ("m", "v")
        }

    def _trained_nets(self) -> tuple[str, ...]:
        return ("critic", "actor", "critic2") if self.cfg.replay and self.cfg.twin_critic else ("critic", "actor")

    def begin_episode(self, rng: np.random.Generator | None = None) -> None:
        """Forget the previous transition (weights and time are kept); ``rng`` replaces the exploration generator.

        With replay, the transitions still waiting for their n-step return are stored with the
        shorter return they have, bootstrapped from the last state seen.
        """
        if rng is not None:
            self.rng = rng
        self._q_prev = None
        self._flush_pending()

    def _flush_pending(self, terminal: bool = False) -> None:
        a = self.cfg.alpha
        while self._pending and self.buffer is not None and self._last_x is not None:
            x0, u0, _ = self._pending[0]
            utils = [g for _, _, g in self._pending]
            disc = 0.0 if terminal else a ** len(utils)
            self.buffer.push(x0, u0, n_step_return(utils, a), self._last_x, disc)
            self._pending.pop(0)
        self._pending = []

    # -- acting -----------------------------------------------------------------------------------
    def policy(self, x: np.ndarray) -> np.ndarray:
        """The actor's output u(x) ∈ (−1, 1)^m, no exploration."""
        u, _ = mlp_forward(self.actor, x, "bipolar")
        return u

    def act(self, x: np.ndarray) -> np.ndarray:
        """Action with exploration noise (if configured), clipped to (−1, 1)."""
        u = self.policy(x)
        std = self.cfg.exploration_std.at(self.time)
        if std > 0.0 and not self.diverged:
            if self.rng is None:
                raise RuntimeError("exploration needs a generator: call reset(rng) or begin_episode(rng) first")
            u = np.clip(u + std * self.rng.standard_normal(u.shape), -0.999, 0.999)
        return u

    def q(self, x: np.ndarray, u: np.ndarray) -> float:
        """Critic output Q(x, u)."""
        return critic_value(self.critic, x, u)[0]

    # -- learning ---------------------------------------------------------------------------------
    def learn(
        self, x_prev: np.ndarray, u_prev: np.ndarray, utility: float, x: np.ndarray, terminal: bool = False
    ) -> dict[str, float]:
        """One online learning step. Returns diagnostics (Q, e_c, E_a, learning rates, diverged).

        ``terminal`` marks a failure at x: the TD target is then γ alone.
        """
        c = self.cfg
        self.time += self.period
        if self.diverged:
            nan = math.nan
            return {
                "q": nan,
                "critic_error": nan,
                "actor_error": nan,
                "critic_lr": nan,
                "actor_lr": nan,
                "diverged": 1.0,
            }
        lc, la = c.critic_lr.at(self.time), c.actor_lr.at(self.time)
        if c.replay:
            return self._learn_replay(x_prev, u_prev, utility, x, terminal, lc, la)
        u_now = self.policy(x)
        old_c, old_a = self.critic, self.actor
        copts = UpdateOptions(c.critic_cycles, c.critic_threshold, c.grad_clip, c.weight_max_norm)
        aopts = UpdateOptions(c.actor_cycles, c.actor_threshold, c.grad_clip, c.weight_max_norm)
        if c.critic_update == "td":
            q_now = 0.0 if terminal else self.q(x, u_now)
            self.critic, e_c = critic_td_step(self.critic, x_prev, u_prev, utility + c.alpha * q_now, lc, copts)
        else:
            q_prev = self._q_prev if self._q_prev is not None else self.q(x_prev, u_prev)
            self.critic, e_c = critic_paper_step(self.critic, x, u_now, q_prev, utility, c.alpha, lc, copts)
        self.actor, e_a = actor_step(self.actor, self.critic, x, c.actor_objective, la, aopts)
        q_after = self.q(x, self.policy(x))
        self._q_prev = q_after
        reason = self._divergence(q_after)
        if reason:
            self.critic, self.actor = old_c, old_a
            self.diverged = True
            self.diverged_reason = f"diverged at t = {self.time:g}: {reason}; learning stopped"
            return {
                "q": q_after,
                "critic_error": e_c,
                "actor_error": e_a,
                "critic_lr": lc,
                "actor_lr": la,
                "diverged": 1.0,
            }
        return {"q": q_after, "critic_error": e_c, "actor_error": e_a, "critic_lr": lc, "actor_lr": la, "diverged": 0.0}

    def _divergence(self, q_after: float) -> str:
        """Why the agent has diverged after an update ("" if it has not): Q or a weight out of bounds."""
        c = self.cfg
        if not (math.isfinite(q_after) and abs(q_after) <= c.q_limit):
            return (
                f"|Q| = {abs(q_after):.3g} exceeds q_limit {c.q_limit:g}"
                if math.isfinite(q_after)
                else "Q is not finite"
            )
        nets = [self.critic, self.actor, *([self.critic2] if self.critic2 else [])]
        if not all(_finite_and_bounded(p, c.weight_limit) for p in nets):
            return f"a weight is non-finite or exceeds weight_limit {c.weight_limit:g}"
        return ""

    def _learn_replay(
        self,
        x_prev: np.ndarray,
        u_prev: np.ndarray,
        utility: float,
        x: np.ndarray,
        terminal: bool,
        lc: float,
        la: float,
    ) -> dict[str, float]:
        """Store the transition (as an n-step return) and run the minibatch updates (module docstring)."""
        c = self.cfg
        buf = self.buffer
        assert buf is not None
        self._pending.append((np.array(x_prev, dtype=float), np.array(u_prev, dtype=float), utility / c.utility_scale))
        self._last_x = np.array(x, dtype=float)
        if terminal:
            self._flush_pending(terminal=True)
        elif len(self._pending) >= c.n_step:
            x0, u0, _ = self._pending[0]
            g = n_step_return([u for _, _, u in self._pending], c.alpha)
            buf.push(x0, u0, g, self._last_x, c.alpha**c.n_step)
            self._pending.pop(0)
        nan = math.nan
        out = {"q": nan, "critic_error": nan, "actor_error": nan, "critic_lr": lc, "actor_lr": la, "diverged": 0.0}
        if buf.size < max(c.learning_starts, 1):
            return out
        if self.rng is None:
            raise RuntimeError("replay needs a generator: call reset(rng) or begin_episode(rng) first")
        names = ("critic", "actor", "critic2", "critic_target", "actor_target", "critic2_target")
        old = ({n: getattr(self, n) for n in names}, dict(self.adam), self.updates)
        use_target = c.target_tau > 0.0
        loss_c = loss_a = nan
        for _ in range(c.updates_per_step):
            xs, us, gs, x1s, disc = buf.sample(self.rng, c.batch_size)
            pa_t = self.actor_target if use_target else self.actor
            u1, _ = mlp_forward(pa_t, x1s, "bipolar")
            if c.target_noise > 0.0:
                lim = 2.5 * c.target_noise
                eps = np.clip(c.target_noise * self.rng.standard_normal(u1.shape), -lim, lim)
                u1 = np.clip(u1 + eps, -0.999, 0.999)
            xu1 = np.concatenate([x1s, u1], axis=1)
            q1 = mlp_forward(self.critic_target if use_target else self.critic, xu1, "linear")[0][:, 0]
            if c.twin_critic:
                q1b = mlp_forward(self.critic2_target if use_target else self.critic2, xu1, "linear")[0][:, 0]
                q1 = np.maximum(q1, q1b)
            y = gs + disc * q1
            self.updates += 1
            gc, loss_c = critic_batch_grads(self.critic, xs, us, y)
            self.critic = self._step("critic", self.critic, _clip(gc, c.grad_clip), lc)
            if c.twin_critic:
                gc2, _ = critic_batch_grads(self.critic2, xs, us, y)
                self.critic2 = self._step("critic2", self.critic2, _clip(gc2, c.grad_clip), lc)
            delayed = self.updates % c.policy_delay == 0
            if delayed:
                ga, loss_a = actor_batch_grads(self.actor, self.critic, xs, c.actor_objective)
                self.actor = self._step("actor", self.actor, _clip(ga, c.grad_clip), la)
            if use_target:
                self.critic_target = polyak(self.critic_target, self.critic, c.target_tau)
                if c.twin_critic:
                    self.critic2_target = polyak(self.critic2_target, self.critic2, c.target_tau)
                if delayed:
                    self.actor_target = polyak(self.actor_target, self.actor, c.target_tau)
        q_after = self.q(x, self.policy(x))
        reason = self._divergence(q_after)
        if reason:
            for n, v in old[0].items():
                setattr(self, n, v)
            self.adam, self.updates = old[1], old[2]
            self.diverged = True
            self.diverged_reason = f"diverged at t = {self.time:g}: {reason}; learning stopped"
            out["diverged"] = 1.0
        out.update(q=q_after, critic_error=math.sqrt(2.0 * loss_c), actor_error=loss_a)
        return out

    def _step(self, net: str, p: Params, grads: Params, lr: float) -> Params:
        """One optimiser step of network ``net`` (its Adam moments are kept in ``self.adam``)."""
        c = self.cfg
        if c.optimizer == "adam":
            p, self.adam[f"{net}.m"], self.adam[f"{net}.v"] = adam_step(
                p, grads, self.adam[f"{net}.m"], self.adam[f"{net}.v"], self.updates, lr, c.weight_max_norm
            )
            return p
        return _apply(p, grads, lr, c.weight_max_norm)

    # -- warm start ---------------------------------------------------------------------------------
    def warm_start(self, xs: np.ndarray, targets: np.ndarray, iterations: int = 400, lr: float = 0.05) -> float:
        """Fit the actor to ``targets`` (n, m) on states ``xs`` (n, d) by full-batch Adam.

        A named deviation from the paper (option ``warm_start`` of the heading controller): it gives
        the actor a prior on the control direction. Returns the final RMS error.
        """
        if self.fit_backend is not None:
            self.actor, rms = self.fit_backend(self.actor, xs, targets, iterations, lr)
            return rms
        p = self.actor
        m = {k: np.zeros_like(v) for k, v in p.items()}
        v2 = {k: np.zeros_like(v) for k, v in p.items()}
        b1, b2, eps = 0.9, 0.999, 1e-8
        rms = math.nan
        n = len(xs)
        for it in range(1, iterations + 1):
            u, acts = mlp_forward(p, xs, "bipolar")
            d = u - targets
            rms = math.sqrt(float(np.sum(d * d)) / n)
            g_tot, _ = mlp_backward(p, acts, d, "bipolar")
            for k in p:
                g = g_tot[k] / n
                m[k] = b1 * m[k] + (1 - b1) * g
                v2[k] = b2 * v2[k] + (1 - b2) * g * g
                mh = m[k] / (1 - b1**it)
                vh = v2[k] / (1 - b2**it)
                p = {**p, k: p[k] - lr * mh / (np.sqrt(vh) + eps)}
        self.actor = p
        return rms

    # -- state ------------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, np.ndarray]:
        """Weights as ``critic.W0``, …, ``actor.W0``, … and the agent time.

        With replay also the target networks (``critic_target.*``, ``actor_target.*``), the Adam
        moments (``adam.critic.m.*``, …), the update count, the buffer (``replay.*``, its stored rows
        oldest first) and the transitions waiting for their n-step return (``pending.*``), so that
        training resumes exactly.
        """
        d = {f"critic.{k}": v.copy() for k, v in self.critic.items()}
        d.update({f"actor.{k}": v.copy() for k, v in self.actor.items()})
        d["time"] = np.array(self.time)
        if self.cfg.replay and self.buffer is not None:
            d.update({f"critic_target.{k}": v.copy() for k, v in self.critic_target.items()})
            d.update({f"actor_target.{k}": v.copy() for k, v in self.actor_target.items()})
            if self.cfg.twin_critic:
                d.update({f"critic2.{k}": v.copy() for k, v in self.critic2.items()})
                d.update({f"critic2_target.{k}": v.copy() for k, v in self.critic2_target.items()})
            for name, p in self.adam.items():
                d.update({f"adam.{name}.{k}": v.copy() for k, v in p.items()})
            d["updates"] = np.array(float(self.updates))
            d.update({f"replay.{k}": v for k, v in self.buffer.arrays().items()})
            k = len(self._pending)
            d["pending.x"] = np.array([p[0] for p in self._pending]).reshape(k, self.n_state)
            d["pending.u"] = np.array([p[1] for p in self._pending]).reshape(k, self.n_action)
            d["pending.g"] = np.array([p[2] for p in self._pending], dtype=float).reshape(k)
            last = self._last_x if self._last_x is not None else np.zeros(0)
            d["pending.last_x"] = np.array(last, dtype=float)
        return d

    def clear_replay(self) -> None:
        """Empty the replay buffer and the pending transitions (e.g. before shipping a trained controller)."""
        if self.buffer is not None:
            self.buffer = ReplayBuffer(self.cfg.replay_size, self.n_state, self.n_action)
        self._pending = []
        self._last_x = None

    def _net_shapes(self) -> dict[str, tuple[int, ...]]:
        c = self.cfg
        shapes: dict[str, tuple[int, ...]] = {}
        for net, sizes, bias in (
            ("critic", (self.n_state + self.n_action, *c.critic_hidden, 1), c.critic_bias),
            ("actor", (self.n_state, *c.actor_hidden, self.n_action), c.actor_bias),
        ):
            for i in range(len(sizes) - 1):
                shapes[f"{net}.W{i}"] = (sizes[i + 1], sizes[i])
                if bias:
                    shapes[f"{net}.b{i}"] = (sizes[i + 1],)
        return shapes

    def expected_shapes(self) -> dict[str, tuple[int, ...]]:
        """The shape of every fixed-size array of :meth:`state_dict` for this configuration.

        (The replay buffer and the pending transitions, ``replay.*`` and ``pending.*``, vary in
        length and are checked by :meth:`load_state_dict`.)
        """
        nets = self._net_shapes()
        shapes: dict[str, tuple[int, ...]] = {"time": (), **nets}
        if self.cfg.replay:
            for k, shp in nets.items():
                net, rest = k.split(".", 1)
                for name in (net, "critic2") if net == "critic" and self.cfg.twin_critic else (net,):
                    if name == "critic2":
                        shapes[f"critic2.{rest}"] = shp
                    shapes[f"{name}_target.{rest}"] = shp
                    shapes[f"adam.{name}.m.{rest}"] = shp
                    shapes[f"adam.{name}.v.{rest}"] = shp
            shapes["updates"] = ()
        return shapes

    VARIABLE_ARRAYS = (
        *("replay.x", "replay.u", "replay.g", "replay.x1", "replay.disc", "replay.count"),
        *("pending.x", "pending.u", "pending.g", "pending.last_x"),
    )

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore weights (shapes are checked against the configuration).

        A file without the replay arrays (e.g. a shipped controller whose buffer was cleared, or one
        saved without replay) starts with an empty buffer; weights and targets are restored.
        """
        shapes = self.expected_shapes()
        variable = set(self.VARIABLE_ARRAYS) if self.cfg.replay else set()
        fixed = {k: v for k, v in state.items() if k not in variable}
        if set(fixed) != set(shapes):
            missing = sorted(set(shapes) - set(fixed))
            extra = sorted(set(fixed) - set(shapes))
            raise ConfigError("state", f"missing {missing}, unexpected {extra}", "arrays must match the configuration")
        for k, shp in shapes.items():
            a = np.asarray(state[k], dtype=float)
            if a.shape != shp:
                raise ConfigError(f"state.{k}", a.shape, f"must have shape {shp}")
            if not np.all(np.isfinite(a)):
                raise ConfigError(f"state.{k}", "non-finite", "weights must be finite")

        def net(prefix: str) -> Params:
            return {k[len(prefix) :]: np.array(v, dtype=float) for k, v in state.items() if k.startswith(prefix)}

        self.critic = net("critic.")
        self.actor = net("actor.")
        self.time = float(state["time"])
        self.diverged = False
        self._reset_replay()
        if self.cfg.replay:
            self.critic_target = net("critic_target.")
            self.actor_target = net("actor_target.")
            if self.cfg.twin_critic:
                self.critic2 = net("critic2.")
                self.critic2_target = net("critic2_target.")
            for name in self.adam:
                self.adam[name] = net(f"adam.{name}.")
            self.updates = int(float(state["updates"]))
            rep = {k.split(".", 1)[1]: np.asarray(state[k], dtype=float) for k in variable if k.startswith("replay.")}
            if rep and self.buffer is not None:
                if len(rep) != 6:
                    raise ConfigError("state.replay", sorted(rep), "must hold x, u, g, x1, disc and count")
                self.buffer.load(rep)
            pend = {k: np.asarray(state[k], dtype=float) for k in variable if k.startswith("pending.")}
            if pend:
                px, pu, pg = pend.get("pending.x"), pend.get("pending.u"), pend.get("pending.g")
                last = pend.get("pending.last_x")
                if px is None or pu is None or pg is None or last is None:
                    raise ConfigError("state.pending", sorted(pend), "must hold x, u, g and last_x")
                k = pg.shape[0] if pg.ndim == 1 else -1
                if k < 0 or px.shape != (k, self.n_state) or pu.shape != (k, self.n_action):
                    raise ConfigError("state.pending", [px.shape, pu.shape, pg.shape], "shapes do not match")
                if last.shape not in ((0,), (self.n_state,)) or (k and last.shape == (0,)):
                    raise ConfigError("state.pending.last_x", last.shape, f"must have shape ({self.n_state},)")
                self._pending = [(px[i].copy(), pu[i].copy(), float(pg[i])) for i in range(k)]
                self._last_x = last.copy() if last.size else None
        self._q_prev = None
