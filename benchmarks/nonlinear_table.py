"""The per-cell table of docs/nonlinear.md from a benchmark's leaderboard.csv (no simulation).

    python benchmarks/nonlinear_table.py OUT/leaderboard.csv [--csv docs/data/FILE.csv]

prints the markdown table (median settling ÷ the nonlinear bound per cell and controller, and the
geometric mean over the cells that settle, with the count of those that do not) and writes its
data as CSV.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

SHIPS = ("kvlcc2-mmg", "mariner-nl")
ORDER = ("mpc", "mpc-adaptive", "learned", "pid-cell", "pid-nomoto", "pid-tuned", "parallel", "adhdp")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("leaderboard", type=Path)
    ap.add_argument("--csv", type=Path)
    a = ap.parse_args()
    with a.leaderboard.open() as f:
        rows = [r for r in csv.DictReader(f) if r["ship"] in SHIPS and not r["sea"]]
    ctrls = [c for c in ORDER if any(r["controller"] == c for r in rows)]
    cells = list(dict.fromkeys(r["cell"] for r in rows))
    val = {(r["controller"], r["cell"]): float(r["settling_ratio_median"]) for r in rows}
    bound = {r["cell"]: float(r["bound_s"]) for r in rows}
    fmt = lambda x: "∞" if math.isinf(x) else f"{x:.2f}"  # noqa: E731
    print("| cell | bound [s] | " + " | ".join(f"`{c}`" for c in ctrls) + " |")
    print("|---|---|" + "---|" * len(ctrls))
    for cell in cells:
        print(f"| {cell} | {bound[cell]:.1f} | " + " | ".join(fmt(val[(c, cell)]) for c in ctrls) + " |")
    gm = []
    for c in ctrls:
        v = [val[(c, cell)] for cell in cells]
        fin = [x for x in v if math.isfinite(x)]
        g = math.exp(sum(math.log(x) for x in fin) / len(fin)) if fin else math.inf
        n_inf = len(v) - len(fin)
        gm.append(f"{g:.3f}" + (f" ({n_inf} ∞)" if n_inf else ""))
    print(f"| geometric mean ({len(cells)} cells; of those that settle) | | " + " | ".join(gm) + " |")
    if a.csv:
        a.csv.parent.mkdir(parents=True, exist_ok=True)
        with a.csv.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["cell", "bound_s", *ctrls])
            for cell in cells:
                w.writerow([cell, bound[cell], *(val[(c, cell)] for c in ctrls)])


if __name__ == "__main__":
    main()
