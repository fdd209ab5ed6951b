"""Step-response metrics: the paper's Table 2 and python-control's ``step_info``.

Everything is computed on the *normalised step* z = (y − y₀)/(y_f − y₀) of one leg, so steps
down (90° → 0°) and non-zero initial values are handled; times are measured from ``t[0]`` (the
instant of the set-point change).

Conventions
-----------
``"paper"`` (Table 2, as established in paper-reading.md §3; MATLAB ``stepinfo`` data
convention for the final value):

- y_f = the last sample (unless ``final_value`` is given);
- delay time: first time z reaches 0.5 (linear interpolation between samples);
- rise time: first time z reaches 1.0 (0 → 100 %; interpolated);
- peak time: time of max z; ``peak`` (the paper's "maximum response") = y there;
- overshoot: 100·(max z − 1) if positive, else 0 [%];
- settling ("adjustment") time: last exit from the band |z − 1| < ``settling_band``
  (interpolated);
- settling_min/max: min/max of y after the rise time.

``"python-control"``: the formulas of ``control.step_info`` applied to y − y₀ (rise 10 → 90 %,
settling at the first sample after the last one outside the band, peak = max |y − y₀|), with
the same sample-based (not interpolated) times. For a response starting at 0 with a positive
step, and for a response from 0 with a negative step, every number equals
``control.step_info(y, t)`` (``peak`` is then the magnitude max |y − y₀|, shifted by y₀, as
python-control reports it); python-control treats a final value of 0 as "not given" and assumes
y₀ = 0, which we do not.

A quantity that is undefined (never reaches the level, never settles, zero step) is NaN and
``reasons[name]`` says why; it is never a misleading number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import ConfigError

__all__ = [
    "COURSE_KEEPING_NAMES",
    "LEG_METRIC_NAMES",
    "REVERSAL_DEADBAND_DEG",
    "StepInfo",
    "course_keeping",
    "leg_metrics",
    "rudder_reversals",
    "step_info",
]

_NAN = float("nan")


@dataclass(frozen=True)
class StepInfo:
    """Step-response characteristics (units of ``t`` and ``y``; overshoots in %)."""

    rise_time: float
    settling_time: float
    settling_min: float
    settling_max: float
    overshoot: float
    undershoot: float
    peak: float
    peak_time: float
    steady_state_value: float
    delay_time: float
    initial_value: float
    convention: str
    reasons: dict[str, str] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """All fields as a plain dict."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _first_crossing(t: np.ndarray, z: np.ndarray, level: float, interpolate: bool) -> float:
    idx = np.nonzero(z >= level)[0]
    if idx.size == 0:
        return _NAN
    i = int(idx[0])
    if i == 0 or not interpolate:
        return float(t[i] - t[0])
    z0, z1 = z[i - 1], z[i]
    frac = (level - z0) / (z1 - z0) if z1 != z0 else 1.0
    return float(t[i - 1] + frac * (t[i] - t[i - 1]) - t[0])


