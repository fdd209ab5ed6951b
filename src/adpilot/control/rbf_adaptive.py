r"""Adaptive RBF-network controller with a Lyapunov design (paper eqs 17–23).

The heading obeys ψ̈ = f(x) + g δ (eq 17) with f = a21 v + a22 r unknown and g a design constant.
With E = [e, ė]ᵀ, e = rin − ψ (eq 18), the control (eq 19 with f replaced by its RBF estimate,
eq 21) is

    δ = (1/g) [−f̂(E) + r̈in + Kᵀ E],    f̂ = Ŵᵀ h(E),   K = [k1, k2]ᵀ,

so that with f̂ = f the error obeys ë + k2 ė + k1 e = 0 (eq 20); s² + k2 s + k1 must be Hurwitz
(k1 > 0, k2 > 0; checked). P solves the Lyapunov equation ΛᵀP + PΛ = −I (eq 22), Λ = [[0, 1],
[−k1, −k2]]. Eq (23) is the *adaptation law*, a derivative (from V = ½EᵀPE + W̃ᵀW̃/(2φ)):

    dŴ/dt = −φ EᵀPB h(E),   B = [0, 1]ᵀ,

integrated over each control period (forward Euler) in ``learn`` (``act`` only computes δ), which
makes V̇ = −½‖E‖² ≤ 0 for an exactly representable f.

Design constant g (``g``): ``None`` takes b21 of the ship model (the instantaneous rudder
effectiveness, negative here); its sign must equal the ship's ``rudder_sign``. Only k/g and φ/g
matter. Under rudder saturation the adaptation winds up: with ``freeze_when_saturated`` (default)
it is frozen while the command exceeds the rudder limit; ``sigma`` > 0 adds σ-modification
(−σφŴ). Neither is in the paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from ..config import config_from_mapping, config_to_dict
from ..errors import ConfigError, check_finite_positive, check_int, check_nonnegative
from .base import ControlContext, Controller, Observation
from .networks import ordered_dot, rbf_features, rbf_grid_centres

__all__ = [
    "RBFAdaptiveConfig",
    "RBFAdaptiveController",
    "RBFDesign",
    "lyapunov_P",
    "rbf_adapt",
    "rbf_command",
    "rbf_input_features",
]


def lyapunov_P(k1: float, k2: float) -> np.ndarray:  # noqa: N802 - the paper's P
    """P of eq (22): ΛᵀP + PΛ = −I. Raises if s² + k2 s + k1 is not Hurwitz."""
    if not (k1 > 0 and k2 > 0):
        raise ConfigError("controller.k", [k1, k2], "s² + k2 s + k1 must be Hurwitz: k1 > 0 and k2 > 0")
    lam = np.array([[0.0, 1.0], [-k1, -k2]])
    return solve_continuous_lyapunov(lam.T, -np.eye(2))


@dataclass(frozen=True)
class RBFAdaptiveConfig:
    """Options of the adaptive RBF controller.

    Parameters
    ----------
    k : tuple of float
        (k1, k2) of eq (20) [1/s², 1/s]; default (0.08, 0.52) (paper-reading §4: close to the
        paper's adaptive ADHDP column with an unlimited rudder).
    k_limited : tuple of float
        (k1, k2) used with a limited rudder (default (0.0074, 0.148): the ``pid-fast`` PD law
        times |b21|).
    phi : float
        Adaptation gain φ of eq (23) (default 1e-5; a textbook φ = 1 would command ~10⁴° of rudder).
    g : float or None
        Design constant of eq (19) [rad/s² per rad]; None = b21 of the ship.
    n_centres : int
        Centres per input dimension (a regular grid over the scaled box [−1, 1]²).
    width : float
        b_j of every Gaussian in scaled units.
    input_scale : tuple of float
        (e_scale rad, ė_scale rad/s) for the RBF input.
    freeze_when_saturated : bool
        Freeze adaptation while |δ| exceeds the rudder limit (anti-windup; not in the paper).
    sigma : float
        σ-modification gain (0 = off, paper).
    name : str
    """

    k: tuple[float, float] = (0.08, 0.52)
    k_limited: tuple[float, float] = (0.0074, 0.148)
    phi: float = 1e-5
    g: float | None = None
    n_centres: int = 5
    width: float = 0.5
    input_scale: tuple[float, float] = (math.pi / 2, 0.05)
    freeze_when_saturated: bool = True
    sigma: float = 0.0
    name: str = "rbf"

    def __post_init__(self) -> None:
        for name in ("k", "k_limited"):
            v = getattr(self, name)
            if len(v) != 2:
                raise ConfigError(f"controller.{name}", v, "must be [k1, k2]")
            lyapunov_P(*v)
        check_nonnegative("controller.phi", self.phi)
        if self.g is not None:
            if (
                isinstance(self.g, bool)
                or not isinstance(self.g, (int, float))
                or not math.isfinite(self.g)
                or self.g == 0
            ):
                raise ConfigError("controller.g", self.g, "must be a finite non-zero number (or omitted: b21)")
        check_int("controller.n_centres", self.n_centres, 1, 50)
        check_finite_positive("controller.width", self.width)
        for i, v in enumerate(self.input_scale):
            check_finite_positive(f"controller.input_scale[{i}]", v)
        check_nonnegative("controller.sigma", self.sigma)

    def to_dict(self) -> dict[str, Any]:
        """TOML/JSON-ready mapping."""
        return config_to_dict(self)

    @classmethod
    def from_dict(cls, data: Any) -> RBFAdaptiveConfig:
        """Build from a mapping (unknown keys rejected)."""
        return config_from_mapping(cls, data, "controller")


class RBFDesign(NamedTuple):
    """The resolved constants of one adaptive RBF controller (SI; see the module docstring).

    ``pb`` = (P·B)ᵀ = the second column of P (eq 22); ``u_max`` = the rudder's angle limit [rad].
    """

    k1: float
    k2: float
    g: float
    phi: float
    sigma: float
    pb0: float
    pb1: float
    centres: np.ndarray
    width: float
    e_scale: float
    edot_scale: float
    u_max: float
    freeze_when_saturated: bool


def rbf_input_features(d: RBFDesign, e: float, e_dot: float) -> np.ndarray:
    """h(E) of eq (21) on the scaled error [e/e_scale, ė/ė_scale]."""
    x = np.array([e / d.e_scale, e_dot / d.edot_scale])
    return rbf_features(x, d.centres, np.full(d.centres.shape[0], d.width))


def rbf_command(d: RBFDesign, W: np.ndarray, h: np.ndarray, e: float, e_dot: float) -> tuple[float, float]:
    """Rudder δ of eq (19) with f̂ = Ŵᵀh (eq 21). Returns ``(delta, f_hat)``."""
    f_hat = ordered_dot(W, h)
    return (-f_hat + d.k1 * e + d.k2 * e_dot) / d.g, f_hat


def rbf_adapt(
    d: RBFDesign, W: np.ndarray, h: np.ndarray, e: float, e_dot: float, delta: float, dt: float
) -> np.ndarray:
    """Ŵ after integrating eq (23) (forward Euler over ``dt``), or Ŵ unchanged while frozen.

    dŴ/dt = −φ EᵀPB h − σφŴ; frozen while |δ| > u_max if ``freeze_when_saturated``.
    """
    if d.freeze_when_saturated and abs(delta) > d.u_max:
        return W
    s = e * d.pb0 + e_dot * d.pb1  # EᵀPB
    return W + dt * (-d.phi * s * h - d.sigma * d.phi * W)


class RBFAdaptiveController(Controller):
    """Adaptive RBF controller (see module docstring)."""

    family = "rbf"

    def __init__(self, config: RBFAdaptiveConfig, context: ControlContext, g: float) -> None:
        super().__init__(context)
        self.cfg = config
        self.name = config.name
        if config.g is not None:
            g = config.g
        if math.copysign(1.0, g) != context.rudder_sign:
            raise ConfigError(
                "controller.g", g, f"its sign must match the ship's rudder_sign ({context.rudder_sign:+g})"
            )
        self.g = float(g)
        self.k1, self.k2 = config.k if math.isinf(context.max_rudder_rad) else config.k_limited
        self.P = lyapunov_P(self.k1, self.k2)
        self.pb = self.P @ np.array([0.0, 1.0])
        n = config.n_centres
        self.centres = rbf_grid_centres([-1.0, -1.0], [1.0, 1.0], n) if n > 1 else np.zeros((1, 2))
        self.W = np.zeros(self.centres.shape[0])
        self.reset_on_simulate = True
        self.last_f_hat = 0.0
        self.design = RBFDesign(
            self.k1,
            self.k2,
            self.g,
            float(config.phi),
            float(config.sigma),
            float(self.pb[0]),
            float(self.pb[1]),
            self.centres,
            float(config.width),
            float(config.input_scale[0]),
            float(config.input_scale[1]),
            float(context.max_rudder_rad),
            bool(config.freeze_when_saturated),
        )

    def reset(self, rng: np.random.Generator | None = None) -> None:  # noqa: D102
        self.W = np.zeros(self.centres.shape[0])

    def act(self, obs: Observation) -> float:  # noqa: D102
        h = rbf_input_features(self.design, obs.error, obs.error_rate)
        delta, self.last_f_hat = rbf_command(self.design, self.W, h, obs.error, obs.error_rate)
        return delta

    def learn(self, prev_obs: Observation, applied_rudder: float, utility: float, obs: Observation) -> dict:  # noqa: D102
        # eq (23) over the period that just ended, with the error and the command of its start
        d = self.design
        h = rbf_input_features(d, prev_obs.error, prev_obs.error_rate)
        delta, _ = rbf_command(d, self.W, h, prev_obs.error, prev_obs.error_rate)
        self.W = rbf_adapt(d, self.W, h, prev_obs.error, prev_obs.error_rate, delta, self.context.control_period_s)
        return {}

    def lyapunov_value(self, e: float, e_dot: float, w_tilde: np.ndarray) -> float:
        """V = ½EᵀPE + W̃ᵀW̃/(2φ)."""
        E = np.array([e, e_dot])
        return float(0.5 * E @ self.P @ E + (w_tilde @ w_tilde) / (2 * self.cfg.phi))

    def config(self) -> dict:  # noqa: D102
        d = self.cfg.to_dict()
        d["type"] = self.family
        d["g_resolved"] = self.g
        d["control_period_s"] = self.context.control_period_s
        return d

    def state_dict(self) -> dict[str, np.ndarray]:  # noqa: D102
        return {"W": self.W.copy()}

    def expected_shapes(self) -> dict[str, tuple[int, ...]]:
        """Shapes of :meth:`state_dict`."""
        return {"W": self.W.shape}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:  # noqa: D102
        if set(state) != {"W"}:
            raise ConfigError("state", sorted(state), "an rbf controller has exactly one array, W")
        W = np.asarray(state["W"], dtype=float)
        if W.shape != self.W.shape or not np.all(np.isfinite(W)):
            raise ConfigError("state.W", W.shape, f"must be finite with shape {self.W.shape}")
        self.W = W.copy()
