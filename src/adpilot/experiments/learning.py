"""Learning experiments: the leaderboard score of a controller, learning curves, online adaptation.

- :func:`score_controller`: the benchmark's score (:mod:`adpilot.report.leaderboard`: geometric mean
  over cells of settling ÷ bound, worst cell, share of good cells) of a live controller object or a
  controller spec on a set of benchmark cells, each run from a copy of the controller as given
  (learning on, as ``adpilot benchmark`` runs a saved controller).
- :func:`learning_curves`: ADHDP (``adhdp-rl`` or any learning controller) trained with the
  :class:`~adpilot.experiments.train.Curriculum` for several training seeds, scored every ``eval_every``
  episodes; optionally SAC (stable-baselines3) on the same distribution of episodes
  (``adpilot/HeadingControl-v1``'s random set-points and random ships, the same legs, the same number
  of environment steps), scored at the same points through :class:`~adpilot.control.policy.PolicyController`.
  Writes ``curves.csv`` (one row per algorithm, seed and checkpoint), ``curves-summary.csv``
  (median, p10, p90 over seeds) and ``learning-curves.png``.
- :data:`ADAPTATION_SCENARIOS` and :func:`adaptation`: the ship changes during a run (speed 9 → 4.5
  m/s, rudder effectiveness halved, centre of gravity 8 m aft); each controller is scored on the
  manoeuvres after the change (settling ÷ the changed ship's bound, IAE).
"""

from __future__ import annotations

import copy
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..io import atomic_write_text, json_clean, write_csv
from ..metrics import leg_metrics
from ..plant.ship.fleet import FLEET, ORIGINAL_FLEET
from ..report.leaderboard import OVERSHOOT_LIMIT_PCT, _run_metrics
from ..sim import RunSpec, run
from ..sim.scenarios import Scenario, ShipChange
from .benchmark import BENCH_DT_S, BENCH_RUDDER, BenchCell, bench_bounds, bench_spec

__all__ = [
    "ADAPTATION_SCENARIOS",
    "CURVE_CELLS",
    "VALIDATION_CELLS",
    "adaptation",
    "learning_curves",
    "score_controller",
]

#: The cells a learning curve is scored on: every fleet ship, a small turn and a large one (benchmark cells).
CURVE_CELLS = tuple(BenchCell(s, m) for s in ORIGINAL_FLEET for m in ("port-10", "stbd-90"))
#: The cells the best checkpoint of a training run is chosen on: every ship, 20° and 60° turns, which
#: the benchmark does not contain (so the choice does not look at the test cells).
VALIDATION_CELLS = tuple(BenchCell(s, m) for s in ORIGINAL_FLEET for m in ("stbd-20", "port-60"))


def _progress(msg: str, quiet: bool) -> None:
    if not quiet:
        print(msg, file=sys.stderr, flush=True)


def _status(res) -> str:
    bad = [e for e in res.events if e.startswith("non-finite")]
    return "failed" if bad else "ok"


