"""Any policy as a heading controller: a Python callable or a saved stable-baselines3 model.

A policy maps the observation vector of :mod:`adpilot.control.observation` (the layout the
Gymnasium env ``adpilot/HeadingControl-v1`` gives an agent) to a normalised rudder a ∈ [−1, 1];
the command is a · δ_scale (the rudder's angle limit, or ``unlimited_rudder_scale_rad``), exactly as
the env maps its action. So an agent trained on the env runs through ``simulate``, ``reproduce``
and ``benchmark`` on equal terms with the other controllers.

Controller tables::

    [controller]
    type = "policy"
    callable = "my_package.my_module:my_policy"   # f(obs: np.ndarray) -> float or array
    observation = "normalised"                     # or "paper" ([e, ė], the v0 env)
    include_integral = true
    include_sway = false

    [controller]
    type = "policy"
    sb3 = "runs/sac/model.zip"                     # stable-baselines3 model (optional extra `sb3`)
    algo = "SAC"                                   # SAC, TD3, PPO, A2C, DDPG
    sb3_sha256 = "…"                               # filled in when the table is resolved

Shorthands accepted wherever a controller name is: ``callable:MODULE:FUNCTION`` and
``sb3:PATH.zip`` (``sb3:ALGO:PATH.zip`` for an algorithm other than SAC).

A stable-baselines3 ``.zip`` is read by stable-baselines3's own loader, which unpickles parts of
the file: load only models you trust. Its sha256 is recorded in the run spec, and a file that has
changed since is refused.
"""

from __future__ import annotations

import hashlib
import importlib
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from .base import ControlContext, Controller, Observation, rudder_scale
from .observation import ObservationSpec, observation_vector

__all__ = ["SB3_ALGOS", "PolicyController", "policy_from_mapping", "policy_from_spec"]

SB3_ALGOS = ("SAC", "TD3", "PPO", "A2C", "DDPG")
_KEYS = {
    "name",
    "callable",
    "sb3",
    "algo",
    "sb3_sha256",
    "observation",
    "include_integral",
    "include_sway",
    "deterministic",
    "unlimited_rudder_scale_rad",
}


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _load_callable(ref: str):
    if not isinstance(ref, str) or ref.count(":") != 1 or not all(ref.split(":")):
        raise ConfigError("controller.callable", ref, "must be 'module:function'")
    mod_name, fn_name = ref.split(":")
    try:
        mod = importlib.import_module(mod_name)
    except Exception as exc:  # ImportError, or an error raised by the module
        raise ConfigError(
            "controller.callable", ref, f"cannot import {mod_name!r} ({type(exc).__name__}: {exc})"
        ) from None
    fn = getattr(mod, fn_name, None)
    if not callable(fn):
        raise ConfigError("controller.callable", ref, f"{mod_name!r} has no callable {fn_name!r}")
    return fn


def _load_sb3(path_text: str, algo: str, sha: str | None):
    if algo not in SB3_ALGOS:
        raise ConfigError("controller.algo", algo, f"must be one of {list(SB3_ALGOS)}")
    path = Path(path_text)
    if not path.is_file():
        raise ConfigError("controller.sb3", path_text, "file not found (a stable-baselines3 model .zip)")
    digest = _sha256(path)
    if sha is not None and sha != digest:
        raise ConfigError(
            "controller.sb3", path_text, f"has changed since the run was specified (sha256 {digest[:12]}…)"
        )
    try:
        import stable_baselines3 as sb3
    except ImportError:
        raise ConfigError("controller.sb3", path_text, "needs stable-baselines3: pip install 'adpilot[sb3]'") from None
    try:
        import torch

        torch.set_num_threads(1)  # one small MLP per control step: threads only contend (runs are parallel already)
        model = getattr(sb3, algo).load(str(path), device="cpu")
    except Exception as exc:  # a damaged or foreign file
        raise ConfigError(
            "controller.sb3", path_text, f"is not a loadable {algo} model ({type(exc).__name__}: {str(exc)[:120]})"
        ) from None
    return model, digest


