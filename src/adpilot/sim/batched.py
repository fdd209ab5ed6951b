"""A batched heading environment: many random hulls stepped together, for training the ``learned`` policy.

Issue 19. :class:`HullDistribution` is the training distribution: hulls drawn from continuous ranges
of their particulars (length, Froude number, beam, draught, block coefficient, rudder area, centre of
gravity), the control period in the ship's time, the paper's white noise (in ship time) scaled by a
random factor, a steady yaw moment, the rudder of the hull's class or another, and course changes of
random size. It is wider than the benchmark: every fleet hull's ratios lie inside it (tested).

:class:`TurnBatch` holds M such episodes (each a hull, its rudder, its noise and two course changes);
:func:`rollout` runs P coefficient vectors of the ``learned`` policy on all M episodes at once, with
the same noise for every candidate (common random numbers), as numpy arrays of shape (P, M). It
steps the same exact zero-order hold as the reference engine (:func:`adpilot.sim.plant.discretise`),
the actuator of :func:`adpilot.plant.actuator.actuator_step` element-wise (pinned to it by a test),
and the controller's own functions (:func:`adpilot.control.learned.policy_effort`, :func:`rls_step`),
so a trajectory here equals the reference engine's (tested to 1e-9).

A distribution file is TOML (or JSON) with a ``[distribution]`` table of ``name = [low, high]``
pairs (:data:`RANGE_LIMITS` lists the names and what each may be) and ``rudders = [...]``.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..control.base import wrap_angles
from ..control.learned import (
    MIN_STEP_RAD,
    lag_step,
    physical_estimate,
    policy_effort,
    rls_init,
    rls_step,
)
from ..errors import ConfigError

__all__ = [
    "RANGE_LIMITS",
    "HullDistribution",
    "TurnBatch",
    "actuator_steps",
    "load_distribution",
    "rollout",
    "sample_batch",
]

_G = 9.81

#: Each range of a distribution: (hard low, hard high, what it is). A file's ranges must lie inside.
RANGE_LIMITS: dict[str, tuple[float, float, str]] = {
    "length_m": (2.0, 500.0, "hull length L [m] (drawn log-uniform)"),
    "froude": (0.03, 0.8, "Froude number U/√(gL)"),
    "beam_ratio": (0.08, 0.35, "B/L"),
    "draught_ratio": (0.15, 0.6, "T/B"),
    "block_coefficient": (0.35, 0.9, "Cb"),
    "rudder_ratio": (0.005, 0.06, "rudder area / (L·T)"),
    "xg_ratio": (-0.08, 0.05, "x_G / L (positive forward)"),
    "period_factor": (0.1, 5.0, "control period ÷ 0.0125 L/U (the benchmark's 0.25 s on the paper's ship)"),
    "swing_ratio": (0.05, 3.0, "time to swing a ±35° rudder from limit to limit ÷ L/U"),
    "unstable_ratio": (0.5, 1000.0, "a directionally unstable hull's pole time ÷ L/U: at least this"),
    "noise_factor": (0.0, 20.0, "the paper's white noise (in ship time) × this"),
    "bias": (0.0, 0.3, "|steady yaw acceleration| × (L/U)² [-]"),
    "step_deg": (1.0, 180.0, "course change [deg] (drawn log-uniform, either side)"),
}
#: The rudder's angle limit in training [rad] (every preset's).
RUDDER_ANGLE_RAD = math.radians(35.0)


@dataclass(frozen=True)
class HullDistribution:
    """The training distribution (module docstring). Each field but ``name`` is a (low, high) pair.

    In the prime system the linear hull depends on its ratios (B/L, T/B, Cb, rudder area ÷ L·T,
    x_G/L) alone; length and Froude number set the ship time; the rudder enters through its swing
    time in ship time (the fleet's: 0.25–0.85), the loop through its period in ship time. Hulls
    whose unstable pole is faster than ``unstable_ratio``'s low × L/U are drawn again (the fleet's
    most unstable, usv-6, has 4.7).
    """

    length_m: tuple[float, float] = (4.0, 450.0)
    froude: tuple[float, float] = (0.08, 0.65)
    beam_ratio: tuple[float, float] = (0.11, 0.28)
    draught_ratio: tuple[float, float] = (0.2, 0.5)
    block_coefficient: tuple[float, float] = (0.42, 0.86)
    rudder_ratio: tuple[float, float] = (0.009, 0.04)
    xg_ratio: tuple[float, float] = (-0.05, 0.04)
    period_factor: tuple[float, float] = (0.4, 2.0)
    swing_ratio: tuple[float, float] = (0.2, 1.0)
    unstable_ratio: tuple[float, float] = (3.0, 3.0)
    noise_factor: tuple[float, float] = (0.0, 1.5)
    bias: tuple[float, float] = (0.0, 0.02)
    step_deg: tuple[float, float] = (5.0, 180.0)
    #: ``name``: recorded with the policy.
    name: str = "default"

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "name":
                continue
            v = getattr(self, f.name)
            lo_h, hi_h, what = RANGE_LIMITS[f.name]
            where = f"distribution.{f.name}"
            if not isinstance(v, (list, tuple)) or len(v) != 2:
                raise ConfigError(where, v, f"must be a [low, high] pair ({what})")
            for x in v:
                if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                    raise ConfigError(where, v, f"must be two finite numbers ({what})")
            lo, hi = float(v[0]), float(v[1])
            if lo > hi:
                raise ConfigError(where, v, "low must be <= high")
            if lo < lo_h or hi > hi_h:
                raise ConfigError(where, v, f"must lie within [{lo_h:g}, {hi_h:g}] ({what})")
            object.__setattr__(self, f.name, (lo, hi))
        if not isinstance(self.name, str):
            raise ConfigError("distribution.name", self.name, "must be a string")

    def to_dict(self) -> dict[str, Any]:
        """JSON/TOML-ready mapping (lists)."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_mapping(cls, data: Any, where: str = "distribution") -> HullDistribution:
        """From a mapping; an unknown key is a one-line error naming it."""
        if not isinstance(data, dict):
            raise ConfigError(where, data, "must be a table of name = [low, high]")
        allowed = {f.name for f in fields(cls)}
        for k in data:
            if k not in allowed:
                raise ConfigError(f"{where}.{k}", data[k], f"unknown key; allowed: {sorted(allowed)}")
        return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in data.items()})