def step_info(
    t: np.ndarray,
    y: np.ndarray,
    *,
    convention: str = "paper",
    initial_value: float | None = None,
    final_value: float | None = None,
    settling_band: float = 0.02,
    rise_time_limits: tuple[float, float] = (0.1, 0.9),
) -> StepInfo:
    """Step-response characteristics of sampled data.

    Parameters
    ----------
    t, y : array_like (n,)
        Time (increasing) and response.
    convention : {"paper", "python-control"}
        Which definitions to use (module docstring).
    initial_value : float, optional
        y₀; default ``y[0]``.
    final_value : float, optional
        y_f; default ``y[-1]`` (explicit 0 is honoured, unlike python-control).
    settling_band : float
        Half-width of the settling band as a fraction of the step (0.02 = ±2 %).
    rise_time_limits : (float, float)
        Rise-time levels for the python-control convention.

    Returns
    -------
    StepInfo
    """
    if convention not in ("paper", "python-control"):
        raise ConfigError("convention", convention, "must be 'paper' or 'python-control'")
    if not (0.0 < settling_band < 1.0):
        raise ConfigError("settling_band", settling_band, "must be in (0, 1)")
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or y.shape != t.shape or t.size < 2:
        raise ConfigError("y", y.shape, f"must be 1-D with the same length as t ({t.shape}), >= 2 samples")
    y0 = float(y[0]) if initial_value is None else float(initial_value)
    yf = float(y[-1]) if final_value is None else float(final_value)
    a = yf - y0
    reasons: dict[str, str] = {}
    if not (math.isfinite(a) and np.all(np.isfinite(y))):
        reason = "non-finite response"
        return StepInfo(
            *([_NAN] * 10),
            initial_value=y0,
            convention=convention,
            reasons={k: reason for k in ("rise_time", "settling_time", "overshoot", "peak", "delay_time")},
        )
    scale = max(abs(y0), abs(yf), float(np.max(np.abs(y))), 1e-300)
    if abs(a) <= 1e-12 * scale:
        reason = "zero step (final value equals initial value)"
        names = (
            "rise_time",
            "settling_time",
            "settling_min",
            "settling_max",
            "overshoot",
            "undershoot",
            "peak",
            "peak_time",
            "delay_time",
        )
        return StepInfo(
            _NAN,
            _NAN,
            _NAN,
            _NAN,
            _NAN,
            _NAN,
            _NAN,
            _NAN,
            yf,
            _NAN,
            initial_value=y0,
            convention=convention,
            reasons={k: reason for k in names},
        )
    sgn = 1.0 if a > 0 else -1.0
    d = y - y0

    if convention == "python-control":
        lo, hi = rise_time_limits
        lo_idx = np.nonzero(sgn * (d - lo * a) >= 0)[0]
        hi_idx = np.nonzero(sgn * (d - hi * a) >= 0)[0]
        if lo_idx.size == 0 or hi_idx.size == 0:
            rise = _NAN
            reasons["rise_time"] = f"never reaches {100 * hi:g} % of the step"
            tr_upper = None
        else:
            rise = float(t[hi_idx[0]] - t[lo_idx[0]])
            tr_upper = int(hi_idx[0])
        outside = np.nonzero(np.abs(d / a - 1) >= settling_band)[0]
        settled = 0 if outside.size == 0 else int(outside[-1]) + 1
        if settled < t.size:
            settling = float(t[settled] - t[0])
        else:
            settling = _NAN
            reasons["settling_time"] = "last sample is outside the settling band"
        if tr_upper is None:
            smin = smax = _NAN
            reasons["settling_min"] = reasons["settling_max"] = "rise not completed"
        else:
            smin = y0 + min(float(d[tr_upper:].min()), a)
            smax = y0 + max(float(d[tr_upper:].max()), a)
        y_os = float((sgn * d).max())
        dy_os = abs(y_os) - abs(a)
        overshoot = abs(100.0 * dy_os / a) if dy_os > 0 else 0.0
        us_idx = int((sgn * d).argmin())
        y_us = float(d[us_idx])
        undershoot = (-100.0 * y_us / a) if sgn * y_us < 0 else 0.0
        pk = int(np.abs(d).argmax())
        peak = y0 + float(np.abs(d[pk]))  # python-control: the peak's magnitude, whatever the step's sign
        peak_time = float(t[pk] - t[0])
        return StepInfo(
            rise,
            settling,
            smin,
            smax,
            overshoot,
            undershoot,
            peak,
            peak_time,
            yf,
            _first_crossing(t, d / a, 0.5, False),
            y0,
            convention,
            reasons,
        )

    z = d / a
    delay = _first_crossing(t, z, 0.5, True)
    if math.isnan(delay):
        reasons["delay_time"] = "never reaches 50 % of the step"
    rise = _first_crossing(t, z, 1.0, True)
    if math.isnan(rise):
        reasons["rise_time"] = "never reaches the final value"
    pk = int(np.argmax(z))
    peak = float(y[pk])
    peak_time = float(t[pk] - t[0])
    zmax = float(z[pk])
    overshoot = 100.0 * (zmax - 1.0) if zmax > 1.0 else 0.0
    zmin = float(z.min())
    undershoot = -100.0 * zmin if zmin < 0 else 0.0
    outside = np.nonzero(np.abs(z - 1.0) >= settling_band)[0]
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == z.size - 1:
        settling = _NAN
        reasons["settling_time"] = f"not settled: last sample outside the ±{100 * settling_band:g} % band"
    else:
        i = int(outside[-1])
        # interpolate the exit between sample i (outside) and i+1 (inside)
        zi, zj = z[i], z[i + 1]
        edge = 1.0 + settling_band if zi > 1.0 else 1.0 - settling_band
        frac = (edge - zi) / (zj - zi) if zj != zi else 1.0
        frac = min(max(frac, 0.0), 1.0)
        settling = float(t[i] + frac * (t[i + 1] - t[i]) - t[0])
    if math.isnan(rise):
        smin = smax = _NAN
        reasons["settling_min"] = reasons["settling_max"] = "rise not completed"
    else:
        ri = int(np.nonzero(z >= 1.0)[0][0])
        smin = float(min(y[ri:].min(), yf))
        smax = float(max(y[ri:].max(), yf))
    return StepInfo(
        rise, settling, smin, smax, overshoot, undershoot, peak, peak_time, yf, delay, y0, convention, reasons
    )


