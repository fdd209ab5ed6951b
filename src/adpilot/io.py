"""Files: atomic writes, a small TOML writer, JSON with NaN as null, CSV.

Nothing already computed is lost: every file is written to a temporary sibling and renamed into
place (``os.replace``), so a crash leaves either the old file or the new one, never half of one.
"""

from __future__ import annotations

import csv
import glob
import io
import json
import math
import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "MAX_INPUT_BYTES",
    "atomic_write_bytes",
    "atomic_write_text",
    "clean_stale_tmp",
    "dumps_toml",
    "json_clean",
    "load_toml",
    "read_limited",
    "write_csv",
    "write_json",
]


#: Largest input file (TOML) adpilot reads [bytes]; anything larger is refused, not read.
MAX_INPUT_BYTES = 1 << 20


def read_limited(path: str | Path, what: str, limit: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes; every failure a one-line ConfigError.

    An empty path, a folder, a device (``/dev/zero``) or a file larger than ``limit`` is refused
    without reading it whole.
    """
    from .errors import ConfigError

    if str(path) == "":
        raise ConfigError(what, "", "must be a file path (an empty one was given)")
    path = Path(path)
    try:
        if not path.exists():
            raise ConfigError(what, str(path), "file not found")
        if path.is_dir():
            raise ConfigError(what, str(path), "is a folder; a file is needed")
        if not path.is_file():
            raise ConfigError(what, str(path), "is not a regular file")
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except ConfigError:
        raise
    except OSError as exc:
        raise ConfigError(what, str(path), f"cannot be read ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise ConfigError(what, str(path), f"is larger than the {limit // 1024} KiB an adpilot input file may have")
    return data


def load_toml(path: str | Path, what: str, tables: tuple[str, ...] | None = None) -> dict[str, Any]:
    """Read a TOML file; every failure is a one-line :class:`~adpilot.errors.ConfigError`.

    Parameters
    ----------
    path : str or Path
        The file (a regular file of at most :data:`MAX_INPUT_BYTES`).
    what : str
        What the file is, for messages (e.g. ``"particulars"``).
    tables : tuple of str, optional
        The only top-level tables allowed, all required (e.g. ``("ship",)``).
    """
    import tomllib

    from .errors import ConfigError

    raw = read_limited(path, what)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(what, str(path), "is not UTF-8 text") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(what, str(path), f"is not valid TOML ({exc})") from None
    except RecursionError:
        raise ConfigError(what, str(path), "is nested too deeply to be a valid input file") from None
    if tables is not None:
        extra = sorted(set(data) - set(tables))
        if extra:
            raise ConfigError(
                extra[0],
                data[extra[0]],
                f"unknown table; a {what} file holds only " + ", ".join(f"[{t}]" for t in tables),
            )
        for t in tables:
            if t not in data:
                raise ConfigError(t, None, f"missing [{t}] table")
    return data


_TMP_SUFFIX = ".tmp"


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def clean_stale_tmp(folder: str | Path, name: str | None = None) -> list[Path]:
    """Remove temporary files left in ``folder`` by writers that were killed; return them.

    A temporary file is named ``.{target}.{pid}.{random}.tmp``; it is stale when its writer
    process no longer exists. With ``name`` only the temporaries of that target are looked at.
    """
    folder = Path(folder)
    removed = []
    pattern = f".{glob.escape(name)}.*{_TMP_SUFFIX}" if name else f".*{_TMP_SUFFIX}"
    try:
        candidates = list(folder.glob(pattern))
    except OSError:
        return removed
    for p in candidates:
        parts = p.name.rsplit(".", 3)
        # parts: [".target", pid, random, "tmp"]
        try:
            pid = int(parts[-3])
        except (ValueError, IndexError):
            continue
        if pid == os.getpid() or _pid_alive(pid):
            continue
        try:
            p.unlink()
            removed.append(p)
        except OSError:
            pass
    return removed


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file + rename).

    The file gets the usual permissions (0666 less the umask, as ``open`` would give), not the
    private mode of the temporary file. Temporaries that killed writers left for the same target
    are removed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    clean_stale_tmp(path.parent, path.name)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=_TMP_SUFFIX, dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write UTF-8 text atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def json_clean(obj: Any, keep_nonfinite: bool = False) -> Any:
    """Make ``obj`` JSON-ready: NumPy → Python, tuples → lists, NaN/inf → None.

    With ``keep_nonfinite`` NaN/inf stay floats (Python's ``json`` writes them as ``NaN`` and
    ``Infinity``; used inside adpilot's own files, where configs may hold ``inf``).
    """
    if isinstance(obj, Mapping):
        return {str(k): json_clean(v, keep_nonfinite) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_clean(v, keep_nonfinite) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_clean(obj.tolist(), keep_nonfinite)
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if (keep_nonfinite or math.isfinite(x)) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def write_json(path: str | Path, obj: Any) -> None:
    """Write strict JSON (NaN/inf as null) atomically."""
    atomic_write_text(path, json.dumps(json_clean(obj), indent=2, allow_nan=False) + "\n")


def write_csv(path: str | Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
    """Write a CSV file atomically; floats with repr precision, NaN as empty."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow(["" if isinstance(v, float) and not math.isfinite(v) else v for v in row])
    atomic_write_text(path, buf.getvalue())


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, (list, tuple)) and len(v) > 0 and all(isinstance(x, Mapping) for x in v)


def dumps_toml(data: Mapping[str, Any], _prefix: str = "") -> str:
    """Serialise nested mappings of scalars, arrays and arrays of tables to TOML.

    ``None`` values are omitted (TOML has no null).
    """
    lines: list[str] = []
    scalars = [
        (k, v) for k, v in data.items() if v is not None and not isinstance(v, Mapping) and not _is_table_array(v)
    ]
    for k, v in scalars:
        lines.append(f"{_key(k)} = {_toml_value(v)}")
    for k, v in data.items():
        name = f"{_prefix}{_key(k)}"
        if isinstance(v, Mapping):
            lines.append("")
            lines.append(f"[{name}]")
            body = dumps_toml(v, name + ".")
            if body:
                lines.append(body)
        elif _is_table_array(v):
            for item in v:
                lines.append("")
                lines.append(f"[[{name}]]")
                body = dumps_toml(item, name + ".")
                if body:
                    lines.append(body)
    return "\n".join(lines).strip("\n") + ("\n" if not _prefix else "")


def _key(k: str) -> str:
    if k and all(c.isalnum() or c in "-_" for c in k):
        return k
    return json.dumps(k)
