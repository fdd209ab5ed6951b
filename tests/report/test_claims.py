"""The claims' verdict rules: a claim whose comparison is false does not hold (issue 16)."""

from adpilot.report.claims import claims_markdown


def _row(ctrl, metric, median, sc="turn-90-long", mode="realistic", n=20):
    return {
        "mode": mode,
        "scenario": sc,
        "leg": 0,
        "controller": ctrl,
        "metric": metric,
        "median": median,
        "p10": median,
        "p90": median,
        "n_valid": n,
        "n_seeds": n,
    }


def _runs(ctrl, settle, n=20, sc="turn-90-long", mode="realistic"):
    return {(mode, sc, ctrl): [{"legs": [{"settling_time_s": settle}], "events": []} for _ in range(n)]}


def _verdict(md: str, claim: str) -> str:
    line = next(x for x in md.splitlines() if x.startswith(f"| {claim}"))
    return line.rstrip(" |").rsplit("|", 1)[-1].strip()


def _report(trained_settling: float, n_ok: int = 20) -> str:
    rows = [
        _row("adhdp-trained", "settling_time_s", trained_settling),
        _row("adhdp-trained-frozen", "settling_time_s", trained_settling),
        _row("pid-tuned", "settling_time_s", 59.0),
        _row("adhdp", "settling_time_s", 90.0),
    ]
    runs = {**_runs("adhdp-trained", trained_settling), **_runs("pid-tuned", 59.0), **_runs("pid-fast", 125.0)}
    for r in runs[("realistic", "turn-90-long", "adhdp-trained")][n_ok:]:
        r["legs"][0]["settling_time_s"] = float("nan")
    return claims_markdown(rows, runs, 20)


CLAIM7 = "ADHDP learns the turn from random weights, faster than pid-tuned"


def test_learning_from_random_weights_but_slower_does_not_hold():
    # every run settles, but in 106 s against pid-tuned's 59 s: the comparison is false
    assert _verdict(_report(106.0), CLAIM7) == "does not hold"


def test_learning_from_random_weights_and_faster_holds():
    assert _verdict(_report(50.0), CLAIM7) == "holds"
    assert _verdict(_report(50.0, n_ok=19), CLAIM7) == "holds in part"  # 95 % settle
    assert _verdict(_report(50.0, n_ok=10), CLAIM7) == "does not hold"


CLAIM5 = "ADHDP settles faster than PID but overshoots more"
PID_RUNS = {**_runs("pid-tuned", 59.0), **_runs("pid-fast", 125.0), **_runs("adhdp", 90.0)}


def test_a_two_part_claim_holds_only_where_both_parts_do():
    rows = [
        _row(c, m, v)
        for c, st, os_ in (("pid-fast", 125.0, 4.0), ("pid-tuned", 59.0, 2.0), ("adhdp", 90.0, 0.0))
        for m, v in (("settling_time_s", st), ("overshoot_pct", os_))
    ]
    # adhdp is faster than pid-fast but not than pid-tuned, and overshoots less than both: no variant has both
    md = claims_markdown(rows, PID_RUNS, 20)
    assert _verdict(md, CLAIM5) == "does not hold"
    rows = [r for r in rows if not (r["controller"] == "adhdp" and r["metric"] == "overshoot_pct")]
    rows.append(_row("adhdp", "overshoot_pct", 3.0))  # more than pid-tuned, less than pid-fast
    md = claims_markdown(rows, PID_RUNS, 20)
    assert _verdict(md, CLAIM5) == "does not hold"  # faster than pid-fast (less overshoot), slower than pid-tuned
    rows = [r for r in rows if not (r["controller"] == "adhdp" and r["metric"] == "overshoot_pct")]
    rows.append(_row("adhdp", "overshoot_pct", 5.0))
    md = claims_markdown(rows, PID_RUNS, 20)
    assert _verdict(md, CLAIM5) == "holds in part"  # faster and more overshoot than pid-fast only
