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

Experience replay (``replay_size`` > 0, for training from random weights; all off by default, the
paper's agent learns from the present transition only): transitions go into a ring buffer as
n-step returns (``n_step``) of the utility divided by ``utility_scale``; every step
``updates_per_step`` minibatches of ``batch_size`` are drawn once ``learning_starts`` transitions
are stored; the critic regresses on y = G + α^n Q'(x', u'(x')) with target networks Q', u'
tracking the live ones by Polyak averaging (``target_tau``; 0 = the live networks give the target);
the optimiser is plain gradient descent (the paper's) or Adam (``optimizer``). The actor minimises
the critic's Q (or ½Q²) on the sampled states, its gradient through ∂Q/∂u as in eq (15).

Three modules, one idea each: :mod:`.adhdp_config` (the options, :class:`ADHDPConfig`, and the
learning-rate :class:`Schedule`), :mod:`.adhdp_math` (the per-step and batch math as pure functions
on dicts of arrays: :func:`critic_value`, :func:`critic_td_step`, :func:`critic_paper_step`,
:func:`actor_step`, the batch gradients, Adam, Polyak, n-step returns, and the replay buffer) and
this one (the agent, which holds the state and calls them). Every name is importable from here.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError, check_finite_positive
from .adhdp_config import (
    ACTOR_OBJECTIVES,
    CRITIC_FORMS,
    MAX_HIDDEN_LAYERS,
    MAX_HIDDEN_UNITS,
    MAX_REPLAY,
    OPTIMIZERS,
    ADHDPConfig,
    Schedule,
    schedule_at,
)
from .adhdp_math import (
    ADAM_BETAS,
    ADAM_EPS,
    ReplayBuffer,
    UpdateOptions,
    _apply,
    _clip,
    _finite_and_bounded,
    actor_batch_grads,
    actor_step,
    adam_step,
    critic_batch_grads,
    critic_paper_step,
    critic_td_step,
    critic_value,
    n_step_return,
    polyak,
)
from .networks import Params, mlp_backward, mlp_forward, mlp_init

__all__ = [
    "ACTOR_OBJECTIVES",
    "ADAM_BETAS",
    "ADAM_EPS",
    "CRITIC_FORMS",
    "MAX_HIDDEN_LAYERS",
    "MAX_HIDDEN_UNITS",
    "MAX_REPLAY",
    "OPTIMIZERS",
    "ADHDPAgent",
    "ADHDPConfig",
    "ReplayBuffer",
    "Schedule",
    "UpdateOptions",
    "actor_batch_grads",
    "actor_step",
    "adam_step",
    "critic_batch_grads",
    "critic_paper_step",
    "critic_td_step",
    "critic_value",
    "n_step_return",
    "polyak",
    "schedule_at",
]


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