#: Names of the per-leg metrics written to ``metrics.json`` and ``table2.csv``.
LEG_METRIC_NAMES = (
    "max_response_deg",
    "overshoot_pct",
    "overshoot_cmd_pct",
    "delay_time_s",
    "rise_time_s",
    "peak_time_s",
    "settling_time_s",
    "pc_rise_time_s",
    "pc_settling_time_s",
    "pc_settling_min_deg",
    "pc_settling_max_deg",
    "pc_overshoot_pct",
    "pc_undershoot_pct",
    "pc_peak_deg",
    "pc_peak_time_s",
    "iae_rad_s",
    "ise_rad2_s",
    "itae_rad_s2",
    "max_rudder_deg",
    "max_rudder_cmd_deg",
    "rudder_travel_deg",
    "heading_rms_deg",
    "heading_mean_error_deg",
    "wave_yaw_rms_deg",
    "rudder_rms_deg",
    "rudder_rate_rms_degps",
    "rudder_reversals_per_min",
)

#: The course-keeping metrics (:func:`course_keeping`), part of :data:`LEG_METRIC_NAMES`.
COURSE_KEEPING_NAMES = (
    "heading_rms_deg",
    "heading_mean_error_deg",
    "wave_yaw_rms_deg",
    "rudder_rms_deg",
    "rudder_rate_rms_degps",
    "rudder_reversals_per_min",
    "steering_cost",
)
#: λ of the steering criterion J = E[ψ̃²] + λ E[δ²] (Koyama 1967, as quoted by Fossen 2011 ch. 12;
#: :mod:`adpilot.control.lqg` computes its limit J*).
STEERING_LAMBDA = 0.1
#: The steering criterion is averaged from this long after the leg's start [s]: the stationary cost
#: the limit J* is, not the start from rest into the mean loads.
STEERING_WARMUP_S = 60.0
#: A rudder reversal is counted once the rudder has moved this far [deg] back from its last extreme.
REVERSAL_DEADBAND_DEG = 0.1


def rudder_reversals(rudder_rad: np.ndarray, deadband_rad: float = math.radians(REVERSAL_DEADBAND_DEG)) -> int:
    """How often the rudder's direction of motion reverses (a turning point with hysteresis ``deadband_rad``).

    A reversal is counted when the rudder, after moving one way, has come back by at least the
    deadband from its extreme: the dither of a servo below it is not counted.
    """
    x = np.asarray(rudder_rad, dtype=float)
    if x.size < 2:
        return 0
    # only the start and the turning points matter: between them the rudder moves one way
    moved = np.r_[True, np.diff(x) != 0.0]
    xs = x[moved]
    if xs.size < 2:
        return 0
    s = np.sign(np.diff(xs))
    turns = np.nonzero(s[1:] != s[:-1])[0] + 1
    pts = np.concatenate([xs[:1], xs[turns], xs[-1:]])
    n = 0
    direction = 0  # 0: not yet moved a deadband from the start; +1 / −1: moving up / down
    ext = float(pts[0])
    for val in pts[1:].tolist():
        if direction == 0:
            if abs(val - ext) >= deadband_rad:
                direction = 1 if val > ext else -1
                ext = val
        elif direction == 1:
            if val > ext:
                ext = val
            elif ext - val >= deadband_rad:
                n += 1
                direction, ext = -1, val
        else:
            if val < ext:
                ext = val
            elif val - ext >= deadband_rad:
                n += 1
                direction, ext = 1, val
    return n


