"""Frozen-dataclass configs from mappings (TOML/JSON), with unknown keys rejected."""

from __future__ import annotations

import dataclasses
import typing
from typing import Any, TypeVar

from .errors import ConfigError

__all__ = ["config_from_mapping", "config_to_dict"]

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


def config_from_mapping(cls: type[T], data: Any, where: str) -> T:
    """Build ``cls`` from ``data``: unknown keys are an error; nested dataclasses and tuples are rebuilt."""
    if dataclasses.is_dataclass(data) and isinstance(data, cls):
        return data
    if not isinstance(data, dict):
        raise ConfigError(where, data, f"must be a table of {cls.__name__} fields")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    kwargs: dict[str, Any] = {}
    for k, v in data.items():
        if k not in names:
            raise ConfigError(f"{where}.{k}", v, f"unknown key; allowed: {sorted(names)}")
        hint = hints.get(k)
        if isinstance(hint, type) and dataclasses.is_dataclass(hint):
            v = config_from_mapping(hint, v, f"{where}.{k}")
        elif typing.get_origin(hint) is tuple and isinstance(v, list):
            v = tuple(v)
        kwargs[k] = v
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(where, data, f"invalid fields ({exc})") from None
