"""The paper's experiments as data: what ``adpilot reproduce`` runs, and the paper's own numbers.

- :data:`PAPER_TABLE2`: the paper's Table 2 (S1, paper mode).
- The cells of the reproduction (:func:`default_cells`): every controller of each mode on each of
  the mode's scenarios, with the mode's rudder ("paper": unlimited, as in the paper; "realistic":
  the ``fast`` rudder on the long scenarios), plus any saved or preset controller a user adds.
- :data:`FIGURES`: which cells each of Figs 5–7 draws.
- :func:`compute_bounds`: the time-optimal bound of every realistic leg (LP), cached in ``bounds.json``.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..io import atomic_write_text, json_clean
from ..plant.actuator import RUDDER_PRESETS
from ..plant.ship.model import ShipModel
from ..published import FIGURES, PAPER_COLUMN, PAPER_TABLE2, TABLE2_METRICS
from ..sim.scenarios import SCENARIOS

__all__ = [
    "FIGURES",
    "MODE_RUDDER",
    "MODE_SCENARIOS",
    "PAPER_COLUMN",
    "PAPER_TABLE2",
    "TABLE2_METRICS",
    "Cell",
    "compute_bounds",
    "default_cells",
    "extra_mode",
]


PAPER_CONTROLLERS = (
    "pid-paper",
    "adhdp-paper",
    "adhdp",
    "adhdp-frozen",
    "adhdp-cold",
    "parallel-paper",
    "parallel",
    "rbf",
)
REALISTIC_CONTROLLERS = ("pid-paper", "pid-fast", "pid-tuned", *PAPER_CONTROLLERS[1:])
MODE_SCENARIOS = {"paper": ("turn-90", "narrow-river"), "realistic": ("turn-90-long", "narrow-river-long")}
MODE_RUDDER = {"paper": "unlimited", "realistic": "fast"}


@dataclass(frozen=True)
class Cell:
    """One (mode, scenario, controller) cell of the reproduction, run over all seeds.

    ``spec`` is a controller preset name or file (what a RunSpec's ``controller`` takes).
    """

    mode: str
    scenario: str
    label: str
    spec: str
    rudder: str
    dt: float = 0.01


def default_cells(extra_controllers: tuple[str, ...] = ()) -> list[Cell]:
    """The cells of the reproduction; ``extra_controllers`` are saved-controller files or presets.

    A saved controller runs in the mode of the rudder it was trained for (unlimited → paper).
    """
    cells = []
    for mode, ctrls in (("paper", PAPER_CONTROLLERS), ("realistic", REALISTIC_CONTROLLERS)):
        for sc in MODE_SCENARIOS[mode]:
            for spec in ctrls:
                cells.append(Cell(mode, sc, spec, spec, MODE_RUDDER[mode]))
    for label, spec in trained_controllers():
        for sc in MODE_SCENARIOS["realistic"]:
            cells.append(Cell("realistic", sc, label, spec, MODE_RUDDER["realistic"]))
    for spec in extra_controllers:
        mode, label = extra_mode(spec)
        for sc in MODE_SCENARIOS[mode]:
            cells.append(Cell(mode, sc, label, spec, MODE_RUDDER[mode]))
    return cells


def trained_controllers() -> tuple[tuple[str, str], ...]:
    """(label, spec) of the packaged trained controllers, learning on and frozen.

    The ADHDP trained from random weights and the ``learned`` policy.

    Empty if the package was built without it (docs/learning.md says how it is made).
    """
    from ..control.registry import CONTROLLER_PRESETS
    from ..control.saved import packaged_controller_path

    out: tuple[tuple[str, str], ...] = ()
    path = packaged_controller_path("adhdp-trained")
    if path is not None and path.is_file():
        out = (("adhdp-trained", "adhdp-trained"), ("adhdp-trained-frozen", "frozen:adhdp-trained"))
    if "learned" in CONTROLLER_PRESETS:  # the policy trained on random hulls, and its frozen copy
        out += (("learned", "learned"), ("learned-frozen", "learned-frozen"))
    return out


def extra_mode(spec: str) -> tuple[str, str]:
    """(mode, label) of a user's controller: a saved one in the mode of its rudder, a preset in realistic mode."""
    if spec.endswith(".npz"):
        from ..control.saved import read_meta

        meta, _ = read_meta(spec)
        saved = meta["rudder"]
        for mode, name in MODE_RUDDER.items():
            preset = RUDDER_PRESETS[name]
            if (saved.get("max_angle_rad"), saved.get("max_rate_radps"), saved.get("servo_time_constant_s")) == (
                preset.max_angle_rad,
                preset.max_rate_radps,
                preset.servo_time_constant_s,
            ):
                return mode, f"{Path(spec).stem} (saved)"
        raise ConfigError(
            "--controller",
            spec,
            f"was trained for the rudder {saved.get('name')!r}; reproduce takes controllers trained for "
            "'unlimited' (paper mode) or 'fast' (realistic mode) on the paper ship",
        )
    if spec.endswith(".toml"):
        return "realistic", f"{Path(spec).stem} (preset)"
    return "realistic", spec


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


BOUND_FORMAT_VERSION = 2  # 2: the settle bound with an automatic tail


def compute_bounds(out: Path, scenarios: tuple[str, ...], rudder: str, quiet: bool = False) -> dict[str, list[dict]]:
    """Time-optimal bounds of every leg (from rest at the previous set-point), cached in ``bounds.json``."""
    from .bound import time_optimal_bounds

    ship = ShipModel()
    lim = RUDDER_PRESETS[rudder]
    path = out / "bounds.json"
    key = hashlib.sha256(
        json.dumps(
            json_clean(
                {
                    "v": BOUND_FORMAT_VERSION,
                    "ship": ship.particulars.to_dict(),
                    "rudder": lim.to_dict(),
                    "scenarios": scenarios,
                },
                True,
            ),
            sort_keys=True,
        ).encode()
    ).hexdigest()[:16]
    if path.exists():
        try:
            cached = json.loads(path.read_text())
            ok = isinstance(cached, dict) and cached.get("key") == key and isinstance(cached.get("bounds"), dict)
            if (
                ok
                and all(
                    isinstance(legs, list) and all(isinstance(leg, dict) and "settle_in_band_s" in leg for leg in legs)
                    for legs in cached["bounds"].values()
                )
                and set(cached["bounds"]) == set(scenarios)
            ):
                return cached["bounds"]
            if not quiet and not (isinstance(cached, dict) and cached.get("key") != key):
                _progress(f"{path} is damaged; the bounds are recomputed")
        except (OSError, ValueError):
            if not quiet:
                _progress(f"{path} is damaged; the bounds are recomputed")
    memo: dict[tuple[float, float], dict] = {}
    bounds: dict[str, list[dict]] = {}
    for sc in scenarios:
        s = SCENARIOS[sc]
        prev = s.initial_heading_rad
        legs = []
        for _, _, target in s.legs:
            k = (round(prev, 12), round(target, 12))
            if k not in memo:
                if not quiet:
                    _progress(f"bound: {math.degrees(prev):.0f}° → {math.degrees(target):.0f}°, rudder {rudder}")
                r = time_optimal_bounds(ship.A, ship.B, prev, target, lim.max_angle_rad, lim.max_rate_radps)
                sib = r["settle-in-band"]
                memo[k] = {
                    "first_reach_s": r["first-reach"].time_s,
                    "reach_and_stop_s": r["reach-and-stop"].time_s,
                    "settle_in_band_s": sib.time_s,
                    "settle_tail_s": sib.tail_s,
                    "t_s": sib.t.tolist(),
                    "heading_deg": np.degrees(sib.states[:, 2] - prev).tolist(),
                }
            legs.append(memo[k])
            prev = target
        bounds[sc] = legs
    atomic_write_text(path, json.dumps(json_clean({"key": key, "bounds": bounds}, True)) + "\n")
    return bounds
