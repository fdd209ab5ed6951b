"""Pre-training a learning controller over several episodes (``adpilot train``).

Two modes. With one scenario (``--scenario``) every episode repeats it on one ship. With a
:class:`Curriculum` (``--curriculum``) episode k is a random course-change sequence (random start
heading, ``legs`` steps of 5–180° to either side by default) on a ship drawn from the benchmark fleet
(domain randomisation); both are drawn from ``SeedSequence([seed, k])``'s child, so a seed fixes
the whole curriculum. A controller trained on several ships is saved as fleet-trained (no ship
check when it is loaded).

Episode k runs the scenario with disturbance seed ``SeedSequence(seed)`` child k, keeping what the
controller learned (only the first episode initialises it, from the seed's controller child). After
every episode the controller is saved (atomically) with the training history, so an interrupted
run resumes from the last finished episode with ``resume=True``.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..control.base import Controller
from ..control.saved import load_controller, read_meta, save_controller
from ..errors import ConfigError, check_finite_positive, check_int
from ..io import json_clean
from ..metrics import leg_metrics
from ..plant.actuator import RudderLimits
from ..plant.disturbance import DISTURBANCE_PRESETS, WhiteNoise
from ..plant.ship.fleet import FLEET, ORIGINAL_FLEET, fleet_ship
from ..plant.ship.model import ShipModel
from ..sim import RunSpec, run
from ..sim.scenarios import Scenario, random_scenario

__all__ = ["Curriculum", "train_controller"]


@dataclass(frozen=True)
class Curriculum:
    """Random episodes for training (see module docstring).

    Parameters
    ----------
    ships : tuple of str
        Fleet ship names drawn from (uniformly) per episode.
    step_range_deg : (float, float)
        |course change| per leg [deg].
    legs : int
        Course changes per episode.
    leg_s : float
        Length of each leg [s].
    log_uniform : bool
        Step sizes log-uniform in the range (as many 5–10° steps as 90–180° ones; default), else uniform.
    """

    ships: tuple[str, ...] = ORIGINAL_FLEET
    step_range_deg: tuple[float, float] = (5.0, 180.0)
    legs: int = 2
    leg_s: float = 150.0
    log_uniform: bool = True

    def __post_init__(self) -> None:
        if not self.ships:
            raise ConfigError("--ships", "", f"must name at least one fleet ship: {sorted(FLEET)}")
        for name in self.ships:
            fleet_ship(name)
        lo, hi = self.step_range_deg
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi <= 360.0):
            raise ConfigError("--step-range-deg", f"{lo:g},{hi:g}", "must satisfy 0 < LOW <= HIGH <= 360")
        check_int("--legs", self.legs, 1, 100)
        check_finite_positive("--leg-s", self.leg_s)

    def episode(self, seed: int, k: int) -> tuple[str, Scenario]:
        """The ship and scenario of episode ``k`` for ``seed``."""
        rng = np.random.default_rng(np.random.SeedSequence([seed, k]).spawn(1)[0])
        ship = self.ships[int(rng.integers(len(self.ships)))]
        duration = self.legs * self.leg_s
        return ship, random_scenario(rng, self.step_range_deg, self.legs, duration, f"curriculum-{k}", self.log_uniform)


def _episode_seed(seed: int, k: int) -> int:
    return int(np.random.SeedSequence([seed, k]).generate_state(1)[0])


def train_controller(
    spec: str | dict[str, Any],
    scenario: Scenario | None,
    *,
    ship: ShipModel,
    rudder: RudderLimits,
    episodes: int,
    seed: int,
    out: str | Path,
    resume: bool = False,
    disturbance: WhiteNoise | None = None,
    quiet: bool = False,
    engine: str = "compiled",
    curriculum: Curriculum | None = None,
    dt: float | None = None,
    evaluate: Callable[[Controller], dict[str, Any]] | None = None,
    eval_every: int = 0,
) -> tuple[Controller, list[dict[str, Any]]]:
    """Train ``spec`` for ``episodes`` episodes; save to ``out`` after each.

    Every episode is a :class:`~adpilot.sim.RunSpec` of the same parts with the episode's seed (and,
    with a ``curriculum``, the episode's ship and scenario), run on ``engine`` with the controller
    kept between episodes (both engines leave it in the same state). ``evaluate(controller)``, if
    given, is called on a copy every ``eval_every`` episodes (and after the last); its result is kept
    in the history row as ``eval``; if it has a ``validation`` score, the checkpoint with the lowest
    one so far is also saved as :func:`best_path` (``X-best.npz``).

    Returns the trained controller and the per-episode history (IAE, settling time of each leg,
    divergence events, ship, wall time).
    """
    import copy

    out = Path(out)
    if out.suffix != ".npz":
        raise ConfigError("out", str(out), "a saved controller file must end in .npz")
    if (scenario is None) == (curriculum is None):
        raise ConfigError("--scenario", scenario, "give a scenario or a curriculum (one of them)")
    disturbance = disturbance if disturbance is not None else DISTURBANCE_PRESETS["default"]
    first = curriculum.episode(seed, 0) if curriculum is not None else None
    parts: dict[str, Any] = {"rudder": rudder, "disturbance": disturbance}
    if dt is not None:
        parts["dt_s"] = dt
    if curriculum is not None:
        assert first is not None
        base = RunSpec.create(spec, scenario=first[1], ship=first[0], **parts)
    else:
        base = RunSpec.create(spec, scenario=scenario, ship=ship.particulars, **parts)
    fleet_trained = curriculum is not None and len(curriculum.ships) > 1
    save_ship = None if fleet_trained else (ShipModel(FLEET[curriculum.ships[0]]) if curriculum else ship)
    history: list[dict[str, Any]] = []
    ctrl: Controller
    if resume and out.exists():
        meta, _ = read_meta(out)
        history = list(meta["history"])
        ctrl = load_controller(out, ship=save_ship, rudder=rudder)
        if json.loads(json.dumps(json_clean(base.controller, True))) != meta["config"]:
            raise ConfigError(
                "--controller",
                spec if isinstance(spec, str) else spec.get("name", "table"),
                f"differs from the controller being resumed in {out} ({meta['config'].get('name')!r}); "
                "resume with the same controller, or train into a new file",
            )
        last = history[-1] if history and isinstance(history[-1], dict) else {}
        if history and last.get("seed") != seed:
            raise ConfigError("--seed", seed, f"must equal the seed of the run being resumed ({last.get('seed')})")
    else:
        ctrl = base.build_controller()
        if not hasattr(ctrl, "reset_on_simulate"):
            raise ConfigError("controller", spec, "is not a learning controller: nothing to train")
        ctrl.reset(np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[1]))
    start = len(history)
    t_start = time.monotonic()
    for k in range(start, episodes):
        t0 = time.monotonic()
        ep_spec = base.replace(seed=_episode_seed(seed, k))
        ship_name = None
        if curriculum is not None:
            ship_name, sc = curriculum.episode(seed, k)
            ep_spec = RunSpec.create(base.controller, scenario=sc, ship=ship_name, seed=ep_spec.seed, **parts)
        res = run(ep_spec, engine, controller=ctrl, reset=False)
        legs = leg_metrics(res)
        row: dict[str, Any] = {
            "episode": k,
            "seed": seed,
            "iae_rad_s": float(sum(leg["iae_rad_s"] for leg in legs)),
            "settling_time_s": [leg["settling_time_s"] for leg in legs],
            "overshoot_pct": [leg["overshoot_pct"] for leg in legs],
            "events": list(res.events),
            "wall_s": time.monotonic() - t0,
        }
        if ship_name is not None:
            row["ship"] = ship_name
            row["setpoints_deg"] = [round(leg["setpoint_deg"], 3) for leg in legs]
        if evaluate is not None and eval_every > 0 and ((k + 1) % eval_every == 0 or k + 1 == episodes):
            row["eval"] = evaluate(copy.deepcopy(ctrl))
        history.append(row)
        _save(ctrl, out, save_ship, rudder, history)
        val = row.get("eval", {}).get("validation")
        if val is not None:
            prior = [h["eval"]["validation"] for h in history[:-1] if "validation" in h.get("eval", {})]
            if not prior or val < min(prior):  # the best checkpoint so far (on validation cells)
                _save(ctrl, best_path(out), save_ship, rudder, history)
        if not quiet:
            st = ", ".join("—" if math.isnan(s) else f"{s:.1f}" for s in row["settling_time_s"])
            ev = f", score {row['eval'].get('score', math.nan):.3f}" if "eval" in row else ""
            print(
                f"[episode {k + 1}/{episodes}{' ' + ship_name if ship_name else ''}] IAE {row['iae_rad_s']:.3f} rad·s, "
                f"settling [{st}] s{ev} ({time.monotonic() - t_start:.0f} s)"
                + (f", {row['events'][0]}" if row["events"] else ""),
                file=sys.stderr,
                flush=True,
            )
    return ctrl, history


def best_path(out: str | Path) -> Path:
    """Where :func:`train_controller` keeps the checkpoint with the best validation score (``X-best.npz``)."""
    out = Path(out)
    return out.with_name(out.stem + "-best.npz")


def _save(ctrl: Controller, out: Path, ship: ShipModel | None, rudder: RudderLimits, history: list) -> None:
    save_controller(ctrl, out, ship=ship, rudder=rudder, history=history)
