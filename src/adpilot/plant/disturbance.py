"""White-noise disturbance of eq (27), ẋ = A x + B δ + ω.

ω = [ω₁, ω₂, ω₃] is white noise with intensity σ per √s on each state (units m/s/√s,
rad/s/√s, rad/√s): over an integration step dt the simulator holds ω_k = σ ξ_k / √dt,
ξ_k ~ N(0, I), so the state's random increment has variance ≈ σ² dt and results do not depend
on dt. The generator is passed in (built from a ``SeedSequence`` by the simulator); this module
owns no random state.

The paper gives no intensity. Our default (``"default"``) is small: σ = [0.005 m/s/√s,
5e-5 rad/s/√s, 5e-5 rad/√s], which moves the Table 2 numbers by well under 1 % while making
seeds differ. ``"none"`` switches the noise off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import check_nonnegative

__all__ = ["DISTURBANCE_PRESETS", "WhiteNoise"]


@dataclass(frozen=True)
class WhiteNoise:
    """Intensities of the eq (27) white noise.

    Parameters
    ----------
    sway_mps_per_sqrt_s, yaw_rate_radps_per_sqrt_s, heading_rad_per_sqrt_s : float
        σ of ω₁, ω₂, ω₃ (≥ 0).
    name : str
        Preset name or ``"custom"``.
    """

    sway_mps_per_sqrt_s: float = 0.0
    yaw_rate_radps_per_sqrt_s: float = 0.0
    heading_rad_per_sqrt_s: float = 0.0
    name: str = "custom"

    def __post_init__(self) -> None:
        for f in ("sway_mps_per_sqrt_s", "yaw_rate_radps_per_sqrt_s", "heading_rad_per_sqrt_s"):
            check_nonnegative(f"disturbance.{f}", getattr(self, f))

    @property
    def sigma(self) -> np.ndarray:
        """σ as an array of shape (3,)."""
        return np.array([self.sway_mps_per_sqrt_s, self.yaw_rate_radps_per_sqrt_s, self.heading_rad_per_sqrt_s])

    @property
    def is_zero(self) -> bool:
        """True when all intensities are zero."""
        return not np.any(self.sigma)

    def sample(self, rng: np.random.Generator, n: int, dt: float) -> np.ndarray:
        """N samples of ω held over steps of dt: shape (n, 3), σ ξ / √dt."""
        if self.is_zero:
            return np.zeros((n, 3))
        return rng.standard_normal((n, 3)) * (self.sigma / math.sqrt(dt))

    def time_scaled(self, factor: float, speed_ratio: float) -> WhiteNoise:
        """The intensities with the same effect in ship time on a hull of time scale ``factor``.

        In the prime system (v' = v/U, r' = rL/U, t' = tU/L) white noise of intensity σ (per √s) has
        σ'_v = σ_v √(L/U)/U, σ'_r = σ_r (L/U)^{3/2}, σ'_ψ = σ_ψ √(L/U); keeping σ' gives
        σ_v × (U/U₀)/√s, σ_r × s^{-3/2}, σ_ψ × s^{-1/2} with s = (L/U)/(L₀/U₀) = ``factor`` and
        U/U₀ = ``speed_ratio`` (the paper's ship: L₀ = 180 m, U₀ = 9 m/s).
        """
        s = float(factor)
        return WhiteNoise(
            self.sway_mps_per_sqrt_s * speed_ratio / math.sqrt(s),
            self.yaw_rate_radps_per_sqrt_s * s**-1.5,
            self.heading_rad_per_sqrt_s / math.sqrt(s),
            name=self.name if s == 1.0 and speed_ratio == 1.0 else f"{self.name}@ship-time",
        )

    def to_dict(self) -> dict:
        """TOML-ready mapping."""
        return {
            "name": self.name,
            "sway_mps_per_sqrt_s": self.sway_mps_per_sqrt_s,
            "yaw_rate_radps_per_sqrt_s": self.yaw_rate_radps_per_sqrt_s,
            "heading_rad_per_sqrt_s": self.heading_rad_per_sqrt_s,
        }


DISTURBANCE_PRESETS: dict[str, WhiteNoise] = {
    "none": WhiteNoise(name="none"),
    "default": WhiteNoise(0.005, 5e-5, 5e-5, name="default"),
}
