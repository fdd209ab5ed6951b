"""Save and load trained controllers: one NPZ file, no pickle.

The file holds the controller's arrays (its ``state_dict``) and one JSON string ``__meta__`` with
``format`` = "adpilot-controller", ``format_version``, the family, the full configuration, the
ship and rudder it was built for, the array names and shapes, training history, and a SHA-256 of
the configuration and arrays. A controller trained on several ships (the training curriculum's
fleet) is saved with an empty ship table: it is then loaded for whatever ship the run names, with
no ship check. Loading checks all of it (``allow_pickle=False``), so a wrong shape,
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

from ..errors import ConfigError
from ..io import atomic_write_bytes, json_clean
from ..plant.actuator import RudderLimits
from ..plant.ship.model import ShipModel
from ..plant.ship.particulars import ShipParticulars, particulars_from_mapping
from .base import Controller
from .registry import controller_from_mapping, register_spec_hook

__all__ = ["FORMAT", "FORMAT_VERSION", "PACKAGED", "load_controller", "packaged_controller_path", "save_controller"]

#: Trained controllers shipped with the package (``adpilot/control/presets/*.npz``), by name.
PACKAGED = {"adhdp-trained": "adhdp-trained.npz"}


def packaged_controller_path(name: str) -> Path | None:
    """The file of a packaged trained controller, or None if ``name`` is not one."""
    if name not in PACKAGED:
        return None
    from importlib import resources

    return Path(str(resources.files("adpilot.control").joinpath("presets", PACKAGED[name])))


FORMAT = "adpilot-controller"
#: 2: the checksum covers every metadata field (ship, rudder, config, history), not only config + arrays.
#: 3: the ship table may be empty (trained on a fleet of ships); version 2 files are read as before.
FORMAT_VERSION = 3
READABLE_VERSIONS = (2, 3)
#: Largest saved-controller file read [bytes].
MAX_CONTROLLER_BYTES = 64 << 20


def _digest(meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 of every metadata field but ``sha256`` itself, and of every array."""
    h = hashlib.sha256()
    body = {k: v for k, v in meta.items() if k != "sha256"}
    h.update(json.dumps(json_clean(body, True), sort_keys=True).encode())
    for k in sorted(arrays):
        a = np.ascontiguousarray(np.asarray(arrays[k], dtype=np.float64))
        h.update(k.encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _rudder_meta(rudder: RudderLimits) -> dict[str, Any]:
    return {
        "name": rudder.name,
        "max_angle_rad": rudder.max_angle_rad,
        "max_rate_radps": rudder.max_rate_radps,
        "servo_time_constant_s": rudder.servo_time_constant_s,
    }


def save_controller(
    ctrl: Controller, path: str | Path, *, ship: ShipModel | None, rudder: RudderLimits, history: list | None = None
) -> None:
    """Write ``ctrl`` (configuration + learned arrays) to ``path`` (.npz), atomically.

    ``ship`` None: trained on several ships (saved with an empty ship table, loaded for any ship).
    """
    arrays = {k: np.asarray(v, dtype=np.float64) for k, v in ctrl.state_dict().items()}
    expected = ctrl.expected_shapes() if hasattr(ctrl, "expected_shapes") else {}
    if set(expected) - set(arrays):
        raise ValueError(f"{ctrl.name} has no weights yet: reset(rng) or train it before saving")
    config = ctrl.config()
    meta: dict[str, Any] = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "family": config.get("type"),
        "config": config,
        "ship": ship.particulars.to_dict() if ship is not None else {},
        "rudder": _rudder_meta(rudder),
        "arrays": {k: list(v.shape) for k, v in arrays.items()},
        "history": history or [],
    }
    meta = json.loads(json.dumps(json_clean(meta, True)))  # exactly what a reader will see
    meta["sha256"] = _digest(meta, arrays)
    buf = io.BytesIO()
    np.savez(buf, __meta__=np.array(json.dumps(meta)), **arrays)
    atomic_write_bytes(path, buf.getvalue())


