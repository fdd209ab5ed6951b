"""``RunSpec``: one frozen, validated description of a run.

A run is a ship, a rudder, a disturbance, a scenario, a controller, an integration step, an
integrator and a seed. :class:`RunSpec` holds all of them, validated once; it builds the
controller's :class:`~adpilot.control.base.ControlContext` from *its own* ship and rudder (so
the controller and the actuator cannot disagree), and it round-trips through a mapping (TOML or
JSON)::

    seed = 0
    [simulation]
    dt_s = 0.01
    integrator = "zoh"
    time_scale = "as-given"   # or "ship": dt and the controller's times in the ship's own time
    [ship]            # particulars (SI), or ship = "paper" (a name of adpilot.plant.ship.fleet) or a .toml path
    [rudder]          # name, max_angle_deg, max_rate_degps, servo_time_constant_s; or a preset name
    [disturbance]     # intensities; or a preset name
    [scenario]        # set-points; or a scenario name or .toml path
    [controller]      # the full controller table; or a preset name, a preset file or a saved .npz

:meth:`RunSpec.from_dict` takes either form; :meth:`RunSpec.to_dict` writes the full one, which
is what ``config.toml`` next to every run holds, so any run can be rebuilt from its files.
:func:`apply_overrides` sets dotted keys (``ship.speed_mps``, ``controller.adaptive.phi``) on top
of a base: the sweep's grid.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigError, short_repr
from ..plant.actuator import RUDDER_PRESETS, RudderLimits
from ..plant.disturbance import DISTURBANCE_PRESETS, WhiteNoise
from ..plant.sea import SeaState, all_disturbance_presets, disturbance_from_mapping
from ..plant.ship import PAPER_SHIP, ShipModel, ShipParticulars
from ..plant.ship.nonlinear import NonlinearHull, NonlinearShip, control_model, plant_of, ship_from_mapping
from .plant import INTEGRATORS, check_run_size, check_seed
from .scenarios import SCENARIOS, Scenario, get_scenario, scenario_from_mapping

__all__ = [
    "RESULTS_VERSION",
    "SPEC_FORMAT_VERSION",
    "SPEC_KEYS",
    "TIME_SCALES",
    "RunSpec",
    "apply_overrides",
    "resolve_mapping",
]

#: Version of the mapping :meth:`RunSpec.to_dict` writes.
SPEC_FORMAT_VERSION = 1
#: Version of what a stored run's record means, in :meth:`RunSpec.key`: a change of how a run's end
#: is judged (2: lost runs, limit cycles; 3: ``observer`` and ``notch`` are the honest filters, the
#: earlier ones ``*-clairvoyant``) makes stored runs of an earlier version be run again instead of
#: mixing two meanings in one store.
RESULTS_VERSION = 3
#: Top-level keys of a run specification (``run`` and ``mode`` are informational and ignored on load).
SPEC_KEYS = ("seed", "simulation", "ship", "rudder", "disturbance", "scenario", "controller")
_INFO_KEYS = ("run", "mode", "format_version")
_SIM_KEYS = ("dt_s", "integrator", "time_scale", "heading_filter", "sensors")
#: ``simulation.time_scale``: the numbers as given, or every time given for the paper's ship rescaled
#: to the run's ship (:mod:`adpilot.plant.ship.timescale`, :mod:`adpilot.control.timing`).
TIME_SCALES = ("as-given", "ship")


def _json(data: Any) -> str:
    from ..io import json_clean

    return json.dumps(json_clean(data, True), sort_keys=True, separators=(",", ":"))


def _sha256(path: str) -> str:
    from ..io import read_limited

    return hashlib.sha256(read_limited(path, "controller", limit=256 * 1024 * 1024)).hexdigest()


# ---------------------------------------------------------------------------------------------
# mappings: shorthands → full tables
# ---------------------------------------------------------------------------------------------


def _resolve_controller(value: Any) -> dict[str, Any]:
    from ..control.registry import CONTROLLER_PRESETS, load_controller_preset

    if isinstance(value, dict):
        return copy.deepcopy(value)
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(
            "controller", value, "must be a preset name, a preset .toml, a saved .npz, sb3:/callable: or a table"
        )
    if value in CONTROLLER_PRESETS:
        family, params, period = CONTROLLER_PRESETS[value]
        return {"type": family, "control_period_s": period, **copy.deepcopy(params)}
    frozen = value.startswith("frozen:")
    name = value[len("frozen:") :] if frozen else value
    if name.endswith(".json"):  # a learned policy file
        from ..control.learned import policy_table

        return policy_table(name, learning=not frozen)
    from ..control.saved import packaged_controller_path

    packaged = packaged_controller_path(name)
    if packaged is not None or name.endswith(".npz"):
        path = str(packaged) if packaged is not None else name
        table: dict[str, Any] = {"saved": path, "sha256": _sha256(path)}
        if frozen:
            table["learning"] = False
        return table
    if frozen:
        raise ConfigError("controller", value, "frozen: takes a saved controller (.npz) or adhdp-trained")
    from ..control.policy import policy_from_spec

    table = policy_from_spec(value)
    if table is not None:
        return table
    if value.endswith(".toml") or Path(value).is_file():
        return dict(load_controller_preset(value))
    raise ConfigError("controller", value, f"unknown controller; allowed: {sorted(CONTROLLER_PRESETS)} or a file")


def resolve_mapping(data: Any, where: str = "run") -> dict[str, Any]:
    """A run mapping with every shorthand (preset name, file path) replaced by its full table.

    Unknown top-level keys are refused with a one-line :class:`ConfigError`.
    """
    if not isinstance(data, dict):
        raise ConfigError(where, data, "must be a table")
    out: dict[str, Any] = {}
    for k, v in data.items():
        if k in _INFO_KEYS:
            continue
        if k not in SPEC_KEYS:
            raise ConfigError(f"{k}", short_repr(v), f"unknown key of a run; allowed: {list(SPEC_KEYS)}")
        out[k] = v
    ship = out.get("ship", "paper")
    if isinstance(ship, str):
        from pathlib import Path

        from ..plant.ship.fleet import FLEET, fleet_ship
        from ..plant.ship.nonlinear import NONLINEAR_HULLS, load_ship_file, nonlinear_hull

        if ship in NONLINEAR_HULLS:
            ship = nonlinear_hull(ship).to_dict()
        elif ship in FLEET or not (ship.endswith(".toml") or Path(ship).exists()):
            ship = fleet_ship(ship).to_dict()
        else:
            ship = load_ship_file(ship).to_dict()
    out["ship"] = copy.deepcopy(ship)
    rudder = out.get("rudder", "unlimited")
    if isinstance(rudder, str):
        if rudder not in RUDDER_PRESETS:
            raise ConfigError("rudder", rudder, f"unknown preset; allowed: {sorted(RUDDER_PRESETS)} or a table")
        rudder = RUDDER_PRESETS[rudder].to_dict()
    out["rudder"] = copy.deepcopy(rudder)
    dist = out.get("disturbance", "default")
    if isinstance(dist, str):
        presets = all_disturbance_presets()
        if dist not in presets:
            raise ConfigError("disturbance", dist, f"unknown preset; allowed: {sorted(presets)} or a table")
        dist = presets[dist].to_dict()
    out["disturbance"] = copy.deepcopy(dist)
    sc = out.get("scenario", "turn-90")
    if isinstance(sc, str):
        sc = get_scenario(sc).to_dict()
    out["scenario"] = copy.deepcopy(sc)
    if "controller" not in out:
        raise ConfigError("controller", None, "missing: a run needs a controller (preset name, file or table)")
    out["controller"] = _resolve_controller(out["controller"])
    sim = out.get("simulation", {})
    if not isinstance(sim, dict):
        raise ConfigError("simulation", sim, "must be a table with dt_s and integrator")
    out["simulation"] = dict(sim)
    out.setdefault("seed", 0)
    return out


def apply_overrides(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """``base`` (resolved) with each dotted key of ``overrides`` set, e.g. ``ship.speed_mps``.

    The first part must be a run key (:data:`SPEC_KEYS`); a dotted key through a value that is not
    a table is refused. Values are not checked here: :meth:`RunSpec.from_dict` checks them.
    """
    out = resolve_mapping(base)
    for key, value in overrides.items():
        if not isinstance(key, str) or not key or any(p == "" for p in key.split(".")):
            raise ConfigError("grid", short_repr(key), "keys must be dotted names such as 'ship.speed_mps'")
        parts = key.split(".")
        if parts[0] not in SPEC_KEYS:
            raise ConfigError(key, short_repr(value), f"unknown run key {parts[0]!r}; allowed: {list(SPEC_KEYS)}")
        if len(parts) == 1:
            if parts[0] in ("ship", "rudder", "disturbance", "scenario", "controller") and isinstance(value, str):
                out[parts[0]] = resolve_mapping({"controller": "pid-paper", parts[0]: value})[parts[0]]
                if parts[0] == "controller":
                    out["controller"] = _resolve_controller(value)
            else:
                out[parts[0]] = copy.deepcopy(value)
            continue
        node = out
        for i, p in enumerate(parts[:-1]):
            nxt = node.get(p)
            if nxt is None:
                nxt = node[p] = {}
            if not isinstance(nxt, dict):
                raise ConfigError(key, short_repr(value), f"{'.'.join(parts[: i + 1])} is not a table")
            node = nxt
        node[parts[-1]] = copy.deepcopy(value)
    return out


@functools.lru_cache(maxsize=64)
def _plant(ship: ShipParticulars | NonlinearHull) -> ShipModel | NonlinearShip:
    return plant_of(ship)


def _model(ship: ShipParticulars | NonlinearHull) -> ShipModel:
    """The linear model controllers are given (a nonlinear hull's linearisation)."""
    return control_model(_plant(ship))


@functools.lru_cache(maxsize=64)
def _template(controller_json: str, ship: ShipParticulars | NonlinearHull, rudder: RudderLimits):
    """The controller built once per (table, ship, rudder); runs get deep copies (building parses the table)."""
    plant = _model(ship)
    ctrl = json.loads(controller_json)
    if "saved" in ctrl:
        from ..control.saved import load_controller

        loaded = load_controller(ctrl["saved"], ship=plant, rudder=rudder)
        if ctrl.get("learning", True) is False:
            if not hasattr(loaded, "frozen_copy"):
                raise ConfigError("controller.learning", False, f"{loaded.name} has no frozen copy")
            frozen = loaded.frozen_copy()
            frozen.reset_on_simulate = False
            return frozen
        return loaded
    from ..control.registry import controller_from_mapping

    return controller_from_mapping(ctrl, plant, rudder)


# ---------------------------------------------------------------------------------------------
# the specification
# ---------------------------------------------------------------------------------------------


def _given_factor(run: Any, ship: Any) -> float | None:
    """The time-scale factor of a mapping :meth:`RunSpec.to_dict` wrote for a ship-time spec (or None).

    Its numbers are already rescaled; the ``run`` table says so. The factor is kept (so that the
    round trip gives the same spec and :meth:`RunSpec.key`) when it is the ship's own; a ``run``
    table that does not match the ship (the ship was edited) is informational only, as before.
    """
    if not isinstance(run, dict) or run.get("time_scale") != "ship":
        return None
    f = run.get("time_scale_factor")
    if isinstance(f, bool) or not isinstance(f, (int, float)) or not math.isfinite(f) or f <= 0:
        return None
    from ..plant.ship.timescale import time_scale_factor

    own = time_scale_factor(_model(ship))
    return float(f) if abs(float(f) - own) <= 1e-12 * own else None


@dataclass(frozen=True)
class RunSpec:
    """One run, validated (see module docstring). Build with :meth:`create` or :meth:`from_dict`.

    Parameters
    ----------
    controller_json : str
        The controller's full table as canonical JSON (read it with :attr:`controller`).
    scenario : Scenario
    ship : ShipParticulars
    rudder : RudderLimits
    disturbance : WhiteNoise or SeaState
    dt_s : float
        Integration step [s].
    integrator : {"zoh", "rk4"}
    seed : int
        Split by ``SeedSequence`` into the noise and controller generators.
    time_scale_factor : float or None
        Set when the spec was built with ``time_scale = "ship"``: the factor (L/U)/20 s its times
        were rescaled by (``dt_s`` and the controller table hold the rescaled values).
    heading_filter : str
        The wave filter between the compass and the controller (:mod:`adpilot.control.heading_filter`).
    sensors : str
        The instruments (:mod:`adpilot.plant.sensors`): ``"ideal"`` (default) or ``"marine"``.
    """

    controller_json: str
    scenario: Scenario = field(default_factory=lambda: SCENARIOS["turn-90"])
    ship: ShipParticulars | NonlinearHull = PAPER_SHIP
    rudder: RudderLimits = field(default_factory=lambda: RUDDER_PRESETS["unlimited"])
    disturbance: WhiteNoise | SeaState = field(default_factory=lambda: DISTURBANCE_PRESETS["default"])
    dt_s: float = 0.01
    integrator: str = "zoh"
    seed: int = 0
    time_scale_factor: float | None = None
    heading_filter: str = "none"
    sensors: str = "ideal"

    def __post_init__(self) -> None:
        from ..plant.sensors import check_sensors
        from ..plant.ship.timescale import check_sampling
        from .episode import check_heading_filter

        check_seed(self.seed)
        check_heading_filter(self.heading_filter)
        check_sensors(self.sensors)
        if self.controller.get("type") == "lqg" and self.heading_filter != "none":
            raise ConfigError(
                "simulation.heading_filter",
                self.heading_filter,
                "must be 'none' for lqg: it filters the raw instruments",
            )
        if self.integrator not in INTEGRATORS:
            raise ConfigError("simulation.integrator", self.integrator, f"must be one of {list(INTEGRATORS)}")
        # builds (and caches) the controller once: validates the table against this ship and rudder
        ctrl = _template(self.controller_json, self.ship, self.rudder)
        check_run_size(self.scenario, self.dt_s, ctrl.context.control_period_s)
        if self.integrator == "zoh" and isinstance(self.ship, NonlinearHull):
            raise ConfigError("simulation.integrator", "zoh", "a nonlinear hull needs 'rk4' (the default for one)")
        check_sampling(_model(self.ship), self.dt_s, ctrl.context.control_period_s)

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def create(cls, controller: Any, **parts: Any) -> RunSpec:
        """A spec from a controller (preset name, file or table) and any of the mapping's parts.

        ``parts`` take the same shorthands as :meth:`from_dict`: ``scenario="narrow-river"``,
        ``rudder="fast"``, ``ship="paper"``, ``seed=3``, ``dt_s=0.01``, ``integrator="zoh"``; dotted
        keys (``**{"controller.adaptive.phi": 2e-5}``) are overrides.
        """
        data: dict[str, Any] = {"controller": controller}
        overrides = {k: parts.pop(k) for k in [k for k in parts if "." in k]}
        sim = {}
        for k in _SIM_KEYS:
            if k in parts:
                sim[k] = parts.pop(k)
        if sim:
            data["simulation"] = sim
        for k, v in parts.items():
            if isinstance(v, (ShipParticulars, NonlinearHull)):
                v = v.to_dict()
            elif isinstance(v, (RudderLimits, WhiteNoise, SeaState, Scenario)):
                v = v.to_dict()
            data[k] = v
        return cls.from_dict(data, overrides)

    @classmethod
    def from_dict(cls, data: Any, overrides: dict[str, Any] | None = None) -> RunSpec:
        """Build from a run mapping (shorthands allowed) and optional dotted ``overrides``."""
        d = apply_overrides(data, overrides or {})
        sim = d["simulation"]
        for k in sim:
            if k not in _SIM_KEYS:
                raise ConfigError(f"simulation.{k}", short_repr(sim[k]), f"unknown key; allowed: {list(_SIM_KEYS)}")
        dt = sim.get("dt_s", 0.01)
        if isinstance(dt, bool) or not isinstance(dt, (int, float)):
            raise ConfigError("simulation.dt_s", dt, "must be a number [s]")
        ship = ship_from_mapping(d["ship"], where="ship")
        integ = sim.get("integrator", "rk4" if isinstance(ship, NonlinearHull) else "zoh")
        time_scale = sim.get("time_scale", "as-given")
        if time_scale not in TIME_SCALES:
            raise ConfigError("simulation.time_scale", short_repr(time_scale), f"must be one of {list(TIME_SCALES)}")
        r = d["rudder"]
        if not isinstance(r, dict):
            raise ConfigError("rudder", r, "must be a preset name or a table")
        allowed = {"name", "max_angle_deg", "max_rate_degps", "servo_time_constant_s"}
        for k in r:
            if k not in allowed:
                raise ConfigError(f"rudder.{k}", short_repr(r[k]), f"unknown key; allowed: {sorted(allowed)}")
        for k in ("max_angle_deg", "max_rate_degps", "servo_time_constant_s"):
            v = r.get(k, 0.0 if k == "servo_time_constant_s" else math.inf)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ConfigError(f"rudder.{k}", short_repr(v), "must be a number")
        rname = r.get("name", "custom")
        if not isinstance(rname, str):
            raise ConfigError("rudder.name", short_repr(rname), "must be a string")
        rudder = RudderLimits.from_deg(
            r.get("max_angle_deg", math.inf),
            r.get("max_rate_degps", math.inf),
            r.get("servo_time_constant_s", 0.0),
            name=rname,
        )
        dist = disturbance_from_mapping(d["disturbance"], "disturbance")
        scenario = scenario_from_mapping(d["scenario"])
        ctrl = d["controller"]
        if not isinstance(ctrl, dict):
            raise ConfigError("controller", short_repr(ctrl), "must be a table")
        if "saved" in ctrl:
            extra = set(ctrl) - {"saved", "sha256", "learning"}
            if extra:
                raise ConfigError(
                    f"controller.{sorted(extra)[0]}", "", "a saved controller takes only saved, sha256, learning"
                )
            if "learning" in ctrl and not isinstance(ctrl["learning"], bool):
                raise ConfigError("controller.learning", short_repr(ctrl["learning"]), "must be true or false")
            path = ctrl["saved"]
            if not isinstance(path, str):
                raise ConfigError("controller.saved", short_repr(path), "must be the path of a saved .npz")
            digest = _sha256(path)
            if ctrl.get("sha256", digest) != digest:
                raise ConfigError(
                    "controller.saved", path, "the file has changed since this run was specified (sha256 differs)"
                )
            ctrl = {"saved": path, "sha256": digest, **({"learning": False} if ctrl.get("learning") is False else {})}
        else:
            from ..control.registry import controller_from_mapping

            if ctrl.get("type") == "lqg" and "sea" not in ctrl:  # designed for the run's sea and instruments
                ctrl = {**ctrl, "sea": dist.to_dict() if isinstance(dist, SeaState) else None}
                ctrl.setdefault("sensors", sim.get("sensors", "ideal"))
                if isinstance(ship, NonlinearHull):  # its sea loads need the hull's own mass matrix
                    ctrl["hull"] = ship.to_dict()
            ctrl = controller_from_mapping(ctrl, _model(ship), rudder).config()
        factor = None
        if time_scale == "ship":
            from .shiptime import in_ship_time

            scaled = in_ship_time(ctrl, dt, dist, _model(ship).particulars)
            ctrl, dt, dist, factor = scaled.controller, scaled.dt_s, scaled.disturbance, scaled.factor
        elif isinstance(data, dict):
            factor = _given_factor(data.get("run"), ship)
        return cls(
            controller_json=_json(ctrl),
            scenario=scenario,
            ship=ship,
            rudder=rudder,
            disturbance=dist,
            dt_s=float(dt),
            integrator=integ if isinstance(integ, str) else short_repr(integ),
            seed=check_seed(d["seed"]),
            time_scale_factor=factor,
            heading_filter=sim.get("heading_filter", "none")
            if isinstance(sim.get("heading_filter", "none"), str)
            else short_repr(sim.get("heading_filter")),
            sensors=sim.get("sensors", "ideal")
            if isinstance(sim.get("sensors", "ideal"), str)
            else short_repr(sim.get("sensors")),
        )

    # -- views -----------------------------------------------------------------------------------
    @property
    def controller(self) -> dict[str, Any]:
        """The controller's full table (a fresh copy)."""
        return json.loads(self.controller_json)

    @property
    def is_saved_controller(self) -> bool:
        """True for a controller loaded from a saved ``.npz`` (it keeps its weights: no reset)."""
        return "saved" in self.controller

    def with_seed(self, seed: int) -> RunSpec:
        """A copy with another seed (no other field changes, so nothing else is re-validated)."""
        new = copy.copy(self)
        object.__setattr__(new, "seed", check_seed(seed))
        return new

    def plant(self) -> ShipModel | NonlinearShip:
        """The plant the engines step (a :class:`ShipModel`, or a :class:`NonlinearShip`)."""
        return _plant(self.ship)

    def control_model(self) -> ShipModel:
        """The linear model the controllers are given (a nonlinear hull's linearisation)."""
        return _model(self.ship)

    def build_controller(self, plant: ShipModel | None = None):
        """A fresh controller whose context comes from this spec's ship and rudder (``plant`` is ignored)."""
        return copy.deepcopy(_template(self.controller_json, self.ship, self.rudder))

    def to_dict(self) -> dict[str, Any]:
        """The full run mapping (TOML/JSON-ready); :meth:`from_dict` of it gives this spec back."""
        out = {
            "seed": self.seed,
            "simulation": {
                "dt_s": self.dt_s,
                "integrator": self.integrator,
                **({"heading_filter": self.heading_filter} if self.heading_filter != "none" else {}),
                **({"sensors": self.sensors} if self.sensors != "ideal" else {}),
            },
            "ship": self.ship.to_dict(),
            "rudder": self.rudder.to_dict(),
            "disturbance": self.disturbance.to_dict(),
            "scenario": self.scenario.to_dict(),
            "controller": self.controller,
        }
        if self.time_scale_factor is not None:  # informational: the numbers above are already rescaled
            out["run"] = {"time_scale": "ship", "time_scale_factor": self.time_scale_factor}
        return out

    def replace(self, **overrides: Any) -> RunSpec:
        """A copy with dotted overrides applied (``seed=3``, ``**{"ship.speed_mps": 9.0}``)."""
        return RunSpec.from_dict(self.to_dict(), overrides)

    def key(self) -> str:
        """A stable identifier of this run (hash of its full mapping and :data:`RESULTS_VERSION`)."""
        head = {"v": SPEC_FORMAT_VERSION, "results": RESULTS_VERSION}
        return hashlib.sha256(_json({**head, **self.to_dict()}).encode()).hexdigest()[:20]
