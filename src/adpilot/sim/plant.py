"""The plant interface the engines step, and the pieces of one run both engines share.

A plant is a deterministic model ẋ = f(x, δ) + ω with state [v, r, ψ] (the heading last), no
random state. :class:`Plant` is the interface; :class:`~adpilot.plant.ship.ShipModel` (the linear model
of eqs 24–27) implements it. A new model (e.g. a nonlinear one) implements the same methods and a
``kind``; the engines branch on ``kind``, their callers (``run``, ``sweep``, ``reproduce``) do not
change.

Both engines use :func:`check_run_size`, :func:`setpoint_schedule`, :func:`spawn_generators` and
:func:`discretise` from here, so the step grid, the set-point schedule, the noise and the
discretisation are one implementation.
"""

from __future__ import annotations

import functools
import math
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import ConfigError, check_finite_positive, check_in_range
from ..plant.integrate import zoh_discretise
from .scenarios import Scenario

__all__ = [
    "DT_RANGE_S",
    "HARD_OVER_FRACTION",
    "INTEGRATORS",
    "LIMIT_CYCLE_SWINGS",
    "LOST_AT_END_RAD",
    "LOST_AT_END_RATE_PRIME",
    "LOST_HEADING_RAD",
    "MAX_SEED",
    "MAX_STEPS",
    "MAX_YAW_RATE_PRIME",
    "NON_FINITE",
    "OUT_OF_RANGE",
    "SEA_VALIDITY",
    "STOP_REASONS",
    "Plant",
    "check_run_size",
    "check_seed",
    "discretise",
    "end_event",
    "failure_event",
    "is_lost",
    "leg_target",
    "range_code",
    "setpoint_schedule",
    "spawn_generators",
    "state_limits",
    "stop_event",
]

#: Most integration steps one run may have (≈ 300 MB of memory at the limit; docs/files.md).
MAX_STEPS = 1_000_000
#: Allowed integration steps [s].
DT_RANGE_S = (1e-4, 10.0)
#: Largest seed (seeds are stored as 64-bit integers).
MAX_SEED = 2**63 - 1
#: Integrators: exact zero-order hold, or classical RK4 with the inputs held over the step.
INTEGRATORS = ("zoh", "rk4")


@runtime_checkable
class Plant(Protocol):
    """What an engine needs from a plant (SI units, radians)."""

    #: Engine code of the model ("linear": ẋ = A x + B δ + ω).
    kind: str

    @property
    def rudder_sign(self) -> float:
        """+1 if a positive rudder turns toward positive heading, −1 otherwise."""
        ...

    def derivatives(self, x: np.ndarray, delta: float, w: np.ndarray | None = None) -> np.ndarray:
        """ẋ at state ``x`` [v, r, ψ] with rudder ``delta`` [rad] and disturbance ``w``."""
        ...


def check_seed(seed: object, field: str = "seed") -> int:
    """An integer seed in [0, 2**63 − 1], or a one-line :class:`ConfigError`."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= MAX_SEED:
        raise ConfigError(field, seed, "must be an integer in [0, 2**63 - 1]")
    return int(seed)


def check_run_size(scenario: Scenario, dt: float, control_period_s: float | None = None) -> int:
    """Validate ``dt`` (and the control period) against the scenario; return the number of steps.

    Refuses a ``dt`` outside :data:`DT_RANGE_S`, a run of more than :data:`MAX_STEPS` steps or of
    none, set-points closer together than one step, and a control period that is not a positive
    multiple of ``dt`` or longer than the run, each with a one-line :class:`ConfigError`.
    """
    dt = check_in_range("simulation.dt_s", dt, *DT_RANGE_S)
    n_exact = scenario.duration_s / dt
    if n_exact > MAX_STEPS:
        raise ConfigError(
            "simulation.dt_s",
            dt,
            f"a {scenario.duration_s:g} s run at this step has {n_exact:.3g} steps; at most {MAX_STEPS} are allowed "
            "(use a larger dt or a shorter scenario)",
        )
    n = round(n_exact)
    if n < 1:
        raise ConfigError("simulation.dt_s", dt, f"must be <= the scenario's duration {scenario.duration_s:g} s")
    steps = [round(t / dt) for t, _ in scenario.setpoints]
    for i in range(1, len(steps)):
        if steps[i] <= steps[i - 1] or steps[i] >= n:
            raise ConfigError(
                f"scenario.setpoint[{i}].t_s",
                scenario.setpoints[i][0],
                f"set-points must be at least one step (dt = {dt:g} s) apart and before the end",
            )
    if control_period_s is not None:
        tc = check_finite_positive("controller.control_period_s", control_period_s)
        m_ratio = tc / dt
        m = round(m_ratio)
        if m < 1 or abs(m_ratio - m) > 1e-9 * max(1.0, m_ratio):
            raise ConfigError("controller.control_period_s", tc, f"must be a positive multiple of dt = {dt:g} s")
        if m > n:
            raise ConfigError(
                "controller.control_period_s", tc, f"must be <= the scenario's duration {scenario.duration_s:g} s"
            )
    return n


def spawn_generators(seed: int, n: int = 2) -> list[np.random.Generator]:
    """``n`` independent generators from one seed: [noise, controller, ...]."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