def load_distribution(path: str | Path) -> HullDistribution:
    """A distribution file: TOML with a ``[distribution]`` table, or JSON (module docstring)."""
    from ..io import load_toml, read_limited

    p = str(path)
    if p.endswith(".json"):
        try:
            data = json.loads(read_limited(p, "distribution").decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ConfigError("--distribution", p, f"not valid JSON ({exc.__class__.__name__})") from None
        if isinstance(data, dict) and "distribution" in data:
            data = data["distribution"]
    else:
        data = load_toml(p, "distribution", ("distribution",))["distribution"]
    return HullDistribution.from_mapping(data)


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi)))) if lo < hi else lo


def _uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi)) if lo < hi else lo


def sample_hull(rng: np.random.Generator, dist: HullDistribution, max_tries: int = 200):
    """(ShipParticulars, ShipModel, rudder rate [rad/s]) of one hull; hulls the model refuses are drawn again."""
    from ..plant.ship.model import ShipModel
    from ..plant.ship.particulars import ShipParticulars
    from ..plant.ship.timescale import time_scales

    last = None
    for _ in range(max_tries):
        L = _log_uniform(rng, *dist.length_m)
        fn = _uniform(rng, *dist.froude)
        B = L * _uniform(rng, *dist.beam_ratio)
        T = B * _uniform(rng, *dist.draught_ratio)
        cb = _uniform(rng, *dist.block_coefficient)
        U = fn * math.sqrt(_G * L)
        swing = _uniform(rng, *dist.swing_ratio)
        ar = L * T * _uniform(rng, *dist.rudder_ratio)
        xg = L * _uniform(rng, *dist.xg_ratio)
        try:
            p = ShipParticulars(L, B, T, cb, cb * L * B * T, U, ar, xg_m=xg)
            model = ShipModel(p)
            n = model.nomoto
            if not (math.isfinite(n.K) and math.isfinite(n.T) and n.K != 0.0):
                raise ConfigError("ship", n.K, "no rudder effect")
            if time_scales(model).unstable_pole_time_s < dist.unstable_ratio[0] * L / U:
                raise ConfigError("ship", xg, "too unstable")
        except ConfigError as exc:
            last = exc
            continue
        return p, model, 2.0 * RUDDER_ANGLE_RAD / (swing * L / U)
    raise ConfigError("distribution", dist.name, f"no usable hull in {max_tries} draws (last: {last})")


