r"""Free-running manoeuvring trials: the 35° turning circle and the 10°/10° and 20°/20° zig-zags.

Run on any hull, linear (:class:`~adpilot.plant.ship.ShipModel`, sailing at constant speed) or
nonlinear (:class:`~adpilot.plant.ship.nonlinear.NonlinearShip`, losing speed in the turn), with
the rudder servo of a preset (angle and rate limits, :func:`~adpilot.plant.actuator.actuator_step`),
RK4 at step ``dt``, in calm water, from the straight-course trim at the approach speed. Each is
checked against the IMO Standards for Ship Manoeuvrability (resolution MSC.137(76), 2002):

- turning ability (35° rudder): advance ≤ 4.5 L, tactical diameter ≤ 5 L;
- initial turning ability (10° rudder): ≤ 2.5 L travelled when the heading has changed 10°;
- yaw checking (10°/10° zig-zag): first overshoot ≤ 10° if L/V < 10 s, ≤ 5 + ½ L/V [deg] for
  10–30 s, ≤ 20° for ≥ 30 s; second overshoot ≤ 25°, 17.5 + 0.75 L/V, 40° in the same bands;
  (20°/20° zig-zag): first overshoot ≤ 25°.

Definitions (ITTC 7.5-04-02-01): advance and transfer are the displacement along and across the
approach course when the heading has changed 90°; the tactical diameter the transfer at 180°;
overshoot angles the heading beyond the execute heading after each rudder reversal. Crossing
times are interpolated linearly between steps. A zig-zag whose heading runs more than 180° past the
execute heading is stopped there (``ran_away``: the rudder cannot check the yaw; an overshoot not
reached is NaN, and fails its criterion).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ConfigError, check_in_range
from ..plant.actuator import RudderLimits, actuator_step
from ..plant.integrate import rk4_step
from ..plant.ship.nonlinear import NonlinearShip, kinematics

__all__ = [
    "TRIALS",
    "TrialRun",
    "TrialsResult",
    "imo_criteria",
    "run_trials",
    "trial_derivatives",
    "turning_circle",
    "zigzag",
]

#: The trials: name → (kind, rudder angle [deg], execute heading [deg]).
TRIALS = {
    "turning-35": ("turn", 35.0, 0.0),
    "zigzag-10": ("zigzag", 10.0, 10.0),
    "zigzag-20": ("zigzag", 20.0, 20.0),
}


@dataclass(frozen=True)
class TrialRun:
    """One trial's time series (SI, radians) and its measures."""

    name: str
    t: np.ndarray
    states: np.ndarray  # [v, r, ψ, u, x, y]
    rudder: np.ndarray
    measures: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class TrialsResult:
    """The trials of one hull and their IMO verdicts."""

    ship: str
    model: str
    length_m: float
    speed_mps: float
    runs: tuple[TrialRun, ...]
    criteria: tuple[dict[str, Any], ...]

    def summary(self) -> dict[str, Any]:
        """JSON-ready: each trial's measures and each criterion."""
        return {
            "ship": self.ship,
            "model": self.model,
            "length_m": self.length_m,
            "speed_mps": self.speed_mps,
            "L_over_V_s": self.length_m / self.speed_mps,
            "trials": {r.name: r.measures for r in self.runs},
            "imo_msc137": list(self.criteria),
            "imo_all_met": all(c["met"] for c in self.criteria),
        }


def trial_derivatives(plant: Any):
    """f(x, δ) over the 6 states [v, r, ψ, u, x, y] of any hull (a linear one keeps u = U)."""
    if isinstance(plant, NonlinearShip):
        return lambda x, d: plant.derivatives(x, d)
    A, B = plant.A, plant.B
    U = plant.particulars.speed_mps

    def f(x: np.ndarray, d: float) -> np.ndarray:
        lin = A @ x[:3] + B * d
        _, xd, yd = kinematics(U, x[0], x[1], x[2])
        return np.array([lin[0], lin[1], lin[2], 0.0, xd, yd])

    return f


def _start(plant: Any) -> tuple[np.ndarray, float]:
    if isinstance(plant, NonlinearShip):
        return plant.initial_state(0.0), plant.trim[1]
    return np.array([0.0, 0.0, 0.0, plant.particulars.speed_mps, 0.0, 0.0]), 0.0