class PolicyController(Controller):
    """A callable or stable-baselines3 policy as a heading controller (see module docstring)."""

    family = "policy"
    #: runs on the reference engine by design (the policy is Python)
    kernel = False

    def __init__(self, params: dict[str, Any], context: ControlContext) -> None:
        super().__init__(context)
        for k in params:
            if k not in _KEYS:
                raise ConfigError(f"controller.{k}", params[k], f"unknown key for a policy; allowed: {sorted(_KEYS)}")
        if ("callable" in params) == ("sb3" in params):
            raise ConfigError("controller", "policy", "give exactly one of 'callable' or 'sb3'")
        self.obs_spec = ObservationSpec(
            layout=params.get("observation", "normalised"),
            include_integral=params.get("include_integral", True),
            include_sway=params.get("include_sway", False),
        )
        det = params.get("deterministic", True)
        if not isinstance(det, bool):
            raise ConfigError("controller.deterministic", det, "must be true or false")
        self.deterministic = det
        scale = params.get("unlimited_rudder_scale_rad", 10.0)
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not (0 < scale < math.inf):
            raise ConfigError("controller.unlimited_rudder_scale_rad", scale, "must be a positive number")
        self.unlimited_scale = float(scale)
        self.scale = rudder_scale(context.max_rudder_rad, self.unlimited_scale)
        self.ref_callable = params.get("callable")
        self.sb3_path = params.get("sb3")
        self.algo = params.get("algo", "SAC")
        if self.ref_callable is not None:
            self._fn = _load_callable(self.ref_callable)
            self._model = None
            self.sha = None
            default = "callable:" + self.ref_callable.split(":")[1]
        else:
            if not isinstance(self.sb3_path, str) or not self.sb3_path:
                raise ConfigError("controller.sb3", self.sb3_path, "must be the path of a model .zip")
            self._model, self.sha = _load_sb3(self.sb3_path, self.algo, params.get("sb3_sha256"))
            self._fn = None
            default = "sb3:" + Path(self.sb3_path).stem
        self.name = params.get("name", default)
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError("controller.name", self.name, "must be a non-empty string")
        self.reset()

    def __deepcopy__(self, memo: dict) -> PolicyController:
        """A copy with its own episode state; the policy (a function or a deterministic model) is shared."""
        new = object.__new__(PolicyController)
        new.__dict__.update(self.__dict__)
        new.begin_episode()
        memo[id(self)] = new
        return new

    def reset(self, rng=None) -> None:  # noqa: D102 - documented in base
        self.begin_episode(rng)

    def begin_episode(self, rng=None) -> None:  # noqa: D102
        self._integral = 0.0
        self._applied = 0.0

    def learn(self, prev_obs: Observation, applied_rudder: float, utility: float, obs: Observation) -> dict:  # noqa: D102
        self._applied = applied_rudder
        return {}

    def observe(self, obs: Observation) -> np.ndarray:
        """The observation vector the policy is given at this instant."""
        return observation_vector(
            self.obs_spec, obs.error, obs.error_rate, self._applied, self._integral, obs.sway, self.scale
        )

    def act(self, obs: Observation) -> float:  # noqa: D102
        x = self.observe(obs)
        if self._fn is not None:
            a = self._fn(x)
        else:
            a, _ = self._model.predict(x, deterministic=self.deterministic)
        try:
            a = float(np.asarray(a, dtype=float).reshape(-1)[0])
        except (TypeError, ValueError, IndexError):
            raise ConfigError("controller.callable", self.ref_callable, f"returned {a!r}, not a number") from None
        self._integral += obs.error * self.context.control_period_s
        if not math.isfinite(a):
            return a  # the loop stops the run and records it
        return min(max(a, -1.0), 1.0) * self.scale

    def config(self) -> dict[str, Any]:  # noqa: D102
        d: dict[str, Any] = {"type": "policy", "name": self.name}
        if self.ref_callable is not None:
            d["callable"] = self.ref_callable
        else:
            d.update(sb3=self.sb3_path, algo=self.algo, sb3_sha256=self.sha)
        d.update(
            observation=self.obs_spec.layout,
            include_integral=self.obs_spec.include_integral,
            include_sway=self.obs_spec.include_sway,
            deterministic=self.deterministic,
            unlimited_rudder_scale_rad=self.unlimited_scale,
            control_period_s=self.context.control_period_s,
        )
        return d


def policy_from_mapping(params: dict[str, Any], ctx: ControlContext) -> PolicyController:
    """Registry builder of the ``policy`` family."""
    return PolicyController(dict(params), ctx)


def policy_from_spec(spec: str) -> dict[str, Any] | None:
    """The controller table of a shorthand ``callable:MOD:FN`` / ``sb3:[ALGO:]PATH``, or None."""
    if spec.startswith("callable:"):
        return {"type": "policy", "callable": spec[len("callable:") :], "control_period_s": 0.5}
    if spec.startswith("sb3:"):
        rest = spec[len("sb3:") :]
        algo = "SAC"
        head, _, tail = rest.partition(":")
        if tail and head in SB3_ALGOS:
            algo, rest = head, tail
        return {"type": "policy", "sb3": rest, "algo": algo, "control_period_s": 0.5}
    return None