@dataclass
class TurnBatch:
    """M episodes of the batched environment (module docstring); every array's first axis is M."""

    phi: np.ndarray  # (M, 3, 3)
    gd: np.ndarray  # (M, 3)
    xi: np.ndarray  # (n_sub, M, 3): the noise's and the steady moment's contribution to each step
    dt: np.ndarray  # (M,)
    m: int  # steps per control period
    tau_s: np.ndarray  # (M,) L/U [s]
    amax: np.ndarray  # (M,) rudder angle limit [rad]
    rate: np.ndarray  # (M,) rudder rate limit [rad/s]
    sign: np.ndarray  # (M,) rudder sign
    steps: np.ndarray  # (M, legs) signed course changes [rad]
    leg_periods: int  # control periods per leg
    names: list[str] = field(default_factory=list)
    period: np.ndarray | None = None  # (M,) control period [s] (default dt·m)

    @property
    def size(self) -> int:
        """M."""
        return int(self.tau_s.size)

    @property
    def legs(self) -> int:
        """Course changes per episode."""
        return int(self.steps.shape[1])


def sample_batch(
    seed_seq: np.random.SeedSequence,
    n: int,
    dist: HullDistribution,
    legs: int = 2,
    leg_ship_times: float = 10.0,
    period_factor: float = 1.0,
    steps_per_period: int = 5,
) -> TurnBatch:
    """M = ``n`` random episodes from ``dist``: hulls, rudders, noise and course changes from ``seed_seq``.

    Each episode is ``legs`` course changes, each held ``leg_ship_times`` × L/U; the control period
    is ``period_factor`` × 0.0125 L/U for every episode of the batch (the trainer draws it per batch
    from the distribution's range), ``steps_per_period`` integration steps each.
    """
    from ..plant.disturbance import DISTURBANCE_PRESETS
    from ..plant.ship.timescale import check_sampling, time_scaled_noise
    from .plant import discretise

    hull_ss, noise_ss = seed_seq.spawn(2)
    rng = np.random.default_rng(hull_ss)
    leg_periods = round(leg_ship_times / (0.0125 * period_factor))
    n_sub = legs * leg_periods * steps_per_period
    phi = np.empty((n, 3, 3))
    gd = np.empty((n, 3))
    gws = np.empty((n, 3, 3))
    sig = np.empty((n, 3))
    bias = np.empty(n)
    dt = np.empty(n)
    per = np.empty(n)
    tau = np.empty(n)
    amax = np.empty(n)
    rate = np.empty(n)
    sign = np.empty(n)
    steps = np.empty((n, legs))
    names = []
    default = DISTURBANCE_PRESETS["default"]
    for j in range(n):
        while True:
            p, model, rudder_rate = sample_hull(rng, dist)
            ts = p.length_m / p.speed_mps
            h = 0.0125 * ts * period_factor
            d = h / steps_per_period
            try:
                check_sampling(model, d, h)
            except ConfigError:
                continue
            break
        P, G, Gw = discretise(model, d)
        phi[j], gd[j], gws[j], dt[j], tau[j], per[j] = P, G, Gw, d, ts, h
        amax[j] = RUDDER_ANGLE_RAD
        rate[j] = rudder_rate
        sign[j] = model.rudder_sign
        noise = time_scaled_noise(default, p)
        sig[j] = noise.sigma * _uniform(rng, *dist.noise_factor) / math.sqrt(d)
        bias[j] = _uniform(rng, *dist.bias) * (1.0 if rng.random() < 0.5 else -1.0) / (ts * ts)
        for i in range(legs):
            steps[j, i] = math.radians(_log_uniform(rng, *dist.step_deg)) * (1.0 if rng.random() < 0.5 else -1.0)
        names.append(
            f"L={p.length_m:.1f} m, B/L={p.beam_m / p.length_m:.3f}, T/B={p.draught_m / p.beam_m:.3f}, "
            f"Cb={p.block_coefficient:.2f}, xg/L={p.xg_m / p.length_m:+.3f}, "
            f"swing={2 * RUDDER_ANGLE_RAD / rudder_rate / ts:.2f}"
        )
    nrng = np.random.default_rng(noise_ss)
    w = nrng.standard_normal((n_sub, n, 3)) * sig[None, :, :]
    w[:, :, 1] += bias[None, :]
    xi = np.einsum("mij,kmj->kmi", gws, w)
    return TurnBatch(phi, gd, xi, dt, steps_per_period, tau, amax, rate, sign, steps, leg_periods, names, per)


