"""The closed loop over loopback TCP, measured: ``adpilot autopilot`` ↔ ``adpilot sil``, a 30° course change
set by a chart plotter's APB, against the same controller's settling time in the simulator.

    python examples/wire_loopback.py [OUT_DIR] [--quick]

Writes OUT_DIR/wire-loopback.csv and prints a markdown table (docs/wire.md shows one). Each row runs the
two programs as separate processes; the real-time rows take their ship time divided by the speed.
"""

import csv
import sys
import tempfile
from pathlib import Path

from adpilot.wire.loopback import closed_loop

# (hull, speed, lockstep, APB at [s of ship time], run length [s])
CASES = [
    ("paper", "max", True, 10.0, 100.0),
    ("paper", "1", False, 10.0, 100.0),
    ("paper", "10", False, 10.0, 100.0),
    ("paper", "50", False, 10.0, 100.0),
    ("usv-6", "max", True, 5.0, 40.0),
    ("usv-6", "1", False, 5.0, 40.0),
    ("usv-6", "5", False, 5.0, 40.0),
    ("kvlcc2-mmg", "max", True, 60.0, 600.0),
    ("kvlcc2-mmg", "20", False, 60.0, 600.0),
]
QUICK = [("usv-6", "max", True, 5.0, 30.0)]


def main(argv: list[str]) -> list[dict]:
    quick = "--quick" in argv
    args = [a for a in argv if a != "--quick"]
    out = Path(args[0]) if args else Path(tempfile.mkdtemp())
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for ship, speed, lockstep, step, duration in QUICK if quick else CASES:
        name = f"{ship}-{speed}{'-lockstep' if lockstep else ''}"
        r = closed_loop(out / name, ship=ship, speed=speed, lockstep=lockstep, step_at_s=step, duration_s=duration)
        rows.append(r)
        print(
            f"| {ship} | {'lockstep' if lockstep else speed + '× real time'} | {r['simulator_settling_s']:.2f} | "
            f"{r['loop_settling_s']:.2f} | {r['ratio']:.4f} | {r['orders_received']} | {r['wall_s']:.1f} |",
            flush=True,
        )
    keys = ["ship", "speed", "lockstep", "step_s", "simulator_settling_s", "loop_settling_s", "ratio",
            "orders_logged", "orders_received", "late_orders", "wall_s"]  # fmt: skip
    with open(out / "wire-loopback.csv", "w", newline="") as f:
        w = csv.DictWriter(f, keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {out / 'wire-loopback.csv'}")
    return rows


if __name__ == "__main__":
    print("| hull | loop | simulator settling [s] | loop settling [s] | ratio | orders | wall [s] |")
    print("|---|---|---|---|---|---|---|")
    main(sys.argv[1:])
