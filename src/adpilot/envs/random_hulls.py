"""The ``learned`` policy's training task as a Gymnasium environment, for baselines (SB3 SAC).

``adpilot/RandomHulls-v0``: one episode of :func:`adpilot.sim.batched.sample_batch` (a random hull of
the :class:`~adpilot.sim.batched.HullDistribution`, its rudder, noise and one course change) stepped
one control period at a time with the same plant, actuator and estimator arithmetic as the batched
trainer. The agent sees what the ``learned`` policy sees, scaled: the error as a fraction of the
course change, the yaw rate in ship time, the applied effort, the online estimate (α', β', c') of
:func:`adpilot.control.learned.rls_step`, the rudder's swing time in ship time and the course change;
its action is the effort u ∈ [−1, 1]. The reward is −1 for every period outside the ±2 % band (the
settling objective) minus |e|/step (a shaping term), so its return counts what the settling time
counts. ``evaluate`` scores a policy on given episodes with the trainer's score.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from ..control.base import wrap_angle
from ..control.learned import MIN_STEP_RAD, START, lag_step, rls_init, rls_step
from ..sim.batched import BAND, OVERSHOOT_FREE, OVERSHOOT_WEIGHT, HullDistribution, TurnBatch, sample_batch

__all__ = ["RandomHullsEnv", "evaluate"]


class RandomHullsEnv(gym.Env):
    """One random hull and course change per episode (module docstring)."""

    metadata: dict[str, list[str]] = {"render_modes": []}  # noqa: RUF012 - Gymnasium's convention

    def __init__(
        self,
        distribution: HullDistribution | None = None,
        leg_ship_times: float = 10.0,
        estimator: tuple[float, ...] = START,
        episodes: TurnBatch | None = None,
    ) -> None:
        self.dist = distribution or HullDistribution()
        self.leg_ship_times = float(leg_ship_times)
        self.est = np.asarray(estimator, dtype=float)
        self.fixed = episodes
        self._i = 0
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (8,), np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def _load(self, b: TurnBatch, j: int) -> None:
        self.phi, self.gd = b.phi[j], b.gd[j]
        self.xi = b.xi[:, j, :]
        self.dt, self.m = float(b.dt[j]), b.m
        self.h = float(b.period[j]) if b.period is not None else self.dt * self.m
        self.tau = float(b.tau_s[j])
        self.amax, self.rate, self.sign = float(b.amax[j]), float(b.rate[j]), float(b.sign[j])
        self.step_rad = float(b.steps[j, 0])
        self.n = b.leg_periods

    def reset(self, *, seed: int | None = None, options: dict | None = None):  # noqa: D102
        super().reset(seed=seed)
        if self.fixed is not None:
            self._load(self.fixed, self._i % self.fixed.size)
            self._i += 1
        else:
            ss = np.random.SeedSequence(int(self.np_random.integers(2**63)))
            self._load(sample_batch(ss, 1, self.dist, 1, self.leg_ship_times), 0)
        self.x = np.zeros(3)
        self.applied = 0.0
        self.k = 0
        self.theta, self.P = rls_init(self.est)
        self.uf = 0.0
        self.u_now = 0.0
        self.trace: list[float] = [0.0]
        return self._obs(), {}

    def _obs(self) -> np.ndarray:
        e = wrap_angle(self.step_rad - self.x[2])
        step = max(abs(self.step_rad), MIN_STEP_RAD)
        th = self.theta
        trev = 2.0 * self.amax / self.rate / self.tau
        return np.array([e / step, self.x[1] * self.tau, self.u_now, th[0], th[1], th[2], trev, step / math.pi])

    def step(self, action):  # noqa: D102
        u = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], -1.0, 1.0))
        cmd = self.sign * u * self.amax
        r0 = self.x[1]
        u_start = self.u_now
        lim = self.rate * self.dt
        for j in range(self.m):
            target = min(max(cmd, -self.amax), self.amax)
            self.applied += min(max(target - self.applied, -lim), lim)
            (p00, p01, _), (p10, p11, _), (p20, p21, p22) = self.phi  # the engines' arithmetic, term by term
            g0, g1, g2 = self.gd
            x0, x1, x2 = self.xi[self.k * self.m + j]
            v, r, psi = self.x
            a = self.applied
            self.x = np.array(
                [
                    p00 * v + p01 * r + g0 * a + x0,
                    p10 * v + p11 * r + g1 * a + x1,
                    p20 * v + p21 * r + p22 * psi + g2 * a + x2,
                ]
            )
            self.trace.append(float(self.x[2]))
        self.u_now = self.sign * self.applied / self.amax
        u_mean = 0.5 * (u_start + self.u_now)
        uf0 = self.uf
        self.uf = float(lag_step(np.float64(uf0), np.float64(u_mean), np.float64(self.h), np.float64(self.tau),
                                 self.est[9]))  # fmt: skip
        th, P = rls_step(self.theta, self.P, np.float64(0.5 * (uf0 + self.uf)), np.float64(r0),
                         np.float64(self.x[1]), np.float64(self.h), np.float64(self.tau), self.est[7])  # fmt: skip
        if np.all(np.isfinite(th)) and np.all(np.isfinite(P)):
            self.theta, self.P = th, P
        self.k += 1
        e = wrap_angle(self.step_rad - self.x[2])
        band = BAND * abs(self.step_rad)
        reward = -(1.0 if abs(e) >= band else 0.0) - abs(e) / max(abs(self.step_rad), MIN_STEP_RAD)
        lost = not np.all(np.isfinite(self.x)) or abs(self.x[1]) * self.tau > 50.0
        return self._obs(), reward, bool(lost), self.k >= self.n, {}

    def score(self) -> tuple[float, float, bool]:
        """(settling ÷ L/U, overshoot fraction, settled) of the episode so far (the trainer's definitions)."""
        psi = np.asarray(self.trace)
        dev = psi - self.step_rad
        out = np.nonzero(np.abs(dev) >= BAND * abs(self.step_rad))[0]
        n = psi.size - 1
        last = int(out[-1]) - 1 if out.size else -1  # index of the step after which psi was sampled
        ok = last < n - 1
        settle = ((last + 1) * self.dt if ok else n * self.dt) / self.tau
        os_ = max(0.0, float(np.max(dev[1:] * np.sign(self.step_rad)))) / abs(self.step_rad)
        return settle, os_, ok


def evaluate(policy: Any, env: RandomHullsEnv, episodes: int) -> dict[str, float]:
    """Run ``policy(obs) -> action`` on ``episodes`` episodes of ``env``; the trainer's score and its parts."""
    logs, pens, ok = [], [], []
    for _ in range(episodes):
        obs, _ = env.reset()
        done = trunc = False
        while not (done or trunc):
            obs, _, done, trunc, _ = env.step(policy(obs))
        s, o, k = env.score()
        if done:
            s, k = env.n * env.h / env.tau, False
        logs.append(math.log(s))
        pens.append(OVERSHOOT_WEIGHT * min(max(o - OVERSHOOT_FREE, 0.0), 1.0))
        ok.append(k)
    return {
        "score": float(np.mean(np.array(logs) + np.array(pens))),
        "geomean_settling": float(np.exp(np.mean(logs))),
        "settled": float(np.mean(ok)),
    }
