"""A results store in SQLite: one row per run, one row per leg, written transactionally.

``runs.sqlite`` (format :data:`STORE_FORMAT_VERSION`, in WAL mode) holds

``runs``
    ``run_key`` (unique: the hash of the run's full specification), ``point`` (grid point index),
    ``params_json`` (the swept values of that point), ``seed``, ``status`` (ok | failed | diverged),
    ``reason``, ``wall_s``, ``engine``, ``version``, ``spec_json`` (the full RunSpec mapping: any run
    can be rebuilt), ``events_json``;
``legs``
    ``run_key``, ``leg``, ``t_start_s``, ``t_end_s``, ``setpoint_deg`` and one column per leg metric
    of :data:`adpilot.metrics.LEG_METRIC_NAMES` (NULL where a metric has no value);
``traces``
    optionally, ``run_key`` and the run's trace as NPZ bytes (t, heading, reference, rudder, rudder_cmd;
    no pickle), for figures;
``meta``
    key/value: the store's format version and what it was made for.

A run and its legs (and trace) are inserted in one transaction, so a process killed at any moment
leaves every run either complete or absent; :meth:`RunStore.done_keys` is what a resumed sweep skips.
Only one process writes (the sweep's parent); readers may read while it writes (WAL).
"""

from __future__ import annotations

import io
import json
import math
import sqlite3
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..metrics import COURSE_KEEPING_NAMES, LEG_METRIC_NAMES

__all__ = ["LEG_COLUMNS", "STATUSES", "STORE_FORMAT_VERSION", "RunStore", "trace_from_bytes", "trace_to_bytes"]

STORE_FORMAT_VERSION = 1
STATUSES = ("ok", "failed", "diverged")
#: (the steering criterion is stored too, though the reproduction's table leaves it out)
LEG_COLUMNS = (
    "t_start_s",
    "t_end_s",
    "setpoint_deg",
    *LEG_METRIC_NAMES,
    *(k for k in COURSE_KEEPING_NAMES if k not in LEG_METRIC_NAMES),
)
TRACE_ARRAYS = ("t", "heading", "reference", "rudder", "rudder_cmd")

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    run_key TEXT PRIMARY KEY,
    point INTEGER NOT NULL,
    params_json TEXT NOT NULL,
    seed INTEGER NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('ok', 'failed', 'diverged')),
    reason TEXT NOT NULL,
    wall_s REAL NOT NULL,
    engine TEXT NOT NULL,
    version TEXT NOT NULL,
    spec_json TEXT NOT NULL,
    events_json TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS legs (
    run_key TEXT NOT NULL REFERENCES runs(run_key),
    leg INTEGER NOT NULL,
    {", ".join(f"{c} REAL" for c in LEG_COLUMNS)},
    PRIMARY KEY (run_key, leg)
);
CREATE TABLE IF NOT EXISTS traces (run_key TEXT PRIMARY KEY REFERENCES runs(run_key), npz BLOB NOT NULL);
CREATE INDEX IF NOT EXISTS runs_point ON runs(point);
"""


def trace_to_bytes(result: Any, stride: int = 1) -> bytes:
    """A run's trace (every ``stride``-th sample) as NPZ bytes (float64 arrays only)."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: np.asarray(getattr(result, k), dtype=float)[::stride] for k in TRACE_ARRAYS})
    return buf.getvalue()


def trace_from_bytes(data: bytes) -> dict[str, np.ndarray]:
    """The arrays of :func:`trace_to_bytes` (``ValueError`` if damaged)."""
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            out = {k: np.array(z[k], dtype=float) for k in TRACE_ARRAYS}
    except Exception as exc:
        raise ValueError(f"damaged trace ({type(exc).__name__})") from None
    n = out["t"].shape[0]
    if any(v.shape != (n,) for v in out.values()):
        raise ValueError("damaged trace (arrays of different lengths)")
    return out


def _num(v: Any) -> float | None:
    if v is None or isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None
    return float(v)