def _rudder_from_meta(d: Any, where: str) -> RudderLimits:
    if not isinstance(d, dict):
        raise ConfigError(f"{where}: rudder", d, "must be a table")
    allowed = {"name", "max_angle_rad", "max_rate_radps", "servo_time_constant_s"}
    extra = sorted(set(d) - allowed)
    if extra:
        raise ConfigError(f"{where}: rudder.{extra[0]}", d[extra[0]], f"unknown key; allowed: {sorted(allowed)}")
    name = d.get("name", "custom")
    if not isinstance(name, str):
        raise ConfigError(f"{where}: rudder.name", name, "must be a string")
    return RudderLimits(
        max_angle_rad=d.get("max_angle_rad"),
        max_rate_radps=d.get("max_rate_radps"),
        servo_time_constant_s=d.get("servo_time_constant_s", 0.0),
        name=name,
    )


_META_TYPES: dict[str, type | tuple[type, ...]] = {
    "format": str,
    "format_version": int,
    "family": str,
    "config": dict,
    "ship": dict,
    "rudder": dict,
    "arrays": dict,
    "history": list,
    "sha256": str,
}


def read_meta(path: str | Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Read and check the file's metadata and arrays (not yet a controller).

    Everything that can be wrong with a file is a one-line :class:`ConfigError`: not found, not a
    zip, truncated, damaged, no metadata, metadata of the wrong type, a format version other than
    :data:`FORMAT_VERSION`, missing, extra or misshapen arrays, arrays that are not real float64 or
    not finite, and a checksum that does not match (any edit after saving).
    """
    from ..io import read_limited

    path_s = str(path)
    where = f"controller file {path_s}"
    raw = read_limited(path, "controller", MAX_CONTROLLER_BYTES)
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as z:
            if "__meta__" not in z.files:
                raise ConfigError(where, "no __meta__", "not an adpilot controller file")
            meta = json.loads(str(z["__meta__"]))
            arrays = {k: np.array(z[k]) for k in z.files if k != "__meta__"}
    except ConfigError:
        raise
    except (MemoryError, RecursionError) as exc:
        raise ConfigError(where, "unreadable", f"not a valid adpilot controller file ({type(exc).__name__})") from None
    except Exception as exc:  # BadZipFile, EOFError, zlib.error, ValueError, KeyError, ...: a damaged file
        raise ConfigError(where, "unreadable", f"not a valid adpilot controller file ({type(exc).__name__})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        fmt = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise ConfigError(f"{where}: format", fmt, f"must be {FORMAT!r}")
    if meta.get("format_version") not in READABLE_VERSIONS or isinstance(meta.get("format_version"), bool):
        raise ConfigError(
            f"{where}: format_version",
            meta.get("format_version"),
            f"must be one of {list(READABLE_VERSIONS)} "
            "(files of other versions cannot be verified: train the controller again)",
        )
    for key, typ in _META_TYPES.items():
        if key not in meta:
            raise ConfigError(f"{where}: {key}", None, "missing metadata field")
        if isinstance(meta[key], bool) or not isinstance(meta[key], typ):
            raise ConfigError(f"{where}: {key}", meta[key], f"must be a {getattr(typ, '__name__', typ)}")
    extra = sorted(set(meta) - set(_META_TYPES))
    if extra:
        raise ConfigError(f"{where}: {extra[0]}", meta[extra[0]], "unknown metadata field")
    shapes = meta["arrays"]
    if set(shapes) != set(arrays):
        raise ConfigError(f"{where}: arrays", sorted(arrays), f"must be exactly {sorted(shapes)}")
    for k, shp in shapes.items():
        if not isinstance(shp, list) or any(isinstance(n, bool) or not isinstance(n, int) for n in shp):
            raise ConfigError(f"{where}: arrays.{k}", shp, "must be a list of integers (a shape)")
        a = arrays[k]
        if a.dtype != np.float64:
            raise ConfigError(f"{where}: {k}", str(a.dtype), "must be real float64 weights")
        if list(a.shape) != list(shp):
            raise ConfigError(f"{where}: {k}", list(a.shape), f"must have shape {shp}")
        if not np.all(np.isfinite(a)):
            raise ConfigError(f"{where}: {k}", "non-finite values", "weights must be finite")
    if _digest(meta, arrays) != meta["sha256"]:
        raise ConfigError(where, "checksum mismatch", "the file was modified after it was saved; refused")
    return meta, arrays


def _check_matches(meta: dict[str, Any], path: str, ship: ShipModel | None, rudder: RudderLimits | None) -> None:
    """Refuse a file whose ship or rudder differs from the one the caller asks for."""
    if meta["format_version"] == 2 and not meta["ship"]:
        raise ConfigError(f"controller file {path}: ship", {}, "must be a ship table in a version 2 file")
    if ship is not None and meta["ship"]:

        def key(p: ShipParticulars) -> dict[str, float]:
            return {**p.to_dict(), "radius_of_gyration_m": p.radius_of_gyration}

        want = key(particulars_from_mapping(meta["ship"], where="saved.ship"))
        have = key(ship.particulars)
        diff = sorted(k for k in want if want[k] != have[k])
        if diff:
            k = diff[0]
            raise ConfigError(
                "--particulars",
                f"{k} = {have[k]:g}",
                f"the controller in {path} was trained for a ship with {k} = {want[k]:g}; "
                "pass that ship's particulars (or train for this one)",
            )
    if rudder is not None:
        saved_r = _rudder_from_meta(meta["rudder"], f"controller file {path}")
        same = all(
            getattr(saved_r, f) == getattr(rudder, f)
            for f in ("max_angle_rad", "max_rate_radps", "servo_time_constant_s")
        )
        if not same:
            raise ConfigError(
                "--rudder",
                rudder.name,
                f"the controller in {path} was trained for the rudder {saved_r.name!r} "
                f"({saved_r.to_dict()['max_angle_deg']:g}°, {saved_r.to_dict()['max_rate_degps']:g} °/s); "
                "use that rudder (or train for this one)",
            )


def load_controller(
    path: str | Path,
    *,
    control_period_s: float | None = None,
    ship: ShipModel | None = None,
    rudder: RudderLimits | None = None,
) -> Controller:
    """Load a saved controller, rebuilt for the ship and rudder it was trained with.

    With ``ship`` or ``rudder`` given, a file trained for another ship or rudder is refused with a
    message naming both. The returned controller has ``reset_on_simulate = False``:
    :func:`~adpilot.simulate.simulate` then keeps its learned weights (it still starts a new episode).
    """
    meta, arrays = read_meta(path)
    _check_matches(meta, str(path), ship, rudder)
    if meta["ship"]:
        saved_ship = ShipModel(particulars_from_mapping(meta["ship"], where="saved.ship"))
    else:  # fleet-trained: built for the run's ship (the paper's when none is given)
        saved_ship = ship if ship is not None else ShipModel()
    saved_rudder = _rudder_from_meta(meta["rudder"], f"controller file {path}")
    config = dict(meta["config"])
    ctrl = controller_from_mapping(config, saved_ship, saved_rudder, control_period_s)
    shapes = ctrl.expected_shapes() if hasattr(ctrl, "expected_shapes") else {}
    for k, shp in shapes.items():
        if k in arrays and tuple(arrays[k].shape) != tuple(shp):
            raise ConfigError(f"controller file {path}: {k}", list(arrays[k].shape), f"must have shape {list(shp)}")
    ctrl.load_state_dict(arrays)
    ctrl.reset_on_simulate = False
    ctrl.training_history = meta["history"]
    return ctrl


def _hook(spec: str, ship: ShipModel, rudder: RudderLimits, period: float | None) -> Controller | None:
    frozen = spec.startswith("frozen:")
    name = spec[len("frozen:") :] if frozen else spec
    packaged = packaged_controller_path(name)
    if packaged is not None or name.endswith(".npz"):
        ctrl = load_controller(packaged or name, control_period_s=period, ship=ship, rudder=rudder)
        if frozen and hasattr(ctrl, "frozen_copy"):
            ctrl = ctrl.frozen_copy()
            ctrl.reset_on_simulate = False
        return ctrl
    return None


register_spec_hook(_hook)
