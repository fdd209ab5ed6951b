"""Save and load trained controllers: one NPZ file, no pickle.

The file holds the controller's arrays (its ``state_dict``) and one JSON string ``__meta__`` with
``format`` = "adpilot-controller", ``format_version``, the family, the full configuration, the
ship and rudder it was built for, the array names and shapes, training history, and a SHA-256 of
the configuration and arrays. Loading checks all of it (``allow_pickle=False``), so a wrong shape,
a missing array or a tampered file is a clear one-line error, never a silently different
controller.
"""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..actuator import RudderLimits
from ..errors import ConfigError
from ..io import atomic_write_bytes, json_clean
from ..ship.model import ShipModel
from ..ship.particulars import particulars_from_mapping
from .base import Controller
from .registry import controller_from_mapping, register_spec_hook

__all__ = ["FORMAT", "FORMAT_VERSION", "load_controller", "save_controller"]

FORMAT = "adpilot-controller"
FORMAT_VERSION = 1


def _digest(config: Any, arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    h.update(json.dumps(json_clean(config, True), sort_keys=True).encode())
    for k in sorted(arrays):
        a = np.ascontiguousarray(np.asarray(arrays[k], dtype=float))
        h.update(k.encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save_controller(
    ctrl: Controller, path: str | Path, *, ship: ShipModel, rudder: RudderLimits, history: list | None = None
) -> None:
    """Write ``ctrl`` (configuration + learned arrays) to ``path`` (.npz), atomically."""
    arrays = {k: np.asarray(v, dtype=float) for k, v in ctrl.state_dict().items()}
    config = ctrl.config()
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "family": config.get("type"),
        "config": config,
        "ship": ship.particulars.to_dict(),
        "rudder": {
            "name": rudder.name,
            "max_angle_rad": rudder.max_angle_rad,
            "max_rate_radps": rudder.max_rate_radps,
            "servo_time_constant_s": rudder.servo_time_constant_s,
        },
        "arrays": {k: list(v.shape) for k, v in arrays.items()},
        "history": history or [],
        "sha256": _digest(config, arrays),
    }
    buf = io.BytesIO()
    np.savez(buf, __meta__=np.array(json.dumps(json_clean(meta, True))), **arrays)
    atomic_write_bytes(path, buf.getvalue())


def _rudder_from_meta(d: Any) -> RudderLimits:
    if not isinstance(d, dict):
        raise ConfigError("saved.rudder", d, "must be a table")
    return RudderLimits(
        max_angle_rad=d.get("max_angle_rad"),
        max_rate_radps=d.get("max_rate_radps"),
        servo_time_constant_s=d.get("servo_time_constant_s", 0.0),
        name=d.get("name", "custom"),
    )


def read_meta(path: str | Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read and check the file's metadata and arrays (not yet a controller)."""
    path = Path(path)
    where = f"controller file {path}"
    try:
        with np.load(path, allow_pickle=False) as z:
            if "__meta__" not in z.files:
                raise ConfigError(where, "no __meta__", "not an adpilot controller file")
            meta = json.loads(str(z["__meta__"]))
            arrays = {k: np.array(z[k]) for k in z.files if k != "__meta__"}
    except FileNotFoundError:
        raise ConfigError("controller", str(path), "file not found") from None
    except ConfigError:
        raise
    except (OSError, ValueError, json.JSONDecodeError) as exc:
        raise ConfigError(where, "unreadable", f"not a valid adpilot controller file ({type(exc).__name__})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ConfigError(where, meta.get("format") if isinstance(meta, dict) else meta, f"format must be {FORMAT!r}")
    if meta.get("format_version") != FORMAT_VERSION:
        raise ConfigError(f"{where}: format_version", meta.get("format_version"), f"must be {FORMAT_VERSION}")
    shapes = meta.get("arrays", {})
    if set(shapes) != set(arrays):
        raise ConfigError(f"{where}: arrays", sorted(arrays), f"must be exactly {sorted(shapes)}")
    for k, shp in shapes.items():
        if list(arrays[k].shape) != list(shp):
            raise ConfigError(f"{where}: {k}", list(arrays[k].shape), f"must have shape {shp}")
    if _digest(meta.get("config"), arrays) != meta.get("sha256"):
        raise ConfigError(where, "checksum mismatch", "the file was modified after it was saved")
    return meta, arrays


def load_controller(path: str | Path, *, control_period_s: float | None = None) -> Controller:
    """Load a saved controller, rebuilt for the ship and rudder it was trained with.

    The returned controller has ``reset_on_simulate = False``: :func:`~adpilot.simulate.simulate`
    then keeps its learned weights (it still starts a new episode).
    """
    meta, arrays = read_meta(path)
    ship = ShipModel(particulars_from_mapping(meta.get("ship"), where="saved.ship"))
    rudder = _rudder_from_meta(meta.get("rudder"))
    config = dict(meta["config"])
    ctrl = controller_from_mapping(config, ship, rudder, control_period_s)
    shapes = ctrl.expected_shapes() if hasattr(ctrl, "expected_shapes") else {}
    for k, shp in shapes.items():
        if k in arrays and tuple(arrays[k].shape) != tuple(shp):
            raise ConfigError(f"controller file {path}: {k}", list(arrays[k].shape), f"must have shape {list(shp)}")
    ctrl.load_state_dict(arrays)
    ctrl.reset_on_simulate = False
    ctrl.training_history = meta.get("history", [])
    return ctrl


def _hook(spec: str, ship: ShipModel, rudder: RudderLimits, period: float | None) -> Controller | None:
    if spec.endswith(".npz"):
        return load_controller(spec, control_period_s=period)
    return None


register_spec_hook(_hook)
