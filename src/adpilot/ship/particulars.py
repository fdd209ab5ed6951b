"""Ship particulars (paper Table 1), validated, loadable from TOML.

All quantities are SI. The paper's Table 1 lists "m = 30 000 m³", which is the displacement
*volume* ∇; the mass is ρ∇ (paper-reading.md §1). ρ cancels out of A and B.
"""

from __future__ import annotations

from dataclasses import MISSING, asdict, dataclass, fields
from pathlib import Path
from typing import Any

from ..errors import ConfigError, check_finite_positive, check_in_range

__all__ = ["PAPER_SHIP", "ShipParticulars", "load_particulars", "particulars_from_mapping"]


@dataclass(frozen=True)
class ShipParticulars:
    """Main particulars of a ship.

    Parameters
    ----------
    length_m : float
        Length between perpendiculars L [m].
    beam_m : float
        Beam B [m]; must be smaller than L.
    draught_m : float
        Draught T [m]; must be smaller than B.
    block_coefficient : float
        Block coefficient Cb, in (0.3, 1.0].
    displacement_m3 : float
        Displacement volume ∇ [m³] (Table 1's "m").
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
        for name in (
            "length_m",
            "beam_m",
            "draught_m",
            "displacement_m3",
            "speed_mps",
            "rudder_area_m2",
            "water_density_kgpm3",
        ):
            object.__setattr__(self, name, check_finite_positive(p + name, getattr(self, name)))
        cb = check_in_range(p + "block_coefficient", self.block_coefficient, 0.3, 1.0, lo_open=True)
        object.__setattr__(self, "block_coefficient", cb)
        if self.beam_m >= self.length_m:
            raise ConfigError(p + "beam_m", self.beam_m, f"must be < length_m = {self.length_m:g}")
        if self.draught_m >= self.beam_m:
            raise ConfigError(p + "draught_m", self.draught_m, f"must be < beam_m = {self.beam_m:g}")
        half = self.length_m / 2.0
        xg = check_in_range(p + "xg_m", self.xg_m, -half, half, lo_open=True, hi_open=True)
        object.__setattr__(self, "xg_m", xg)
        if self.radius_of_gyration_m is not None:
            rg = check_finite_positive(p + "radius_of_gyration_m", self.radius_of_gyration_m)
            if rg >= self.length_m:
                raise ConfigError(p + "radius_of_gyration_m", rg, f"must be < length_m = {self.length_m:g}")
            object.__setattr__(self, "radius_of_gyration_m", rg)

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
    from ..io import load_toml

    data = load_toml(path, "particulars", ("ship",))
    return particulars_from_mapping(data["ship"])
