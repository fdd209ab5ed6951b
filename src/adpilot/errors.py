"""Errors raised on bad input.

Every validation failure raises :class:`ConfigError`, whose message is one line naming the
field, the offending value and what is allowed. The CLI turns it into exit status 2.
"""

from __future__ import annotations

__all__ = [
    "MAX_ECHO",
    "ConfigError",
    "RunAbortedError",
    "check_finite_positive",
    "check_in_range",
    "check_int",
    "check_nonnegative",
    "short_repr",
]


#: Longest value echoed in an error message; longer ones are cut in the middle.
MAX_ECHO = 80


def short_repr(value: object, limit: int = MAX_ECHO) -> str:
    """``repr(value)`` on one line, cut to ``limit`` characters (a huge value is never echoed in full)."""
    try:
        r = repr(value)
    except Exception:  # a value whose repr fails (e.g. deeply nested): name its type
        r = f"<{type(value).__name__}>"
    r = " ".join(r.split())
    if len(r) > limit:
        keep = (limit - 5) // 2
        r = f"{r[:keep]} ... {r[-keep:]}"
    return r


class ConfigError(ValueError):
    """Invalid configuration or input.

    Parameters
    ----------
    field : str
        Dotted name of the offending field, e.g. ``"ship.beam_m"``.
    value : object
        The value that was given.
    allowed : str
        Human-readable description of what is allowed.
    """

    def __init__(self, field: str, value: object, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {short_repr(value)}: {' '.join(str(allowed).split())}")

    def __reduce__(self):  # picklable across worker processes
        return (type(self), (self.field, self.value, self.allowed))


class RunAbortedError(RuntimeError):
    """A long run stopped for a reason other than bad input; finished work is kept (CLI exit 1)."""


def _as_float(field: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(field, value, "must be a number")
    try:
        x = float(value)
    except OverflowError:
        raise ConfigError(field, value, "must be finite") from None
    if x != x or x in (float("inf"), float("-inf")):
        raise ConfigError(field, value, "must be finite")
    return x


def check_finite_positive(field: str, value: object) -> float:
    """Return ``value`` as float, or raise if it is not a finite number > 0."""
    x = _as_float(field, value)
    if x <= 0.0:
        raise ConfigError(field, value, "must be > 0")
    return x


def check_in_range(
    field: str,
    value: object,
    lo: float,
    hi: float,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """Return ``value`` as float, or raise if it lies outside the given interval."""
    x = _as_float(field, value)
    bad = (x <= lo if lo_open else x < lo) or (x >= hi if hi_open else x > hi)
    if bad:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise ConfigError(field, value, f"must be in {lb}{lo:g}, {hi:g}{rb}")
    return x


def check_nonnegative(field: str, value: object) -> float:
    """Return ``value`` as float, or raise if it is not a finite number >= 0."""
    x = _as_float(field, value)
    if x < 0.0:
        raise ConfigError(field, value, "must be >= 0")
    return x


def check_int(field: str, value: object, lo: int, hi: int | None = None) -> int:
    """Return ``value`` as int, or raise if it is not an integer in ``[lo, hi]``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(field, value, "must be an integer")
    if value < lo or (hi is not None and value > hi):
        rng = f"[{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise ConfigError(field, value, f"must be an integer {rng}")
    return int(value)
