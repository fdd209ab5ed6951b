"""The ADHDP agent's math as pure functions on dicts of arrays, and its replay buffer (paper eqs 3–16).

Q(x, u) (eqs 3–6), the critic's paper (eqs 7–8) and TD steps, the actor's step (eqs 14–15), the
minibatch gradients of the replay variant, Adam, Polyak averaging, n-step returns, and the ring
buffer of transitions; :class:`~adpilot.control.adhdp.ADHDPAgent` holds the state and calls them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..errors import ConfigError
from .networks import Params, mlp_backward, mlp_forward

__all__ = [
    "ADAM_BETAS",
    "ADAM_EPS",
    "ReplayBuffer",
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
]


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
