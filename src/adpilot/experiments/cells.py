"""The benchmark's cells: its ships and the conditions each runs under, its manoeuvres, one run of a cell.

Split from :mod:`adpilot.experiments.benchmark` (which re-exports every name): what a cell *is*
(:class:`BenchShip`, :class:`BenchCell`, :data:`MANOEUVRES`, :func:`bench_spec`), apart from how the
benchmark computes, caches and scores them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..plant.actuator import RUDDER_PRESETS, rudder_for_ship
from ..plant.sea import SEA_PRESETS
from ..plant.ship.fleet import FLEET, HELD_OUT, ORIGINAL_FLEET, size_class
from ..plant.ship.nonlinear import NONLINEAR_HULLS, NonlinearHull, load_ship_file, nonlinear_hull
from ..plant.ship.particulars import ShipParticulars
from ..plant.ship.timescale import time_scale_factor
from ..sim.scenarios import Scenario
from ..sim.spec import RunSpec

__all__ = [
    "BAND",
    "BENCH_DT_S",
    "BENCH_FLEET",
    "BENCH_RUDDER",
    "DISTURBANCES",
    "MANOEUVRES",
    "NONLINEAR_FLEET",
    "QUICK_MANOEUVRES",
    "QUICK_SEEDS",
    "QUICK_SHIPS",
    "RIVER_LEG_S",
    "SEA_FLEET",
    "SEA_MANOEUVRES",
    "SEA_SEEDS",
    "SEA_STATES",
    "SEEDS",
    "TURN_S",
    "VALIDATION_MANOEUVRES",
    "BenchCell",
    "BenchShip",
    "bench_ship",
    "bench_spec",
    "default_cells",
    "parse_ships",
    "sea_cells",
]

BENCH_DT_S = 0.05
#: The benchmark's rudder (35°, 7 °/s).
BENCH_RUDDER = "fast"
#: Turns last this long [s]; the narrow-river legs RIVER_LEG_S each.
TURN_S = 300.0
RIVER_LEG_S = 200.0
#: ±band of the settling time (2 % of each leg's step).
BAND = 0.02
#: The benchmark's disturbances: the paper's white noise (eq 27), calm water, or a sea state.
DISTURBANCES = ("default", "none", "calm", "ss3", "ss4", "ss5", "ss6")
#: The fleet cells' (``--disturbance``): the paper's white noise or none; the sea states are the sea axis's.
FLEET_DISTURBANCES = ("default", "none")
#: Seeds per cell (full / quick); a sea cell's (the sea axis: its course keeping is 10 minutes of real
#: time, 100 000 steps on the 6 m USV) is the smaller of SEA_SEEDS and those, unless --seeds is given.
SEEDS = 5
QUICK_SEEDS = 2
SEA_SEEDS = 10


def _turn(name: str, deg: float) -> Scenario:
    return Scenario(name, ((0.0, math.radians(deg)),), TURN_S)


def _river(name: str, sign: float) -> Scenario:
    h = math.radians(90.0) * sign
    return Scenario(name, ((0.0, h), (RIVER_LEG_S, 0.0), (2 * RIVER_LEG_S, h)), 3 * RIVER_LEG_S)


#: The manoeuvres: course changes of 10°, 30° and 90° to starboard (positive heading) and to port,
#: and the narrow-river sequence 0 → ±90 → 0 → ±90° (paper S2 with 200 s legs), both ways.
MANOEUVRES: dict[str, Scenario] = {
    "stbd-10": _turn("stbd-10", 10.0),
    "port-10": _turn("port-10", -10.0),
    "stbd-30": _turn("stbd-30", 30.0),
    "port-30": _turn("port-30", -30.0),
    "stbd-90": _turn("stbd-90", 90.0),
    "port-90": _turn("port-90", -90.0),
    "river-stbd": _river("river-stbd", 1.0),
    "river-port": _river("river-port", -1.0),
}

#: Manoeuvres outside the benchmark, for choosing among trained controllers (validation, not test):
#: 20° to starboard and 60° to port.
VALIDATION_MANOEUVRES: dict[str, Scenario] = {
    "stbd-20": _turn("stbd-20", 20.0),
    "port-60": _turn("port-60", -60.0),
}

#: The bounds' zero-order-hold grid step [s] for the paper's ship (scaled by each hull's time factor).
BOUND_GRID_S = 0.25

#: The nonlinear hulls of the benchmark: the MMG tanker and the Mariner's polynomial model.
NONLINEAR_FLEET = ("kvlcc2-mmg", "mariner-nl")
#: Every ship of the benchmark: the linear fleet and the nonlinear hulls.
BENCH_FLEET = (*FLEET, *NONLINEAR_FLEET)

#: The sea-state axis: these sea states, on these hulls (small, medium, large; linear and
#: nonlinear), these manoeuvres: ten minutes of course keeping, and the 90° course change.
SEA_STATES = ("calm", "ss3", "ss5")
#: (``usv-6`` left the axis with the 10 seeds: every sea state from ss3 up is outside the wave-yaw
#: model for a 6 m boat, so its numbers were flagged invalid, and its ten minutes at its own time
#: step were two thirds of the axis's CPU; ``adpilot simulate --particulars usv-6 --disturbance ss3``
#: still runs it, with the validity warning.)
SEA_FLEET = ("paper", "kvlcc2", "ulcv-400", "kvlcc2-mmg", "mariner-nl")
#: Course keeping lasts ten minutes of real time on every hull (the waves' periods are the sea's, not
#: the ship's); the course change is the calm cells' ``stbd-90`` (in the ship's time).
KEEP_S = 600.0
SEA_MANOEUVRES: dict[str, Scenario] = {
    "keep": Scenario("keep", ((0.0, 0.0),), KEEP_S),
    "stbd-90": MANOEUVRES["stbd-90"],
}
#: The quick benchmark's sea cells (CI).
QUICK_SEA = (("paper", "ss3"), ("paper", "ss5"))

#: The quick benchmark (CI): two ships, three manoeuvres.
QUICK_SHIPS = ("paper", "unstable", "usv-6")
QUICK_MANOEUVRES = ("stbd-10", "port-90", "river-stbd")


@dataclass(frozen=True)
class BenchShip:
    """A hull of the benchmark and the conditions it is run under.

    Attributes
    ----------
    name : str
        Its name on the leaderboard (a fleet name, or a particulars file's stem).
    particulars : ShipParticulars or NonlinearHull
        The run's ship: particulars (the linear model of eqs 24–26) or a nonlinear hull.
    rudder : str
        Rudder preset (``fast`` for the original nine ships; the class rule for the others).
    time_scale : {"as-given", "ship"}
        ``ship``: the run's dt, the controllers' times, the windows and the bound's grid in the ship's
        own time (:mod:`adpilot.plant.ship.timescale`).
    disturbance : str
        The runs' disturbance: ``default`` (the paper's white noise, as in the first benchmark),
        ``none`` (no noise), or a sea state of the sea axis (``calm``, ``ss3``, ``ss5``: the hull of a
        sea cell, :func:`sea_cells`).
    """

    name: str
    particulars: ShipParticulars | NonlinearHull
    rudder: str = BENCH_RUDDER
    time_scale: str = "as-given"
    disturbance: str = "default"

    @property
    def factor(self) -> float:
        """What the benchmark's times are multiplied by: (L/U)/20 s in ship time, else 1."""
        return time_scale_factor(self.dims) if self.time_scale == "ship" else 1.0

    @property
    def dims(self) -> ShipParticulars:
        """The main particulars (a nonlinear hull's too): length, speed, the time scale."""
        p = self.particulars
        return p.ship_particulars if isinstance(p, NonlinearHull) else p

    @property
    def nonlinear(self) -> bool:
        """True for a nonlinear hull (its bounds are signed: port and starboard differ)."""
        return isinstance(self.particulars, NonlinearHull)

    @property
    def size_class(self) -> str:
        """``small``, ``medium`` or ``large`` (:func:`adpilot.plant.ship.fleet.size_class`)."""
        return size_class(self.dims.length_m)


