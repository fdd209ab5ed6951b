r"""Nonlinear hulls behind the :class:`~adpilot.sim.plant.Plant` interface, and their linearisation.

Two models: the MMG standard method (:mod:`adpilot.plant.ship.mmg`, the KVLCC2 tanker)
and the whole-ship polynomial model of the Mariner (:mod:`adpilot.plant.ship.abkowitz`).

A :class:`NonlinearHull` is the data (particulars, coefficients, propeller); a
:class:`NonlinearShip` is the plant the engines step. Its state is ``[v, r, ψ, u, x, y]``: the
first three are the linear model's (so every table, metric and figure that reads sway, yaw rate and
heading reads them unchanged), then the surge speed u [m/s] and the position x (north), y (east)
[m]. The disturbance ``w`` of eq (27) enters as on the linear plant: added to v̇, ṙ and ψ̇.

:meth:`NonlinearShip.linearised` is the linear :class:`~adpilot.plant.ship.model.ShipModel` of the
sway–yaw–heading motion at the straight-course operating point (u = U_0, found by solving for the
trim): central differences of the same rate functions. Every linear-model controller (MPC, the
model-based PID, the bound's LP) is given it: an honest model mismatch.

Named hulls (:data:`NONLINEAR_HULLS`): ``kvlcc2-mmg`` (full scale, L = 320 m, 15.5 kn, with the
model-scale coefficients: no scale-effect correction of the wake or the resistance),
``kvlcc2-mmg-l7`` (the same hull Froude-scaled to the L7 tank model, L = 7 m, 1.179 m/s: the
conditions of Y&Y's tests), ``mariner-nl`` (L = 160.93 m, 15 kn).

A coefficient file (TOML)::

    [ship]
    model = "mmg"                 # or "abkowitz"
    propeller_rps = "self-propulsion"   # or a number [1/s]
    [ship.particulars]            # MMG_PARTICULARS
    ...
    [ship.coefficients]           # MMG_COEFFICIENTS (or the Mariner's names)
    ...

Every value is required, finite and checked; an rps that cannot propel the ship is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import ConfigError
from .abkowitz import MARINER_COEFFICIENTS, MARINER_PARTICULARS, abkowitz_rates, pack_abkowitz
from .mmg import (
    KVLCC2_MMG,
    KVLCC2_PARTICULARS,
    MMG_COEFFICIENTS,
    MMG_PARTICULARS,
    mmg_rates,
    pack_mmg,
    self_propulsion_rps,
)
from .model import ShipModel
from .particulars import ShipParticulars

__all__ = [
    "NONLINEAR_HULLS",
    "NONLINEAR_KINDS",
    "NonlinearHull",
    "NonlinearShip",
    "control_model",
    "kinematics",
    "load_ship_file",
    "nonlinear_hull",
    "nonlinear_hull_from_mapping",
    "plant_by_name",
    "plant_of",
    "ship_from_mapping",
]

#: Plant kinds → the engine's plant code (0 is the linear plant).
NONLINEAR_KINDS = {"mmg": 1, "abkowitz": 2}
_RATES = {"mmg": mmg_rates, "abkowitz": abkowitz_rates}
_ABK_PARTICULARS = tuple(MARINER_PARTICULARS)
_ABK_COEFFICIENTS = tuple(MARINER_COEFFICIENTS)
#: A given rps must give a straight-course speed in this range × ``speed_mps`` (the coefficients'
#: speed): the MMG coefficients are measured near one Froude number, and a ship at a crawl does not steer.
RPS_SPEED_RANGE = (0.25, 1.5)
#: The fields of :class:`ShipParticulars` a nonlinear hull fills (time scale, rudder class, range).
_SHIP_FIELDS = (
    "length_m",
    "beam_m",
    "draught_m",
    "block_coefficient",
    "displacement_m3",
    "speed_mps",
    "rudder_area_m2",
    "water_density_kgpm3",
    "xg_m",
    "radius_of_gyration_m",
)
#: The sway speed [m/s] and the rudder [rad] the trim search may reach (beyond: no straight course).
_TRIM_LIMIT = 0.2


def kinematics(u: float, v: float, r: float, psi: float) -> tuple[float, float, float]:
    """(ψ̇, ẋ, ẏ): heading rate [rad/s] and the north, east velocity [m/s] of a ship at heading ψ."""
    c = math.cos(psi)
    s = math.sin(psi)
    return r, u * c - v * s, u * s + v * c


def _scale(p: dict[str, float], lam: float) -> dict[str, float]:
    """Froude scaling by λ (lengths × λ, areas × λ², volume × λ³, speed × √λ)."""
    out = dict(p)
    for k in (
        "length_m",
        "beam_m",
        "draught_m",
        "xg_m",
        "propeller_diameter_m",
        "rudder_span_m",
        "radius_of_gyration_m",
    ):
        out[k] = p[k] * lam
    out["rudder_area_m2"] = p["rudder_area_m2"] * lam**2
    out["displacement_m3"] = p["displacement_m3"] * lam**3
    out["speed_mps"] = p["speed_mps"] * math.sqrt(lam)
    return out


def _finite(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise ConfigError(where, value, "must be a finite number")
    return float(value)


@dataclass(frozen=True, eq=False)
class NonlinearHull:
    """A nonlinear hull: its model, particulars, coefficients and propeller (module docstring).

    Parameters
    ----------
    model : {"mmg", "abkowitz"}
    particulars : dict
        :data:`~adpilot.plant.ship.mmg.MMG_PARTICULARS` (MMG) or the Mariner's names (SI).
    coefficients : dict
        Every coefficient of the model, finite.
    propeller_rps : float or "self-propulsion"
        MMG only: the propeller speed [1/s], or the self-propulsion point at the approach speed
        (solved, :func:`~adpilot.plant.ship.mmg.self_propulsion_rps`). A given rps sets the
        approach speed: the straight-course speed it gives (solved).
    name : str
    """

    model: str
    particulars: dict[str, float]
    coefficients: dict[str, float]
    propeller_rps: float | str = "self-propulsion"
    name: str = "custom"
    rps: float = field(init=False, default=math.nan)
    ship_particulars: ShipParticulars = field(init=False, repr=False, compare=False, default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.model not in NONLINEAR_KINDS:
            raise ConfigError("ship.model", self.model, f"must be 'linear' or one of {sorted(NONLINEAR_KINDS)}")
        names_p, names_c = (
            (MMG_PARTICULARS, MMG_COEFFICIENTS) if self.model == "mmg" else (_ABK_PARTICULARS, _ABK_COEFFICIENTS)
        )
        for what, names, data in (
            ("particulars", names_p, self.particulars),
            ("coefficients", names_c, self.coefficients),
        ):
            if not isinstance(data, dict):
                raise ConfigError(f"ship.{what}", data, "must be a table")
            for k in data:
                if k not in names:
                    raise ConfigError(f"ship.{what}.{k}", data[k], f"unknown key; allowed: {list(names)}")
            for k in names:
                if k not in data:
                    raise ConfigError(
                        f"ship.{what}.{k}", None, f"missing value (a {self.model} hull needs all of {list(names)})"
                    )
            object.__setattr__(self, what, {k: _finite(f"ship.{what}.{k}", data[k]) for k in names})
        p = dict(self.particulars)
        for k in ("length_m", "draught_m", "displacement_m3", "speed_mps", "rudder_area_m2", "water_density_kgpm3"):
            if p[k] <= 0.0:
                raise ConfigError(f"ship.particulars.{k}", p[k], "must be > 0")
        if self.model == "mmg":
            for k in ("propeller_diameter_m", "rudder_span_m", "radius_of_gyration_m"):
                if p[k] <= 0.0:
                    raise ConfigError(f"ship.particulars.{k}", p[k], "must be > 0")
            if self.propeller_rps == "self-propulsion":
                try:
                    rps = self_propulsion_rps(p, self.coefficients)
                except ValueError as exc:
                    raise ConfigError("ship.propeller_rps", "self-propulsion", str(exc)) from None
            else:
                rps = _finite("ship.propeller_rps", self.propeller_rps)
                if rps <= 0.0:
                    raise ConfigError("ship.propeller_rps", rps, "must be > 0 (or 'self-propulsion')")
                p["speed_mps"] = self._straight_speed(p, rps)
                object.__setattr__(self, "particulars", p)
            object.__setattr__(self, "rps", float(rps))
        elif self.propeller_rps != "self-propulsion":
            raise ConfigError("ship.propeller_rps", self.propeller_rps, "only an MMG hull has a propeller model")
        sp = {k: p[k] for k in _SHIP_FIELDS}
        try:
            object.__setattr__(self, "ship_particulars", ShipParticulars(**sp))
        except ConfigError as exc:
            raise ConfigError(exc.field.replace("ship.", "ship.particulars.", 1), exc.value, exc.allowed) from None

    def _straight_speed(self, p: dict[str, float], rps: float) -> float:
        """The surge speed at which X = 0 on a straight course with this rps (bisection)."""
        packed = pack_mmg(p, self.coefficients, rps)

        def x_force(u: float) -> float:
            return mmg_rates(packed, u, 0.0, 0.0, 0.0)[0]

        lo, hi = 1e-3 * p["speed_mps"], 5.0 * p["speed_mps"]
        if not (x_force(lo) > 0.0 and x_force(hi) < 0.0):
            raise ConfigError(
                "ship.propeller_rps",
                rps,
                f"cannot propel the ship: no straight-course speed in [{lo:.3g}, {hi:.3g}] m/s "
                f"(the self-propulsion rps at {p['speed_mps']:g} m/s is "
                f"{self_propulsion_rps(p, self.coefficients):.4g})",
            )
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if x_force(mid) > 0.0:
                lo = mid
            else:
                hi = mid
        speed = 0.5 * (lo + hi)
        a, b = (x * p["speed_mps"] for x in RPS_SPEED_RANGE)
        if not a <= speed <= b:
            raise ConfigError(
                "ship.propeller_rps",
                rps,
                f"cannot propel the ship at a manoeuvring speed: it gives {speed:.4g} m/s, outside "
                f"[{a:.4g}, {b:.4g}] m/s ({RPS_SPEED_RANGE[0]:g}–{RPS_SPEED_RANGE[1]:g} × the approach speed "
                "the coefficients were measured at)",
            )
        return speed

    def _key(self) -> str:
        import json

        return json.dumps(self.to_dict(), sort_keys=True)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, NonlinearHull) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    @property
    def length_m(self) -> float:
        """L [m]."""
        return self.ship_particulars.length_m

    @property
    def speed_mps(self) -> float:
        """Approach speed U_0 [m/s]."""
        return self.ship_particulars.speed_mps

    def packed(self) -> np.ndarray:
        """The constants the rate function reads (:func:`pack_mmg` / :func:`pack_abkowitz`)."""
        if self.model == "mmg":
            return pack_mmg(self.particulars, self.coefficients, self.rps)
        return pack_abkowitz(self.particulars, self.coefficients)

    def to_dict(self) -> dict[str, Any]:
        """The TOML-ready ``[ship]`` table (rebuilds this hull)."""
        d: dict[str, Any] = {
            "model": self.model,
            "name": self.name,
            "particulars": dict(self.particulars),
            "coefficients": dict(self.coefficients),
        }
        if self.model == "mmg":
            d["propeller_rps"] = (
                self.propeller_rps if isinstance(self.propeller_rps, str) else float(self.propeller_rps)
            )
        return d


def _kvlcc2(full: bool) -> NonlinearHull:
    p = dict(KVLCC2_PARTICULARS) if full else _scale(KVLCC2_PARTICULARS, 7.0 / 320.0)
    return NonlinearHull("mmg", p, dict(KVLCC2_MMG), "self-propulsion", "kvlcc2-mmg" if full else "kvlcc2-mmg-l7")


#: The named nonlinear hulls (``ship = "kvlcc2-mmg"`` in a run file or a command).
NONLINEAR_HULLS: dict[str, Any] = {
    "kvlcc2-mmg": lambda: _kvlcc2(True),
    "kvlcc2-mmg-l7": lambda: _kvlcc2(False),
    "mariner-nl": lambda: NonlinearHull(
        "abkowitz", dict(MARINER_PARTICULARS), dict(MARINER_COEFFICIENTS), name="mariner-nl"
    ),
}
_CACHE: dict[str, NonlinearHull] = {}


def nonlinear_hull(name: str) -> NonlinearHull:
    """A named nonlinear hull (cached; hulls are immutable)."""
    if name not in NONLINEAR_HULLS:
        raise ConfigError("ship", name, f"unknown nonlinear hull; allowed: {sorted(NONLINEAR_HULLS)}")
    if name not in _CACHE:
        _CACHE[name] = NONLINEAR_HULLS[name]()
    return _CACHE[name]


def nonlinear_hull_from_mapping(data: Any, where: str = "ship") -> NonlinearHull:
    """A hull from its ``[ship]`` table (``model`` = "mmg" | "abkowitz"); one-line errors."""
    if not isinstance(data, dict):
        raise ConfigError(where, data, "must be a table")
    allowed = {"model", "name", "particulars", "coefficients", "propeller_rps"}
    for k in data:
        if k not in allowed:
            raise ConfigError(f"{where}.{k}", data[k], f"unknown key of a nonlinear hull; allowed: {sorted(allowed)}")
    for k in ("particulars", "coefficients"):
        if k not in data:
            raise ConfigError(f"{where}.{k}", None, "missing table")
    name = data.get("name", "custom")
    if not isinstance(name, str):
        raise ConfigError(f"{where}.name", name, "must be a string")
    rps = data.get("propeller_rps", "self-propulsion")
    if isinstance(rps, str) and rps != "self-propulsion":
        raise ConfigError(f"{where}.propeller_rps", rps, "must be a number [1/s] or 'self-propulsion'")
    return NonlinearHull(data.get("model"), data["particulars"], data["coefficients"], rps, name)


class NonlinearShip:
    """The plant of a :class:`NonlinearHull`: state ``[v, r, ψ, u, x, y]`` (module docstring).

    Parameters
    ----------
    hull : NonlinearHull
    """

    #: Number of states.
    n_states = 6

    def __init__(self, hull: NonlinearHull) -> None:
        self.hull = hull
        self.kind = hull.model
        self.code = NONLINEAR_KINDS[hull.model]
        self.coef = hull.packed()
        self.coef.setflags(write=False)
        self._rates = _RATES[hull.model]
        self._lin: ShipModel | None = None
        self._trim: tuple[float, float] | None = None

    @property
    def particulars(self) -> ShipParticulars:
        """The main particulars (time scale, rudder class, range limits)."""
        return self.hull.ship_particulars

    def rates(self, u: float, v: float, r: float, delta: float) -> tuple[float, float, float]:
        """(u̇, v̇, ṙ) of the hull's model."""
        return self._rates(self.coef, u, v, r, delta)

    def derivatives(self, x: np.ndarray, delta: float, w: np.ndarray | None = None) -> np.ndarray:
        """ẋ of ``x`` = [v, r, ψ, u, x, y] with rudder ``delta`` [rad] and additive rates ``w``.

        ``w`` has 3 entries (the eq-27 noise on v̇, ṙ, ψ̇) or 6 (also on u̇, ẋ, ẏ: the sea's loads
        and current, :func:`adpilot.plant.sea.sea_rates`).
        """
        v, r, psi, u = float(x[0]), float(x[1]), float(x[2]), float(x[3])
        ud, vd, rd = self._rates(self.coef, u, v, r, delta)
        pd, xd, yd = kinematics(u, v, r, psi)
        out = np.array([vd, rd, pd, ud, xd, yd])
        if w is not None:
            out[: len(w)] += w
        return out

    def force_to_acceleration(self) -> np.ndarray:
        """E (3×3): (u̇, v̇, ṙ) = E (X, Y, N) for an external force [N] and moment [N m] on the hull.

        The inverse of the model's mass matrix (rigid body and added mass): MMG eq 4 with its
        dimensional masses; the Mariner's prime masses × ½ρL³ (forces ½ρL²U², moments ½ρL³U²).
        """
        c = self.coef
        if self.kind == "mmg":
            from .mmg import MMG_LAYOUT

            i = {k: j for j, k in enumerate(MMG_LAYOUT)}
            m11, m22, mxg, m66 = c[i["m11"]], c[i["m22"]], c[i["mxg"]], c[i["m66"]]
            Mvr = np.array([[m22, mxg], [mxg, m66]])
            E = np.zeros((3, 3))
            E[0, 0] = 1.0 / m11
            E[1:, 1:] = np.linalg.inv(Mvr)
            return E
        from .abkowitz import ABKOWITZ_LAYOUT

        i = {k: j for j, k in enumerate(ABKOWITZ_LAYOUT)}
        L = c[i["L"]]
        q = 0.5 * self.particulars.water_density_kgpm3 * L**3
        m11, m22, m23, m32, m33 = (c[i[k]] for k in ("m11", "m22", "m23", "m32", "m33"))
        # prime: M' [v̇ L/U², ṙ L²/U²] = [Y/(½ρL²U²), N/(½ρL³U²)]  ⇒  dimensional M = q [[m22, m23 L], [m32 L, m33 L²]]
        Mvr = q * np.array([[m22, m23 * L], [m32 * L, m33 * L * L]])
        E = np.zeros((3, 3))
        E[0, 0] = 1.0 / (q * m11)
        E[1:, 1:] = np.linalg.inv(Mvr)
        return E

    def initial_state(self, psi0: float) -> np.ndarray:
        """The straight-course state at heading ``psi0``: [v_trim, 0, ψ0, U_0, 0, 0]."""
        v0, _ = self.trim
        return np.array([v0, 0.0, psi0, self.particulars.speed_mps, 0.0, 0.0])

    @property
    def trim(self) -> tuple[float, float]:
        """(v [m/s], δ [rad]) of the straight course r = 0 at u = U_0 (zero for a symmetric hull).

        The Mariner's propeller asymmetry (Y_0, N_0) needs a little rudder and drift to sail
        straight; solved by Newton's method on (v̇, ṙ) = 0.
        """
        if self._trim is None:
            U = self.particulars.speed_mps
            v, d = 0.0, 0.0
            for _ in range(50):
                f0 = np.array(self.rates(U, v, 0.0, d)[1:])
                if np.max(np.abs(f0)) < 1e-15:
                    break
                h = 1e-7
                J = np.column_stack(
                    [
                        (np.array(self.rates(U, v + h, 0.0, d)[1:]) - np.array(self.rates(U, v - h, 0.0, d)[1:]))
                        / (2 * h),
                        (np.array(self.rates(U, v, 0.0, d + h)[1:]) - np.array(self.rates(U, v, 0.0, d - h)[1:]))
                        / (2 * h),
                    ]
                )
                step = np.linalg.solve(J, -f0)
                v, d = v + float(step[0]), d + float(step[1])
            if not (abs(v) <= _TRIM_LIMIT * U and abs(d) <= _TRIM_LIMIT):
                raise ConfigError("ship", self.hull.name, f"no straight-course trim (v = {v:.3g} m/s, δ = {d:.3g} rad)")
            self._trim = (v, d)
        return self._trim

    @property
    def rudder_sign(self) -> float:
        """+1 if a positive rudder turns toward positive heading (from the linearisation's b₂)."""
        return self.linearised.rudder_sign

    @property
    def linearised(self) -> ShipModel:
        """The linear sway–yaw–heading model at the straight-course trim (central differences).

        A = ∂(v̇, ṙ, ψ̇)/∂(v, r, ψ), B = ∂(v̇, ṙ, ψ̇)/∂δ at u = U_0, r = 0 and the trim (v, δ).
        The MMG rudder's flow straightening γ_R and wake C₂ change at β = 0: the central difference
        averages the two sides (a kink, not a smooth point). The model also carries the one-sided
        linearisations (``ShipModel.sided``): forward differences toward a turn to positive heading
        (r > 0 with its bow-in drift v < 0, the rudder that starts it) and toward negative heading;
        the MPC predicts each leg with the one of its side.
        """
        if self._lin is None:
            U = self.particulars.speed_mps
            v0, d0 = self.trim
            hv, hr, hd = 1e-6 * U, 1e-6 * U / self.particulars.length_m, 1e-6

            def f(v: float, r: float, d: float) -> np.ndarray:
                return np.array(self.rates(U, v, r, d)[1:])

            def model(lo: tuple[float, float, float], hi: tuple[float, float, float]):
                """(A, B) from differences of (v̇, ṙ) between the offsets ``lo`` and ``hi`` of (v, r, δ)."""
                cols = []
                for i, h in enumerate((hv, hr, hd)):
                    a, b = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
                    a[i], b[i] = lo[i] * h, hi[i] * h
                    cols.append((f(v0 + b[0], b[1], d0 + b[2]) - f(v0 + a[0], a[1], d0 + a[2])) / (b[i] - a[i]))
                dv, dr, dd = cols
                A = np.array([[dv[0], dr[0], 0.0], [dv[1], dr[1], 0.0], [0.0, 1.0, 0.0]])
                return A, np.array([dd[0], dd[1], 0.0])

            A, B = model((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))  # central
            sign = 1.0 if B[1] > 0 else -1.0
            # one-sided toward a turn to positive heading (r > 0, the bow-in drift v < 0, the rudder that
            # starts it), and toward negative heading
            sided = tuple(model((0.0, 0.0, 0.0), (-s, s, s * sign)) for s in (1.0, -1.0))
            self._lin = ShipModel.from_matrices(
                self.particulars, A, B, source=f"linearised {self.hull.name}", sided=sided
            )
        return self._lin

    def summary(self) -> dict[str, Any]:
        """A JSON-ready summary (``adpilot ship --json`` on a nonlinear hull)."""
        lin = self.linearised.summary()
        v0, d0 = self.trim
        return {
            "model": self.kind,
            "name": self.hull.name,
            "propeller_rps": self.hull.rps if self.kind == "mmg" else None,
            "propeller_given": self.kind == "mmg" and not isinstance(self.hull.propeller_rps, str),
            "trim": {"v_mps": v0, "rudder_deg": math.degrees(d0)},
            "rudder_sign": self.rudder_sign,
            "linearised": lin,
            "hull": self.hull.to_dict(),
        }


