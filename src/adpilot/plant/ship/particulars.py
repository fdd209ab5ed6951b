"""Ship particulars (paper Table 1), validated, loadable from TOML.

All quantities are SI. The paper's Table 1 lists "m = 30 000 m³", which is the displacement
*volume* ∇; the mass is ρ∇ (paper-reading.md §1). ρ cancels out of A and B.
"""

from __future__ import annotations

from dataclasses import MISSING, asdict, dataclass, fields
from pathlib import Path
from typing import Any

from ...errors import ConfigError, check_in_range

__all__ = [
    "DISPLACEMENT_CONSISTENCY",
    "PAPER_SHIP",
    "PLAUSIBLE_RANGES",
    "ShipParticulars",
    "load_particulars",
    "particulars_from_mapping",
    "scaled_paper_ship",
]


#: Plausibility range of each particular (SI). Outside them the Clarke (1983) regressions, fitted
#: to merchant hulls, mean nothing, and numbers such as 1e300 or a subnormal length would overflow.
#: An unstable hull inside them is allowed (and reported); see docs/files.md.
PLAUSIBLE_RANGES: dict[str, tuple[float, float]] = {
    "length_m": (1.0, 500.0),
    "beam_m": (0.1, 100.0),
    "draught_m": (0.02, 40.0),
    "block_coefficient": (0.3, 1.0),
    "displacement_m3": (1e-3, 2e6),
    "speed_mps": (0.1, 30.0),
    "rudder_area_m2": (1e-4, 500.0),
    "water_density_kgpm3": (950.0, 1100.0),
    "xg_m": (-125.0, 125.0),
    "radius_of_gyration_m": (0.05, 250.0),
}

#: Dimensionless ratios that must hold: (field, low, high, divided by, what).
_RATIOS = (
    ("beam_m", 0.05, 0.5, "L", "B/L"),
    ("draught_m", 0.05, 0.95, "beam_m", "T/B"),
    ("rudder_area_m2", 0.002, 0.1, "L·T", "A_δ/(L·T)"),
    ("xg_m", -0.25, 0.25, "L", "x_G/L"),
    ("radius_of_gyration_m", 0.1, 0.5, "L", "r_g/L"),
)

#: ∇ / (Cb·L·B·T) must lie in this range (Table 1: 30 000 / 32 985 = 0.91).
DISPLACEMENT_CONSISTENCY = (0.75, 1.25)


@dataclass(frozen=True)
class ShipParticulars:
    """Main particulars of a ship.

    Parameters
    ----------
    length_m : float
        Length between perpendiculars L [m].
    beam_m : float
        Beam B [m]; B/L in [0.05, 0.5].
    draught_m : float
        Draught T [m]; T/B in [0.05, 0.95].
    block_coefficient : float
        Block coefficient Cb, in [0.3, 1.0].
    displacement_m3 : float
        Displacement volume ∇ [m³] (Table 1's "m"); ∇/(Cb·L·B·T) in [0.75, 1.25].
    speed_mps : float
        Service speed V [m/s].
    rudder_area_m2 : float
        Rudder area A_δ [m²].
    water_density_kgpm3 : float, optional
        ρ [kg/m³], default 1025.
    xg_m : float, optional
        Longitudinal centre of gravity from midships [m], default 0 (Table 1 gives none).
    radius_of_gyration_m : float or None, optional
        Yaw radius of gyration [m]; ``None`` means L/4 (I_zz = mL²/16, paper eq 25 text).
    """

    length_m: float
    beam_m: float
    draught_m: float
    block_coefficient: float
    displacement_m3: float
    speed_mps: float
    rudder_area_m2: float
    water_density_kgpm3: float = 1025.0
    xg_m: float = 0.0
    radius_of_gyration_m: float | None = None

    def __post_init__(self) -> None:
        p = "ship."
        for name in PLAUSIBLE_RANGES:
            v = getattr(self, name)
            if name == "radius_of_gyration_m" and v is None:
                continue
            lo, hi = PLAUSIBLE_RANGES[name]
            object.__setattr__(self, name, check_in_range(p + name, v, lo, hi))
        L = self.length_m
        refs = {"L": L, "beam_m": self.beam_m, "L·T": L * self.draught_m}
        for name, lo, hi, ref, what in _RATIOS:
            if getattr(self, name) is None:
                continue
            ratio = getattr(self, name) / refs[ref]
            if not lo <= ratio <= hi:
                raise ConfigError(
                    p + name,
                    getattr(self, name),
                    f"{what} = {ratio:.4g} is implausible; allowed [{lo:g}, {hi:g}]",
                )
        nominal = self.block_coefficient * L * self.beam_m * self.draught_m
        ratio = self.displacement_m3 / nominal
        lo, hi = DISPLACEMENT_CONSISTENCY
        if not lo <= ratio <= hi:
            raise ConfigError(
                p + "displacement_m3",
                self.displacement_m3,
                f"contradicts Cb·L·B·T = {nominal:.6g} m³ (ratio {ratio:.3g}; allowed [{lo:g}, {hi:g}])",
            )

    @property
    def radius_of_gyration(self) -> float:
        """Yaw radius of gyration [m] (L/4 unless given)."""
        if self.radius_of_gyration_m is None:
            return self.length_m / 4.0
        return self.radius_of_gyration_m

    @property
    def mass_kg(self) -> float:
        """Mass m = ρ∇ [kg]."""
        return self.water_density_kgpm3 * self.displacement_m3

    @property
    def inertia_kgm2(self) -> float:
        """Yaw moment of inertia I_zz = m r_g² [kg m²]."""
        return self.mass_kg * self.radius_of_gyration**2

    def to_dict(self) -> dict[str, Any]:
        """The particulars as a TOML-ready mapping (``radius_of_gyration_m`` omitted if None)."""
        d = asdict(self)
        if d["radius_of_gyration_m"] is None:
            del d["radius_of_gyration_m"]
        return d