def setpoint_schedule(scenario: Scenario, dt: float, n: int) -> np.ndarray:
    """The heading set-point [rad] at each of the ``n + 1`` step instants (each change on the step grid)."""
    change_steps = [round(ts / dt) for ts, _ in scenario.setpoints]
    ref = np.empty(n + 1)
    for i, (_, h) in enumerate(scenario.setpoints):
        end = change_steps[i + 1] if i + 1 < len(change_steps) else n + 1
        ref[change_steps[i] : end] = h
    return ref


def discretise(plant: Plant, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact ZOH of a linear plant: x⁺ = Φ x + Γ_δ δ + Γ_ω ω. Returns ``(Phi, Gamma_delta, Gamma_w)``.

    The matrix exponential is computed once per (A, B, dt) in a process (a sweep or a tuner runs the
    same plant thousands of times); each call returns fresh copies.
    """
    if plant.kind != "linear":
        raise ConfigError("plant.kind", plant.kind, "the zoh integrator needs a linear plant (use rk4)")
    A = np.ascontiguousarray(plant.A, dtype=float)  # type: ignore[attr-defined]
    B = np.ascontiguousarray(plant.B, dtype=float)  # type: ignore[attr-defined]
    return tuple(x.copy() for x in _discretise_cached(A.tobytes(), B.tobytes(), float(dt)))  # type: ignore[return-value]


@functools.lru_cache(maxsize=256)
def _discretise_cached(a: bytes, b: bytes, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A = np.frombuffer(a).reshape(3, 3)
    B = np.frombuffer(b)
    Phi, G = zoh_discretise(A, np.column_stack([B, np.eye(3)]), dt)
    out = (np.ascontiguousarray(Phi), np.ascontiguousarray(G[:, 0]), np.ascontiguousarray(G[:, 1:]))
    for x in out:
        x.setflags(write=False)
    return out


# ---------------------------------------------------------------------------------------------
# the physical range of a run (both engines: a run that leaves it ends as diverged)
# ---------------------------------------------------------------------------------------------

#: A heading this far [rad] from where the leg was meant to end (the set-point on the unwrapped
#: axis nearest the leg's start) is lost: a full turn past the target. No controller that holds a
#: course turns the ship through a full circle beyond it.
LOST_HEADING_RAD = 2.0 * math.pi
#: The largest nondimensional yaw rate r' = |r| L/U a run may reach. r' = 2 is a turning diameter
#: of one ship length, tighter than any real ship turns; the linear model with a ±35° rudder reaches
#: 5–14 on the fleet's stable hulls; 50 is beyond any hull, so a run there has blown up.
MAX_YAW_RATE_PRIME = 50.0

#: Range codes → what happened (0: inside the range). 1 stops the run; 3 and 4 flag it as diverged.
STOP_REASONS = {1: "non-finite state", 3: "lost the heading", 4: "yaw rate beyond reach"}


def state_limits(length_m: float, speed_mps: float) -> tuple[float, float]:
    """(heading limit [rad], yaw-rate limit [rad/s]) of a run on a hull of this length and speed."""
    return LOST_HEADING_RAD, MAX_YAW_RATE_PRIME * speed_mps / length_m


def leg_target(psi: float, ref: float) -> float:
    """The set-point ``ref`` on the unwrapped heading axis nearest ``psi`` [rad] (the leg's target)."""
    d = (ref - psi + math.pi) % (2.0 * math.pi)
    if d <= 0.0:
        d += 2.0 * math.pi
    return psi + (d - math.pi)


def range_code(v: float, r: float, psi: float, target: float, psi_limit: float, r_limit: float) -> int:
    """0 if the state is inside the physical range, else the stop code of :data:`STOP_REASONS`."""
    if not (math.isfinite(v) and math.isfinite(r) and math.isfinite(psi)):
        return 1
    if abs(psi - target) > psi_limit:
        return 3
    if abs(r) > r_limit:
        return 4
    return 0


#: The words every range event ends with (a run that leaves the range is flagged, not cut short).
OUT_OF_RANGE = "outside the physical range"


def stop_event(code: int, t: float, psi: float, target: float, r: float, r_limit: float) -> str:
    """The event of :func:`range_code` ``code`` at ``t`` (the same text from both engines).

    A non-finite state stops the run; leaving the range (codes 3, 4) flags it as diverged at the
    first time it happens and the run goes on, so its arrays keep their length and every table and
    figure its time axis.
    """
    if code == 1:
        return f"non-finite state at t = {t:.3f} s; run stopped"
    if code == 3:
        return (
            f"diverged at t = {t:.3f} s: lost the heading ({math.degrees(abs(psi - target)):.0f}° from the leg's "
            f"set-point, limit {math.degrees(LOST_HEADING_RAD):.0f}°), {OUT_OF_RANGE}"
        )
    return (
        f"diverged at t = {t:.3f} s: yaw rate {math.degrees(abs(r)):.4g} °/s beyond any hull's reach (limit "
        f"{math.degrees(r_limit):.4g} °/s, r' = {MAX_YAW_RATE_PRIME:g}), {OUT_OF_RANGE}"
    )


#: A run that *ends* this far [rad] from its last leg's set-point is lost (:func:`end_event`): half a
#: turn, further than any settling or overshooting run is at the end of its window.
LOST_AT_END_RAD = math.pi
#: A run that ends turning away from its set-point faster than this nondimensional yaw rate
#: r' = |r| L/U is lost (:func:`end_event`): r' = 1 is a turning diameter of two ship lengths, tighter
#: than a real ship's hard-over turn (tactical diameters are about 2.5–5 L); a run that settles ends
#: with r ≈ 0 and one still converging turns towards its set-point.
LOST_AT_END_RATE_PRIME = 1.0


def end_event(
    states: np.ndarray, reference: np.ndarray, legs, dt: float, length_m: float, speed_mps: float
) -> str | None:
    """The "lost" event of a run that ends running away from its set-point, or None (both engines).

    At the last sample: the heading more than :data:`LOST_AT_END_RAD` (180°) from the last leg's
    set-point (on the unwrapped axis nearest the heading where the leg began, as the engines' range
    check takes it), or turning away from it at r' > :data:`LOST_AT_END_RATE_PRIME`. Such a run ends
    as diverged, with this reason; the text begins with "diverged" so that every count of diverged
    runs counts it, and contains "lost" so that summaries count it on its own.
    """
    n = states.shape[0] - 1
    if n < 1 or not legs:
        return None
    psi, r = float(states[n, 2]), float(states[n, 1])
    if not (math.isfinite(psi) and math.isfinite(r)):
        return None  # a non-finite state has its own event
    k0 = min(n, max(0, round(float(legs[-1][0]) / dt)))
    psi0 = float(states[k0, 2])
    if not math.isfinite(psi0):
        return None
    target = leg_target(psi0, float(reference[n]))
    err = target - psi
    t = n * dt
    if abs(err) > LOST_AT_END_RAD:
        return (
            f"diverged at t = {t:.3f} s (the run's end): lost, the heading {math.degrees(abs(err)):.0f}° from its "
            f"set-point (limit {math.degrees(LOST_AT_END_RAD):.0f}°), turning at {math.degrees(r):.4g} °/s"
        )
    rp = abs(r) * length_m / speed_mps
    if r * err < 0.0 and rp > LOST_AT_END_RATE_PRIME:
        return (
            f"diverged at t = {t:.3f} s (the run's end): lost, turning away from its set-point at "
            f"{math.degrees(abs(r)):.4g} °/s (r' = {rp:.3g}, limit {LOST_AT_END_RATE_PRIME:g}), "
            f"{math.degrees(abs(err)):.0f}° from it"
        )
    return None


def is_lost(run: dict) -> bool:
    """True for a stored run (a mapping with ``status`` and ``reason`` or ``events``) that lost its heading.

    Lost during the run (a full turn from the set-point, :func:`stop_event`) or at its end
    (:func:`end_event`); such a run is also diverged.
    """
    if run.get("status") != "diverged":
        return False
    texts = [str(run.get("reason", "")), *(str(e) for e in run.get("events", []) or [])]
    return any("lost" in t for t in texts)


#: A rudder at or beyond this share of its angle limit is hard over (:func:`limit_cycle_event`).
HARD_OVER_FRACTION = 0.9
#: This many hard-over swings to alternate sides within one leg (three full periods) are a limit cycle.
LIMIT_CYCLE_SWINGS = 6


def limit_cycle_event(rudder: np.ndarray, reference: np.ndarray, dt: float, max_angle_rad: float) -> str | None:
    """The "limit-cycle" event of a run whose rudder swings hard over to alternate sides, or None.

    Within each leg (the set-point constant), the applied rudder's hard-over swings
    (|δ| ≥ :data:`HARD_OVER_FRACTION` × δ_max) are counted each time the side changes; a leg with at
    least :data:`LIMIT_CYCLE_SWINGS` of them (three full periods of a hard-over oscillation) limit-cycles.
    A time-optimal course change swings hard over once each way per leg; a limit cycle keeps doing it.
    The run is not stopped or marked diverged: the event is recorded (both engines) and counted by
    every summary (``runs_limit_cycle``). None for an unlimited rudder.
    """
    if not math.isfinite(max_angle_rad) or rudder.size < 2:
        return None
    hard = HARD_OVER_FRACTION * max_angle_rad
    side = np.where(rudder >= hard, 1, np.where(rudder <= -hard, -1, 0))
    best = np.zeros(0)  # the times of the hard-over swings of the leg with the most of them [s]
    start = 0
    n = rudder.size
    change = np.flatnonzero(np.diff(reference) != 0.0) + 1
    for stop in [*change.tolist(), n]:
        s = side[start:stop]
        k = np.flatnonzero(s)
        if k.size:
            swings = np.concatenate([[k[0]], k[np.flatnonzero(np.diff(s[k]) != 0) + 1]])
            if swings.size > best.size:
                best = (start + swings) * dt
        start = stop
    swings = int(best.size)
    if swings < LIMIT_CYCLE_SWINGS:
        return None
    t0, t1 = float(best[0]), float(best[-1])
    half = float(np.median(np.diff(best)))  # the cycle's half-period (a course change's first swing is longer)
    return (
        f"limit-cycle at t = {t0:.3f} s: the rudder hard over (≥ {HARD_OVER_FRACTION:.0%} of "
        f"{math.degrees(max_angle_rad):.3g}°) to alternate sides {swings} times by t = {t1:.3f} s, "
        f"period ≈ {2 * half:.3g} s"
    )


#: The words a sea-model-validity warning begins with (:func:`adpilot.plant.sea.model_validity`).
SEA_VALIDITY = "sea-model-validity"


def has_event(run: dict, prefix: str) -> bool:
    """True for a stored run (a mapping with ``events``) with an event that begins with ``prefix``."""
    return any(str(e).startswith(prefix) for e in run.get("events", []) or [])


def is_limit_cycle(run: dict) -> bool:
    """True for a stored run whose rudder limit-cycled (:func:`limit_cycle_event`)."""
    return has_event(run, "limit-cycle")


#: What the engines do when a controller returns a non-finite command.
NON_FINITE = "non-finite rudder command: rudder to midships"


def failure_event(t_first: float, reason: str, n_failed: int, n_periods: int) -> str:
    """The event of a controller that could not act in ``n_failed`` periods (``reason``: what, and the safe action)."""
    return f"controller-failure at t = {t_first:.3f} s: {reason} (in {n_failed} of {n_periods} control periods)"
