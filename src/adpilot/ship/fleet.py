"""The benchmark's ships: the paper's hull and eight variants a heading autopilot must cope with.

Every entry is a :class:`~adpilot.ship.particulars.ShipParticulars` (so the Clarke regressions of
eqs 24–26 build its linear model). ``RunSpec`` accepts these names as ``ship = "<name>"``.

========================= ================================================================
name                      what changes (from the paper's Table 1 ship unless said)
========================= ================================================================
``paper``                 nothing (L = 180 m, V = 9 m/s, A_δ = 38 m²)
``slow``                  speed 4.5 m/s (0.5×)
``fast``                  speed 13.5 m/s (1.5×)
``loaded``                draught 11.5 m, displacement scaled with it (∇ ∝ T at equal Cb)
``ballast``               draught 7.5 m, displacement scaled with it
``mariner``               a second hull: the Mariner-class cargo ship (L = 160.93 m,
                          B = 23.17 m, T = 8.23 m, Cb = 0.6, ∇ = 18 541 m³, 7.7 m/s = 15 kn,
                          A_δ = 22.2 m² ≈ L·T/60; Chislett & Strøm-Tejsen 1965, as in Fossen's
                          *Handbook of Marine Craft Hydrodynamics*)
``half-rudder``           rudder area 19 m² (0.5×)
``cg-aft``                centre of gravity 3 m aft of midships (still stable, |K| doubles)
``unstable``              centre of gravity 8 m aft: directionally unstable (T1 < 0)
========================= ================================================================
"""

from __future__ import annotations

from dataclasses import replace

from ..errors import ConfigError
from .particulars import PAPER_SHIP, ShipParticulars

__all__ = ["FLEET", "fleet_ship"]

_P = PAPER_SHIP

FLEET: dict[str, ShipParticulars] = {
    "paper": _P,
    "slow": replace(_P, speed_mps=4.5),
    "fast": replace(_P, speed_mps=13.5),
    "loaded": replace(_P, draught_m=11.5, displacement_m3=_P.displacement_m3 * 11.5 / _P.draught_m),
    "ballast": replace(_P, draught_m=7.5, displacement_m3=_P.displacement_m3 * 7.5 / _P.draught_m),
    "mariner": ShipParticulars(
        length_m=160.93,
        beam_m=23.17,
        draught_m=8.23,
        block_coefficient=0.6,
        displacement_m3=18541.0,
        speed_mps=7.7,
        rudder_area_m2=22.2,
    ),
    "half-rudder": replace(_P, rudder_area_m2=_P.rudder_area_m2 / 2.0),
    "cg-aft": replace(_P, xg_m=-3.0),
    "unstable": replace(_P, xg_m=-8.0),
}


def fleet_ship(name: str) -> ShipParticulars:
    """The particulars of a benchmark ship by name (a one-line error naming the allowed ones)."""
    try:
        return FLEET[name]
    except (KeyError, TypeError):
        raise ConfigError("ship", name, f"unknown ship; allowed: {sorted(FLEET)} or a .toml file") from None