def actuator_steps(applied: np.ndarray, command: np.ndarray, dt: np.ndarray, amax: np.ndarray, rate: np.ndarray):
    """:func:`adpilot.plant.actuator.actuator_step` element-wise (no servo lag: the presets have none)."""
    target = np.clip(command, -amax, amax)
    lim = rate * dt
    return applied + np.clip(target - applied, -lim, lim)


#: Score of an overshoot beyond OVERSHOOT_FREE (fraction of the step), per unit fraction, added to ln(settling).
OVERSHOOT_FREE = 0.05
OVERSHOOT_WEIGHT = 3.0
BAND = 0.02


def rollout(params: np.ndarray, batch: TurnBatch, learning: bool = True, trace: bool = False) -> dict[str, np.ndarray]:
    """Run P coefficient vectors (``params`` (P, 10)) on every episode of ``batch`` (module docstring).

    Returns ``settling`` (P, M, legs) in units of L/U (the leg's window if it never settles),
    ``overshoot`` (P, M, legs) as a fraction of the step, ``settled`` (P, M, legs) bool, ``activity``
    (P, M, legs) the rudder's travel in each leg's last quarter (the course held) in full rudder
    angles per L/U (not scored: how hard the policy works the rudder), ``score``
    (P,) the mean of ln(settling) plus the overshoot penalty (lower is better), ``transitions``
    (the number of control periods stepped, P·M·legs·leg_periods); with ``trace``, ``heading``
    (P, M, steps + 1) [rad] and ``rudder`` (P, M, steps) [rad], every integration step.
    """
    params = np.asarray(params, dtype=float)
    Pn, M, legs, lp, m = params.shape[0], batch.size, batch.legs, batch.leg_periods, batch.m
    pp = params[:, None, :]  # (P, 1, 9): broadcast over the episodes
    tau = batch.tau_s[None, :]
    trev = np.where(np.isinf(batch.rate), 0.0, 2.0 * batch.amax / batch.rate)[None, :]
    phi, gd, dt = batch.phi, batch.gd, batch.dt
    p00, p01, p10, p11 = phi[:, 0, 0], phi[:, 0, 1], phi[:, 1, 0], phi[:, 1, 1]
    p20, p21, p22 = phi[:, 2, 0], phi[:, 2, 1], phi[:, 2, 2]
    g0, g1, g2 = gd[:, 0], gd[:, 1], gd[:, 2]
    h = batch.period if batch.period is not None else dt * m
    v = np.zeros((Pn, M))
    r = np.zeros((Pn, M))
    psi = np.zeros((Pn, M))
    applied = np.zeros((Pn, M))
    theta, Pc = rls_init(params[:, None, :], (Pn, M))
    lf = params[:, None, 7]
    u_now = np.zeros((Pn, M))
    uf = np.zeros((Pn, M))
    llag = params[:, None, 9]
    settling = np.empty((Pn, M, legs))
    overshoot = np.empty((Pn, M, legs))
    settled = np.empty((Pn, M, legs), dtype=bool)
    activity = np.empty((Pn, M, legs))
    target = np.zeros(M)
    start = 0.0
    big = 50.0 / tau  # the engines' yaw-rate limit r' = 50
    dead = np.zeros((Pn, M), dtype=bool)
    r_prev = None
    u_mean = None
    if trace:
        tr_psi = np.zeros((Pn, M, legs * lp * m + 1))
        tr_rud = np.zeros((Pn, M, legs * lp * m))
    for leg in range(legs):
        start = target
        step = batch.steps[:, leg]
        target = start + step
        band = BAND * np.abs(step)
        last_out = np.full((Pn, M), -1)
        leg_step = np.maximum(np.abs(wrap_angles(target - psi)), MIN_STEP_RAD)  # what the controller sees
        peak = np.zeros((Pn, M))
        travel = np.zeros((Pn, M))  # the rudder's travel in the leg's last quarter [rad]
        k_hold = lp - lp // 4
        for k in range(lp):
            e = wrap_angles(target - psi)
            if r_prev is not None:
                uf0 = uf
                uf = lag_step(uf0, u_mean, h, tau, llag)
            if r_prev is not None and learning:
                th, Pn_ = rls_step(theta, Pc, 0.5 * (uf0 + uf), r_prev, r, h, tau, lf)
                ok = np.all(np.isfinite(th), axis=-1) & np.all(np.isfinite(Pn_), axis=(-1, -2))
                theta = np.where(ok[..., None], th, theta)
                Pc = np.where(ok[..., None, None], Pn_, Pc)
            a, b, c = physical_estimate(theta, tau)
            u = policy_effort(e, r, u_now, a, b, c, tau, trev, pp, leg_step)
            cmd = batch.sign * u * batch.amax
            cmd = np.where(dead, 0.0, cmd)
            u_start = u_now
            r_prev = r
            kk = (leg * lp + k) * m
            for j in range(m):
                a_prev = applied
                applied = actuator_steps(applied, cmd, dt, batch.amax, batch.rate)
                if k >= k_hold:
                    travel = travel + np.abs(applied - a_prev)
                x = batch.xi[kk + j]
                v, r, psi = (
                    p00 * v + p01 * r + g0 * applied + x[:, 0],
                    p10 * v + p11 * r + g1 * applied + x[:, 1],
                    p20 * v + p21 * r + p22 * psi + g2 * applied + x[:, 2],
                )
                dev = psi - target
                out = np.abs(dev) >= band
                last_out = np.where(out, k * m + j, last_out)
                peak = np.maximum(peak, dev * np.sign(step))
                if trace:
                    tr_psi[:, :, kk + j + 1] = psi
                    tr_rud[:, :, kk + j] = applied
            u_now = batch.sign * applied / batch.amax
            u_mean = 0.5 * (u_start + u_now)
            bad = ~np.isfinite(r) | (np.abs(r) > big)
            if bad.any():
                dead |= bad
                v, r, psi = (np.where(bad, 0.0, x) for x in (v, r, psi))
        n_samples = lp * m
        ok = (last_out < n_samples - 1) & ~dead
        t_set = (last_out + 1) * dt[None, :] / tau
        window = n_samples * dt[None, :] / tau
        settling[:, :, leg] = np.where(ok, t_set, window)
        overshoot[:, :, leg] = np.maximum(peak, 0.0) / np.abs(step)
        settled[:, :, leg] = ok
        hold_time = (lp - k_hold) * m * dt[None, :] / tau
        activity[:, :, leg] = travel / batch.amax[None, :] / hold_time
    pen = OVERSHOOT_WEIGHT * np.clip(overshoot - OVERSHOOT_FREE, 0.0, 1.0)
    score = np.mean(np.log(settling) + pen, axis=(1, 2))
    extra = {"heading": tr_psi, "rudder": tr_rud} if trace else {}
    return {
        **extra,
        "settling": settling,
        "overshoot": overshoot,
        "settled": settled,
        "activity": activity,
        "score": score,
        "transitions": Pn * M * legs * lp,
    }