def _cross(t: np.ndarray, h: np.ndarray, level: float, what: np.ndarray) -> float:
    """``what`` where the rising series ``h`` first reaches ``level`` (linear interpolation; nan if never)."""
    idx = np.nonzero(h >= level)[0]
    if idx.size == 0:
        return math.nan
    i = int(idx[0])
    if i == 0:
        return float(what[0])
    f = (level - h[i - 1]) / (h[i] - h[i - 1])
    return float(what[i - 1] + f * (what[i] - what[i - 1]))


def turning_circle(
    plant: Any, rudder: RudderLimits, dt: float, angle_deg: float = 35.0, turns: float = 2.0
) -> TrialRun:
    """The turning circle to starboard (positive heading) at ``angle_deg`` of rudder, for ``turns`` turns."""
    f = trial_derivatives(plant)
    sign = plant.rudder_sign
    L, U0 = plant.particulars.length_m, plant.particulars.speed_mps
    x, applied = _start(plant)
    cmd = sign * math.radians(angle_deg)
    t_max = 400.0 * L / U0
    n_max = int(t_max / dt)
    T, X, D = [0.0], [x.copy()], [applied]
    psi_end = 2.0 * math.pi * turns
    for k in range(n_max):
        applied = actuator_step(
            applied, cmd, dt, rudder.max_angle_rad, rudder.max_rate_radps, rudder.servo_time_constant_s
        )
        x = rk4_step(f, x, applied, dt)
        T.append((k + 1) * dt)
        X.append(x.copy())
        D.append(applied)
        if not np.all(np.isfinite(x)):
            break
        if x[2] >= psi_end:
            break
    t, S, R = np.array(T), np.array(X), np.array(D)
    psi = S[:, 2]
    adv = _cross(t, psi, math.pi / 2, S[:, 4])
    tr = _cross(t, psi, math.pi / 2, S[:, 5])
    tac = _cross(t, psi, math.pi, S[:, 5])
    # steady turn: the last full turn
    last = psi >= psi[-1] - 2.0 * math.pi
    Us = np.hypot(S[-1, 3], S[-1, 0])
    rs = S[-1, 1]
    meas = {
        "rudder_deg": angle_deg,
        "advance_m": adv,
        "transfer_m": tr,
        "tactical_diameter_m": tac,
        "advance_L": adv / L,
        "transfer_L": tr / L,
        "tactical_diameter_L": tac / L,
        "time_to_90_s": _cross(t, psi, math.pi / 2, t),
        "time_to_180_s": _cross(t, psi, math.pi, t),
        "steady_diameter_L": float(np.ptp(S[last, 5]) / L) if psi[-1] >= 2 * math.pi else math.nan,
        "steady_speed_mps": float(Us),
        "steady_speed_ratio": float(Us / U0),
        "steady_yaw_rate_degps": math.degrees(rs),
        "steady_yaw_rate_prime": float(rs * L / Us) if Us > 0 else math.nan,
        "steady_drift_deg": math.degrees(math.atan2(-S[-1, 0], S[-1, 3])),
        "completed": bool(psi[-1] >= psi_end),
    }
    return TrialRun(f"turning-{angle_deg:g}", t, S, R, meas)


