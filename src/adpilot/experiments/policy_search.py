"""Training the ``learned`` policy: the cross-entropy method on the batched environment.

Each generation draws ``population`` coefficient vectors around the search's mean (the mean itself
among them), runs all of them on ``episodes`` fresh random episodes of the training distribution at
once (:func:`adpilot.sim.batched.rollout`, common random numbers), and moves the mean and spread
toward the best ``elite``. Every ``eval_every`` generations the mean is scored on a fixed
validation batch (its own seed, never trained on); the policy kept is the best-validation mean
(the start included, so training never keeps a policy worse than where it began).

Everything random in generation g comes from ``SeedSequence([seed, g])``, and the search's state
(mean, spread, best, history) is written atomically after every generation as JSON, so a killed
training resumes bit for bit (``resume=True``). The state file and the policy file are JSON with a
format version; nothing is pickled.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..control.learned import PARAM_NAMES, START, clip_params, save_policy_file
from ..errors import ConfigError
from ..sim.batched import HullDistribution, rollout, sample_batch

__all__ = ["STATE_FORMAT", "SearchConfig", "train_policy"]

STATE_FORMAT = "adpilot-policy-search"
STATE_VERSION = 2  # 2: the switching law of learned.py format 2
#: The search's initial spread per coefficient (:data:`adpilot.control.learned.PARAM_NAMES`).
START_STD = (0.3, 0.3, 0.3, 0.7, 0.3, 0.7, 0.3, 0.8, 1.0, 0.5, 0.7)
#: The seed offset of the validation batch (never a training generation's).
VALIDATION_KEY = 1_000_003


def _count(name: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise ConfigError(name, v, f"must be an integer in [{lo}, {hi}]")
    return v


@dataclass(frozen=True)
class SearchConfig:
    """Options of the policy search (module docstring); each is checked with a one-line error."""

    generations: int = 30
    population: int = 32
    elite: int = 8
    episodes: int = 128
    validation_episodes: int = 128
    eval_every: int = 5
    legs: int = 2
    leg_ship_times: float = 10.0
    smoothing: float = 0.7
    seed: int = 0

    def __post_init__(self) -> None:
        _count("--generations", self.generations, 1, 100_000)
        _count("--population", self.population, 2, 4096)
        _count("--elite", self.elite, 1, self.population)
        _count("--episodes", self.episodes, 1, 100_000)
        _count("--validation-episodes", self.validation_episodes, 1, 100_000)
        _count("--eval-every", self.eval_every, 1, 100_000)
        _count("--legs", self.legs, 1, 20)
        _count("--seed", self.seed, 0, 2**63 - 1)
        v = self.leg_ship_times
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and 1.0 <= v <= 200.0):
            raise ConfigError("--leg-ship-times", v, "must be a number in [1, 200] (ship times L/U per course change)")
        s = self.smoothing
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not (0.0 < s <= 1.0):
            raise ConfigError("--smoothing", s, "must be in (0, 1]")


def _state_path(out: Path) -> Path:
    return out.with_name(out.stem + ".search.json")


def _load_state(path: Path, cfg: SearchConfig, dist: HullDistribution) -> dict[str, Any]:
    try:
        state = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError("--resume", str(path), f"cannot read the search state ({type(exc).__name__})") from None
    if (
        not isinstance(state, dict)
        or state.get("format") != STATE_FORMAT
        or state.get("format_version") != STATE_VERSION
    ):
        raise ConfigError("--resume", str(path), f"not an {STATE_FORMAT} v{STATE_VERSION} file")
    same = {k: v for k, v in asdict(cfg).items() if k != "generations"}
    old = {k: v for k, v in state.get("config", {}).items() if k != "generations"}
    if old != same or state.get("distribution") != dist.to_dict():
        raise ConfigError("--resume", str(path), "was written with other options or another distribution")
    for key in ("mean", "std", "best_params"):
        if len(state.get(key, [])) != len(PARAM_NAMES):
            raise ConfigError("--resume", str(path), f"damaged: {key!r} is not {len(PARAM_NAMES)} numbers")
    return state


def validation_batch(cfg: SearchConfig, dist: HullDistribution):
    """The fixed validation episodes: their own seed, at the nominal control period (factor 1)."""
    return sample_batch(
        np.random.SeedSequence([cfg.seed, VALIDATION_KEY]), cfg.validation_episodes, dist, cfg.legs, cfg.leg_ship_times
    )


def generation_draws(cfg: SearchConfig, dist: HullDistribution, g: int, n_params: int):
    """Generation ``g``'s random draws: the candidates' standard normals (population − 1, n_params) and its batch.

    From its own seed ([seed, g]): the candidates' generator also draws the batch's control period.
    """
    cand_ss, batch_ss = np.random.SeedSequence([cfg.seed, g]).spawn(2)
    rng = np.random.default_rng(cand_ss)
    z = rng.standard_normal((cfg.population - 1, n_params))
    pf = float(np.exp(rng.uniform(np.log(dist.period_factor[0]), np.log(dist.period_factor[1]))))
    return z, sample_batch(batch_ss, cfg.episodes, dist, cfg.legs, cfg.leg_ship_times, pf)


def _summary(out: dict[str, np.ndarray], i: int) -> dict[str, float]:
    s = out["settling"][i]
    return {
        "score": float(out["score"][i]),
        "geomean_settling": float(np.exp(np.mean(np.log(s)))),
        "settled": float(np.mean(out["settled"][i])),
        "good": float(np.mean(out["settled"][i] & (out["overshoot"][i] <= 0.05))),
    }


def train_policy(
    out: str | Path,
    cfg: SearchConfig | None = None,
    dist: HullDistribution | None = None,
    resume: bool = False,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) the search; write the best-validation policy to ``out`` and return the state.

    ``out`` is the policy file (JSON, :func:`adpilot.control.learned.save_policy_file`); the search
    state is written beside it as ``<stem>.search.json`` after every generation.
    """
    cfg = cfg or SearchConfig()
    dist = dist or HullDistribution()
    out = Path(out)
    sp = _state_path(out)
    from ..io import atomic_write_text

    if resume and sp.is_file():
        state = _load_state(sp, cfg, dist)
    else:
        if resume and not sp.is_file() and progress:
            progress(f"no search state at {sp}: starting afresh")
        state = {
            "format": STATE_FORMAT,
            "format_version": STATE_VERSION,
            "config": asdict(cfg),
            "distribution": dist.to_dict(),
            "generation": 0,
            "mean": list(START),
            "std": list(START_STD),
            "best_params": list(START),
            "best_validation": math.inf,
            "best_generation": -1,
            "history": [],
            "transitions": 0,
            "wall_s": 0.0,
        }
    state["config"]["generations"] = cfg.generations
    val = validation_batch(cfg, dist)
    if state["generation"] == 0 and not state["history"]:  # the start is a candidate too: never keep worse
        v0 = rollout(clip_params(np.array(state["mean"])[None, :]), val)
        state["best_validation"] = _summary(v0, 0)["score"]
        state["transitions"] += int(v0["transitions"])
    while state["generation"] < cfg.generations:
        g = state["generation"]
        t0 = time.perf_counter()
        mean = np.array(state["mean"])
        std = np.array(state["std"])
        z, batch = generation_draws(cfg, dist, g, mean.size)
        cands = clip_params(np.vstack([mean, mean + std * z]))
        res = rollout(cands, batch)
        order = np.argsort(res["score"], kind="stable")
        elite = cands[order[: cfg.elite]]
        a = cfg.smoothing
        new_mean = (1 - a) * mean + a * elite.mean(axis=0)
        new_std = (1 - a) * std + a * elite.std(axis=0)
        entry = {"generation": g, "train_mean": _summary(res, 0), "train_best": _summary(res, int(order[0]))}
        trans = res["transitions"]
        if (g + 1) % cfg.eval_every == 0 or g + 1 == cfg.generations:
            vres = rollout(clip_params(new_mean[None, :]), val)
            vs = _summary(vres, 0)
            entry["validation"] = vs
            trans += vres["transitions"]
            if vs["score"] < state["best_validation"]:
                state["best_validation"] = vs["score"]
                state["best_params"] = [float(x) for x in clip_params(new_mean)]
                state["best_generation"] = g
        state["mean"] = [float(x) for x in new_mean]
        state["std"] = [float(x) for x in new_std]
        state["generation"] = g + 1
        state["transitions"] += int(trans)
        dt = time.perf_counter() - t0
        state["wall_s"] += dt
        entry["wall_s"] = dt
        entry["transitions"] = int(trans)
        state["history"].append(entry)
        atomic_write_text(sp, json.dumps(state, indent=1) + "\n")
        if progress:
            v = entry.get("validation")
            vtxt = f", validation {v['score']:.3f} (settled {v['settled']:.0%})" if v else ""
            progress(
                f"generation {g + 1}/{cfg.generations}: mean's score {entry['train_mean']['score']:.3f}, "
                f"best {entry['train_best']['score']:.3f}{vtxt}; {trans / dt:,.0f} transitions/s"
            )
    meta = {
        "name": "learned",
        "trained": {
            "method": "cross-entropy policy search on the batched environment",
            "config": asdict(cfg),
            "distribution": dist.to_dict(),
            "best_generation": state["best_generation"],
            "best_validation": state["best_validation"],
            "transitions": state["transitions"],
            "wall_s": state["wall_s"],
        },
    }
    save_policy_file(out, state["best_params"], meta)
    return state