def batch_of(
    models: list, rudders: list, steps_deg: list, leg_periods: int, periods_s: list, steps_per_period: int = 5
):
    """A :class:`TurnBatch` of given hulls (linear :class:`~adpilot.plant.ship.model.ShipModel`) in calm water.

    ``rudders``: :class:`~adpilot.plant.actuator.RudderLimits` (finite angle and rate); ``steps_deg``:
    per hull, its signed course changes [deg]; ``periods_s``: per hull, the control period [s].
    What the tests pin :func:`rollout` to the reference engine with.
    """
    from .plant import discretise

    n = len(models)
    legs = len(steps_deg[0])
    phi = np.empty((n, 3, 3))
    gd = np.empty((n, 3))
    for j, model in enumerate(models):
        phi[j], gd[j], _ = discretise(model, periods_s[j] / steps_per_period)
    return TurnBatch(
        phi,
        gd,
        np.zeros((legs * leg_periods * steps_per_period, n, 3)),
        np.array([h / steps_per_period for h in periods_s]),
        steps_per_period,
        np.array([m.particulars.length_m / m.particulars.speed_mps for m in models]),
        np.array([r.max_angle_rad for r in rudders]),
        np.array([r.max_rate_radps for r in rudders]),
        np.array([m.rudder_sign for m in models]),
        np.radians(np.array(steps_deg, dtype=float)),
        leg_periods,
        period=np.array(periods_s, dtype=float),
    )
