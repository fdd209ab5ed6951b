"""``adpilot reproduce``: the paper's experiments over many seeds, in paper and realistic mode.

Every run is cached in ``OUT/runs/`` as an NPZ file (arrays + metrics as JSON, with a format
version and the hash of its resolved job), written atomically, so an interrupted reproduction
resumes where it stopped and a finished one is re-plotted without re-simulating.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..actuator import RUDDER_PRESETS
from ..control.registry import make_controller
from ..disturbance import DISTURBANCE_PRESETS
from ..errors import ConfigError, RunAbortedError
from ..io import atomic_write_bytes, atomic_write_text, json_clean, write_csv
from ..metrics import LEG_METRIC_NAMES, leg_metrics
from ..scenarios import SCENARIOS
from ..ship.model import ShipModel
from ..simulate import simulate
from .figures import Band, plot_bands

__all__ = ["PAPER_TABLE2", "Job", "RunAbortedError", "default_jobs", "reproduce"]

RUN_FORMAT_VERSION = 1

#: The paper's Table 2 (S1, paper mode): controller label → metric → value.
PAPER_TABLE2: dict[str, dict[str, float]] = {
    "pid": {
        "max_response_deg": 111.1079,
        "overshoot_pct": 23.29,
        "delay_time_s": 2.1400,
        "rise_time_s": 5.4600,
        "peak_time_s": 10.8650,
        "settling_time_s": 22.5850,
    },
    "parallel": {
        "max_response_deg": 90.0,
        "overshoot_pct": 0.0,
        "delay_time_s": 7.5535,
        "rise_time_s": 23.9995,
        "peak_time_s": 23.9995,
        "settling_time_s": 16.3405,
    },
}

#: Which paper column a controller label corresponds to.
PAPER_COLUMN = {"pid-paper": "pid", "parallel": "parallel", "parallel-paper": "parallel"}

TABLE2_METRICS = (
    "max_response_deg",
    "overshoot_pct",
    "delay_time_s",
    "rise_time_s",
    "peak_time_s",
    "settling_time_s",
)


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
class Job:
    """One (mode, scenario, controller) cell, run over all seeds.

    ``spec`` is what :func:`~adpilot.control.registry.make_controller` takes (a preset name or a
    file); ``key`` identifies the controller's full configuration for the cache.
    """

    mode: str
    scenario: str
    label: str
    spec: str
    rudder: str
    key: str = ""
    dt: float = 0.01


def _spec_key(spec: str) -> str:
    from ..control.registry import CONTROLLER_PRESETS

    if spec in CONTROLLER_PRESETS:
        return json.dumps(json_clean(CONTROLLER_PRESETS[spec], True), sort_keys=True)
    p = Path(spec)
    return hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else spec


def default_jobs(extra_controllers: tuple[str, ...] = ()) -> list[Job]:
    """The jobs of the reproduction; ``extra_controllers`` are saved-controller files or presets.

    A saved controller runs in the mode of the rudder it was trained for (unlimited → paper).
    """
    jobs = []
    for mode, ctrls in (("paper", PAPER_CONTROLLERS), ("realistic", REALISTIC_CONTROLLERS)):
        for sc in MODE_SCENARIOS[mode]:
            for spec in ctrls:
                jobs.append(Job(mode, sc, spec, spec, MODE_RUDDER[mode], key=_spec_key(spec)))
    for spec in extra_controllers:
        mode, label = _extra_mode(spec)
        for sc in MODE_SCENARIOS[mode]:
            jobs.append(Job(mode, sc, label, spec, MODE_RUDDER[mode], key=_spec_key(spec)))
    return jobs


def _extra_mode(spec: str) -> tuple[str, str]:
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


def run_one(job: Job, seed: int) -> tuple[Any, list[dict]]:
    """Simulate one job for one seed: (result, leg metrics)."""
    ctrl = make_controller(job.spec, ship=ShipModel(), rudder=RUDDER_PRESETS[job.rudder])
    res = simulate(
        ctrl,
        SCENARIOS[job.scenario],
        rudder=RUDDER_PRESETS[job.rudder],
        disturbance=DISTURBANCE_PRESETS["default"],
        dt=job.dt,
        seed=seed,
        reset_controller=getattr(ctrl, "reset_on_simulate", True),
    )
    return res, leg_metrics(res)


def _worker(args: tuple[Job, int, str]) -> str:
    job, seed, path = args
    res, legs = run_one(job, seed)
    _save_run(Path(path), res, legs, _run_key(job, seed))
    return path


def _run_key(job: Job, seed: int) -> str:
    ident = json.dumps(
        {
            "v": RUN_FORMAT_VERSION,
            "adpilot": __version__,
            "mode": job.mode,
            "scenario": job.scenario,
            "label": job.label,
            "key": job.key,
            "rudder": job.rudder,
            "seed": seed,
            "dt": job.dt,
        },
        sort_keys=True,
    )
    return hashlib.sha256(ident.encode()).hexdigest()[:16]


def _slug(label: str) -> str:
    import re

    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label).strip("._") or "controller"


def _run_path(out: Path, job: Job, seed: int) -> Path:
    return out / "runs" / job.mode / job.scenario / _slug(job.label) / f"seed{seed:03d}-{_run_key(job, seed)}.npz"


def _save_run(path: Path, result, legs: list[dict], key: str) -> None:
    import io

    buf = io.BytesIO()
    meta = {
        "format_version": RUN_FORMAT_VERSION,
        "key": key,
        "legs": legs,
        "events": list(result.events),
        "config": result.config,
    }
    np.savez_compressed(
        buf,
        t=result.t,
        heading=result.heading,
        reference=result.reference,
        rudder=result.rudder,
        rudder_cmd=result.rudder_cmd,
        meta=np.array(json.dumps(json_clean(meta))),
    )
    atomic_write_bytes(path, buf.getvalue())


def _load_run(path: Path, key: str, problems: list[str] | None = None) -> dict | None:
    """Load a cached run; None if missing, stale or damaged (it is then recomputed).

    A file that exists but cannot be read, or whose content is not what this version writes
    (truncated, flipped bytes, metadata of the wrong type), is never trusted: its path and the
    reason are appended to ``problems``.
    """
    if not path.exists():
        return None

    def bad(reason: str) -> None:
        if problems is not None:
            problems.append(f"{path}: {reason}")

    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if not isinstance(meta, dict):
                bad("metadata is not a table")
                return None
            if meta.get("format_version") != RUN_FORMAT_VERSION or meta.get("key") != key:
                return None  # stale: another version or another job; recomputed silently
            data = {k: np.array(z[k]) for k in ("t", "heading", "reference", "rudder", "rudder_cmd")}
    except Exception as exc:  # BadZipFile, EOFError, zlib.error, OSError, KeyError, ValueError, ...
        bad(f"unreadable ({type(exc).__name__})")
        return None
    n = data["t"].shape[0]
    if n < 2 or any(v.shape != (n,) or v.dtype != np.float64 or not np.all(np.isfinite(v)) for v in data.values()):
        if n >= 2 and all(v.shape == (n,) for v in data.values()) and not np.all(np.isfinite(data["t"])):
            bad("non-finite time axis")
        else:
            bad("arrays of the wrong shape or type")
        return None
    legs, events = meta.get("legs"), meta.get("events")
    if not (isinstance(legs, list) and legs and all(isinstance(leg, dict) for leg in legs)):
        bad("no per-leg metrics")
        return None
    if not (isinstance(events, list) and all(isinstance(e, str) for e in events)):
        bad("events are not a list of strings")
        return None
    for leg in legs:
        for k in LEG_METRIC_NAMES:
            v = leg.get(k)
            if v is None:
                leg[k] = math.nan
            elif isinstance(v, bool) or not isinstance(v, (int, float)):
                bad(f"metric {k} is not a number")
                return None
    data["legs"] = legs
    data["events"] = events
    return data


def _watch_parent(parent_pid: int) -> None:
    """Pool-worker initialiser: exit as soon as the parent process is gone (never an orphan)."""
    import os
    import threading

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(0.5)

    threading.Thread(target=watch, name="adpilot-parent-watch", daemon=True).start()


def _clean_tmp_tree(root: Path) -> int:
    """Remove temporaries that killed writers left anywhere below ``root``; return how many."""
    from ..io import clean_stale_tmp

    if not root.is_dir():
        return 0
    return sum(len(clean_stale_tmp(d)) for d in (root, *root.rglob("*")) if d.is_dir())


def _progress(msg: str, stream=None) -> None:
    stream = stream if stream is not None else sys.stderr
    print(msg, file=stream, flush=True)


def run_jobs(
    jobs: list[Job], seeds: list[int], out: Path, quiet: bool = False, workers: int = 1
) -> dict[tuple, list[dict]]:
    """Run (or load from cache) every job × seed; return runs keyed by (mode, scenario, label).

    With ``workers`` > 1 the missing runs are computed in that many processes; each run is
    seeded on its own, so the results do not depend on ``workers``.
    """
    total = len(jobs) * len(seeds)
    t0 = time.monotonic()
    todo = []
    n_cached = 0
    problems: list[str] = []
    stale = _clean_tmp_tree(out / "runs")
    for job in jobs:
        for seed in seeds:
            path = _run_path(out, job, seed)
            if _load_run(path, _run_key(job, seed), problems) is None:
                todo.append((job, seed, str(path)))
            else:
                n_cached += 1
    if not quiet:
        if stale:
            _progress(f"removed {stale} temporary file(s) left by an interrupted run")
        if problems:
            _progress(f"{len(problems)} damaged run file(s) will be recomputed, e.g. {problems[0]}")
        _progress(f"{total} runs: {n_cached} cached, {len(todo)} to simulate ({workers} worker(s))")
    done = 0

    def report(job: Job, seed: int) -> None:
        nonlocal done
        done += 1
        if not quiet:
            el = time.monotonic() - t0
            eta = el / done * (len(todo) - done)
            _progress(
                f"[{done:4d}/{len(todo)}] {job.mode:9s} {job.scenario:18s} {job.label:22s} seed {seed:3d}"
                f"  {el:6.1f} s elapsed, ~{eta:5.0f} s left"
            )

    if workers > 1 and len(todo) > 1:
        import multiprocessing as mp
        import os
        from concurrent.futures import ProcessPoolExecutor, as_completed
        from concurrent.futures.process import BrokenProcessPool

        with ProcessPoolExecutor(
            max_workers=workers,
            mp_context=mp.get_context("spawn"),
            initializer=_watch_parent,
            initargs=(os.getpid(),),
        ) as ex:
            futs = {ex.submit(_worker, item): item for item in todo}
            try:
                for f in as_completed(futs):
                    f.result()
                    report(futs[f][0], futs[f][1])
            except BrokenProcessPool:
                raise RunAbortedError(
                    "a worker process died (killed or out of memory); finished runs are kept: run again to resume"
                ) from None
    else:
        for item in todo:
            _worker(item)
            report(item[0], item[1])
    runs: dict[tuple, list[dict]] = {}
    for job in jobs:
        lst = []
        for seed in seeds:
            path = _run_path(out, job, seed)
            data = _load_run(path, _run_key(job, seed), problems)
            if data is None:
                raise RunAbortedError(f"run file {path} could not be read back after it was written; run again")
            lst.append(data)
        runs[(job.mode, job.scenario, job.label)] = lst
    return runs


BOUND_FORMAT_VERSION = 2  # 2: the settle bound with an automatic tail


def compute_bounds(out: Path, scenarios: tuple[str, ...], rudder: str, quiet: bool = False) -> dict[str, list[dict]]:
    """Time-optimal bounds of every leg (from rest at the previous set-point), cached in ``bounds.json``."""
    from ..bound import time_optimal_bounds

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


def bound_rows(runs: dict[tuple, list[dict]], bounds: dict[str, list[dict]], n_seeds: int) -> list[dict[str, Any]]:
    """table2.csv rows of the bound itself, and every controller's settling time as a ratio to it."""
    rows = []
    for sc, legs in bounds.items():
        for leg, b in enumerate(legs):
            for metric, v in (
                ("rise_time_s", b["first_reach_s"]),
                ("settling_time_s", b["settle_in_band_s"]),
                ("reach_and_stop_s", b["reach_and_stop_s"]),
            ):
                rows.append(
                    dict(
                        mode="realistic",
                        scenario=sc,
                        leg=leg,
                        controller="bound",
                        metric=metric,
                        paper_value="",
                        median=v,
                        p10=v,
                        p90=v,
                        n_seeds=1,
                        n_valid=1,
                    )
                )
    for (mode, sc, label), lst in runs.items():
        if mode != "realistic" or sc not in bounds:
            continue
        for leg, b in enumerate(bounds[sc]):
            vals = [r["legs"][leg]["settling_time_s"] / b["settle_in_band_s"] for r in lst]
            med, p10, p90, nv = _stats(vals)
            rows.append(
                dict(
                    mode=mode,
                    scenario=sc,
                    leg=leg,
                    controller=label,
                    metric="settling_ratio_to_bound",
                    paper_value="",
                    median=med,
                    p10=p10,
                    p90=p90,
                    n_seeds=n_seeds,
                    n_valid=nv,
                )
            )
    return rows