def score_controller(
    controller: Any,
    cells: list[BenchCell] | tuple[BenchCell, ...],
    bounds: dict[str, float],
    *,
    seeds: tuple[int, ...] = (0,),
    engine: str = "compiled",
    frozen: bool = False,
) -> dict[str, Any]:
    """The leaderboard score of ``controller`` (an object, or a spec/table) on ``cells``.

    ``frozen``: score the object's frozen copy (its policy without exploration or learning, as a
    learning curve scores a policy); otherwise each run starts from a copy that keeps learning.

    Returns ``score`` (geometric mean over cells of the median settling ÷ bound, a cell that never
    settles counted at Σ windows ÷ Σ bounds), ``worst``, ``good_share`` (settled with median overshoot
    ≤ 5 %), ``settled_share`` and ``cells`` (per-cell medians).
    """
    live = not isinstance(controller, (str, dict))
    if live and frozen:
        controller = controller.frozen_copy()
    per_cell = []
    for cell in cells:
        bsum = sum(bounds[f"{cell.ship}:{s:g}"] for s in cell.bound_steps_deg())
        ms = []
        for seed in seeds:
            if live:
                spec = cell.spec(controller.config(), seed)
                res = run(spec, engine, controller=copy.deepcopy(controller), reset=False)
            else:
                res = run(cell.spec(controller, seed), engine)
            ms.append(_run_metrics({"status": _status(res), "legs": leg_metrics(res)}, bsum))
        ratios = sorted(m["ratio"] for m in ms)
        med = float(np.median(np.where(np.isinf(ratios), 1e300, ratios)))
        med = math.inf if med >= 1e299 else med
        over = float(np.nanmedian([m["overshoot"] for m in ms])) if ms else math.nan
        per_cell.append(
            {
                "cell": cell.name,
                "ratio": med,
                "cap": sum(cell.windows_s()) / bsum,
                "overshoot_pct": over,
                "iae_rad_s": float(np.nanmedian([m["iae"] for m in ms])),
            }
        )
    capped = [min(c["ratio"], c["cap"]) for c in per_cell]
    good = [c for c in per_cell if math.isfinite(c["ratio"]) and c["overshoot_pct"] <= OVERSHOOT_LIMIT_PCT]
    return {
        "score": float(np.exp(np.mean(np.log(capped)))),
        "worst": max(c["ratio"] for c in per_cell),
        "good_share": len(good) / len(per_cell),
        "settled_share": sum(math.isfinite(c["ratio"]) for c in per_cell) / len(per_cell),
        "cells": per_cell,
    }


# ---------------------------------------------------------------------------------------------
# learning curves
# ---------------------------------------------------------------------------------------------

CURVE_COLUMNS = ("algo", "seed", "episode", "env_steps", "score", "worst", "good_share", "settled_share", "wall_s")


def _train_on_curriculum(
    controller: Any,
    seed: int,
    episodes: int,
    path: Path,
    evaluate,
    eval_every: int,
    engine: str,
    log_uniform: bool = True,
):
    """`train_controller` on the benchmark's rudder and dt, the fleet curriculum, resumable."""
    from ..plant.actuator import RUDDER_PRESETS
    from ..plant.ship import ShipModel
    from .train import Curriculum, train_controller

    return train_controller(
        controller,
        None,
        ship=ShipModel(),
        rudder=RUDDER_PRESETS[BENCH_RUDDER],
        episodes=episodes,
        seed=seed,
        out=path,
        resume=True,
        curriculum=Curriculum(log_uniform=log_uniform),
        dt=BENCH_DT_S,
        evaluate=evaluate,
        eval_every=eval_every,
        quiet=True,
        engine=engine,
    )


def _period(controller: Any) -> float:
    """The control period [s] of a controller spec."""
    return float(RunSpec.create(controller, rudder=BENCH_RUDDER).controller["control_period_s"])


def _train_adhdp(item: tuple) -> list[dict[str, Any]]:
    controller, seed, episodes, eval_every, out, bounds, cells, engine = item
    from .train import Curriculum

    cells = [BenchCell(*c) for c in cells]
    t0 = time.monotonic()

    def evaluate(ctrl):
        sc = score_controller(ctrl, cells, bounds, engine=engine, frozen=True)
        val = score_controller(ctrl, VALIDATION_CELLS, bounds, engine=engine, frozen=True)
        return {**{k: v for k, v in sc.items() if k != "cells"}, "validation": val["score"]}

    _, hist = _train_on_curriculum(
        controller, seed, episodes, Path(out) / f"adhdp-seed{seed}.npz", evaluate, eval_every, engine
    )
    steps_per_episode = round(Curriculum().legs * Curriculum().leg_s / _period(controller))
    rows = []
    for r in hist:
        if "eval" in r:
            ev = r["eval"]
            rows.append(
                {
                    "algo": "adhdp",
                    "seed": seed,
                    "episode": r["episode"] + 1,
                    "env_steps": (r["episode"] + 1) * steps_per_episode,
                    **{k: ev[k] for k in ("score", "worst", "good_share", "settled_share")},
                    "wall_s": sum(h.get("wall_s", 0.0) for h in hist[: r["episode"] + 1]),
                }
            )
    _ = t0
    return rows


