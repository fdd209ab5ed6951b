"""The benchmark's ships: the paper's hull and eight variants a heading autopilot must cope with.

Every entry is a :class:`~adpilot.plant.ship.particulars.ShipParticulars` (so the Clarke regressions of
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

**The scale fleet**: hulls far from the paper's, from a small USV to a very large
tanker. They are run in their own time (``time_scale = "ship"``) with the rudder of their class
(:func:`adpilot.plant.actuator.rudder_for_ship`); :data:`SCALE_FLEET` lists them.

========================= ================================================================
``usv-6``                 a 6 m survey USV: L = 6 m, B = 1.6 m, T = 0.35 m, Cb = 0.45,
                          2.5 m/s (4.9 kn), A_δ = L·T/40 = 0.0525 m². Our reasoning: the size and
                          speed of small hydrographic USVs; the finest of the hull forms we tried
                          (Clarke makes every 6 m hull we tried unstable; this one only mildly, T1 = −11 s)
``patrol-40``             a fast 40 m patrol boat: L = 40 m, B = 7.5 m, T = 2.0 m, Cb = 0.45,
                          12 m/s (23 kn), A_δ = 2.4 m² (L·T/33). Our reasoning (typical of the
                          class); Froude number 0.61 (a high-speed craft: the small-craft rudder),
                          beyond the Clarke regressions' merchant hulls
``kvlcc2``                the KVLCC2 tanker at full scale (SIMMAN; Yasukawa & Yoshimura 2015):
                          L = 320 m, B = 58 m, T = 20.8 m, Cb = 0.810, ∇ = 312 600 m³,
                          x_G = 11.2 m, r_g = 0.24 L, A_δ = 112.5 m², 15.5 kn = 7.97 m/s.
                          Directionally unstable under Clarke, as full-form tankers are
``ulcv-400``              a 400 m container ship (24 000 TEU class; our reasoning from the class's
                          published main dimensions): L = 400 m, B = 61.5 m, T = 16 m, Cb = 0.65,
                          11.3 m/s (22 kn), A_δ = L·T/55 = 116 m²
========================= ================================================================
"""

from __future__ import annotations

from dataclasses import replace

from ...errors import ConfigError
from .particulars import PAPER_SHIP, ShipParticulars

__all__ = ["FLEET", "HELD_OUT", "ORIGINAL_FLEET", "SCALE_FLEET", "fleet_ship", "size_class"]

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
    "usv-6": ShipParticulars(
        length_m=6.0,
        beam_m=1.6,
        draught_m=0.35,
        block_coefficient=0.45,
        displacement_m3=0.45 * 6.0 * 1.6 * 0.35,
        speed_mps=2.5,
        rudder_area_m2=6.0 * 0.35 / 40.0,
    ),
    "patrol-40": ShipParticulars(
        length_m=40.0,
        beam_m=7.5,
        draught_m=2.0,
        block_coefficient=0.45,
        displacement_m3=0.45 * 40.0 * 7.5 * 2.0,
        speed_mps=12.0,
        rudder_area_m2=2.4,
    ),
    "kvlcc2": ShipParticulars(
        length_m=320.0,
        beam_m=58.0,
        draught_m=20.8,
        block_coefficient=0.810,
        displacement_m3=312600.0,
        speed_mps=15.5 * 1852.0 / 3600.0,
        rudder_area_m2=112.5,
        xg_m=11.2,
        radius_of_gyration_m=0.24 * 320.0,
    ),
    "ulcv-400": ShipParticulars(
        length_m=400.0,
        beam_m=61.5,
        draught_m=16.0,
        block_coefficient=0.65,
        displacement_m3=0.65 * 400.0 * 61.5 * 16.0,
        speed_mps=11.3,
        rudder_area_m2=400.0 * 16.0 / 55.0,
    ),
}

#: The hulls run in their own time scale with the rudder of their class (the rest of the fleet keeps
#: the paper's time numbers and the ``fast`` rudder, as in the first benchmark).
SCALE_FLEET = ("usv-6", "patrol-40", "kvlcc2", "ulcv-400")
#: The nine ships of the first benchmark (the paper's hull and its variants): the learning
#: curriculum, the Gymnasium env's random ships and the learning experiments draw from these.
ORIGINAL_FLEET = tuple(name for name in FLEET if name not in SCALE_FLEET)


#: **Held-out hulls**: chosen before the ``learned`` policy was trained, never drawn by its
#: training (which draws hulls from continuous ranges, :class:`adpilot.sim.batched.HullDistribution`)
#: and not in the benchmark's default fleet; ``adpilot benchmark --ships`` takes their names, and they
#: run in their own time with the rudder of their class. Our reasoning for each (typical of its type):
#: a 12 m aluminium workboat, a 90 m coaster, a 150 m fast RoPax ferry, a 250 m Capesize-class bulk
#: carrier (full and slow, directionally unstable under Clarke).
HELD_OUT: dict[str, ShipParticulars] = {
    "workboat-12": ShipParticulars(12.0, 3.4, 0.6, 0.45, 0.45 * 12.0 * 3.4 * 0.6, 4.0, 12.0 * 0.6 / 30.0),
    "coaster-90": ShipParticulars(90.0, 14.0, 5.5, 0.72, 0.72 * 90.0 * 14.0 * 5.5, 6.2, 90.0 * 5.5 / 60.0),
    "ferry-150": ShipParticulars(150.0, 26.0, 6.0, 0.55, 0.55 * 150.0 * 26.0 * 6.0, 11.0, 150.0 * 6.0 / 45.0),
    "bulker-250": ShipParticulars(250.0, 43.0, 14.5, 0.84, 0.84 * 250.0 * 43.0 * 14.5, 7.2, 250.0 * 14.5 / 70.0),
}


def size_class(length_m: float) -> str:
    """``small`` (< 24 m), ``medium`` (24–200 m) or ``large`` (≥ 200 m): the rudder classes' lengths."""
    from ..actuator import LARGE_SHIP_LENGTH_M, SMALL_CRAFT_LENGTH_M

    if length_m < SMALL_CRAFT_LENGTH_M:
        return "small"
    return "large" if length_m >= LARGE_SHIP_LENGTH_M else "medium"


def fleet_ship(name: str) -> ShipParticulars:
    """The particulars of a benchmark ship by name (a one-line error naming the allowed ones)."""
    try:
        return FLEET[name]
    except (KeyError, TypeError):
        raise ConfigError("ship", name, f"unknown ship; allowed: {sorted(FLEET)} or a .toml file") from None
