"""``report.md``: each claim of the paper, the measured evidence, and a verdict, for both modes.

Verdict rules (stated in the report itself):

- *0 % overshoot*: holds if p90 ≤ 0.5 %, holds in part if the median ≤ 2 %, else does not hold;
- comparisons of medians (settling, delay, overshoot) hold when the inequality holds and at least
  90 % of seeds gave a value; "in part" when only some of the compared variants agree. A claim with
  two halves ("faster but overshoots more") holds for a variant only if both do; a claim whose
  comparison is false for every variant does not hold, whatever else is true of it;
- *learns from random weights, faster than pid-tuned*: holds if every run settles and the median is
  faster; in part if ≥ 90 % settle and it is faster; else does not hold;
- *online model-free learning*: holds if ADHDP from random weights (``adhdp-cold``) succeeds in
  ≥ 90 % of seeds; in part if the warm-started ADHDP succeeds and learning improves on its warm
  start (``adhdp-frozen``); else does not hold.

A run *succeeds* when every leg settles (finite settling time) within its window.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["claims_markdown"]

S1 = {"paper": "turn-90", "realistic": "turn-90-long"}
S2 = {"paper": "narrow-river", "realistic": "narrow-river-long"}
PID = {"paper": ("pid-paper",), "realistic": ("pid-fast", "pid-tuned")}
HOLDS, PART, NO, NA = "holds", "holds in part", "does not hold", "not measured"


def _f(x: float, nd: int = 2) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{nd}f}"


class _Table:
    def __init__(self, rows: list[dict[str, Any]], runs: dict[tuple, list[dict]], n: int) -> None:
        self.idx = {(r["mode"], r["scenario"], r["leg"], r["controller"], r["metric"]): r for r in rows}
        self.runs = runs
        self.n = n

    def get(self, mode: str, sc: str, leg: int, ctrl: str, metric: str) -> dict[str, Any] | None:
        return self.idx.get((mode, sc, leg, ctrl, metric))

    def med(self, mode: str, sc: str, leg: int, ctrl: str, metric: str) -> float:
        r = self.get(mode, sc, leg, ctrl, metric)
        return math.nan if r is None else r["median"]

    def valid(self, mode: str, sc: str, leg: int, ctrl: str, metric: str) -> bool:
        r = self.get(mode, sc, leg, ctrl, metric)
        return r is not None and r["n_valid"] >= 0.9 * r["n_seeds"]

    def cell(self, mode: str, sc: str, leg: int, ctrl: str, metric: str) -> str:
        r = self.get(mode, sc, leg, ctrl, metric)
        if r is None:
            return "n/a"
        s = f"{_f(r['median'])} [{_f(r['p10'])}, {_f(r['p90'])}]"
        if r["n_valid"] < r["n_seeds"]:
            s += f" ({r['n_valid']}/{r['n_seeds']} valid)"
        return s

    def legs(self, mode: str, sc: str, ctrl: str) -> int:
        lst = self.runs.get((mode, sc, ctrl))
        return len(lst[0]["legs"]) if lst else 0

    def success(self, mode: str, sc: str, ctrl: str) -> tuple[int, int]:
        lst = self.runs.get((mode, sc, ctrl), [])
        ok = sum(
            all(
                isinstance(leg["settling_time_s"], float) and math.isfinite(leg["settling_time_s"]) for leg in r["legs"]
            )
            for r in lst
        )
        return ok, len(lst)

    def diverged(self, mode: str, sc: str, ctrl: str) -> tuple[int, int]:
        lst = self.runs.get((mode, sc, ctrl), [])
        return sum(any("diverged" in e for e in r["events"]) for r in lst), len(lst)

    def mean_over_legs(self, mode: str, sc: str, ctrl: str, metric: str) -> float:
        vals = [self.med(mode, sc, k, ctrl, metric) for k in range(self.legs(mode, sc, ctrl))]
        vals = [v for v in vals if not math.isnan(v)]
        return sum(vals) / len(vals) if vals else math.nan


def _faster(T: _Table, mode: str, sc: str, c: str, pid: str) -> bool:
    """``c`` settles (≥ 90 % of seeds) and faster than ``pid`` in the median (or ``pid`` does not settle)."""
    return T.valid(mode, sc, 0, c, "settling_time_s") and (
        not T.valid(mode, sc, 0, pid, "settling_time_s")
        or T.med(mode, sc, 0, c, "settling_time_s") < T.med(mode, sc, 0, pid, "settling_time_s")
    )


def _combine(results: list[bool]) -> str:
    if not results:
        return NA
    if all(results):
        return HOLDS
    return PART if any(results) else NO


def claims_markdown(rows: list[dict[str, Any]], runs: dict[tuple, list[dict]], n_seeds: int) -> str:
    """The claims report (see module docstring)."""
    T = _Table(rows, runs, n_seeds)
    out = [
        "# The paper's claims, measured",
        "",
        f"Each number is a median [p10, p90] over {n_seeds} seeds. Paper mode: unlimited rudder, the paper's "
        "50 s windows. Realistic mode: the `fast` rudder (±35°, 7 °/s) with 300 s / 3 × 150 s windows. "
        "`parallel` and `adhdp` are the working variants, `parallel-paper` and `adhdp-paper` the literal "
        "reading of eqs (7)–(8), (14)–(15). The working ADHDP uses, beyond the paper: a TD critic with a "
        "bias, the actor minimising Q, inputs scaled to order one, a warm start of the actor onto a PD law, "
        "and learning every 0.5 s (all named options; no pre-training with `adpilot train` was used here). "
        "In realistic mode the PID comparisons are against both the hand-set `pid-fast` and the tuned "
        "`pid-tuned`; a claim holds only if it holds against both.",
        "",
        __doc__.split("Verdict rules (stated in the report itself):")[1].split("A run *succeeds*")[0].strip(),
        "",
    ]
    for mode in ("paper", "realistic"):
        s1, s2 = S1[mode], S2[mode]
        pids = [p for p in PID[mode] if T.runs.get((mode, s1, p))]
        if not pids:
            continue
        out += [f"## {mode.capitalize()} mode", "", "| claim | evidence | verdict |", "|---|---|---|"]

        # 1. zero overshoot
        res = []
        ev = []
        for c in ("parallel", "parallel-paper"):
            r = T.get(mode, s1, 0, c, "overshoot_pct")
            if r is None:
                continue
            good, total = T.success(mode, s1, c)
            if good < 0.9 * total:
                res.append(NO)
                ev.append(
                    f"{c}: overshoot {T.cell(mode, s1, 0, c, 'overshoot_pct')} %, but only {good}/{total} "
                    "runs reach and settle at the set-point (no overshoot because no turn)"
                )
                continue
            v = HOLDS if r["p90"] <= 0.5 else (PART if r["median"] <= 2.0 else NO)
            res.append(v)
            ev.append(f"{c}: overshoot {T.cell(mode, s1, 0, c, 'overshoot_pct')} %")
        verdict = res[0] if res and all(x == res[0] for x in res) else (PART if any(x != NO for x in res) else NO)
        out.append(
            f"| The parallel method eliminates overshoot (0 %, S1) | {'; '.join(ev)} | {verdict if res else NA} |"
        )

        # 2. settles faster than PID
        ok = []
        ev = [f"{pid}: {T.cell(mode, s1, 0, pid, 'settling_time_s')} s" for pid in pids]
        for c in ("parallel", "parallel-paper"):
            if T.get(mode, s1, 0, c, "settling_time_s") is None:
                continue
            ok += [_faster(T, mode, s1, c, pid) for pid in pids]
            ev.append(f"{c}: {T.cell(mode, s1, 0, c, 'settling_time_s')} s")
        out.append(f"| Shorter adjustment (settling, ±2 %) time than PID (S1) | {'; '.join(ev)} | {_combine(ok)} |")

        # 3. longer delay than PID; the paper's 7.55 s
        ok = []
        ev = [f"{pid}: {T.cell(mode, s1, 0, pid, 'delay_time_s')} s" for pid in pids]
        for c in ("parallel", "parallel-paper"):
            if T.get(mode, s1, 0, c, "delay_time_s") is None:
                continue
            d = T.med(mode, s1, 0, c, "delay_time_s")
            ok += [
                T.valid(mode, s1, 0, c, "delay_time_s") and d > T.med(mode, s1, 0, pid, "delay_time_s") for pid in pids
            ]
            within = (
                ""
                if math.isnan(d) or mode != "paper"
                else f" ({100 * (d / 7.5535 - 1):+.1f} % vs the paper's 7.5535 s)"
            )
            ev.append(f"{c}: {T.cell(mode, s1, 0, c, 'delay_time_s')} s{within}")
        out.append(f"| Longer delay time than PID (S1; paper 7.55 s vs 2.14 s) | {'; '.join(ev)} | {_combine(ok)} |")

        # 4. ADHDP alone overshoots more than the parallel method in S2
        ok = []
        ev = []
        for a, p in (("adhdp", "parallel"), ("adhdp-paper", "parallel-paper")):
            oa, op = T.mean_over_legs(mode, s2, a, "overshoot_pct"), T.mean_over_legs(mode, s2, p, "overshoot_pct")
            if math.isnan(oa) or math.isnan(op):
                continue
            ok.append(oa > op)
            sa, na = T.success(mode, s2, a)
            sp, n_p = T.success(mode, s2, p)
            ev.append(
                f"{a} {_f(oa)} % ({sa}/{na} settle) vs {p} {_f(op)} % ({sp}/{n_p} settle) "
                "(mean over legs of the median overshoot)"
            )
        out.append(f"| ADHDP alone overshoots more than the parallel method (S2) | {'; '.join(ev)} | {_combine(ok)} |")

        # 5. ADHDP settles faster than PID but overshoots more
        ok = []
        ev = [
            f"{pid}: settling {T.cell(mode, s1, 0, pid, 'settling_time_s')} s, overshoot "
            f"{T.cell(mode, s1, 0, pid, 'overshoot_pct')} %"
            for pid in pids
        ]
        for c in ("adhdp", "adhdp-paper"):
            if T.get(mode, s1, 0, c, "settling_time_s") is None:
                continue
            for pid in pids:
                more = T.med(mode, s1, 0, c, "overshoot_pct") > T.med(mode, s1, 0, pid, "overshoot_pct")
                ok.append(_faster(T, mode, s1, c, pid) and more)  # both halves of the claim, per variant
            ev.append(
                f"{c}: settling {T.cell(mode, s1, 0, c, 'settling_time_s')} s, overshoot "
                f"{T.cell(mode, s1, 0, c, 'overshoot_pct')} %"
            )
        out.append(f"| ADHDP settles faster than PID but overshoots more (S1) | {'; '.join(ev)} | {_combine(ok)} |")

        # 6. online model-free learning
        dv, dn = T.diverged(mode, s1, "adhdp-paper")
        cold, cn = T.success(mode, s1, "adhdp-cold")
        warm, wn = T.success(mode, s1, "adhdp")
        iae_l, iae_f = T.med(mode, s1, 0, "adhdp", "iae_rad_s"), T.med(mode, s1, 0, "adhdp-frozen", "iae_rad_s")
        if cn and cold >= 0.9 * cn and dv == 0:
            verdict = HOLDS
        elif wn and warm >= 0.9 * wn and iae_l < iae_f:
            verdict = PART
        else:
            verdict = NO
        ev = (
            f"literal ADHDP diverged in {dv}/{dn} seeds; from random weights (adhdp-cold) {cold}/{cn} runs "
            f"settle; warm-started (adhdp) {warm}/{wn} settle; IAE with learning {_f(iae_l, 3)} vs its warm start "
            f"frozen {_f(iae_f, 3)} rad·s"
        )
        out.append(f"| Online, model-free learning makes ADHDP work (S1) | {ev} | {verdict} |")
        if mode == "realistic" and T.get(mode, s1, 0, "adhdp-trained", "settling_time_s") is not None:
            # 7. trained from random weights over random episodes of the fleet, then deployed
            ok_t, n_t = T.success(mode, s1, "adhdp-trained")
            st = {
                c: T.med(mode, s1, 0, c, "settling_time_s")
                for c in ("adhdp-trained", "adhdp-trained-frozen", "pid-tuned", "adhdp")
            }
            faster = _faster(T, mode, s1, "adhdp-trained", "pid-tuned")
            # a comparison: if it is not faster than pid-tuned it does not hold, however often it settles
            settles = ok_t == n_t if n_t else False
            verdict_t = HOLDS if settles and faster else (PART if n_t and ok_t >= 0.9 * n_t and faster else NO)
            ev_t = (
                "trained from random weights on random fleet episodes (adhdp-trained, docs/learning.md): "
                f"{ok_t}/{n_t} runs settle, settling {_f(st['adhdp-trained'])} s "
                f"(frozen copy {_f(st['adhdp-trained-frozen'])} s) vs pid-tuned {_f(st['pid-tuned'])} s "
                f"and the warm-started adhdp {_f(st['adhdp'])} s"
            )
            out.append(
                f"| ADHDP learns the turn from random weights, faster than pid-tuned (S1) | {ev_t} | {verdict_t} |"
            )
        out.append("")
        if mode == "realistic":
            ratios = [(c, T.get(mode, s1, 0, c, "settling_ratio_to_bound")) for c in sorted({k[2] for k in T.runs})]
            ratios = [(c, r) for c, r in ratios if r is not None and r["n_valid"] > 0]
            if ratios:
                out += [
                    "Settling time in S1 as a multiple of the time-optimal bound (1 = the physical limit, "
                    "`adpilot bound`):",
                    "",
                    "| controller | settling / bound |",
                    "|---|---|",
                ]
                out += [
                    f"| {c} | {_f(r['median'])} [{_f(r['p10'])}, {_f(r['p90'])}]"
                    + (f" ({r['n_valid']}/{r['n_seeds']})" if r["n_valid"] < r["n_seeds"] else "")
                    + " |"
                    for c, r in ratios
                ]
                out.append("")
        # success table
        out += ["Runs in which every leg settles within its window:", "", "| controller | S1 | S2 |", "|---|---|---|"]
        labels = sorted({k[2] for k in T.runs if k[0] == mode})
        for c in labels:
            a, an = T.success(mode, s1, c)
            b, bn = T.success(mode, s2, c)
            out.append(f"| {c} | {a}/{an} | {b}/{bn} |")
        out.append("")
    return "\n".join(out) + "\n"
