"""Old module paths (before the layered layout), kept importable with a deprecation warning.

``adpilot.ship`` is now ``adpilot.plant.ship``, ``adpilot.sweep`` is ``adpilot.experiments.sweep``
and so on (:data:`MOVED`). A meta-path finder maps the old name onto the new module (the same module
object, so ``isinstance`` checks and monkeypatches still work) and warns once per import.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

__all__ = ["MOVED", "install"]

#: Old top-level module → its new place.
MOVED: dict[str, str] = {
    "adpilot.ship": "adpilot.plant.ship",
    "adpilot.actuator": "adpilot.plant.actuator",
    "adpilot.disturbance": "adpilot.plant.disturbance",
    "adpilot.integrate": "adpilot.plant.integrate",
    "adpilot.scenarios": "adpilot.sim.scenarios",
    "adpilot.sweep": "adpilot.experiments.sweep",
    "adpilot.store": "adpilot.experiments.store",
    "adpilot.benchmark": "adpilot.experiments.benchmark",
    "adpilot.learning": "adpilot.experiments.learning",
    "adpilot.reproduce": "adpilot.experiments.reproduce",
    "adpilot.paper": "adpilot.experiments.paper",
    "adpilot.tune": "adpilot.experiments.tune",
    "adpilot.train": "adpilot.experiments.train",
    "adpilot.bound": "adpilot.experiments.bound",
}


def _new_name(fullname: str) -> str | None:
    for old, new in MOVED.items():
        if fullname == old or fullname.startswith(old + "."):
            return new + fullname[len(old) :]
    return None


class _Loader(importlib.abc.Loader):
    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec):  # the new module itself stands under the old name
        return importlib.import_module(self.new)

    def exec_module(self, module) -> None:
        pass


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        new = _new_name(fullname)
        if new is None:
            return None
        warnings.warn(
            f"{fullname} has moved to {new}; the old name will be removed in a later release",
            DeprecationWarning,
            stacklevel=3,
        )
        return importlib.util.spec_from_loader(fullname, _Loader(new))


def install() -> None:
    """Put the finder on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())