def _train_sac(item: tuple) -> list[dict[str, Any]]:
    seed, episodes, eval_every, out, bounds, cells, period = item
    import gymnasium as gym
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    from .. import envs  # noqa: F401  (registers the env ids)
    from .train import Curriculum

    torch.set_num_threads(1)
    cur = Curriculum()
    env = gym.make(
        "adpilot/HeadingControl-v1",
        reward="band",
        random_ships=True,
        include_integral=False,
        legs=cur.legs,
        duration_s=cur.legs * cur.leg_s,
        step_range_deg=cur.step_range_deg,
        dt=BENCH_DT_S,
        control_period_s=period,
        max_episode_steps=round(cur.legs * cur.leg_s / period),
    )
    env.reset(seed=seed)
    steps_per_episode = round(cur.legs * cur.leg_s / period)
    cells = [BenchCell(*c) for c in cells]
    rows: list[dict[str, Any]] = []
    t0 = time.monotonic()
    folder = Path(out)

    class Checkpoint(BaseCallback):
        def _on_step(self) -> bool:
            n = self.num_timesteps
            if n % (eval_every * steps_per_episode) == 0:
                path = folder / f"sac-seed{seed}-{n}.zip"
                self.model.save(str(path))
                table = {
                    "type": "policy",
                    "name": "sac",
                    "sb3": str(path),
                    "algo": "SAC",
                    "include_integral": False,
                    "control_period_s": period,
                }
                sc = score_controller(table, cells, bounds)
                rows.append(
                    {
                        "algo": "sac",
                        "seed": seed,
                        "episode": n // steps_per_episode,
                        "env_steps": n,
                        **{k: sc[k] for k in ("score", "worst", "good_share", "settled_share")},
                        "wall_s": time.monotonic() - t0,
                    }
                )
            return True

    model = SAC("MlpPolicy", env, seed=seed, gamma=0.98, train_freq=4, gradient_steps=1, verbose=0, device="cpu")
    model.learn(total_timesteps=episodes * steps_per_episode, callback=Checkpoint())
    return rows


def learning_curves(
    out: str | Path,
    *,
    seeds: int = 5,
    episodes: int = 100,
    eval_every: int = 20,
    controller: str = "adhdp-rl",
    sac: bool = True,
    workers: int = 1,
    quiet: bool = False,
    engine: str = "compiled",
) -> dict[str, Any]:
    """Train and score (see module docstring); write ``curves.csv``, ``curves-summary.csv``, the PNG."""
    from .benchmark import _pool_map

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if episodes % eval_every:
        raise ConfigError("--eval-every", eval_every, f"must divide --episodes ({episodes})")
    if sac:
        import importlib.util

        if importlib.util.find_spec("stable_baselines3") is None:
            raise ConfigError("--no-sac", False, "SAC needs the optional extra sb3 (pip install 'adpilot[sb3]')")
    cells = list(CURVE_CELLS)
    bounds = bench_bounds(out, cells + list(VALIDATION_CELLS), workers=workers, quiet=quiet)
    t0 = time.monotonic()
    cell_items = tuple((c.ship, c.manoeuvre) for c in cells)
    _progress(f"learning curves: {controller} × {seeds} seeds × {episodes} episodes", quiet)
    items = [(controller, s, episodes, eval_every, str(out), bounds, cell_items, engine) for s in range(seeds)]
    rows = [r for rs in _pool_map(_train_adhdp, items, workers) for r in rs]
    t_adhdp = time.monotonic() - t0
    t_sac = 0.0
    if sac:
        _progress(f"learning curves: SAC × {seeds} seeds × {episodes} episodes", quiet)
        period = _period(controller)  # SAC steps the env at the ADHDP's period: equal environment steps
        items2 = [(s, episodes, eval_every, str(out), bounds, cell_items, period) for s in range(seeds)]
        rows += [r for rs in _pool_map(_train_sac, items2, workers) for r in rs]
        t_sac = time.monotonic() - t0 - t_adhdp
    write_csv(out / "curves.csv", CURVE_COLUMNS, [[r[c] for c in CURVE_COLUMNS] for r in rows])
    summary_rows = curve_summary(rows)
    write_csv(
        out / "curves-summary.csv",
        list(summary_rows[0]) if summary_rows else [],
        [list(r.values()) for r in summary_rows],
    )
    from ..report.figures import plot_learning_curves

    plot_learning_curves(summary_rows, out / "learning-curves.png")
    summary = {"seeds": seeds, "episodes": episodes, "adhdp_s": t_adhdp, "sac_s": t_sac, "rows": len(rows)}
    atomic_write_text(out / "curves.json", json.dumps(json_clean(summary, True), indent=2) + "\n")
    return summary


