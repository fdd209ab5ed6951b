"""Helpers of the tests that run real processes: children from /proc, liveness, a store's run count."""

import sqlite3
from pathlib import Path


def children(pid: int) -> list[int]:
    """PIDs whose parent is ``pid``."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(d.name))
    return out


def gone(pid: int) -> bool:
    """True once ``pid`` has exited (or is a zombie)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return True
    return state in ("Z", "X")


def stored(db: Path) -> int:
    """Runs in a runs.sqlite (0 if it cannot be read yet)."""
    try:
        con = sqlite3.connect(db, timeout=5)
        try:
            return con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        finally:
            con.close()
    except sqlite3.OperationalError:
        return 0


def kill_once_stored(cmd: list[str], db: Path, at_least: int, timeout: float = 300.0) -> int:
    """Start ``cmd``, SIGKILL it once ``db`` holds ``at_least`` runs; return how many it stored.

    Fails if the command finished before it could be killed.
    """
    import signal
    import subprocess
    import time

    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t0 = time.monotonic()
        while stored(db) < at_least and proc.poll() is None:
            if time.monotonic() - t0 > timeout:
                raise AssertionError("timed out")
            time.sleep(0.1)
        assert proc.poll() is None, "the command finished before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    return stored(db)