def bench_ship(name: str, rudder: str | None = None, disturbance: str = "default") -> BenchShip:
    """A fleet ship by name, or a particulars file, under the benchmark's conditions for it.

    The original nine ships keep the ``fast`` rudder and the paper's times; the scale fleet and any
    hull given as a file run in their own time with the rudder of their class
    (:func:`adpilot.plant.actuator.rudder_for_ship`); ``rudder`` overrides the rudder.
    """
    if rudder is not None and rudder not in RUDDER_PRESETS:
        raise ConfigError("--rudder", rudder, f"unknown preset; allowed: {sorted(RUDDER_PRESETS)}")
    if disturbance not in FLEET_DISTURBANCES:
        raise ConfigError(
            "--disturbance",
            disturbance,
            f"must be one of {list(FLEET_DISTURBANCES)} (none: calm water; the sea states are the sea axis: --seas)",
        )
    d = disturbance
    if name in NONLINEAR_HULLS:
        h = nonlinear_hull(name)
        return BenchShip(name, h, rudder or rudder_for_ship(h.length_m, h.speed_mps, name), "ship", d)
    if name in FLEET:
        p = FLEET[name]
        if name in ORIGINAL_FLEET:
            return BenchShip(name, p, rudder or BENCH_RUDDER, "as-given", d)
        return BenchShip(name, p, rudder or rudder_for_ship(p.length_m, p.speed_mps), "ship", d)
    if name in HELD_OUT:  # the held-out hulls: in their own time, the rudder of their class
        p = HELD_OUT[name]
        return BenchShip(name, p, rudder or rudder_for_ship(p.length_m, p.speed_mps), "ship", d)
    if not (name.endswith(".toml") or Path(name).is_file()):
        raise ConfigError(
            "--ships",
            name,
            f"unknown ship; allowed: {sorted(BENCH_FLEET)}, the held-out {sorted(HELD_OUT)}, "
            "a particulars or nonlinear-hull .toml file",
        )
    p = load_ship_file(name)
    dims = p.ship_particulars if isinstance(p, NonlinearHull) else p
    return BenchShip(Path(name).stem, p, rudder or rudder_for_ship(dims.length_m, dims.speed_mps), "ship", d)


