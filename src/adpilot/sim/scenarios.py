"""Heading set-point scenarios: a registry and TOML loading.

A scenario is a list of timed heading set-points (the first at t = 0), a duration and an
initial heading. Each set-point starts a *leg*, which lasts until the next set-point (or the
end); metrics are computed per leg.

Registered (paper Section 5.2):

- ``turn-90`` (S1): 0 → 90° at t = 0, 50 s.
- ``narrow-river`` (S2): 90° for 0–50 s, 0° for 50–100 s, 90° for 100–150 s, from 0°.
- ``turn-90-long``: S1 over 300 s (for a real rudder).
- ``narrow-river-long``: S2 with 150 s legs (3 × 150 s).

A scenario may change the ship during the run (``change``, for the online-adaptation
experiments): from ``t_s`` on, the plant is the ship with the given particulars replaced, e.g.
``speed_mps = 4.5`` (9 → 4.5 m/s), ``rudder_area_m2`` halved (rudder effectiveness halved), or
``xg_m`` moved aft (centre of gravity shifted). The noise and the state carry over.

TOML schema::

    [scenario]
    name = "dogleg"
    duration_s = 200.0
    initial_heading_deg = 0.0       # optional, default 0
    [scenario.change]               # optional: the ship changes at t_s
    t_s = 100.0
    speed_mps = 4.5                 # any ship particular
    [[scenario.setpoint]]
    t_s = 0.0
    heading_deg = 45.0
    [[scenario.setpoint]]
    t_s = 100.0
    heading_deg = -30.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import exact_degrees
from ..errors import ConfigError, check_in_range

__all__ = [
    "HEADING_RANGE_DEG",
    "MAX_DURATION_S",
    "MAX_SETPOINTS",
    "SCENARIOS",
    "Scenario",
    "ShipChange",
    "get_scenario",
    "load_scenario",
    "random_scenario",
    "scenario_from_mapping",
]

#: Longest scenario [s] (a day and a bit); the number of steps is limited too, by the simulator.
MAX_DURATION_S = 100_000.0
#: Set-points and the initial heading must lie in this range [deg].
HEADING_RANGE_DEG = (-360.0, 360.0)
#: Most set-points a scenario may have.
MAX_SETPOINTS = 10_000


@dataclass(frozen=True)
class ShipChange:
    """From ``t_s`` [s] on, the ship's particulars ``changes`` (``(name, value)`` pairs) are replaced."""

    t_s: float
    changes: tuple[tuple[str, float], ...]

    def __post_init__(self) -> None:
        from ..plant.ship.particulars import ShipParticulars

        check_in_range("scenario.change.t_s", self.t_s, 0.0, MAX_DURATION_S, lo_open=True)
        names = {f.name for f in __import__("dataclasses").fields(ShipParticulars)}
        if not self.changes:
            raise ConfigError("scenario.change", {}, f"must change at least one particular of {sorted(names)}")
        for k, v in self.changes:
            if k not in names:
                raise ConfigError(f"scenario.change.{k}", v, f"unknown ship particular; allowed: {sorted(names)}")
            _num(f"scenario.change.{k}", v)

    def apply(self, particulars):
        """The changed particulars (validated by :class:`~adpilot.plant.ship.particulars.ShipParticulars`)."""
        import dataclasses

        return dataclasses.replace(particulars, **dict(self.changes))


