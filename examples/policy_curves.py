"""Learning curves of ``adpilot train-policy`` runs: validation score against transitions, one line per seed.

Reads the search states (``POLICY.search.json``, written beside each policy file) and writes
``policy-curves.csv`` and ``policy-curves.png`` into ``--out``::

    for s in 0 1 2 3 4; do adpilot train-policy --out runs/s$s.json --seed $s; done
    python examples/policy_curves.py runs/s*.search.json --out docs
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("states", nargs="+")
    ap.add_argument("--out", default=".")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for path in a.states:
        st = json.loads(Path(path).read_text(encoding="utf-8"))
        seed = st["config"]["seed"]
        done = 0
        for h in st["history"]:
            done += h["transitions"]
            if "validation" in h:
                v = h["validation"]
                rows.append(
                    [seed, h["generation"] + 1, done, v["score"], v["geomean_settling"], v["settled"], v["good"]]
                )
    header = ["seed", "generation", "transitions", "validation_score", "geomean_settling_ship_times", "settled", "good"]
    with open(out / "policy-curves.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for seed in sorted({r[0] for r in rows}):
        mine = [r for r in rows if r[0] == seed]
        ax.plot([r[2] / 1e6 for r in mine], [r[4] for r in mine], marker="o", ms=3, label=f"seed {seed}")
    ax.set_xlabel("transitions (millions of control periods)")
    ax.set_ylabel("validation: geometric mean settling [L/U]")
    ax.set_title("adpilot train-policy: the learned policy's validation score")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "policy-curves.png", dpi=150)
    print(f"{len(rows)} points -> {out / 'policy-curves.csv'}, {out / 'policy-curves.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