def bound_markdown(rows: list[dict[str, Any]]) -> str:
    """table2.md section: settling time as a multiple of the time-optimal bound (realistic mode)."""
    ratio = [r for r in rows if r["metric"] == "settling_ratio_to_bound"]
    bnd = {
        (r["scenario"], r["leg"]): r["median"]
        for r in rows
        if r["controller"] == "bound" and r["metric"] == "settling_time_s"
    }
    if not ratio:
        return ""
    lines = [
        "## Realistic mode: settling time / time-optimal bound",
        "",
        "The bound is the least time from which the heading can stay in the ±2 % band while the ship is "
        "brought to rest, with the same rudder limits (`adpilot bound`, LP on a 0.25 s grid). A ratio of 1 "
        "is the physical limit; no controller can go below it.",
        "",
    ]
    keys = list(dict.fromkeys((r["scenario"], r["leg"]) for r in ratio))
    ctrls = list(dict.fromkeys(r["controller"] for r in ratio))
    lines.append(
        "| controller |"
        + "".join(f" {sc} leg {leg} (bound {_f(bnd.get((sc, leg), math.nan), 1)} s) |" for sc, leg in keys)
    )
    lines.append("|---" * (1 + len(keys)) + "|")
    for c in ctrls:
        cells = []
        for k in keys:
            r = next((x for x in ratio if x["controller"] == c and (x["scenario"], x["leg"]) == k), None)
            if r is None:
                cells.append("")
                continue
            cell = f"{_f(r['median'], 2)} [{_f(r['p10'], 2)}, {_f(r['p90'], 2)}]"
            if r["n_valid"] < r["n_seeds"]:
                cell += f" ({r['n_valid']}/{r['n_seeds']})"
            cells.append(cell)
        lines.append(f"| {c} |" + "".join(f" {x} |" for x in cells))
    return "\n".join(lines) + "\n"