@dataclass(frozen=True)
class Scenario:
    """Timed heading set-points.

    Parameters
    ----------
    name : str
    setpoints : tuple of (float, float)
        ``(t_s, heading_rad)`` pairs, strictly increasing in time, the first at t = 0.
    duration_s : float
        Length of the run [s], greater than the last set-point time.
    initial_heading_rad : float
        Heading at t = 0 [rad].
    change : ShipChange or None
        A change of the ship during the run (module docstring).
    """

    name: str
    setpoints: tuple[tuple[float, float], ...]
    duration_s: float
    initial_heading_rad: float = 0.0
    change: ShipChange | None = None

    def __post_init__(self) -> None:
        check_in_range("scenario.duration_s", self.duration_s, 0.0, MAX_DURATION_S, lo_open=True)
        if not isinstance(self.name, str) or not self.name or len(self.name) > 200:
            raise ConfigError("scenario.name", self.name, "must be a non-empty string of at most 200 characters")
        if not self.setpoints:
            raise ConfigError("scenario.setpoint", [], "at least one set-point is required")
        if len(self.setpoints) > MAX_SETPOINTS:
            raise ConfigError("scenario.setpoint", f"{len(self.setpoints)} set-points", f"at most {MAX_SETPOINTS}")
        check_in_range("scenario.initial_heading_deg", math.degrees(self.initial_heading_rad), *HEADING_RANGE_DEG)
        times = [t for t, _ in self.setpoints]
        if times[0] != 0.0:
            raise ConfigError("scenario.setpoint[0].t_s", times[0], "the first set-point must be at t_s = 0")
        for i in range(1, len(times)):
            if not times[i] > times[i - 1]:
                raise ConfigError(
                    f"scenario.setpoint[{i}].t_s", times[i], f"must be > {times[i - 1]:g} (strictly increasing)"
                )
        if not times[-1] < self.duration_s:
            raise ConfigError(
                "scenario.duration_s", self.duration_s, f"must be > the last set-point time {times[-1]:g}"
            )
        for i, (_, h) in enumerate(self.setpoints):
            check_in_range(f"scenario.setpoint[{i}].heading_deg", math.degrees(h), *HEADING_RANGE_DEG)
        if self.change is not None and not self.change.t_s < self.duration_s:
            raise ConfigError("scenario.change.t_s", self.change.t_s, f"must be < duration_s {self.duration_s:g}")

    @property
    def legs(self) -> list[tuple[float, float, float]]:
        """``(t_start, t_end, setpoint_rad)`` of each leg."""
        out = []
        for i, (t, h) in enumerate(self.setpoints):
            t_end = self.setpoints[i + 1][0] if i + 1 < len(self.setpoints) else self.duration_s
            out.append((t, t_end, h))
        return out

    def to_dict(self) -> dict[str, Any]:
        """TOML-ready mapping (degrees at the edge)."""
        d: dict[str, Any] = {
            "name": self.name,
            "duration_s": self.duration_s,
            "initial_heading_deg": exact_degrees(self.initial_heading_rad),
            "setpoint": [{"t_s": t, "heading_deg": exact_degrees(h)} for t, h in self.setpoints],
        }
        if self.change is not None:
            d["change"] = {"t_s": self.change.t_s, **dict(self.change.changes)}
        return d


def _deg_setpoints(*pairs: tuple[float, float]) -> tuple[tuple[float, float], ...]:
    return tuple((float(t), math.radians(h)) for t, h in pairs)


SCENARIOS: dict[str, Scenario] = {
    "turn-90": Scenario("turn-90", _deg_setpoints((0, 90)), 50.0),
    "narrow-river": Scenario("narrow-river", _deg_setpoints((0, 90), (50, 0), (100, 90)), 150.0),
    "turn-90-long": Scenario("turn-90-long", _deg_setpoints((0, 90)), 300.0),
    "narrow-river-long": Scenario("narrow-river-long", _deg_setpoints((0, 90), (150, 0), (300, 90)), 450.0),
    # hold the course for ten minutes (a sea state's course keeping: heading RMS and rudder activity)
    "course-keeping": Scenario("course-keeping", _deg_setpoints((0, 0)), 600.0),
}


