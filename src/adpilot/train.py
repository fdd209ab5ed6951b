"""Pre-training a learning controller over several episodes (``adpilot train``).

Episode k runs the scenario with disturbance seed ``SeedSequence(seed)`` child k, keeping what the
controller learned (only the first episode initialises it, from the seed's controller child). After
every episode the controller is saved (atomically) with the training history, so an interrupted
run resumes from the last finished episode with ``resume=True``.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .actuator import RudderLimits
from .control.base import Controller
from .control.saved import load_controller, read_meta, save_controller
from .disturbance import DISTURBANCE_PRESETS, WhiteNoise
from .errors import ConfigError
from .io import json_clean
from .metrics import leg_metrics
from .scenarios import Scenario
from .ship.model import ShipModel
from .sim import RunSpec, run

__all__ = ["train_controller"]


def _episode_seed(seed: int, k: int) -> int:
    return int(np.random.SeedSequence([seed, k]).generate_state(1)[0])


def train_controller(
    spec: str,
    scenario: Scenario,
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
) -> tuple[Controller, list[dict[str, Any]]]:
    """Train ``spec`` for ``episodes`` episodes on ``scenario``; save to ``out`` after each.

    Every episode is a :class:`~adpilot.sim.RunSpec` of the same parts with the episode's seed, run
    on ``engine`` with the controller kept between episodes (both engines leave it in the same state).

    Returns the trained controller and the per-episode history (IAE, settling time of each leg,
    divergence events).
    """
    out = Path(out)
    if out.suffix != ".npz":
        raise ConfigError("out", str(out), "a saved controller file must end in .npz")
    disturbance = disturbance if disturbance is not None else DISTURBANCE_PRESETS["default"]
    base = RunSpec.create(spec, scenario=scenario, ship=ship.particulars, rudder=rudder, disturbance=disturbance)
    history: list[dict[str, Any]] = []
    ctrl: Controller
    if resume and out.exists():
        meta, _ = read_meta(out)
        history = list(meta["history"])
        ctrl = load_controller(out, ship=ship, rudder=rudder)
        if json.loads(json.dumps(json_clean(base.controller, True))) != meta["config"]:
            raise ConfigError(
                "--controller",
                spec,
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
    for k in range(start, episodes):
        res = run(base.replace(seed=_episode_seed(seed, k)), engine, controller=ctrl, reset=False)
        legs = leg_metrics(res)
        row = {
            "episode": k,
            "seed": seed,
            "iae_rad_s": float(sum(leg["iae_rad_s"] for leg in legs)),
            "settling_time_s": [leg["settling_time_s"] for leg in legs],
            "overshoot_pct": [leg["overshoot_pct"] for leg in legs],
            "events": list(res.events),
        }
        history.append(row)
        save_controller(ctrl, out, ship=ship, rudder=rudder, history=history)
        if not quiet:
            st = ", ".join("—" if math.isnan(s) else f"{s:.1f}" for s in row["settling_time_s"])
            print(
                f"[episode {k + 1}/{episodes}] IAE {row['iae_rad_s']:.3f} rad·s, settling [{st}] s"
                + (f", {row['events'][0]}" if row["events"] else ""),
                file=sys.stderr,
                flush=True,
            )
    return ctrl, history