def _stats(values: list[float]) -> tuple[float, float, float, int]:
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan, math.nan, 0
    return float(np.median(v)), float(np.percentile(v, 10)), float(np.percentile(v, 90)), int(v.size)


def table_rows(runs: dict[tuple, list[dict]], n_seeds: int) -> list[dict[str, Any]]:
    """Rows of table2.csv: one per (mode, scenario, leg, controller, metric)."""
    rows = []
    for (mode, scenario, label), lst in runs.items():
        n_legs = len(lst[0]["legs"])
        col = PAPER_COLUMN.get(label)
        for leg in range(n_legs):
            for metric in LEG_METRIC_NAMES:
                med, p10, p90, nv = _stats([r["legs"][leg][metric] for r in lst])
                paper = ""
                if mode == "paper" and scenario == "turn-90" and leg == 0 and col in PAPER_TABLE2:
                    paper = PAPER_TABLE2[col].get(metric, "")
                rows.append(
                    dict(
                        mode=mode,
                        scenario=scenario,
                        leg=leg,
                        controller=label,
                        metric=metric,
                        paper_value=paper,
                        median=med,
                        p10=p10,
                        p90=p90,
                        n_seeds=n_seeds,
                        n_valid=nv,
                    )
                )
    return rows


TABLE_COLUMNS = (
    "mode",
    "scenario",
    "leg",
    "controller",
    "metric",
    "paper_value",
    "median",
    "p10",
    "p90",
    "n_seeds",
    "n_valid",
)