def _num(field: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(field, v, "must be a number")
    if not math.isfinite(v):
        raise ConfigError(field, v, "must be finite")
    return float(v)


def scenario_from_mapping(data: Any) -> Scenario:
    """Build a scenario from the ``[scenario]`` table of a TOML document."""
    if not isinstance(data, dict):
        raise ConfigError("scenario", data, "must be a table")
    allowed = {"name", "duration_s", "initial_heading_deg", "setpoint", "change"}
    for k in data:
        if k not in allowed:
            raise ConfigError(f"scenario.{k}", data[k], f"unknown key; allowed: {sorted(allowed)}")
    for k in ("duration_s", "setpoint"):
        if k not in data:
            raise ConfigError(f"scenario.{k}", None, "missing required key")
    sps = data["setpoint"]
    if not isinstance(sps, list) or not sps:
        raise ConfigError("scenario.setpoint", sps, "must be a non-empty array of tables")
    pairs = []
    for i, sp in enumerate(sps):
        if not isinstance(sp, dict):
            raise ConfigError(f"scenario.setpoint[{i}]", sp, "must be a table with t_s and heading_deg")
        for k in sp:
            if k not in ("t_s", "heading_deg"):
                raise ConfigError(f"scenario.setpoint[{i}].{k}", sp[k], "unknown key; allowed: ['heading_deg', 't_s']")
        for k in ("t_s", "heading_deg"):
            if k not in sp:
                raise ConfigError(f"scenario.setpoint[{i}].{k}", None, "missing required key")
        pairs.append(
            (
                _num(f"scenario.setpoint[{i}].t_s", sp["t_s"]),
                math.radians(_num(f"scenario.setpoint[{i}].heading_deg", sp["heading_deg"])),
            )
        )
    name = data.get("name", "custom")
    if not isinstance(name, str) or not name:
        raise ConfigError("scenario.name", name, "must be a non-empty string")
    change = None
    if "change" in data:
        ch = data["change"]
        if not isinstance(ch, dict) or "t_s" not in ch:
            raise ConfigError("scenario.change", ch, "must be a table with t_s and the particulars that change")
        rest = {k: v for k, v in ch.items() if k != "t_s"}
        change = ShipChange(
            _num("scenario.change.t_s", ch["t_s"]), tuple((k, _num(f"scenario.change.{k}", v)) for k, v in rest.items())
        )
    return Scenario(
        name=name,
        setpoints=tuple(pairs),
        duration_s=_num("scenario.duration_s", data["duration_s"]),
        initial_heading_rad=math.radians(_num("scenario.initial_heading_deg", data.get("initial_heading_deg", 0.0))),
        change=change,
    )


def load_scenario(path: str | Path) -> Scenario:
    """Load a scenario from a TOML file with a ``[scenario]`` table."""
    from ..io import load_toml

    data = load_toml(path, "scenario", ("scenario",))
    return scenario_from_mapping(data["scenario"])


def get_scenario(name_or_path: str) -> Scenario:
    """A registered scenario by name, or one loaded from a ``.toml`` path."""
    if name_or_path in SCENARIOS:
        return SCENARIOS[name_or_path]
    if name_or_path == "":
        raise ConfigError("scenario", "", f"must be one of {sorted(SCENARIOS)} or a .toml file (empty given)")
    if name_or_path.endswith(".toml") or Path(name_or_path).exists():
        return load_scenario(name_or_path)
    raise ConfigError("scenario", name_or_path, f"unknown scenario; allowed: {sorted(SCENARIOS)} or a .toml file")


def random_scenario(
    rng,
    step_range_deg: tuple[float, float],
    legs: int,
    duration_s: float,
    name: str = "random",
    log_uniform: bool = False,
) -> Scenario:
    """A random course-change sequence (start heading uniform in ±180°, then ``legs`` set-points).

    One set-point every ``duration_s / legs`` s, each a step of |size| uniform in ``step_range_deg`` [deg] to
    either side (headings kept inside :data:`HEADING_RANGE_DEG`); with ``log_uniform`` the log of
    |size| is uniform (as many 5–10° steps as 90–180° ones). Drawn from the generator ``rng``.

    Used by the Gymnasium env's random set-points and by the training curriculum (one definition).
    """
    lo, hi = step_range_deg
    start = float(rng.uniform(-180.0, 180.0))
    pts = []
    h = start
    leg = duration_s / legs
    for i in range(legs):
        size = math.exp(rng.uniform(math.log(lo), math.log(hi))) if log_uniform else rng.uniform(lo, hi)
        step = float(size) * (1.0 if rng.random() < 0.5 else -1.0)
        h = h + step
        if abs(h) > 360.0:  # stay inside the scenario's heading range
            h -= math.copysign(360.0, h)
        pts.append((i * leg, math.radians(h)))
    return Scenario(name, tuple(pts), duration_s, math.radians(start))
