"""The layered layout: old module paths still import (with a warning), the CLI is one module per command."""

import importlib
import sys
import warnings

import pytest

from adpilot._compat import MOVED


@pytest.mark.parametrize("old", sorted(MOVED))
def test_old_module_paths_import_the_same_module_with_a_warning(old):
    new = MOVED[old]
    mod_new = importlib.import_module(new)
    sys.modules.pop(old, None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mod_old = importlib.import_module(old)
    assert mod_old is mod_new
    assert any(issubclass(w.category, DeprecationWarning) and new in str(w.message) for w in caught)


def test_no_top_level_module_is_a_layer_in_disguise():
    import adpilot

    top = {m.name for m in __import__("pkgutil").iter_modules(adpilot.__path__)}
    assert top == {
        "_compat",
        "cli",
        "config",
        "control",
        "envs",
        "errors",
        "experiments",
        "io",
        "metrics",
        "published",
        "plant",
        "report",
        "sim",
        "wire",
        "simulate",
        "__main__",
    }


def test_each_command_has_its_module():
    from adpilot.cli import COMMANDS, build_parser

    names = [m.__name__.rsplit(".", 1)[-1].replace("_", "-") for m in COMMANDS]  # train_policy: train-policy
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    assert sorted(sub.choices) == sorted(names)