def parse_ships(text: str | None, rudder: str | None = None, disturbance: str = "default") -> list[BenchShip]:
    """``--ships a,b,FILE.toml`` (default: the whole fleet), each with its conditions (:func:`bench_ship`)."""
    if text is None:
        return [bench_ship(n, rudder, disturbance) for n in BENCH_FLEET]
    items = [x.strip() for x in text.split(",")]
    if not items or any(not x for x in items):
        raise ConfigError("--ships", text, "must be a comma-separated list of fleet names or particulars files")
    ships = [bench_ship(x, rudder, disturbance) for x in dict.fromkeys(items)]
    names = [s.name for s in ships]
    if len(set(names)) != len(names):
        raise ConfigError("--ships", text, "two ships have the same name (file stems must differ from fleet names)")
    return ships


def _scaled_scenario(sc: Scenario, factor: float) -> Scenario:
    if factor == 1.0:
        return sc
    return Scenario(sc.name, tuple((t * factor, h) for t, h in sc.setpoints), sc.duration_s * factor)


@dataclass(frozen=True)
class BenchCell:
    """One cell: a ship (a fleet name, or a :class:`BenchShip`) and a manoeuvre.

    A sea cell's manoeuvre is ``MANOEUVRE@SEA`` (``keep@ss3``, ``stbd-90@calm``): a manoeuvre of
    :data:`SEA_MANOEUVRES` in a sea state of :data:`SEA_STATES`, its hull's disturbance that sea.
    """

    ship: str
    manoeuvre: str
    hull: BenchShip | None = None

    def __post_init__(self) -> None:
        if self.hull is None:
            object.__setattr__(self, "hull", bench_ship(self.ship))

    @property
    def name(self) -> str:
        """``ship/manoeuvre``."""
        return f"{self.ship}/{self.manoeuvre}"

    @property
    def sea(self) -> str | None:
        """The sea state of a sea cell, else None."""
        return self.manoeuvre.split("@", 1)[1] if "@" in self.manoeuvre else None

    @property
    def base(self) -> str:
        """The manoeuvre without its sea state."""
        return self.manoeuvre.split("@", 1)[0]

    @property
    def keeping(self) -> bool:
        """True for a course-keeping cell (scored by heading RMS and rudder activity, not settling)."""
        return self.base == "keep"

    @property
    def base_hull(self) -> BenchShip:
        """The hull under the benchmark's default disturbance (what bounds and ``pid-cell`` are computed for)."""
        from dataclasses import replace

        return replace(self.hull, disturbance="default") if self.sea is not None else self.hull

    @property
    def scenario(self) -> Scenario:
        """The manoeuvre's scenario (its times in the ship's time if the hull runs in it; course keeping: 600 s)."""
        if self.sea is not None:
            sc = SEA_MANOEUVRES[self.base]
            return sc if self.keeping else _scaled_scenario(sc, self.hull.factor)
        sc = MANOEUVRES[self.manoeuvre] if self.manoeuvre in MANOEUVRES else VALIDATION_MANOEUVRES[self.manoeuvre]
        return _scaled_scenario(sc, self.hull.factor)

    def steps_deg(self) -> list[float]:
        """|step| of each leg [deg] (each leg starts from rest at the previous set-point)."""
        sc = self.scenario
        prev = sc.initial_heading_rad
        out = []
        for _, _, target in sc.legs:
            out.append(round(abs(math.degrees(target - prev)), 9))
            prev = target
        return out

    def bound_resolution_s(self) -> float:
        """The resolution of the cell's summed bound [s]: one bound grid step (in the hull's time) per leg.

        The bound is that of the sampled problem (a zero-order-hold grid of :data:`BOUND_GRID_S`);
        a controller acting more often may beat it by up to about a grid step per leg.
        """
        return len(self.bound_steps_deg()) * BOUND_GRID_S * self.hull.factor

    def bound_steps_deg(self) -> list[float]:
        """The step of each leg as its bound is keyed [deg].

        |step| on a linear hull (its bound is symmetric), the signed step on a nonlinear one (port
        and starboard turns differ); none for a course-keeping cell (it has no step to settle).
        """
        if self.keeping:
            return []
        if not self.hull.nonlinear:
            return self.steps_deg()
        sc = self.scenario
        prev = sc.initial_heading_rad
        out = []
        for _, _, target in sc.legs:
            out.append(round(math.degrees(target - prev), 9))
            prev = target
        return out

    def spec(self, controller: Any, seed: int = 0) -> RunSpec:
        """The cell's run of ``controller`` with ``seed`` (:func:`bench_spec`; in a sea with the notch filter)."""
        return bench_spec(controller, self.scenario, self.hull, seed)

    def windows_s(self) -> list[float]:
        """Length of each leg [s]."""
        return [t1 - t0 for t0, t1, _ in self.scenario.legs]