def _f(x: Any, nd: int = 3) -> str:
    if x == "" or x is None:
        return ""
    if isinstance(x, float) and math.isnan(x):
        return "—"
    return f"{x:.{nd}f}"


def table_markdown(rows: list[dict[str, Any]]) -> str:
    """table2.md: the paper's Table 2 metrics side by side with ours, per mode/scenario/leg."""
    lines = [
        "# Table 2, reproduced",
        "",
        "Median [p10, p90] over seeds; `n_valid/n_seeds` where some runs gave no value (NaN: never "
        "reached / never settled). Paper values only exist for S1 (`turn-90`) in paper mode.",
        "",
    ]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        if r["metric"] in TABLE2_METRICS:
            groups.setdefault((r["mode"], r["scenario"], r["leg"]), []).append(r)
    for (mode, sc, leg), rs in groups.items():
        ctrls = list(dict.fromkeys(r["controller"] for r in rs))
        lines.append(f"## {mode} mode, {sc}, leg {leg}")
        lines.append("")
        head = "| metric |" + "".join(f" {c} |" for c in ctrls)
        has_paper = any(r["paper_value"] != "" for r in rs)
        if has_paper:
            head += " paper PID | paper adaptive ADHDP |"
        lines.append(head)
        lines.append("|---" * (1 + len(ctrls) + (2 if has_paper else 0)) + "|")
        for m in TABLE2_METRICS:
            cells = []
            for c in ctrls:
                r = next((x for x in rs if x["controller"] == c and x["metric"] == m), None)
                if r is None:
                    cells.append("")
                    continue
                cell = f"{_f(r['median'])} [{_f(r['p10'])}, {_f(r['p90'])}]"
                if r["n_valid"] < r["n_seeds"]:
                    cell += f" ({r['n_valid']}/{r['n_seeds']})"
                cells.append(cell)
            line = f"| {m} |" + "".join(f" {c} |" for c in cells)
            if has_paper:
                line += f" {_f(PAPER_TABLE2['pid'][m], 4)} | {_f(PAPER_TABLE2['parallel'][m], 4)} |"
            lines.append(line)
        lines.append("")
    return "\n".join(lines)