#: The paper's Table 1 ship (∇ = 30 000 m³, x_G = 0, r_g = L/4).
PAPER_SHIP = ShipParticulars(
    length_m=180.0,
    beam_m=27.8,
    draught_m=10.3,
    block_coefficient=0.64,
    displacement_m3=30000.0,
    speed_mps=9.0,
    rudder_area_m2=38.0,
)


def scaled_paper_ship(length_m: float, speed_mps: float) -> ShipParticulars:
    """The paper's hull (Table 1) scaled geometrically to ``length_m``, sailing at ``speed_mps``.

    Every length × λ = L/180 m, areas × λ², the displacement × λ³: the Clarke regressions depend
    only on the ratios, so the nondimensional model is the paper's, in the new ship's time L/U.
    """
    lam = length_m / PAPER_SHIP.length_m
    p = PAPER_SHIP
    return ShipParticulars(
        length_m=length_m,
        beam_m=p.beam_m * lam,
        draught_m=p.draught_m * lam,
        block_coefficient=p.block_coefficient,
        displacement_m3=p.displacement_m3 * lam**3,
        speed_mps=speed_mps,
        rudder_area_m2=p.rudder_area_m2 * lam**2,
        water_density_kgpm3=p.water_density_kgpm3,
    )


_FIELDS = {f.name for f in fields(ShipParticulars)}
_REQUIRED = [f.name for f in fields(ShipParticulars) if f.default is MISSING]


def particulars_from_mapping(data: Any, *, where: str = "ship") -> ShipParticulars:
    """Build particulars from a mapping (the ``[ship]`` table of a TOML file).

    Raises
    ------
    ConfigError
        On unknown or missing keys, or any invalid value.
    """
    if not isinstance(data, dict):
        raise ConfigError(where, data, "must be a table of ship particulars")
    for key in data:
        if key not in _FIELDS:
            raise ConfigError(f"{where}.{key}", data[key], f"unknown key; allowed: {sorted(_FIELDS)}")
    for key in _REQUIRED:
        if key not in data:
            raise ConfigError(f"{where}.{key}", None, "missing required key")
    return ShipParticulars(**data)


def load_particulars(path: str | Path) -> ShipParticulars:
    """Load particulars from a TOML file with a ``[ship]`` table.

    Raises
    ------
    ConfigError
        If the file cannot be read or parsed, or its content is invalid.
    """
    from ...io import load_toml

    data = load_toml(path, "particulars", ("ship",))
    return particulars_from_mapping(data["ship"])