def bench_spec(controller: Any, scenario: Scenario, ship: str | BenchShip, seed: int = 0) -> RunSpec:
    """A run under the benchmark's conditions for ``ship``: its rudder and disturbance, dt = 0.05 s.

    A hull that runs in its own time gets ``time_scale = "ship"``: dt and the controller's times are
    rescaled by (L/U)/20 s (the scenario is passed as it is: :attr:`BenchCell.scenario` scales it).
    """
    hull = ship if isinstance(ship, BenchShip) else bench_ship(ship)
    waves = hull.disturbance in ("ss3", "ss4", "ss5", "ss6")
    return RunSpec.create(
        controller,
        scenario=scenario,
        ship=hull.particulars,
        rudder=hull.rudder,
        disturbance=hull.disturbance,
        dt_s=BENCH_DT_S,
        time_scale=hull.time_scale,
        seed=seed,
        **({"heading_filter": SEA_HEADING_FILTER, "sensors": SEA_SENSORS} if waves else {}),
    )


#: The wave filter every controller gets in a sea state with waves (docs/sea.md: so that no baseline is
#: scored for chasing the first-order wave yaw): the honest one, from the controller's own model and
#: a sea estimated from the compass.
SEA_HEADING_FILTER = "observer"
#: The instruments of the sea cells (:mod:`adpilot.plant.sensors`): the course-keeping limit J* is
#: computed for them.
SEA_SENSORS = "marine"


def sea_cells(quick: bool = False, ships: list[BenchShip] | None = None) -> list[BenchCell]:
    """The sea axis: every hull of :data:`SEA_FLEET` (or ``ships``) × :data:`SEA_STATES` × :data:`SEA_MANOEUVRES`.

    Course keeping in calm water is left out: with nothing to disturb it, every controller holds the
    course exactly (heading RMS 0, no rudder), as the first full run showed. ``quick``:
    :data:`QUICK_SEA`'s (ship, sea) pairs, both manoeuvres.
    """
    from dataclasses import replace

    if ships is None:
        ships = [bench_ship(s) for s in SEA_FLEET]
    by = {s.name: s for s in ships}
    pairs = [(s, sea) for s in by for sea in SEA_STATES] if not quick else [p for p in QUICK_SEA if p[0] in by]
    return [
        BenchCell(name, f"{m}@{sea}", replace(by[name], disturbance=sea))
        for name, sea in pairs
        for m in SEA_MANOEUVRES
        if not (m == "keep" and SEA_PRESETS[sea].is_zero)  # calm water: nothing to keep the course against
    ]


def default_cells(quick: bool = False, ships: list[BenchShip] | None = None) -> list[BenchCell]:
    """Every ship × every manoeuvre (``quick``: :data:`QUICK_SHIPS` × :data:`QUICK_MANOEUVRES`).

    ``ships`` replaces the fleet (``--ships``).
    """
    if ships is None:
        ships = [bench_ship(s) for s in (QUICK_SHIPS if quick else BENCH_FLEET)]
    mans = QUICK_MANOEUVRES if quick else tuple(MANOEUVRES)
    return [BenchCell(s.name, m, s) for s in ships for m in mans]
