"""Meta-tests (as python-control does): public API documented, unknown configuration keys rejected."""

import importlib
import inspect
import pkgutil

import pytest

import adpilot
from adpilot.control.adhdp import ADHDPConfig
from adpilot.control.adhdp_heading import ADHDPHeadingConfig
from adpilot.control.rbf_adaptive import RBFAdaptiveConfig
from adpilot.errors import ConfigError

MODULES = [m.name for m in pkgutil.walk_packages(adpilot.__path__, "adpilot.") if not m.name.endswith("__main__")]


@pytest.mark.parametrize("modname", MODULES)
def test_public_api_is_documented(modname):
    mod = importlib.import_module(modname)
    assert mod.__doc__, f"{modname} has no module docstring"
    for name in getattr(mod, "__all__", []):
        obj = getattr(mod, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert inspect.getdoc(obj), f"{modname}.{name} has no docstring"
            if inspect.isfunction(obj):
                doc = inspect.getdoc(obj)
                params = [p for p in inspect.signature(obj).parameters if p not in ("self", "cls")]
                if "Parameters" in doc:
                    for p in params:
                        assert p in doc, f"{modname}.{name}: parameter {p!r} is not documented"


@pytest.mark.parametrize("cls", [ADHDPConfig, ADHDPHeadingConfig, RBFAdaptiveConfig])
def test_unknown_keys_rejected(cls):
    with pytest.raises(ConfigError, match="unknown key"):
        cls.from_dict({"definitely_not_a_field": 1})


def test_unknown_controller_keys_rejected_for_every_family(tmp_path):
    from adpilot.control import make_controller

    for family in ("pid", "adhdp", "rbf", "parallel"):
        p = tmp_path / f"{family}.toml"
        p.write_text(f'[controller]\ntype = "{family}"\nbogus = 1\n')
        with pytest.raises(ConfigError, match="bogus"):
            make_controller(str(p))
