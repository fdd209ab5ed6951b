"""What every row family shares: the table of rows, the timer, a subprocess timer."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

ROWS: list[tuple[str, str, str, float, str, str]] = []


def row(name: str, ours_s: float, base_s: float, baseline: str, target: str = "", met: bool | None = None) -> None:
    ratio = base_s / ours_s
    ROWS.append(
        (name, _t(ours_s), f"{_t(base_s)} ({baseline})", ratio, target, "" if met is None else ("yes" if met else "NO"))
    )
    print(f"  {name}: {_t(ours_s)} vs {_t(base_s)} → {ratio:,.1f}×", file=sys.stderr, flush=True)


def _t(s: float) -> str:
    return f"{s * 1e3:.1f} ms" if s < 1 else f"{s:.2f} s"


def best_of(f, n: int = 3) -> float:
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def _py(code: str, env: dict | None = None) -> tuple[float, dict]:
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ, **(env or {})})
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(p.stderr)
    return dt, json.loads(p.stdout.strip().splitlines()[-1]) if p.stdout.strip() else {}