def course_keeping(
    t: np.ndarray, heading: np.ndarray, setpoint: float, rudder: np.ndarray, wave_yaw: np.ndarray | None = None
) -> dict[str, float]:
    """Course-keeping metrics over the samples ``t`` [s] (the classic autopilot trade-off).

    Parameters
    ----------
    t : array
        Times [s], uniformly spaced.
    heading : array
        The hull's (low-frequency) heading ψ [rad].
    setpoint : float
        The course to keep [rad].
    rudder : array
        The applied rudder angle δ [rad].
    wave_yaw : array, optional
        The first-order wave yaw ψ_w [rad] on top of ψ (:mod:`adpilot.plant.sea`); the heading the
        compass shows is ψ + ψ_w.

    Returns
    -------
    dict
        ``heading_rms_deg``: RMS of the error of the compass heading from the set-point;
        ``heading_mean_error_deg``: its mean (a standing error, e.g. a controller without integral
        action under wind); ``wave_yaw_rms_deg``; ``rudder_rms_deg``; ``rudder_rate_rms_degps``: RMS
        of dδ/dt (finite differences); ``rudder_reversals_per_min``: :func:`rudder_reversals` per
        minute; ``steering_cost``: the steering criterion J = mean(ψ̃²) + λ mean(δ²) [rad²] of the
        hull's low-frequency heading error ψ̃ (no wave yaw) and the rudder, λ = :data:`STEERING_LAMBDA`,
        over the samples from :data:`STEERING_WARMUP_S` after the first (NaN if the leg is shorter).
    """
    t = np.asarray(t, dtype=float)
    psi = np.asarray(heading, dtype=float)
    wy = np.zeros_like(psi) if wave_yaw is None else np.asarray(wave_yaw, dtype=float)
    err = np.remainder(setpoint - (psi + wy) + math.pi, 2.0 * math.pi) - math.pi
    d = np.asarray(rudder, dtype=float)
    span = float(t[-1] - t[0]) if t.size > 1 else 0.0
    dt = span / (t.size - 1) if t.size > 1 else math.nan
    rate = np.diff(d) / dt if t.size > 1 else np.array([math.nan])
    late = t >= t[0] + STEERING_WARMUP_S if t.size else np.zeros(0, dtype=bool)
    lf = np.remainder(setpoint - psi[late] + math.pi, 2.0 * math.pi) - math.pi
    cost = float(np.mean(lf**2) + STEERING_LAMBDA * np.mean(d[late] ** 2)) if late.sum() > 1 else math.nan
    return {
        "heading_rms_deg": math.degrees(float(np.sqrt(np.mean(err**2)))),
        "heading_mean_error_deg": math.degrees(float(np.mean(err))),
        "wave_yaw_rms_deg": math.degrees(float(np.sqrt(np.mean(wy**2)))),
        "rudder_rms_deg": math.degrees(float(np.sqrt(np.mean(d**2)))),
        "rudder_rate_rms_degps": math.degrees(float(np.sqrt(np.mean(rate**2)))),
        "rudder_reversals_per_min": rudder_reversals(d) * 60.0 / span if span > 0 else math.nan,
        "steering_cost": cost,
    }


