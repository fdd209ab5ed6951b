"""The seaway's measurements: wave filters, the online sea estimate, the course-keeping limit.

    python benchmarks/seaway.py [--seeds 5] [--out docs/data] [--img docs/img] [--only PART]

1. ``wave-filters.csv``: ten minutes of course keeping on the paper's hull in ss3 and ss5, each
   controller behind each filter (``none``, the honest ``notch`` and ``observer``, and the two
   clairvoyant ones), ``--seeds`` seeds: the median and worst heading RMS, the median rudder rate
   RMS and the count of limit-cycling runs.
2. ``wave-estimate.csv``: the encounter-frequency estimate the honest filters run on
   (:mod:`adpilot.control.wave_estimator`, the same function on the same compass samples), on the
   sea fleet in ss3–ss6 (the ship held on course by ``pid-tuned`` behind the clairvoyant observer):
   its final error against the sea's encounter frequency at the course, and the time after which it
   stays within 10 %.
3. ``keeping-limits.csv``: J* (λ = 0.1, marine instruments, sampled at the benchmark's step) on
   the sea fleet in ss3–ss6, its spectral check, and the ``lqg`` controller's own simulation
   (unlimited rudder, 20 seeds × 10 min, J after the first minute) against its prediction for such
   a run (the closed loop's mean and covariance propagated from the simulator's start).
4. ``frontier-*.csv`` and ``docs/img/frontier-*.png``: the optimum's heading RMS against its rudder
   RMS over λ, with each default controller's point (mean over ``--seeds`` seeds, behind the honest
   observer, marine instruments) and its J ÷ J*.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from adpilot.control.heading_filter import notch_frequency
from adpilot.control.wave_estimator import (
    EncounterFrequencyEstimator,
    estimator_decimation,
)
from adpilot.io import write_csv
from adpilot.metrics import leg_metrics
from adpilot.plant.sea import wave_filter_design
from adpilot.sim import RunSpec, run

FILTERS = ("none", "notch", "observer", "notch-clairvoyant", "observer-clairvoyant")
CONTROLLERS = ("pid-tuned", "pid-nomoto", "mpc-adaptive")
SEA_FLEET = ("paper", "kvlcc2-mmg", "mariner-nl", "kvlcc2", "ulcv-400")
SEAS = ("ss3", "ss4", "ss5", "ss6")


def _spec(controller: str, ship: str, sea: str, hf: str, seed: int) -> RunSpec:
    return RunSpec.create(
        controller,
        ship=ship,
        scenario="course-keeping",
        rudder="fast" if ship == "paper" else "solas",
        dt_s=0.05,
        disturbance=sea,
        heading_filter=hf,
        seed=seed,
        time_scale="as-given" if ship == "paper" else "ship",
    )


def filters_table(seeds: int) -> list[tuple]:
    rows = []
    for sea in ("ss3", "ss5"):
        for c in CONTROLLERS:
            for hf in FILTERS:
                rms, rate, cyc = [], [], 0
                for seed in range(seeds):
                    r = run(_spec(c, "paper", sea, hf, seed))
                    m = leg_metrics(r)[0]
                    rms.append(m["heading_rms_deg"])
                    rate.append(m["rudder_rate_rms_degps"])
                    cyc += any(e.startswith("limit-cycle") for e in r.events)
                row = (sea, c, hf, statistics.median(rms), max(rms), statistics.median(rate), cyc, seeds)
                rows.append(row)
                print(f"{sea} {c:13s} {hf:21s} heading RMS median {row[3]:.3f}° worst {row[4]:.3f}°, "
                      f"rate {row[5]:.2f} °/s, limit cycles {cyc}/{seeds}", flush=True)  # fmt: skip
    return rows


def estimate_table(seeds: int) -> list[tuple]:
    rows = []
    for ship in SEA_FLEET:
        for sea in SEAS:
            for seed in range(seeds):
                # the ship held on its course by pid-tuned behind the clairvoyant observer (a steady track:
                # behind the honest one it limit-cycles on some hulls, and its own slow swings then pull
                # the estimate down; the closed loop's numbers are the filters table's)
                spec = _spec("pid-tuned", ship, sea, "observer-clairvoyant", seed)
                r = run(spec)
                tc = spec.build_controller().context.control_period_s
                dec = estimator_decimation(tc)
                step = round(dec * tc / spec.dt_s)
                compass = (r.heading + r.diagnostics["wave_yaw"])[::step]
                est = EncounterFrequencyEstimator(dec * tc)
                out = np.array([est.update(float(x)) for x in compass])
                d = spec.disturbance
                ws, _ = wave_filter_design(d.hs_m, d.tp_s, d.gamma)
                u = spec.plant().particulars.speed_mps
                true = notch_frequency(ws, u, math.radians(d.wave_from_deg) + math.pi, float(np.mean(r.heading)))
                err = out / true - 1.0
                outside = np.nonzero(np.abs(err) > 0.1)[0]
                t_in = math.inf if outside.size and outside[-1] == err.size - 1 else (
                    0.0 if not outside.size else (outside[-1] + 1) * dec * tc)  # fmt: skip
                rows.append((ship, sea, seed, true, float(out[-1]), float(err[-1]), t_in))
                print(f"{ship:11s} {sea} seed {seed}: ω_e {true:.3f}, estimate {out[-1]:.3f} ({100 * err[-1]:+.1f} %), "
                      f"within 10 % from {t_in:.0f} s", flush=True)  # fmt: skip
    return rows


LIMIT_FLEET = ("paper", "mariner", "kvlcc2", "ulcv-400", "kvlcc2-mmg", "mariner-nl")
# the default controllers but `pid-cell` (its gains are tuned per benchmark cell: its point is in the benchmark)
FRONTIER_CONTROLLERS = ("pid-tuned", "pid-nomoto", "mpc", "mpc-adaptive", "learned", "parallel", "adhdp", "lqg")


def _lqg_spec(ship: str, sea: str, seed: int) -> RunSpec:
    return RunSpec.create(
        "lqg",
        ship=ship,
        scenario="course-keeping",
        rudder="unlimited",
        dt_s=0.05,
        disturbance=sea,
        sensors="marine",
        seed=seed,
        time_scale="as-given" if ship in ("paper", "mariner") else "ship",
    )


def limits_table(sim_seeds: int) -> list[tuple]:
    from adpilot.experiments.keeping_limit import check_by_simulation, keeping_limit
    from adpilot.plant.sea import SEA_PRESETS

    rows = []
    for ship in LIMIT_FLEET:
        for sea in SEAS:
            spec = _lqg_spec(ship, sea, 0)
            k = keeping_limit(spec.plant(), SEA_PRESETS[sea], sensors="marine", period_s=spec.dt_s, check=True)
            c = check_by_simulation(lambda s, ship=ship, sea=sea: _lqg_spec(ship, sea, s), seeds=sim_seeds)
            deg2 = math.degrees(1.0) ** 2
            row = (ship, sea, k["linearised"], k["J"] * deg2, k["J_spectral"] * deg2, c["stationary"] * deg2,
                   c["predicted"] * deg2, c["ratio"], c["ratio_standard_error"], c["min_ratio"], c["max_ratio"],
                   sim_seeds)  # fmt: skip
            rows.append(row)
            print(f"{ship:11s} {sea}: J* {row[3]:.4g} deg² (spectral {row[4]:.4g}), lqg stationary {row[5]:.4g}, "
                  f"its 10-minute runs' prediction {row[6]:.4g}, simulated ÷ predicted {row[7]:.3f} ± {row[8]:.3f} "
                  f"({row[9]:.2f}–{row[10]:.2f})" + (" [linearisation]" if row[2] else ""), flush=True)  # fmt: skip
    return rows


def frontier_figure(ship: str, sea: str, seeds: int, out: Path, img: Path) -> list[tuple]:
    import matplotlib

    matplotlib.use("Agg")
    from dataclasses import replace

    from adpilot.experiments.cells import BENCH_DT_S, bench_ship, bench_spec
    from adpilot.experiments.keeping_limit import frontier, keeping_limit
    from adpilot.plant.sea import SEA_PRESETS

    hull = bench_ship(ship)
    base = bench_spec("pid-tuned", _lqg_spec(ship, sea, 0).scenario, hull)
    plant = base.plant()
    k = keeping_limit(plant, SEA_PRESETS[sea], sensors="marine", period_s=base.dt_s)
    fr = frontier(plant, SEA_PRESETS[sea], sensors="marine", period_s=base.dt_s)
    pts = []
    for c in FRONTIER_CONTROLLERS:
        hs, rs, js, cyc = [], [], [], 0
        for seed in range(seeds):
            if c == "lqg":  # the limit's own controller on the benchmark's rudder: the raw instruments
                spec = RunSpec.create("lqg", scenario=base.scenario, ship=hull.particulars, rudder=hull.rudder,
                                      disturbance=sea, dt_s=BENCH_DT_S, time_scale=hull.time_scale, seed=seed,
                                      sensors="marine")  # fmt: skip
            else:  # as the benchmark's sea cells run it: the honest observer, the marine instruments
                spec = bench_spec(c, base.scenario, replace(hull, disturbance=sea), seed)
            r = run(spec)
            m = leg_metrics(r)[0]
            lf = r.heading - r.reference
            hs.append(float(np.sqrt(np.mean(lf**2))))
            rs.append(float(np.sqrt(np.mean(r.rudder**2))))
            js.append(m["steering_cost"])
            cyc += any(e.startswith("limit-cycle") for e in r.events)
        jr = np.array(js) / k["J"]
        pts.append((c, math.degrees(float(np.mean(hs))), math.degrees(float(np.mean(rs))),
                    float(np.mean(jr)), float(np.median(jr)), float(np.percentile(jr, 90)), float(np.max(jr)),
                    cyc, seeds))  # fmt: skip
        print(f"{ship} {sea} {c:13s} J ÷ J*: mean {pts[-1][3]:.3g}, median {pts[-1][4]:.3g}, p90 {pts[-1][5]:.3g}, "
              f"worst {pts[-1][6]:.3g}; limit cycles {cyc}/{seeds}", flush=True)  # fmt: skip
    stem = f"frontier-{ship}-{sea}"
    write_csv(out / f"{stem}.csv", list(fr[0]), ([r[c] for c in fr[0]] for r in fr))
    write_csv(out / f"{stem}-controllers.csv",
              ("controller", "heading_rms_lf_deg", "rudder_rms_deg", "J_ratio_mean", "J_ratio_median",
               "J_ratio_p90", "J_ratio_worst", "runs_limit_cycle", "runs"), pts)  # fmt: skip
    plot_frontier(stem, seeds, out, img)
    return pts


def plot_frontier(stem: str, seeds: int, out: Path, img: Path) -> None:
    """The frontier figure from its two CSVs (``--only plot`` redraws it without simulating)."""
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FormatStrFormatter, NullFormatter

    fr = list(csv.DictReader((out / f"{stem}.csv").open()))
    pts = list(csv.DictReader((out / f"{stem}-controllers.csv").open()))
    _, ship, sea = (
        stem.split("-", 2) if stem.count("-") == 2 else (None, *stem.removeprefix("frontier-").rsplit("-", 1))
    )
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    lin = fr[0]["linearised"] == "True"
    ax.plot([float(r["rudder_rms_deg"]) for r in fr], [float(r["heading_rms_deg"]) for r in fr], "k-", lw=1.5,
            label="LQG optimum, λ 0.01–1" + (" (linearisation)" if lin else ""))  # fmt: skip
    for r in pts:
        x, y = float(r["rudder_rms_deg"]), float(r["heading_rms_lf_deg"])
        ax.plot(x, y, "o")
        ax.annotate(f"{r['controller']} ({float(r['J_ratio_mean']):.3g}×)", (x, y), fontsize=7, xytext=(3, 3),
                    textcoords="offset points")  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(FormatStrFormatter("%g"))
        axis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("rudder RMS [°]")
    ax.set_ylabel("low-frequency heading error RMS [°]")
    ax.set_title(f"course keeping, {ship} in {sea}: mean J ÷ J* in brackets ({seeds} seeds)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    img.mkdir(parents=True, exist_ok=True)
    fig.savefig(img / f"{stem}.png", dpi=150)
    fig.savefig(img / f"{stem}.svg")
    plt.close(fig)


def markdown_tables(out: Path) -> str:
    """The docs' tables from the CSVs in ``out`` (those that exist)."""
    import csv

    md = []
    f = out / "keeping-limits.csv"
    if f.is_file():
        rows = list(csv.DictReader(f.open()))
        md += ["| hull | sea | J* [deg²] | spectral check | lqg's runs: simulated ÷ predicted (± s.e.), seeds' range |",
               "|---|---|---|---|---|"]  # fmt: skip
        for r in rows:
            lin = " (linearisation)" if r["linearised"] == "True" else ""
            lo, hi = float(r["seed_min"]), float(r["seed_max"])
            md.append(f"| `{r['ship']}`{lin} | {r['sea']} | {float(r['J_star_deg2']):.4g} | "
                      f"{float(r['J_star_spectral_deg2']):.4g} | {float(r['lqg_simulated_over_predicted']):.3f} ± "
                      f"{float(r['standard_error']):.3f} ({lo:.2f}–{hi:.2f}) |")  # fmt: skip
        md.append("")
    f = out / "wave-filters.csv"
    if f.is_file():
        rows = list(csv.DictReader(f.open()))
        md += ["| sea | controller | filter | heading RMS median / worst [°] | rudder rate RMS [°/s] | limit cycles |",
               "|---|---|---|---|---|---|"]  # fmt: skip
        for r in rows:
            med, worst = float(r["heading_rms_median_deg"]), float(r["heading_rms_worst_deg"])
            md.append(f"| {r['sea']} | `{r['controller']}` | `{r['filter']}` | {med:.3f} / {worst:.3f} | "
                      f"{float(r['rudder_rate_rms_median_degps']):.2f} | "
                      f"{r['runs_limit_cycle']} of {r['runs']} |")  # fmt: skip
        md.append("")
    for f in sorted(out.glob("frontier-*-controllers.csv")):
        rows = list(csv.DictReader(f.open()))
        md += [f"{f.stem.removesuffix('-controllers')}:", "",
               "| controller | J ÷ J* mean / median / p90 / worst | limit cycles |", "|---|---|---|"]  # fmt: skip
        for r in rows:
            md.append(f"| `{r['controller']}` | {float(r['J_ratio_mean']):.3g} / {float(r['J_ratio_median']):.3g} / "
                      f"{float(r['J_ratio_p90']):.3g} / {float(r['J_ratio_worst']):.3g} | "
                      f"{r['runs_limit_cycle']} of {r['runs']} |")  # fmt: skip
        md.append("")
    return "\n".join(md)