def _band(label: str, t: np.ndarray, curves: np.ndarray, stride: int) -> Band:
    return Band(
        label=label,
        t=t[::stride],
        median=np.median(curves, axis=0)[::stride],
        p10=np.percentile(curves, 10, axis=0)[::stride],
        p90=np.percentile(curves, 90, axis=0)[::stride],
    )


#: figure name → (scenario by mode, controller labels, title)
FIGURES: dict[str, tuple[dict[str, str], tuple[str, ...], str]] = {
    "fig5": (
        {"paper": "turn-90", "realistic": "turn-90-long"},
        ("pid-paper", "pid-fast", "pid-tuned", "parallel", "parallel-paper"),
        "Fig. 5: 90° course change, PID vs parallel action-network ADHDP",
    ),
    "fig6": (
        {"paper": "narrow-river", "realistic": "narrow-river-long"},
        ("pid-paper", "pid-fast", "pid-tuned", "parallel", "parallel-paper"),
        "Fig. 6: narrow-river sequence, PID vs parallel action-network ADHDP",
    ),
    "fig7": (
        {"paper": "narrow-river", "realistic": "narrow-river-long"},
        ("adhdp", "adhdp-paper", "parallel"),
        "Fig. 7: narrow-river sequence, ADHDP alone vs parallel action-network ADHDP",
    ),
}


def _bound_curve(scenario, legs: list[dict], t: np.ndarray) -> np.ndarray:
    """The bound's optimal heading [deg] on ``t``, leg by leg (each from rest at the previous set-point)."""
    out = np.full(t.size, np.nan)
    prev = math.degrees(scenario.initial_heading_rad)
    for (ts, te, target), b in zip(scenario.legs, legs, strict=True):
        sel = (t >= ts - 1e-9) & (t <= te + 1e-9)
        tt = np.asarray(b["t_s"]) + ts
        hh = prev + np.asarray(b["heading_deg"])
        out[sel] = np.interp(t[sel], tt, hh, right=math.degrees(target))
        prev = math.degrees(target)
    return out