def _trapz(y: np.ndarray, x: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def leg_metrics(result: Any, *, settling_band: float = 0.02, keeping: bool = True) -> list[dict[str, Any]]:
    """Per-leg metrics of a :class:`~adpilot.simulate.SimResult`.

    Each leg runs from its set-point change to the next (both samples included). The paper's
    metrics use the leg's last sample as the final value (paper-reading.md §3) *if* that sample
    lies within the settling band of the set-point; otherwise the leg did not settle, the
    set-point is used as the final value, and ``settling_time_s`` is NaN with a reason (so an
    unsettled leg never reports a number relative to wherever it happened to end).
    ``overshoot_cmd_pct`` is always against the set-point. ``keeping = False`` leaves the
    course-keeping metrics (:data:`COURSE_KEEPING_NAMES`) NaN (the tuner's inner loop does not need them).

    Returns
    -------
    list of dict
        One per leg: ``leg``, ``t_start_s``, ``t_end_s``, ``initial_deg``, ``setpoint_deg``,
        ``final_deg``, ``final_value_source``, the :data:`LEG_METRIC_NAMES`, and ``reasons``.
    """
    t_all, psi_all = result.t, result.heading
    out = []
    dt = float(t_all[1] - t_all[0]) if t_all.size > 1 else 1.0
    events = tuple(getattr(result, "events", ()))
    stopped = [e for e in events if e.endswith("run stopped")]
    failed = [e for e in events if e.startswith("controller-failure")]
    out_of_range = [e for e in events if e.endswith("outside the physical range")]
    t_stop = float(t_all[-1]) if stopped else math.inf
    t_range = float(out_of_range[0].split("t = ")[1].split(" s")[0]) if out_of_range else math.inf
    for i, (ts, te, sp) in enumerate(result.legs):
        i0 = round(ts / dt)
        i1 = min(round(te / dt), t_all.size - 1)
        row: dict[str, Any] = {
            "leg": i,
            "t_start_s": ts,
            "t_end_s": te,
            "setpoint_deg": math.degrees(sp),
        }
        reasons: dict[str, str] = {}
        if i1 - i0 < 2:
            for k in LEG_METRIC_NAMES:
                row[k] = _NAN
            why = f": {stopped[0]}" if stopped else ""
            row["reasons"] = {"all": f"leg not simulated (run stopped early{why})"}
            out.append(row)
            continue
        # a run that lost the heading, blew up or whose controller could not act says so first, so that
        # no metric's own reason (e.g. "zero step" for a rudder held at midships) stands for it
        if bool(stopped) and te > t_stop + 1e-9:
            reasons["all"] = f"leg cut short: {stopped[0]}"
        elif te > t_range:
            reasons["all"] = out_of_range[0]
        elif failed:
            reasons["all"] = failed[0]
        t = t_all[i0 : i1 + 1]
        psi = psi_all[i0 : i1 + 1]
        y0 = float(psi[0])
        # the set-point expressed on the unwrapped heading axis nearest to the start
        sp_u = y0 + math.remainder(sp - y0, 2 * math.pi)
        yl = float(psi[-1])
        step = sp_u - y0
        settled_at_end = abs(step) > 0 and abs(yl - sp_u) < settling_band * abs(step)
        if settled_at_end:
            info = step_info(t, psi, initial_value=y0, settling_band=settling_band)
            row["final_value_source"] = "last sample"
        else:
            info = step_info(t, psi, initial_value=y0, final_value=sp_u, settling_band=settling_band)
            row["final_value_source"] = "set-point (leg not settled)"
            if abs(step) > 0:
                reasons["settling_time_s"] = (
                    f"not settled: final heading {math.degrees(yl):.3f} deg is outside "
                    f"±{100 * settling_band:g} % of the step to {math.degrees(sp_u):.3f} deg"
                )
        pc = step_info(t, psi, convention="python-control", initial_value=y0, settling_band=settling_band)
        cmd = step_info(t, psi, initial_value=y0, final_value=sp_u, settling_band=settling_band)
        row["initial_deg"] = math.degrees(y0)
        row["final_deg"] = math.degrees(yl)
        row["max_response_deg"] = math.degrees(info.peak)
        row["overshoot_pct"] = info.overshoot
        row["overshoot_cmd_pct"] = cmd.overshoot
        row["delay_time_s"] = info.delay_time
        row["rise_time_s"] = info.rise_time
        row["peak_time_s"] = info.peak_time
        cut = bool(stopped) and te > t_stop + 1e-9
        row["settling_time_s"] = info.settling_time if settled_at_end and not cut else _NAN
        if cut:
            reasons["settling_time_s"] = reasons["all"]
        for k, v in info.reasons.items():
            reasons.setdefault(f"{k}_s" if k.endswith("time") else k, v)
        row["pc_rise_time_s"] = pc.rise_time
        row["pc_settling_time_s"] = pc.settling_time
        row["pc_settling_min_deg"] = math.degrees(pc.settling_min)
        row["pc_settling_max_deg"] = math.degrees(pc.settling_max)
        row["pc_overshoot_pct"] = pc.overshoot
        row["pc_undershoot_pct"] = pc.undershoot
        row["pc_peak_deg"] = math.degrees(pc.peak)
        row["pc_peak_time_s"] = pc.peak_time
        for k, v in pc.reasons.items():
            reasons.setdefault("pc_" + k, v)
        err = result.error[i0 : i1 + 1]
        tt = t - t[0]
        row["iae_rad_s"] = _trapz(np.abs(err), t)
        row["ise_rad2_s"] = _trapz(err**2, t)
        row["itae_rad_s2"] = _trapz(tt * np.abs(err), t)
        rud = result.rudder[i0:i1]
        rud_full = result.rudder[max(i0 - 1, 0) : i1]
        row["max_rudder_deg"] = math.degrees(float(np.max(np.abs(rud))))
        row["max_rudder_cmd_deg"] = math.degrees(float(np.max(np.abs(result.rudder_cmd[i0:i1]))))
        row["rudder_travel_deg"] = math.degrees(
            float(np.sum(np.abs(np.diff(rud_full)))) + (abs(float(rud[0])) if i0 == 0 else 0.0)
        )
        wy = getattr(result, "diagnostics", {}).get("wave_yaw")
        if keeping:
            row.update(
                course_keeping(
                    t, psi, sp_u, result.rudder[i0 : i1 + 1], None if wy is None else np.asarray(wy)[i0 : i1 + 1]
                )
            )
        else:
            row.update(dict.fromkeys(COURSE_KEEPING_NAMES, _NAN))
        row["reasons"] = reasons
        out.append(row)
    return out