def csv_rows(path: Path) -> list[dict]:
    import csv

    return list(csv.DictReader(path.open()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--out", type=Path, default=Path("docs/data"))
    ap.add_argument("--img", type=Path, default=Path("docs/img"))
    ap.add_argument("--sim-seeds", type=int, default=40, help="seeds of the lqg's own check (default 40)")
    ap.add_argument("--only", choices=("filters", "estimate", "limits", "frontier", "tables", "plot"))
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    if a.only == "tables":
        print(markdown_tables(a.out))
        return
    if a.only == "plot":
        for f in sorted(a.out.glob("frontier-*-controllers.csv")):
            n = int(csv_rows(f)[0]["runs"])
            plot_frontier(f.stem.removesuffix("-controllers"), n, a.out, a.img)
        return
    if a.only in (None, "filters"):
        cols = ("sea", "controller", "filter", "heading_rms_median_deg", "heading_rms_worst_deg",
                "rudder_rate_rms_median_degps", "runs_limit_cycle", "runs")  # fmt: skip
        write_csv(a.out / "wave-filters.csv", cols, filters_table(a.seeds))
    if a.only in (None, "estimate"):
        cols = ("ship", "sea", "seed", "omega_e_radps", "estimate_radps", "error", "within_10pct_from_s")
        rows = estimate_table(min(a.seeds, 3))
        write_csv(a.out / "wave-estimate.csv", cols, rows)
        fin = [abs(r[5]) for r in rows]
        print(f"final error: median {100 * statistics.median(fin):.1f} %, worst {100 * max(fin):.1f} %, "
              f"{sum(x <= 0.1 for x in fin)}/{len(fin)} within 10 %")  # fmt: skip
    if a.only in (None, "limits"):
        cols = ("ship", "sea", "linearised", "J_star_deg2", "J_star_spectral_deg2", "lqg_stationary_deg2",
                "lqg_run_predicted_deg2", "lqg_simulated_over_predicted", "standard_error", "seed_min", "seed_max",
                "seeds")  # fmt: skip
        write_csv(a.out / "keeping-limits.csv", cols, limits_table(a.sim_seeds))
    if a.only in (None, "frontier"):
        for ship, sea in (("paper", "ss5"), ("kvlcc2", "ss5")):
            frontier_figure(ship, sea, a.seeds, a.out, a.img)


if __name__ == "__main__":
    main()