def write_figures(
    runs: dict[tuple, list[dict]], out: Path, n_seeds: int, figures=None, bounds: dict[str, list[dict]] | None = None
) -> list[str]:
    """fig*.png (paper mode) and fig*_realistic.png, each with its CSV."""
    written = []
    figures = figures if figures is not None else FIGURES
    for name, (scen, labels, title) in figures.items():
        for mode in ("paper", "realistic"):
            sc = scen[mode]
            present = [lab for lab in labels if (mode, sc, lab) in runs]
            if not present:
                continue
            first = runs[(mode, sc, present[0])][0]
            t = first["t"]
            stride = max(1, round(0.1 / float(t[1] - t[0])))
            hb, rb = [], []
            cols: dict[str, np.ndarray] = {
                "t_s": t[::stride],
                "reference_deg": np.degrees(first["reference"])[::stride],
            }
            for lab in present:
                lst = runs[(mode, sc, lab)]
                n = min(r["t"].size for r in lst)
                H = np.degrees(np.array([r["heading"][:n] for r in lst]))
                R = np.degrees(np.array([r["rudder"][:n] for r in lst]))
                tb = t[:n]
                h, rr = _band(lab, tb, H, stride), _band(lab, tb, R, stride)
                hb.append(h)
                rb.append(rr)
                m = h.t.size
                for suffix, arr in (
                    ("heading_median_deg", h.median),
                    ("heading_p10_deg", h.p10),
                    ("heading_p90_deg", h.p90),
                    ("rudder_median_deg", rr.median),
                    ("rudder_p10_deg", rr.p10),
                    ("rudder_p90_deg", rr.p90),
                ):
                    full = np.full(cols["t_s"].size, np.nan)
                    full[:m] = arr
                    cols[f"{lab}_{suffix}"] = full
            stem = name if mode == "paper" else f"{name}_realistic"
            extra = []
            if bounds and sc in bounds and mode == "realistic" and name != "fig7":
                bh = _bound_curve(SCENARIOS[sc], bounds[sc], cols["t_s"])
                cols["bound_heading_deg"] = bh
                extra.append(("time-optimal bound (settle in ±2 %)", cols["t_s"], bh))
            plot_bands(
                hb,
                rb,
                cols["t_s"],
                cols["reference_deg"],
                out / f"{stem}.png",
                f"{title}\n{mode} mode: {sc}, rudder {'unlimited' if mode == 'paper' else 'fast'}",
                n_seeds,
                extra=extra,
            )
            header = list(cols)
            write_csv(out / f"{stem}.csv", header, zip(*[cols[h] for h in header], strict=True))
            written += [f"{stem}.png", f"{stem}.csv"]
    return written


def reproduce(
    out: str | Path,
    *,
    seeds: int = 20,
    quick: bool = False,
    quiet: bool = False,
    jobs: list[Job] | None = None,
    workers: int = 1,
    extra_controllers: tuple[str, ...] = (),
) -> dict[str, Any]:
    """Run the reproduction into ``out``; return a summary (files written, timings)."""
    from .claims import claims_markdown

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    n = 3 if quick else seeds
    seed_list = list(range(n))
    t0 = time.monotonic()
    for spec in extra_controllers:  # fail here, with a clear message, not in a worker
        mode, _ = _extra_mode(spec)
        make_controller(spec, ship=ShipModel(), rudder=RUDDER_PRESETS[MODE_RUDDER[mode]])
    jobs = jobs if jobs is not None else default_jobs(tuple(extra_controllers))
    runs = run_jobs(jobs, seed_list, out, quiet=quiet, workers=workers)
    bounds = compute_bounds(out, MODE_SCENARIOS["realistic"], MODE_RUDDER["realistic"], quiet=quiet)
    rows = table_rows(runs, n) + bound_rows(runs, bounds, n)
    write_csv(out / "table2.csv", TABLE_COLUMNS, ([r[c] for c in TABLE_COLUMNS] for r in rows))
    atomic_write_text(out / "table2.md", table_markdown(rows) + "\n" + bound_markdown(rows))
    atomic_write_text(out / "report.md", claims_markdown(rows, runs, n))
    files = ["table2.csv", "table2.md", "report.md", "bounds.json", *write_figures(runs, out, n, bounds=bounds)]
    elapsed = time.monotonic() - t0
    summary = {"seeds": n, "quick": quick, "elapsed_s": elapsed, "files": files}
    atomic_write_text(out / "summary.json", json.dumps(json_clean(summary), indent=2) + "\n")
    return summary