def ship_from_mapping(data: Any, where: str = "ship") -> ShipParticulars | NonlinearHull:
    """The ``[ship]`` table of a run: particulars (the linear model), or a nonlinear hull (``model`` key)."""
    from .particulars import particulars_from_mapping

    if isinstance(data, dict) and data.get("model", "linear") != "linear":
        return nonlinear_hull_from_mapping(data, where)
    if isinstance(data, dict) and "model" in data:
        data = {k: v for k, v in data.items() if k != "model"}
    return particulars_from_mapping(data, where=where)


def plant_of(ship: ShipParticulars | NonlinearHull) -> ShipModel | NonlinearShip:
    """The plant the engines step for a run's ship."""
    return NonlinearShip(ship) if isinstance(ship, NonlinearHull) else ShipModel(ship)


def control_model(plant: Any) -> ShipModel:
    """The linear model a controller is given: the plant itself, or a nonlinear plant's linearisation."""
    return plant.linearised if isinstance(plant, NonlinearShip) else plant


def load_ship_file(path: str | Path) -> ShipParticulars | NonlinearHull:
    """A ship file: a ``[ship]`` table of particulars, or of a nonlinear hull (``model = "mmg"``)."""
    from ...io import load_toml

    data = load_toml(path, "ship", ("ship",))
    ship = ship_from_mapping(data["ship"])
    if isinstance(ship, NonlinearHull) and ship.name == "custom":
        object.__setattr__(ship, "name", Path(path).stem)
    return ship


def plant_by_name(name: str | None) -> ShipModel | NonlinearShip:
    """The plant of a ship named in a command or an environment: a fleet ship, a nonlinear hull or a ship file."""
    from .fleet import FLEET

    if name is None:
        return ShipModel()
    if name in FLEET:
        return ShipModel(FLEET[name])
    if name in NONLINEAR_HULLS:
        return NonlinearShip(nonlinear_hull(name))
    if not (name.endswith(".toml") or Path(name).exists()):
        raise ConfigError(
            "ship", name, f"unknown ship; allowed: {sorted(FLEET)}, {sorted(NONLINEAR_HULLS)} or a ship .toml file"
        )
    return plant_of(load_ship_file(name))