def curve_summary(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Median, p10 and p90 over seeds of the score at each (algorithm, episode)."""
    out = []
    keys = sorted({(r["algo"], r["episode"]) for r in rows})
    for algo, ep in keys:
        sc = np.array([r["score"] for r in rows if r["algo"] == algo and r["episode"] == ep])
        gs = np.array([r["good_share"] for r in rows if r["algo"] == algo and r["episode"] == ep])
        steps = next(r["env_steps"] for r in rows if r["algo"] == algo and r["episode"] == ep)
        out.append(
            {
                "algo": algo,
                "episode": ep,
                "env_steps": steps,
                "seeds": sc.size,
                "score_median": float(np.median(sc)),
                "score_p10": float(np.percentile(sc, 10)),
                "score_p90": float(np.percentile(sc, 90)),
                "good_share_median": float(np.median(gs)),
            }
        )
    return out


# ---------------------------------------------------------------------------------------------
# online adaptation
# ---------------------------------------------------------------------------------------------

#: When the ship changes [s], and the manoeuvres around it: a 90° turn before, then 0 → 90 → 0 after.
CHANGE_AT_S = 200.0
ADAPT_LEG_S = 200.0


def _adapt(name: str, **changes: float) -> Scenario:
    h = math.radians(90.0)
    sps = ((0.0, h), (CHANGE_AT_S, 0.0), (CHANGE_AT_S + ADAPT_LEG_S, h), (CHANGE_AT_S + 2 * ADAPT_LEG_S, 0.0))
    return Scenario(name, sps, CHANGE_AT_S + 3 * ADAPT_LEG_S, 0.0, ShipChange(CHANGE_AT_S, tuple(changes.items())))


#: Paper ship; at t = 200 s its speed halves (9 → 4.5 m/s), its rudder area halves, or its centre of
#: gravity moves 3 m aft (the fleet's ``slow``, ``half-rudder`` and ``cg-aft`` ships).
ADAPTATION_SCENARIOS: dict[str, tuple[Scenario, str]] = {
    "speed-halved": (_adapt("speed-halved", speed_mps=FLEET["slow"].speed_mps), "slow"),
    "rudder-halved": (_adapt("rudder-halved", rudder_area_m2=FLEET["half-rudder"].rudder_area_m2), "half-rudder"),
    "cg-aft": (_adapt("cg-aft", xg_m=FLEET["cg-aft"].xg_m), "cg-aft"),
}

ADAPT_COLUMNS = (
    "scenario",
    "controller",
    "seed",
    "ratio_after",
    "iae_after_rad_s",
    "overshoot_after_pct",
    "settled_after",
)


def adaptation(
    out: str | Path,
    controllers: dict[str, Any],
    *,
    seeds: int = 5,
    quiet: bool = False,
    engine: str = "compiled",
) -> list[dict[str, Any]]:
    """Run every controller on every :data:`ADAPTATION_SCENARIOS` entry; write ``adaptation.csv`` and a summary.

    ``controllers`` maps a label to a spec (preset name, table or saved file). The legs after the
    change are scored against the changed ship's bounds (each leg from rest at 90° or 0°).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    need = [BenchCell(ship, "stbd-90") for _, ship in ADAPTATION_SCENARIOS.values()]
    bounds = bench_bounds(out, need, quiet=quiet)
    rows = []
    for sname, (sc, ship_after) in ADAPTATION_SCENARIOS.items():
        bsum = 3 * bounds[f"{ship_after}:90"]
        for label, ctrl in controllers.items():
            for seed in range(seeds):
                res = run(bench_spec(ctrl, sc, "paper", seed), engine)
                legs = leg_metrics(res)[1:]
                m = _run_metrics({"status": _status(res), "legs": legs}, bsum)
                rows.append(
                    {
                        "scenario": sname,
                        "controller": label,
                        "seed": seed,
                        "ratio_after": m["ratio"],
                        "iae_after_rad_s": m["iae"],
                        "overshoot_after_pct": m["overshoot"],
                        "settled_after": math.isfinite(m["ratio"]),
                    }
                )
            _progress(f"adaptation: {sname} / {label} done", quiet)
    write_csv(
        out / "adaptation.csv",
        ADAPT_COLUMNS,
        [["inf" if isinstance(r[c], float) and math.isinf(r[c]) else r[c] for c in ADAPT_COLUMNS] for r in rows],
    )
    return rows


def adaptation_summary(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (scenario, controller): median ratio after the change, median IAE, settled share."""
    out = []
    for key in dict.fromkeys((r["scenario"], r["controller"]) for r in rows):
        mine = [r for r in rows if (r["scenario"], r["controller"]) == key]
        rat = np.array([r["ratio_after"] for r in mine])
        med = float(np.median(np.where(np.isinf(rat), 1e300, rat)))
        out.append(
            {
                "scenario": key[0],
                "controller": key[1],
                "ratio_after_median": math.inf if med >= 1e299 else med,
                "iae_after_median_rad_s": float(np.median([r["iae_after_rad_s"] for r in mine])),
                "settled_share": float(np.mean([r["settled_after"] for r in mine])),
            }
        )
    return out


# ---------------------------------------------------------------------------------------------
# ablation
# ---------------------------------------------------------------------------------------------

#: Each variant of ``adhdp-rl`` with one design choice taken back toward the paper's form (dotted
#: overrides of its controller table). "online" removes replay and everything that needs it.
ABLATIONS: dict[str, dict[str, Any]] = {
    "adhdp-rl": {},
    "online (no replay)": {
        "agent.replay_size": 0,
        "agent.n_step": 1,
        "agent.target_tau": 0.0,
        "agent.optimizer": "sgd",
        "agent.twin_critic": False,
        "agent.policy_delay": 1,
        "agent.target_noise": 0.0,
        "agent.critic_lr": {"initial": 0.05, "final": 0.005, "time_constant": 100.0},
        "agent.actor_lr": {"initial": 0.001, "final": 0.0001, "time_constant": 100.0},
    },
    "no target networks": {"agent.target_tau": 0.0},
    "1-step targets": {"agent.n_step": 1},
    "one critic (no TD3 parts)": {"agent.twin_critic": False, "agent.policy_delay": 1, "agent.target_noise": 0.0},
    "SGD instead of Adam": {
        "agent.optimizer": "sgd",
        "agent.critic_lr": {"initial": 0.01, "final": 0.01},
        "agent.actor_lr": {"initial": 0.01, "final": 0.01},
    },
    "no exploration": {"agent.exploration_std": {"initial": 0.0, "final": 0.0}},
    "constant learning rates": {
        "agent.critic_lr": {"initial": 1e-3, "final": 1e-3},
        "agent.actor_lr": {"initial": 1e-3, "final": 1e-3},
    },
    "angle action": {"action": "angle"},
    "no √e, e/step features": {"sqrt_error": False, "relative_error": False},
    "utility eq (28)": {"utility": "eq28", "agent.utility_scale": 10.0},
    "uniform step sizes": {"curriculum.log_uniform": False},
    "period 1 s": {"control_period_s": 1.0},
}

ABLATION_COLUMNS = ("variant", "seed", "episodes", "score", "worst", "good_share", "settled_share", "train_s")


def variant_table(base: str, overrides: dict[str, Any]) -> dict[str, Any]:
    """The controller table of preset ``base`` with dotted ``overrides`` applied."""
    from ..control.registry import CONTROLLER_PRESETS

    family, params, period = CONTROLLER_PRESETS[base]
    table: dict[str, Any] = copy.deepcopy({**params, "type": family, "control_period_s": period})
    for key, value in overrides.items():
        d = table
        parts = key.split(".")
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = copy.deepcopy(value)
    return table


def _ablation_one(item: tuple) -> dict[str, Any]:
    variant, seed, episodes, eval_every, out, bounds, engine = item

    overrides = dict(ABLATIONS[variant])
    log_uniform = overrides.pop("curriculum.log_uniform", True)
    table = variant_table("adhdp-rl", overrides)
    table["name"] = "adhdp-rl-" + "".join(ch if ch.isalnum() else "-" for ch in variant).strip("-")
    path = Path(out) / f"{table['name']}-seed{seed}.npz"

    def evaluate(ctrl):
        return {"validation": score_controller(ctrl, VALIDATION_CELLS, bounds, engine=engine, frozen=True)["score"]}

    ctrl, hist = _train_on_curriculum(table, seed, episodes, path, evaluate, eval_every, engine, log_uniform)
    from ..control.saved import load_controller
    from .train import best_path

    ctrl = load_controller(best_path(path))
    sc = score_controller(ctrl, CURVE_CELLS, bounds, engine=engine, frozen=True)
    return {
        "variant": variant,
        "seed": seed,
        "episodes": episodes,
        **{k: sc[k] for k in ("score", "worst", "good_share", "settled_share")},
        "train_s": sum(h.get("wall_s", 0.0) for h in hist),
    }


def ablation(
    out: str | Path,
    *,
    seeds: int = 2,
    episodes: int = 100,
    eval_every: int = 20,
    variants: tuple[str, ...] | None = None,
    workers: int = 1,
    quiet: bool = False,
    engine: str = "compiled",
) -> list[dict[str, Any]]:
    """Train every :data:`ABLATIONS` variant for ``seeds`` seeds; write ``ablation.csv`` and ``ablation.md``.

    Each training keeps its best checkpoint on the validation cells (scored every ``eval_every``
    episodes), and that checkpoint's frozen policy is scored on :data:`CURVE_CELLS`.
    """
    from .benchmark import _pool_map

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = variants or tuple(ABLATIONS)
    for v in names:
        if v not in ABLATIONS:
            raise ConfigError("--variants", v, f"unknown ablation; allowed: {list(ABLATIONS)}")
    bounds = bench_bounds(out, list(CURVE_CELLS) + list(VALIDATION_CELLS), workers=workers, quiet=quiet)
    _progress(f"ablation: {len(names)} variants × {seeds} seeds × {episodes} episodes", quiet)
    items = [(v, s, episodes, eval_every, str(out), bounds, engine) for v in names for s in range(seeds)]
    rows = _pool_map(_ablation_one, items, workers)
    write_csv(out / "ablation.csv", ABLATION_COLUMNS, [[r[c] for c in ABLATION_COLUMNS] for r in rows])
    lines = [
        f"| variant | score (median of {seeds} seeds) | best seed | worst cell (median) | good cells (median) |",
        "|---|---|---|---|---|",
    ]
    for v in names:
        mine = [r for r in rows if r["variant"] == v]
        sc = [r["score"] for r in mine]
        wc = [min(r["worst"], 1e300) for r in mine]
        worst = float(np.median(wc))
        good = 100 * float(np.median([r["good_share"] for r in mine]))
        w = "∞" if worst >= 1e299 else f"{worst:.2f}"
        lines.append(f"| {v} | {float(np.median(sc)):.2f} | {min(sc):.2f} | {w} | {good:.0f} % |")
    atomic_write_text(out / "ablation.md", "\n".join(lines) + "\n")
    return rows
