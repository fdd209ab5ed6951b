"""The course-keeping mode measured on the sea axis: J ÷ J*, limit cycles, the rudder's work, course changes.

    python benchmarks/keeping.py [--seeds 10] [--off-seeds 3] [--workers 2] [--out docs/data]

For every hull of the benchmark's sea fleet (``paper``, ``kvlcc2``, ``ulcv-400``, and the nonlinear
``kvlcc2-mmg`` and ``mariner-nl``) in ``ss3``–``ss6``, under the benchmark's conditions (its rudder,
the honest observer, the marine instruments): ten minutes of course keeping and the 90° course
change, each default controller with its course-keeping mode (``lq``, ``--seeds`` seeds) and
without it (``off``, ``--off-seeds`` seeds), and the ``lqg`` (which knows the hull and the sea,
the same rudder, no observer: the optimum's own 10-minute runs) on the keeping cells.

Writes ``keeping-mode.csv``: one row per cell × controller × mode, with the mean J over the seeds
÷ J* (the stationary optimum, :func:`adpilot.experiments.keeping_limit.keeping_limit`), the worst
seed's and the p90 ratio, the limit-cycling runs, the rudder-rate RMS and the reversals per minute
(means), and for the course change the runs that settle, the median and worst settling time and
overshoot. Prints the geometric means over the linear hulls' cells.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from adpilot.experiments.cells import SEA_FLEET, BenchCell, bench_ship
from adpilot.io import write_csv

CONTROLLERS = ("pid-nomoto", "mpc", "mpc-adaptive", "learned")
SEAS = ("ss3", "ss4", "ss5", "ss6")
MANOEUVRES = ("keep", "stbd-90")
LINEAR = ("paper", "kvlcc2", "ulcv-400")


def _cell(ship: str, sea: str, man: str) -> BenchCell:
    return BenchCell(ship, f"{man}@{sea}", replace(bench_ship(ship), disturbance=sea))


def _table(controller: str, mode: str):
    from adpilot.experiments.benchmark import ADAPTIVE_FROM_LINEARISATION
    from adpilot.sim import RunSpec

    return {**RunSpec.create(controller).to_dict()["controller"], "keeping": mode}, ADAPTIVE_FROM_LINEARISATION


def _one(job: tuple) -> dict:
    ship, sea, man, controller, mode, seed = job
    from adpilot.metrics import leg_metrics
    from adpilot.sim import RunSpec, run

    cell = _cell(ship, sea, man)
    if controller == "lqg":
        h = cell.hull
        spec = RunSpec.create({"type": "lqg", "name": "lqg", "control_period_s": 0.05}, scenario=cell.scenario,
                              ship=h.particulars, rudder=h.rudder, disturbance=h.disturbance, dt_s=0.05,
                              time_scale=h.time_scale, seed=seed, heading_filter="none", sensors="marine")  # fmt: skip
    else:
        table, adaptive_nl = _table(controller, mode)
        if controller == "mpc-adaptive" and cell.hull.nonlinear:  # as the benchmark runs it
            table = {**adaptive_nl, "keeping": mode}
        spec = cell.spec(table, seed)
    res = run(spec)
    m = leg_metrics(res)[0]
    return {
        "job": job,
        "J": m.get("steering_cost", math.nan),
        "cycle": any(e.startswith("limit-cycle") for e in res.events),
        "rate": m.get("rudder_rate_rms_degps", math.nan),
        "rev": m.get("rudder_reversals_per_min", math.nan),
        "settle": m.get("settling_time_s", math.nan),
        "overshoot": m.get("overshoot_pct", math.nan),
    }


def _limits() -> dict:
    from adpilot.experiments.keeping_limit import keeping_limit

    out = {}
    for ship in SEA_FLEET:
        for sea in SEAS:
            spec = _cell(ship, sea, "keep").spec("pid-tuned")
            k = keeping_limit(spec.plant(), spec.disturbance, sensors=spec.sensors, period_s=spec.dt_s)
            out[(ship, sea)] = (k["J"], bool(k["linearised"]))
    return out


def _geomean(xs) -> float:
    xs = [x for x in xs if math.isfinite(x) and x > 0]
    return math.exp(sum(math.log(x) for x in xs) / len(xs)) if xs else math.nan


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--off-seeds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("docs/data"))
    ap.add_argument("--ships", default=",".join(SEA_FLEET))
    a = ap.parse_args()
    ships = a.ships.split(",")
    jobs = []
    for ship in ships:
        for sea in SEAS:
            for man in MANOEUVRES:
                for c in CONTROLLERS:
                    jobs += [(ship, sea, man, c, "lq", s) for s in range(a.seeds)]
                    jobs += [(ship, sea, man, c, "off", s) for s in range(a.off_seeds)]
                if man == "keep":
                    jobs += [(ship, sea, man, "lqg", "-", s) for s in range(a.seeds)]
    t0 = time.monotonic()
    limits = _limits()
    results: dict[tuple, list[dict]] = {}
    with ProcessPoolExecutor(a.workers) as pool:
        for i, r in enumerate(pool.map(_one, jobs, chunksize=4)):
            results.setdefault(r["job"][:5], []).append(r)
            if (i + 1) % 100 == 0:
                print(f"{i + 1}/{len(jobs)} runs, {time.monotonic() - t0:.0f} s", file=sys.stderr, flush=True)
    rows = []
    for key, rs in results.items():
        ship, sea, man, c, mode = key
        js, lin = limits[(ship, sea)]
        ratios = [r["J"] / js for r in rs] if man == "keep" else []
        settles = [r["settle"] for r in rs if math.isfinite(r["settle"])]
        rows.append((
            ship, sea, man, c, mode, "linearised" if lin else "linear", len(rs), sum(r["cycle"] for r in rs),
            float(np.mean([r["J"] for r in rs])) / js if ratios else math.nan,
            float(np.percentile(ratios, 90)) if ratios else math.nan, max(ratios) if ratios else math.nan,
            float(np.mean([r["rate"] for r in rs])), float(np.mean([r["rev"] for r in rs])),
            len(settles) if man != "keep" else math.nan,
            statistics.median(settles) if settles and man != "keep" else math.nan,
            max(settles) if settles and man != "keep" else math.nan,
            statistics.median([r["overshoot"] for r in rs]) if man != "keep" else math.nan,
            max(r["overshoot"] for r in rs) if man != "keep" else math.nan,
        ))  # fmt: skip
    rows.sort()
    cols = ("ship", "sea", "manoeuvre", "controller", "keeping", "model", "runs", "runs_limit_cycle",
            "J_over_J_star", "J_over_J_star_p90", "J_over_J_star_worst", "rudder_rate_rms_degps",
            "reversals_per_min", "runs_settled", "settling_median_s", "settling_worst_s", "overshoot_median_pct",
            "overshoot_worst_pct")  # fmt: skip
    a.out.mkdir(parents=True, exist_ok=True)
    write_csv(a.out / "keeping-mode.csv", cols, rows)
    print(f"{len(jobs)} runs in {time.monotonic() - t0:.0f} s; wrote {a.out / 'keeping-mode.csv'}")
    for c in (*CONTROLLERS, "lqg"):
        for mode in ("lq", "off", "-"):
            mine = [r for r in rows if r[3] == c and r[4] == mode]
            if not mine:
                continue
            keep = [r for r in mine if r[2] == "keep" and r[0] in LINEAR]
            cyc = sum(r[7] for r in mine)
            runs = sum(r[6] for r in mine)
            g = _geomean([r[8] for r in keep])
            worst = max((r[8] for r in keep), default=math.nan)
            rate, rev = _geomean([r[11] for r in keep]), _geomean([r[12] for r in keep])
            print(f"{c:13s} {mode:3s}: J/J* geomean over the linear keeping cells {g:.3f} (worst cell {worst:.3f}), "
                  f"limit cycles {cyc}/{runs}, rate {rate:.3f} deg/s, reversals {rev:.2f}/min")  # fmt: skip


if __name__ == "__main__":
    main()
