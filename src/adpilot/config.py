"""Frozen-dataclass configs from mappings (TOML/JSON), with unknown keys rejected."""

from __future__ import annotations

import dataclasses
import functools
import types
import typing
from typing import Any, TypeVar

from .errors import ConfigError

__all__ = ["check_type", "config_from_mapping", "config_to_dict", "exact_degrees"]


def exact_degrees(rad: float) -> float:
    """Degrees ``d`` with ``math.radians(d) == rad`` exactly (when one is within a few ulps of degrees(rad)).

    Configs are written in degrees and read back through ``math.radians``; this keeps that round
    trip bit-identical, so a run rebuilt from its ``config.toml`` is the same run.
    """
    import math

    d = math.degrees(rad)
    if not math.isfinite(d) or math.radians(d) == rad:
        return d
    lo = hi = d
    for _ in range(8):
        lo, hi = math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)
        for c in (lo, hi):
            if math.radians(c) == rad:
                return c
    return d


T = TypeVar("T")


def config_to_dict(cfg: Any) -> dict[str, Any]:
    """A (nested) config dataclass as a plain dict; tuples become lists."""

    def conv(v: Any) -> Any:
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (tuple, list)):
            return [conv(x) for x in v]
        return v

    return conv(cfg)


def _type_name(hint: Any) -> str:
    origin = typing.get_origin(hint)
    if origin is tuple:
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_type_name(args[0])}s"
        return f"a list of {len(args)} " + (f"{_type_name(args[0])}s" if len(set(args)) == 1 else "values")
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(hint))
    return {float: "number", int: "integer", bool: "boolean", str: "string", type(None): "omitted"}.get(
        hint, getattr(hint, "__name__", str(hint))
    )


def check_type(hint: Any, v: Any, where: str) -> Any:
    """``v`` checked against the type ``hint`` of a config field (lists become tuples).

    Numbers may be int or float (not bool) for a ``float`` field; ``int`` fields take only
    integers; a tuple field takes a list of the right length and element types; ``X | None``
    takes ``X`` or nothing. Raises a one-line :class:`ConfigError` naming the field.
    """
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        if v is None and type(None) in args:
            return None
        for a in args:
            if a is type(None):
                continue
            try:
                return check_type(a, v, where)
            except ConfigError:
                continue
        raise ConfigError(where, v, f"must be {_type_name(hint)}")
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(v, (list, tuple)):
            raise ConfigError(where, v, f"must be {_type_name(hint)}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(check_type(args[0], x, f"{where}[{i}]") for i, x in enumerate(v))
        if len(v) != len(args):
            raise ConfigError(where, v, f"must be {_type_name(hint)}")
        return tuple(check_type(a, x, f"{where}[{i}]") for i, (a, x) in enumerate(zip(args, v)))
    if hint is float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(where, v, "must be a number")
        return v
    if hint is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ConfigError(where, v, "must be an integer")
        return v
    if hint is bool:
        if not isinstance(v, bool):
            raise ConfigError(where, v, "must be true or false")
        return v
    if hint is str:
        if not isinstance(v, str):
            raise ConfigError(where, v, "must be a string")
        return v
    return v


@functools.cache
def _fields(cls: type) -> tuple[dict[str, Any], frozenset[str]]:
    """Type hints and field names of a config dataclass (resolved once per class)."""
    return typing.get_type_hints(cls), frozenset(f.name for f in dataclasses.fields(cls))


def config_from_mapping(cls: type[T], data: Any, where: str) -> T:
    """Build ``cls`` from ``data``: unknown keys are an error; every value is checked against its type.

    Nested dataclasses are built recursively, lists become tuples; range checks are the
    dataclass's own (``__post_init__``).
    """
    if dataclasses.is_dataclass(data) and isinstance(data, cls):
        return data
    if not isinstance(data, dict):
        raise ConfigError(where, data, f"must be a table of {cls.__name__} fields")
    hints, names = _fields(cls)
    kwargs: dict[str, Any] = {}
    for k, v in data.items():
        if k not in names:
            raise ConfigError(f"{where}.{k}", v, f"unknown key; allowed: {sorted(names)}")
        hint = hints.get(k)
        if isinstance(hint, type) and dataclasses.is_dataclass(hint):
            if not (dataclasses.is_dataclass(v) and isinstance(v, hint)):
                v = config_from_mapping(hint, v, f"{where}.{k}")
        else:
            v = check_type(hint, v, f"{where}.{k}")
        kwargs[k] = v
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(where, data, f"invalid fields ({exc})") from None