class RunStore:
    """``runs.sqlite`` (see module docstring). Use as a context manager, or call :meth:`close`."""

    def __init__(self, path: str | Path, *, create: bool = True) -> None:
        self.path = Path(path)
        if not create and not self.path.is_file():
            raise ConfigError("store", str(self.path), "no such results store (run the sweep first)")
        try:
            self.db = sqlite3.connect(self.path, timeout=60.0, isolation_level=None)
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=NORMAL")
            self.db.executescript(_SCHEMA)
            # a store written before a metric was added gets its column (NULL for the old runs)
            have = {d[1] for d in self.db.execute("PRAGMA table_info(legs)")}
            for c in LEG_COLUMNS:
                if c not in have:
                    self.db.execute(f"ALTER TABLE legs ADD COLUMN {c} REAL")
            row = self.db.execute("SELECT value FROM meta WHERE key = 'format_version'").fetchone()
            if row is None:
                self.db.execute("INSERT INTO meta VALUES ('format_version', ?)", (str(STORE_FORMAT_VERSION),))
            elif row[0] != str(STORE_FORMAT_VERSION):
                raise ConfigError(
                    "store", str(self.path), f"format {row[0]}, this version reads {STORE_FORMAT_VERSION}"
                )
        except sqlite3.DatabaseError as exc:
            raise ConfigError("store", str(self.path), f"is not a readable results store ({exc})") from None

    def __enter__(self) -> RunStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection."""
        self.db.close()

    # -- meta -------------------------------------------------------------------------------------
    def get_meta(self, key: str) -> str | None:
        """A meta value, or None."""
        row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return None if row is None else row[0]

    def set_meta(self, key: str, value: str) -> None:
        """Set a meta value."""
        self.db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, value))

    # -- writing ----------------------------------------------------------------------------------
    def add(self, row: dict[str, Any], legs: Sequence[dict[str, Any]], trace: bytes | None = None) -> bool:
        """Insert one run with its legs (and trace) in one transaction; False if it was already stored."""
        if row["status"] not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}")
        cur = self.db.cursor()
        cur.execute("BEGIN IMMEDIATE")
        try:
            if cur.execute("SELECT 1 FROM runs WHERE run_key = ?", (row["run_key"],)).fetchone():
                cur.execute("ROLLBACK")
                return False
            cur.execute(
                "INSERT INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    row["run_key"],
                    int(row["point"]),
                    row["params_json"],
                    int(row["seed"]),
                    row["status"],
                    row["reason"],
                    float(row["wall_s"]),
                    row["engine"],
                    row["version"],
                    row["spec_json"],
                    json.dumps(list(row.get("events", []))),
                ),
            )
            cols = ", ".join(("run_key", "leg", *LEG_COLUMNS))
            marks = ", ".join("?" * (2 + len(LEG_COLUMNS)))
            cur.executemany(
                f"INSERT INTO legs ({cols}) VALUES ({marks})",
                [(row["run_key"], int(leg["leg"]), *(_num(leg.get(c)) for c in LEG_COLUMNS)) for leg in legs],
            )
            if trace is not None:
                cur.execute("INSERT INTO traces VALUES (?, ?)", (row["run_key"], sqlite3.Binary(trace)))
            cur.execute("COMMIT")
        except BaseException:
            cur.execute("ROLLBACK")
            raise
        return True

    def delete(self, keys: Iterable[str]) -> int:
        """Remove runs (with their legs and traces) in one transaction, e.g. damaged ones to recompute."""
        keys = list(keys)
        cur = self.db.cursor()
        cur.execute("BEGIN IMMEDIATE")
        try:
            for table in ("traces", "legs", "runs"):
                cur.executemany(f"DELETE FROM {table} WHERE run_key = ?", [(k,) for k in keys])
            cur.execute("COMMIT")
        except BaseException:
            cur.execute("ROLLBACK")
            raise
        return len(keys)

    # -- reading ----------------------------------------------------------------------------------
    def done_keys(self) -> set[str]:
        """run_key of every stored run."""
        return {r[0] for r in self.db.execute("SELECT run_key FROM runs")}

    def count(self) -> int:
        """Number of stored runs."""
        return int(self.db.execute("SELECT COUNT(*) FROM runs").fetchone()[0])

    def runs(self, keys: Iterable[str] | None = None) -> list[dict[str, Any]]:
        """Stored runs (all, or those of ``keys``), each with its legs as dicts (None → NaN)."""
        cols = [d[1] for d in self.db.execute("PRAGMA table_info(runs)")]
        rows = [dict(zip(cols, r, strict=True)) for r in self.db.execute("SELECT * FROM runs ORDER BY point, seed")]
        if keys is not None:
            want = set(keys)
            rows = [r for r in rows if r["run_key"] in want]
        legs: dict[str, list[dict[str, Any]]] = {}
        lcols = [d[1] for d in self.db.execute("PRAGMA table_info(legs)")]
        for r in self.db.execute("SELECT * FROM legs ORDER BY run_key, leg"):
            d = dict(zip(lcols, r, strict=True))
            for c in LEG_COLUMNS:
                if d[c] is None:
                    d[c] = math.nan
            legs.setdefault(d["run_key"], []).append(d)
        for r in rows:
            r["legs"] = legs.get(r["run_key"], [])
            r["params"] = json.loads(r["params_json"])
            r["events"] = json.loads(r["events_json"])
        return rows

    def trace(self, run_key: str) -> dict[str, np.ndarray] | None:
        """The stored trace of a run, or None."""
        row = self.db.execute("SELECT npz FROM traces WHERE run_key = ?", (run_key,)).fetchone()
        return None if row is None else trace_from_bytes(bytes(row[0]))
