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
        self.diverged = False
        self.diverged_reason = ""
        self.time = 0.0
        self.begin_episode()

    def begin_episode(self, rng: np.random.Generator | None = None) -> None:
        """Forget the previous transition (weights and time are kept); ``rng`` replaces the exploration generator."""
        if rng is not None:
            self.rng = rng
        self._q_prev = None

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
        reason = ""
        if not (math.isfinite(q_after) and abs(q_after) <= c.q_limit):
            reason = (
                f"|Q| = {abs(q_after):.3g} exceeds q_limit {c.q_limit:g}"
                if math.isfinite(q_after)
                else "Q is not finite"
            )
        elif not (_finite_and_bounded(self.critic, c.weight_limit) and _finite_and_bounded(self.actor, c.weight_limit)):
            reason = f"a weight is non-finite or exceeds weight_limit {c.weight_limit:g}"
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
        """Weights as ``critic.W0``, …, ``actor.W0``, … and the agent time."""
        d = {f"critic.{k}": v.copy() for k, v in self.critic.items()}
        d.update({f"actor.{k}": v.copy() for k, v in self.actor.items()})
        d["time"] = np.array(self.time)
        return d

    def expected_shapes(self) -> dict[str, tuple[int, ...]]:
        """The shape of every array of :meth:`state_dict` for this configuration."""
        c = self.cfg
        shapes: dict[str, tuple[int, ...]] = {"time": ()}
        for net, sizes, bias in (
            ("critic", (self.n_state + self.n_action, *c.critic_hidden, 1), c.critic_bias),
            ("actor", (self.n_state, *c.actor_hidden, self.n_action), c.actor_bias),
        ):
            for i in range(len(sizes) - 1):
                shapes[f"{net}.W{i}"] = (sizes[i + 1], sizes[i])
                if bias:
                    shapes[f"{net}.b{i}"] = (sizes[i + 1],)
        return shapes

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore weights (shapes are checked against the configuration)."""
        shapes = self.expected_shapes()
        if set(state) != set(shapes):
            missing = sorted(set(shapes) - set(state))
            extra = sorted(set(state) - set(shapes))
            raise ConfigError("state", f"missing {missing}, unexpected {extra}", "arrays must match the configuration")
        for k, shp in shapes.items():
            a = np.asarray(state[k], dtype=float)
            if a.shape != shp:
                raise ConfigError(f"state.{k}", a.shape, f"must have shape {shp}")
            if not np.all(np.isfinite(a)):
                raise ConfigError(f"state.{k}", "non-finite", "weights must be finite")
        self.critic = {
            k.split(".", 1)[1]: np.array(v, dtype=float) for k, v in state.items() if k.startswith("critic.")
        }
        self.actor = {k.split(".", 1)[1]: np.array(v, dtype=float) for k, v in state.items() if k.startswith("actor.")}
        self.time = float(state["time"])
        self.diverged = False
        self.begin_episode()
