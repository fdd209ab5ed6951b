"""Controller presets by name, and controller preset files (TOML).

``make_controller(spec, ...)`` accepts a registered preset name or a path to a TOML preset file::

    [controller]
    type = "pid"                # the controller family
    name = "pid-tuned"
    kp = 2.0
    ki = 0.0
    kd = 40.0
    derivative_on = "measurement"
    filter_coefficient = inf
    anti_windup = "conditional"
    control_period_s = 0.01     # optional

Presets
-------
``pid-paper``
    kp = 17.95, ki = 0.234, kd = 68.35, D on error with filter N = 100, no anti-windup, control
    period 0.01 s. The three gains were fitted (least squares on the relative errors, Nelder–Mead
    from a hand-set start) to the six PID numbers of the paper's Table 2 with an unlimited rudder
    (paper-reading.md §4); ``adpilot tune --fit-targets`` repeats that fit. It reproduces the
    paper's PID column within 3 % in paper mode, and commands ~600° of rudder: paper mode only.
``adhdp`` / ``adhdp-paper``
    The working ADHDP heading controller (TD critic with bias, actor minimising Q, scaled
    inputs, warm start onto a PD law, learning every 0.5 s) and the literal reading of the paper
    (eqs 7–8 and 14–15 as printed, no biases, raw inputs, random weights, learning every 0.01 s).
    ``adhdp-frozen`` is the working variant with learning switched off (its warm start alone),
    ``adhdp-cold`` the working variant from random weights: ablations that show what learning adds.
``rbf``
    The adaptive RBF controller alone (eqs 17–23), control period 0.1 s.
``parallel`` / ``parallel-paper``
    Fig. 4 with the "lesser" selection rule, around ``adhdp`` / ``adhdp-paper``.
``pid-nomoto``
    A PID whose gains are computed from the run ship's first-order Nomoto model by pole placement
    (Fossen 2011), bandwidth from the hull and the rudder (:mod:`adpilot.control.pid_nomoto`).
``pid-fast``
    kp = 2.0, ki = 0, kd = 40.0 (D on the measured yaw rate, no kick), conditional anti-windup,
    control period 0.05 s: hand-set by a coarse grid on ``turn-90-long`` with the ``fast``
    rudder (settling ≈ 125 s, overshoot ≈ 4 %). A deliberately plain baseline: ``adpilot tune``
    does better.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..errors import ConfigError, check_in_range
from ..plant.actuator import RudderLimits
from ..plant.ship.model import ShipModel
from .base import ControlContext, Controller
from .pid import PIDConfig, PIDController

__all__ = ["CONTROLLER_PRESETS", "controller_from_mapping", "load_controller_preset", "make_controller"]

Factory = Callable[[ControlContext], Controller]

#: preset name → (family, parameters, default control period [s])
CONTROLLER_PRESETS: dict[str, tuple[str, dict[str, Any], float]] = {
    "pid-paper": (
        "pid",
        dict(
            kp=17.95,
            ki=0.234,
            kd=68.35,
            derivative_on="error",
            filter_coefficient=100.0,
            anti_windup="none",
            name="pid-paper",
        ),
        0.01,
    ),
    "pid-fast": (
        "pid",
        dict(
            kp=2.0,
            ki=0.0,
            kd=40.0,
            derivative_on="measurement",
            filter_coefficient=math.inf,
            anti_windup="conditional",
            name="pid-fast",
        ),
        0.05,
    ),
}

Builder = Callable[[dict[str, Any], ControlContext, ShipModel], Controller]
_FAMILIES: dict[str, Builder] = {}


def register_family(name: str, builder: Builder) -> None:
    """Register a controller family (``type`` in preset files)."""
    _FAMILIES[name] = builder


def _build_pid(params: dict[str, Any], ctx: ControlContext, ship: ShipModel) -> Controller:
    from ..config import config_from_mapping

    return PIDController(config_from_mapping(PIDConfig, params, "controller"), ctx)


register_family("pid", _build_pid)


#: Allowed control periods [s] (documented in docs/files.md).
CONTROL_PERIOD_RANGE_S = (1e-3, 60.0)


def _context(ship: ShipModel, rudder: RudderLimits, period: float) -> ControlContext:
    return ControlContext(
        control_period_s=period,
        rudder_sign=ship.rudder_sign,
        max_rudder_rad=rudder.max_angle_rad,
        max_rudder_rate_radps=rudder.max_rate_radps,
    )


def controller_from_mapping(
    data: dict[str, Any], ship: ShipModel, rudder: RudderLimits, control_period_s: float | None = None
) -> Controller:
    """Build a controller from a ``[controller]`` table."""
    if not isinstance(data, dict):
        raise ConfigError("controller", data, "must be a table")
    params = dict(data)
    family = params.pop("type", None)
    if not isinstance(family, str) or family not in _FAMILIES:
        raise ConfigError("controller.type", family, f"must be one of {sorted(_FAMILIES)}")
    period = params.pop("control_period_s", None)
    if control_period_s is not None:
        period = control_period_s
    lo, hi = CONTROL_PERIOD_RANGE_S
    period = check_in_range("controller.control_period_s", 0.01 if period is None else period, lo, hi)
    keeping = params.pop("keeping", None)
    ctrl = _FAMILIES[family](params, _context(ship, rudder, period), ship)
    if keeping is None:
        return ctrl
    from .keeping import CourseKeeping, keeping_config_from_mapping

    kc = keeping_config_from_mapping(keeping)
    if kc.mode == "off":
        return ctrl
    p = ship.particulars
    prior = CONTROLLER_PRESETS["learned"][1]["params"] if "learned" in CONTROLLER_PRESETS else None
    return CourseKeeping(ctrl, kc, p.length_m / p.speed_mps, prior)


def load_controller_preset(path: str | Path) -> dict[str, Any]:
    """Read the ``[controller]`` table of a TOML preset file."""
    from ..io import load_toml

    data = load_toml(path, "controller", ("controller",))
    table = data["controller"]
    if not isinstance(table, dict):
        kind = "an array of tables" if isinstance(table, list) else type(table).__name__
        raise ConfigError("controller", f"{path}: {kind}", "[controller] must be one table (type = ..., its options)")
    return table


def make_controller(
    spec: str,
    *,
    ship: ShipModel | None = None,
    rudder: RudderLimits | None = None,
    control_period_s: float | None = None,
) -> Controller:
    """A controller from a preset name or a TOML preset file.

    Parameters
    ----------
    spec : str
        A key of :data:`CONTROLLER_PRESETS` or a path to a ``.toml`` preset.
    ship : ShipModel, optional
        Supplies the rudder sign (sign of the Nomoto K). Paper ship by default.
    rudder : RudderLimits, optional
        Supplies the angle limit for anti-windup. Unlimited by default.
    control_period_s : float, optional
        Overrides the preset's control period.
    """
    from ..plant.actuator import RUDDER_PRESETS

    ship = ship if ship is not None else ShipModel()
    rudder = rudder if rudder is not None else RUDDER_PRESETS["unlimited"]
    if spec in CONTROLLER_PRESETS:
        family, params, period = CONTROLLER_PRESETS[spec]
        data = {"type": family, "control_period_s": period, **params}
        return controller_from_mapping(data, ship, rudder, control_period_s)
    for hook in _SPEC_HOOKS:
        c = hook(spec, ship, rudder, control_period_s)
        if c is not None:
            return c
    if spec.endswith(".toml") or Path(spec).is_file():
        return controller_from_mapping(load_controller_preset(spec), ship, rudder, control_period_s)
    raise ConfigError("controller", spec, f"unknown controller; allowed: {sorted(CONTROLLER_PRESETS)} or a preset file")


_SPEC_HOOKS: list[Callable[[str, ShipModel, RudderLimits, float | None], Controller | None]] = []


def register_spec_hook(hook: Callable[[str, ShipModel, RudderLimits, float | None], Controller | None]) -> None:
    """Register a resolver for other controller specs (e.g. saved learned controllers)."""
    _SPEC_HOOKS.append(hook)


def _build_adhdp(params: dict[str, Any], ctx: ControlContext, ship: ShipModel) -> Controller:
    from .adhdp_heading import ADHDPController, ADHDPHeadingConfig

    return ADHDPController(ADHDPHeadingConfig.from_dict(params), ctx)


def _build_rbf(params: dict[str, Any], ctx: ControlContext, ship: ShipModel) -> Controller:
    from .rbf_adaptive import RBFAdaptiveConfig, RBFAdaptiveController

    params = {k: v for k, v in params.items() if k != "g_resolved"}
    return RBFAdaptiveController(RBFAdaptiveConfig.from_dict(params), ctx, g=float(ship.B[1]))


def _build_parallel(params: dict[str, Any], ctx: ControlContext, ship: ShipModel) -> Controller:
    from .parallel import ParallelController

    params = dict(params)
    allowed = {"name", "selection", "actor", "adaptive"}
    for k in params:
        if k not in allowed:
            raise ConfigError(f"controller.{k}", params[k], f"unknown key for a parallel; allowed: {sorted(allowed)}")
    subs = {}
    for part, family in (("actor", "adhdp"), ("adaptive", "rbf")):
        sub = params.get(part, {})
        if not isinstance(sub, dict):
            raise ConfigError(f"controller.{part}", sub, f"must be a table of {family} options")
        sub = dict(sub)
        if sub.pop("type", family) != family:
            raise ConfigError(f"controller.{part}.type", params[part]["type"], f"must be {family!r} (or omitted)")
        sub.pop("control_period_s", None)
        subs[part] = sub
    for key, default in (("selection", "lesser"), ("name", "parallel")):
        if not isinstance(params.get(key, default), str):
            raise ConfigError(f"controller.{key}", params[key], "must be a string")
    return ParallelController(
        _build_adhdp(subs["actor"], ctx, ship),
        _build_rbf(subs["adaptive"], ctx, ship),
        ctx,
        selection=params.get("selection", "lesser"),
        name=params.get("name", "parallel"),
    )


def _build_mpc(params: dict[str, Any], ctx: ControlContext, ship: ShipModel) -> Controller:
    from ..config import config_from_mapping
    from .mpc import MPCConfig, MPCController

    params = dict(params)
    if isinstance(params.get("estimator_params"), list):
        params["estimator_params"] = tuple(params["estimator_params"])
    cfg = config_from_mapping(MPCConfig, params, "controller")
    if cfg.adaptive and cfg.estimator == "nomoto" and not cfg.estimator_params:
        from dataclasses import replace

        if "learned" not in CONTROLLER_PRESETS:
            raise ConfigError("controller.estimator_params", "()", "no shipped learned policy to take them from")
        cfg = replace(cfg, estimator_params=tuple(CONTROLLER_PRESETS["learned"][1]["params"]))
    if cfg.model == "known":
        model = ship
    elif cfg.model == "nominal-scaled":
        from ..plant.ship.particulars import scaled_paper_ship

        p = ship.particulars
        model = ShipModel(scaled_paper_ship(p.length_m, p.speed_mps))
    else:
        model = ShipModel()
    known = model is ship
    return MPCController(
        cfg,
        ctx,
        model.A,
        model.B,
        sided=getattr(model, "sided", None) if known else None,
        linearised=known and getattr(model, "source", "clarke") != "clarke",
        ship_time_s=ship.particulars.length_m / ship.particulars.speed_mps,
    )


def _build_pid_nomoto(params: dict[str, Any], ctx: ControlContext, ship: ShipModel) -> Controller:
    from ..config import config_from_mapping
    from .pid_nomoto import NomotoPIDConfig, NomotoPIDController

    return NomotoPIDController(config_from_mapping(NomotoPIDConfig, params, "controller"), ctx, ship)


def _build_lqg(params: dict[str, Any], ctx: ControlContext, ship: ShipModel) -> Controller:
    import math

    from ..plant.sea import SeaState, disturbance_from_mapping
    from .lqg import DEFAULT_LAMBDA, LQGController, keeping_model, lqg_design

    p = dict(params)
    name = p.pop("name", "lqg")
    sea = p.pop("sea", None)
    lam = p.pop("lambda", DEFAULT_LAMBDA)
    course = p.pop("course_deg", 0.0)
    sensors = p.pop("sensors", "ideal")
    hull = p.pop("hull", None)
    if p:
        k = sorted(p)[0]
        raise ConfigError(f"controller.{k}", p[k], "unknown key; allowed: name, sea, lambda, course_deg, sensors, hull")
    plant: Any = ship
    if hull is not None:  # a nonlinear hull: the sea's loads act through its own mass, the LQG on its linearisation
        from ..plant.ship.nonlinear import NonlinearHull, NonlinearShip, ship_from_mapping

        h = ship_from_mapping(hull, where="controller.hull")
        if not isinstance(h, NonlinearHull):
            raise ConfigError("controller.hull", "particulars", "must be a nonlinear hull's table (model = ...)")
        plant = NonlinearShip(h)
    if sea is None:
        raise ConfigError("controller.sea", "none", "lqg is designed for a sea: give the run a sea-state disturbance")
    sea = disturbance_from_mapping(sea, "controller.sea")
    if not isinstance(sea, SeaState):
        raise ConfigError("controller.sea", "white noise", "lqg is designed for a sea state (ss3 ... or a table)")
    if isinstance(lam, bool) or not isinstance(lam, (int, float)) or not (math.isfinite(lam) and lam > 0.0):
        raise ConfigError("controller.lambda", lam, "must be a finite number > 0 (the steering criterion's weight)")
    if isinstance(course, bool) or not isinstance(course, (int, float)) or not math.isfinite(course):
        raise ConfigError("controller.course_deg", course, "must be a finite heading [deg]")
    model = keeping_model(plant, sea, math.radians(course), sensors)
    design = lqg_design(model, float(lam), ctx.control_period_s, regularise=True)
    ctrl = LQGController(design, ctx, name)
    ctrl._table = {"sea": sea.to_dict(), "course_deg": float(course), "sensors": sensors}
    if hull is not None:
        ctrl._table["hull"] = hull
    return ctrl


def _build_policy(params: dict[str, Any], ctx: ControlContext, ship: ShipModel) -> Controller:
    from .policy import policy_from_mapping

    return policy_from_mapping(params, ctx)


def _policy_hook(spec: str, ship: ShipModel, rudder: RudderLimits, period: float | None) -> Controller | None:
    from .policy import policy_from_spec

    table = policy_from_spec(spec)
    return None if table is None else controller_from_mapping(table, ship, rudder, period)


def _build_learned(params: dict[str, Any], ctx: ControlContext, ship: ShipModel) -> Controller:
    from ..config import config_from_mapping
    from .learned import LearnedConfig, LearnedController

    params = dict(params)
    if isinstance(params.get("params"), list):
        params["params"] = tuple(params["params"])
    cfg = config_from_mapping(LearnedConfig, params, "controller")
    p = ship.particulars
    return LearnedController(cfg, ctx, p.length_m / p.speed_mps)


def _learned_hook(spec: str, ship: ShipModel, rudder: RudderLimits, period: float | None) -> Controller | None:
    """A policy file (``[frozen:]FILE.json`` of format ``adpilot-learned-policy``) as a controller."""
    frozen = spec.startswith("frozen:")
    path = spec[len("frozen:") :] if frozen else spec
    if not path.endswith(".json"):
        return None
    from .learned import policy_table

    return controller_from_mapping(policy_table(path, learning=not frozen), ship, rudder, period)


register_family("adhdp", _build_adhdp)
register_family("learned", _build_learned)
register_spec_hook(_learned_hook)
register_family("mpc", _build_mpc)
register_family("pid-nomoto", _build_pid_nomoto)
register_family("lqg", _build_lqg)
register_family("policy", _build_policy)
register_spec_hook(_policy_hook)
register_family("rbf", _build_rbf)
register_family("parallel", _build_parallel)

#: The literal reading of the paper's ADHDP (eqs 7–8, 14–15 as printed; no bias, no input scaling,
#: no warm start; learning every 0.01 s).
ADHDP_PAPER = {
    "name": "adhdp-paper",
    "warm_start": "none",
    "input_scale": [1.0, 1.0],
    "agent": {
        "critic_update": "paper",
        "actor_objective": "half-q-squared",
        "critic_bias": False,
        "actor_bias": False,
    },
}

#: ADHDP set up to learn the heading task from random weights (docs/learning.md): the
#: markov observation with √e and e/step features, the rudder rate as action, the settling utility,
#: replay with 5-step returns, twin critics and target networks with policy smoothing and a delayed
#: actor (TD3's three parts), Adam, exploration decaying over ~70 training episodes, gradient
#: clipping, a 0.5 s control period with α = 0.99 (a 50 s horizon); an odd (bias-free) actor.
ADHDP_RL = {
    "name": "adhdp-rl",
    "warm_start": "none",
    "observation": "markov",
    "include_integral": False,
    "sqrt_error": True,
    "relative_error": True,
    "utility": "settling",
    "action": "rate",
    "agent": {
        "critic_hidden": [32, 32],
        "actor_hidden": [32, 32],
        "critic_bias": True,
        "actor_bias": False,
        "alpha": 0.99,
        "optimizer": "adam",
        "critic_lr": {"initial": 1e-3, "final": 2e-4, "time_constant": 30000.0},
        "actor_lr": {"initial": 1e-3, "final": 1e-4, "time_constant": 30000.0},
        "exploration_std": {"initial": 0.3, "final": 0.0, "time_constant": 20000.0},
        "replay_size": 100000,
        "batch_size": 64,
        "learning_starts": 500,
        "n_step": 5,
        "target_tau": 0.005,
        "grad_clip": 10.0,
        "twin_critic": True,
        "policy_delay": 2,
        "target_noise": 0.2,
    },
}

_NO_LEARNING = {"actor_lr": {"initial": 0.0, "final": 0.0}, "critic_lr": {"initial": 0.0, "final": 0.0}}

CONTROLLER_PRESETS.update(
    {
        "adhdp": ("adhdp", {"name": "adhdp"}, 0.5),
        # ablations of the working variant: its warm start without learning, and no warm start
        "adhdp-frozen": ("adhdp", {"name": "adhdp-frozen", "agent": _NO_LEARNING}, 0.5),
        "adhdp-cold": ("adhdp", {"name": "adhdp-cold", "warm_start": "none"}, 0.5),
        "adhdp-paper": ("adhdp", ADHDP_PAPER, 0.01),
        "adhdp-rl": ("adhdp", ADHDP_RL, 0.5),
        "rbf": ("rbf", {"name": "rbf"}, 0.1),
        "parallel": ("parallel", {"name": "parallel", "selection": "lesser", "actor": {"name": "adhdp"}}, 0.5),
        "parallel-paper": ("parallel", {"name": "parallel-paper", "selection": "lesser", "actor": ADHDP_PAPER}, 0.01),
        # model-predictive baselines (optional extra `mpc`): the run's own model; the paper ship's model
        # whatever the ship; that nominal model identified online
        # a PID designed at run time from the ship's own Nomoto model (control/pid_nomoto.py)
        "pid-nomoto": ("pid-nomoto", {"name": "pid-nomoto", "keeping": {}}, 0.05),
        # the course-keeping limit's controller: knows the hull and the sea (control/lqg.py)
        "lqg": ("lqg", {"name": "lqg"}, 0.5),
        "mpc": ("mpc", {"name": "mpc", "model": "known", "keeping": {}}, 0.5),
        "mpc-nominal": ("mpc", {"name": "mpc-nominal", "model": "nominal"}, 0.5),
        # identifies the ship as `learned` does (the first-order Nomoto estimate in prime units)
        "mpc-adaptive": (
            "mpc",
            {"name": "mpc-adaptive", "model": "nominal", "adaptive": True, "estimator": "nomoto", "keeping": {}},
            0.5,
        ),
        # the earlier adaptive MPC: the 12 coefficients of the sampled 3-state model, from the nominal ship
        "mpc-adaptive-state": ("mpc", {"name": "mpc-adaptive-state", "model": "nominal", "adaptive": True}, 0.5),
    }
)


def _load_packaged_presets() -> None:
    """Presets shipped as files in ``adpilot/control/presets``: TOML (e.g. ``pid-tuned``), the learned policy."""
    from importlib import resources

    from .learned import CONTROL_PERIOD_S as LEARNED_PERIOD_S
    from .learned import load_policy_file

    pol = resources.files(__package__).joinpath("presets", "learned.json")
    data = None
    if pol.is_file():
        try:
            with resources.as_file(pol) as path:
                data = load_policy_file(path)
        except ConfigError:  # a damaged installation: every other controller still works, 'learned' is unknown
            data = None
    if data is not None:
        base = {"params": data["params"], "source": "adpilot/control/presets/learned.json"}
        CONTROLLER_PRESETS["learned"] = ("learned", {"name": "learned", **base, "keeping": {}}, LEARNED_PERIOD_S)
        CONTROLLER_PRESETS["learned-frozen"] = (
            "learned",
            {"name": "learned-frozen", "learning": False, **base, "keeping": {}},
            LEARNED_PERIOD_S,
        )
    for entry in resources.files(__package__).joinpath("presets").iterdir():
        if not entry.name.endswith(".toml"):
            continue
        data = tomllib.loads(entry.read_text(encoding="utf-8"))["controller"]
        data = dict(data)
        family = data.pop("type")
        period = data.pop("control_period_s", 0.01)
        CONTROLLER_PRESETS[data["name"]] = (family, data, period)


_load_packaged_presets()