def zigzag(plant: Any, rudder: RudderLimits, dt: float, angle_deg: float, execute_deg: float) -> TrialRun:
    """The ``angle_deg``/``execute_deg`` zig-zag, starboard first, to the third overshoot."""
    f = trial_derivatives(plant)
    sign = plant.rudder_sign
    L, U0 = plant.particulars.length_m, plant.particulars.speed_mps
    x, applied = _start(plant)
    ex = math.radians(execute_deg)
    delta = math.radians(angle_deg)
    direction = 1.0
    rev_k: list[int] = []
    n_max = int(200.0 * L / U0 / dt)
    T, X, D = [0.0], [x.copy()], [applied]
    dist = 0.0
    dist_at_ex = math.nan
    ran_away = False
    for k in range(n_max):
        h = x[2]
        if abs(h) > math.pi + ex:  # a half turn past the execute heading: the rudder cannot check the yaw
            ran_away = True
            break
        if (direction > 0 and h >= ex) or (direction < 0 and h <= -ex):
            direction = -direction
            rev_k.append(k)
            if len(rev_k) > 3:
                break
        cmd = sign * direction * delta
        applied = actuator_step(
            applied, cmd, dt, rudder.max_angle_rad, rudder.max_rate_radps, rudder.servo_time_constant_s
        )
        x_new = rk4_step(f, x, applied, dt)
        dist += math.hypot(x_new[4] - x[4], x_new[5] - x[5])
        if math.isnan(dist_at_ex) and x_new[2] >= ex:
            dist_at_ex = dist
        x = x_new
        T.append((k + 1) * dt)
        X.append(x.copy())
        D.append(applied)
        if not np.all(np.isfinite(x)):
            break
    t = np.array(T)
    S = np.array(X)
    over: list[float] = []
    t_check = math.nan
    for i, k0 in enumerate(rev_k[:3]):  # the extremum between reversal i and the next
        k1 = rev_k[i + 1] if i + 1 < len(rev_k) else len(t) - 1
        seg = S[k0 : k1 + 1, 2] * (1.0 if i % 2 == 0 else -1.0)
        j = int(np.argmax(seg))
        if j == len(seg) - 1 and i + 1 >= len(rev_k):
            break  # still turning at the end of the run: no overshoot measured
        over.append(math.degrees(seg[j]) - execute_deg)
        if i == 0:
            t_check = float(t[k0 + j] - t[k0])
    reversals = [float(t[k]) for k in rev_k]
    meas = {
        "rudder_deg": angle_deg,
        "execute_deg": execute_deg,
        "first_overshoot_deg": over[0] if len(over) > 0 else math.nan,
        "second_overshoot_deg": over[1] if len(over) > 1 else math.nan,
        "third_overshoot_deg": over[2] if len(over) > 2 else math.nan,
        "initial_turning_time_s": reversals[0] if reversals else math.nan,
        "distance_at_execute_L": dist_at_ex / L,
        "time_to_check_yaw_s": t_check,
        "completed": len(over) >= 3,
        "ran_away": ran_away,
    }
    return TrialRun(f"zigzag-{angle_deg:g}", t, S, np.array(D), meas)


def imo_criteria(runs: dict[str, TrialRun], length_m: float, speed_mps: float) -> list[dict[str, Any]]:
    """Each MSC.137(76) criterion: measured value, limit, met (module docstring)."""
    lv = length_m / speed_mps
    if lv < 10.0:
        os1, os2 = 10.0, 25.0
    elif lv < 30.0:
        os1, os2 = 5.0 + 0.5 * lv, 17.5 + 0.75 * lv
    else:
        os1, os2 = 20.0, 40.0
    rows = []

    def add(name: str, value: float, limit: float, unit: str) -> None:
        met = bool(value <= limit)  # NaN (never reached: the heading ran away) fails
        rows.append({"criterion": name, "value": value, "limit": limit, "unit": unit, "met": met})

    tc = runs["turning-35"].measures
    add("turning: advance", tc["advance_L"], 4.5, "L")
    add("turning: tactical diameter", tc["tactical_diameter_L"], 5.0, "L")
    z10 = runs["zigzag-10"].measures
    add("initial turning: distance at 10° heading change (10° rudder)", z10["distance_at_execute_L"], 2.5, "L")
    add("10/10 zig-zag: first overshoot", z10["first_overshoot_deg"], os1, "deg")
    add("10/10 zig-zag: second overshoot", z10["second_overshoot_deg"], os2, "deg")
    add("20/20 zig-zag: first overshoot", runs["zigzag-20"].measures["first_overshoot_deg"], 25.0, "deg")
    return rows


def run_trials(plant: Any, rudder: RudderLimits, dt: float | None = None, name: str = "ship") -> TrialsResult:
    """The three trials on ``plant`` with ``rudder``; ``dt`` defaults to (L/U)/400 (1/20 s on the paper's ship)."""
    p = plant.particulars
    L, U = p.length_m, p.speed_mps
    if rudder.unlimited or not math.isfinite(rudder.max_angle_rad) or rudder.max_angle_rad < math.radians(35.0):
        raise ConfigError("rudder", rudder.name, "the trials need a rudder of finite rate that reaches 35°")
    dt = (L / U) / 400.0 if dt is None else check_in_range("--dt", dt, 1e-4, 0.1 * L / U)
    runs = {
        name: turning_circle(plant, rudder, dt, angle) if kind == "turn" else zigzag(plant, rudder, dt, angle, ex)
        for name, (kind, angle, ex) in TRIALS.items()
    }
    model = getattr(plant, "kind", "linear")
    return TrialsResult(name, model, L, U, tuple(runs.values()), tuple(imo_criteria(runs, L, U)))
