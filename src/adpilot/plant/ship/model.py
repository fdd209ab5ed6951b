"""The linear ship model as a deterministic plant, with its derived quantities.

:class:`ShipModel` owns no random state: the disturbance ``w`` of eq (27) is an input.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...errors import ConfigError
from .clarke import clarke_derivatives, state_space_closed_form
from .particulars import PAPER_SHIP, ShipParticulars

__all__ = ["Nomoto", "ShipModel", "nomoto_from_state_space"]


@dataclass(frozen=True)
class Nomoto:
    """Nomoto transfer-function parameters of r/δ.

    Second order: r/δ = K(1 + T3 s) / ((1 + T1 s)(1 + T2 s)); first order: r/δ = K/(1 + T s)
    with T = T1 + T2 - T3.

    Attributes
    ----------
    K : float
        Gain [1/s] (rad/s of yaw rate per rad of rudder). Negative for the paper's sign convention.
    T1, T2, T3 : float
        Time constants [s]; T1 is the dominant one (|T1| ≥ |T2|). For an unstable hull T1 < 0
        (and K changes sign: it is then the gain of an unstable pole, not a steady turn rate).
    T : float
        First-order time constant T1 + T2 - T3 [s].
    """

    K: float
    T1: float
    T2: float
    T3: float

    @property
    def T(self) -> float:  # noqa: N802 - Nomoto's symbol
        """First-order Nomoto time constant T = T1 + T2 - T3 [s]."""
        return self.T1 + self.T2 - self.T3


def nomoto_from_state_space(A: np.ndarray, B: np.ndarray) -> Nomoto:
    """Nomoto K, T1, T2, T3 of the sway–yaw subsystem of ``(A, B)``.

    r/δ = (b21 s + (a21 b11 - a11 b21)) / (s² - (a11 + a22) s + (a11 a22 - a12 a21)).
    """
    a11, a12, a21, a22 = A[0, 0], A[0, 1], A[1, 0], A[1, 1]
    b11, b21 = B[0], B[1]
    det = a11 * a22 - a12 * a21
    num0 = a21 * b11 - a11 * b21
    K = num0 / det
    T3 = b21 / num0
    # (1 + T1 s)(1 + T2 s) = 1 + (T1 + T2) s + T1 T2 s²
    s_sum = -(a11 + a22) / det
    s_prod = 1.0 / det
    disc = s_sum**2 - 4.0 * s_prod
    if disc < 0:  # complex time constants: report their real parts
        T1 = T2 = s_sum / 2.0
    else:
        root = math.sqrt(disc)
        T1, T2 = (s_sum + root) / 2.0, (s_sum - root) / 2.0
        if abs(T2) > abs(T1):  # T1 is the dominant time constant (negative if unstable)
            T1, T2 = T2, T1
    return Nomoto(K=float(K), T1=float(T1), T2=float(T2), T3=float(T3))


@dataclass(frozen=True)
class ShipModel:
    """Linear sway–yaw–heading model ẋ = A x + B δ + w (paper eqs 24, 27).

    Parameters
    ----------
    particulars : ShipParticulars
        Main particulars; the paper's Table 1 by default.
    """

    particulars: ShipParticulars = PAPER_SHIP
    A: np.ndarray = field(init=False, repr=False)
    B: np.ndarray = field(init=False, repr=False)
    #: Plant kind for the engines (:class:`adpilot.sim.plant.Plant`).
    kind: str = field(default="linear", init=False, repr=False)
    #: Where A and B come from: "clarke" (eqs 24–26) or e.g. "linearised kvlcc2-mmg".
    source: str = field(default="clarke", repr=False, compare=False)
    _matrices: tuple | None = field(default=None, repr=False, compare=False)
    #: A kinked nonlinear hull's one-sided linearisations ``((A, B) turning toward positive heading,
    #: (A, B) toward negative)``; None for a smooth model (the same both ways).
    sided: tuple | None = field(default=None, repr=False, compare=False)

    @classmethod
    def from_matrices(
        cls, particulars: ShipParticulars, A: np.ndarray, B: np.ndarray, source: str, sided: tuple | None = None
    ) -> ShipModel:
        """A linear model with given A (3×3 over [v, r, ψ]) and B (3,), e.g. a nonlinear hull's linearisation."""
        A = np.array(A, dtype=float).reshape(3, 3)
        B = np.array(B, dtype=float).reshape(3)
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
            raise ConfigError("ship", source, "the linear model has non-finite coefficients")
        return cls(particulars, source=source, _matrices=(A, B), sided=sided)

    def __post_init__(self) -> None:
        if self._matrices is not None:
            A, B = (np.array(x, dtype=float) for x in self._matrices)
        else:
            A, B = state_space_closed_form(self.particulars)
        A.setflags(write=False)
        B.setflags(write=False)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)

    # -- dynamics -------------------------------------------------------------------------
    def derivatives(self, x: np.ndarray, delta: float, w: np.ndarray | None = None) -> np.ndarray:
        """ẋ = A x + B δ (+ w) (eq 27). ``x`` = [v m/s, r rad/s, ψ rad], ``delta`` in rad."""
        dx = self.A @ x + self.B * delta
        if w is not None:
            dx = dx + w
        return dx

    def force_to_acceleration(self) -> np.ndarray:
        """E (3×3): (u̇, v̇, ṙ) = E (X, Y, N) for an external force [N] and moment [N m] (u̇ row zero).

        The inverse of the dimensional mass matrix of eq (24) (rigid body and Clarke's added mass):
        M = ½ρL³ [[m' − Y'_v̇, (m'x'_G − Y'_ṙ) L], [(m'x'_G − N'_v̇) L, (I'_z − N'_ṙ) L²]]. The linear
        model's speed is constant: a surge force changes nothing.
        """
        if self.source != "clarke":
            from ...errors import ConfigError

            raise ConfigError("ship", self.source, "external loads need the hull's mass matrix (a Clarke hull)")
        d = clarke_derivatives(self.particulars)
        L = self.particulars.length_m
        q = 0.5 * self.particulars.water_density_kgpm3 * L**3
        mxg = d.m * d.xg
        M = q * np.array([[d.m - d.Yv_dot, (mxg - d.Yr_dot) * L], [(mxg - d.Nv_dot) * L, (d.Iz - d.Nr_dot) * L * L]])
        E = np.zeros((3, 3))
        E[1:, 1:] = np.linalg.inv(M)
        return E

    # -- derived quantities -----------------------------------------------------------------
    @property
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A [1/s], sorted by real part (one is always 0: heading)."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.argsort(ev.real)]

    @property
    def stability_criterion(self) -> float:
        """Straight-line stability criterion C' = Y'v(N'r - m'x'G) - N'v(Y'r - m').

        The hull is straight-line (dynamically) stable iff C' > 0 (Abkowitz).
        """
        if self.source != "clarke":  # det of the sway-yaw block, in the same sign as C' (stable: > 0)
            return float(np.linalg.det(self.A[:2, :2]))
        d = clarke_derivatives(self.particulars)
        return d.Yv * (d.Nr - d.m * d.xg) - d.Nv * (d.Yr - d.m)

    @property
    def mass_matrix_positive_definite(self) -> bool:
        """True iff the prime mass matrix M' (rigid body + added mass) is positive definite.

        False means the Clarke regressions are used far outside their range (e.g. a very wide,
        deep barge): the model is then not physical, although A and B can still be computed.
        """
        if self.source != "clarke":
            return True
        d = clarke_derivatives(self.particulars)
        mxg = d.m * d.xg
        M = np.array([[d.m - d.Yv_dot, mxg - d.Yr_dot], [mxg - d.Nv_dot, d.Iz - d.Nr_dot]])
        return bool(np.all(np.linalg.eigvals(0.5 * (M + M.T)).real > 0))

    @property
    def stable(self) -> bool:
        """True iff the sway–yaw subsystem has all eigenvalues in the open left half plane."""
        ev = np.linalg.eigvals(self.A[:2, :2])
        return bool(np.all(ev.real < 0.0))

    @property
    def nomoto(self) -> Nomoto:
        """Nomoto first- and second-order parameters of r/δ."""
        return nomoto_from_state_space(self.A, self.B)

    @property
    def rudder_sign(self) -> float:
        """+1 if a positive rudder turns the ship toward positive heading, −1 otherwise.

        Taken from the rudder's *direct* effect on the yaw rate, b₂ = B[1] (the initial slope of
        r, hence the initial curvature of ψ, after a rudder step), not from the Nomoto gain K,
        whose sign flips with T1 on a directionally unstable hull.
        """
        b2 = float(self.B[1])
        if b2 == 0.0 or not math.isfinite(b2):
            raise ConfigError(
                "ship", self.particulars.to_dict(), f"the rudder has no effect on the yaw rate (b2 = {b2})"
            )
        return 1.0 if b2 > 0 else -1.0

    @property
    def steady_yaw_rate_per_deg(self) -> float:
        """Steady yaw rate per degree of rudder [(deg/s)/deg] = K (signed)."""
        return self.nomoto.K

    def turning_radius_m(self, delta_rad: float) -> float:
        """Steady turning radius V/|K δ| [m] of the linear model (inf for δ = 0 or unstable)."""
        r = abs(self.nomoto.K * delta_rad)
        if r == 0.0 or not self.stable:
            return math.inf
        return self.particulars.speed_mps / r

    def summary(self) -> dict:
        """A JSON-ready summary (the ``adpilot ship --json`` object)."""
        n = self.nomoto
        ev = self.eigenvalues
        return {
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "eigenvalues_real": ev.real.tolist(),
            "eigenvalues_imag": ev.imag.tolist(),
            "nomoto": {"K": n.K, "T": n.T, "T1": n.T1, "T2": n.T2, "T3": n.T3},
            "stable": self.stable,
            "stability_criterion": self.stability_criterion,
            "mass_matrix_positive_definite": self.mass_matrix_positive_definite,
            "steady_yaw_rate_degps_per_deg": self.steady_yaw_rate_per_deg,
            "turning_radius_m_at_35deg": self.turning_radius_m(math.radians(35.0)),
            "rudder_sign": self.rudder_sign,
            "sign_convention": "paper: positive rudder turns to "
            + ("positive" if self.rudder_sign > 0 else "negative")
            + " heading (from b2, the rudder's direct effect on the yaw rate)",
            "particulars": self.particulars.to_dict(),
            "source": self.source,
        }
