"""The MMG hull (KVLCC2) against an independent computation from Yasukawa & Yoshimura (2015).

The reference here is written from the paper's equations again, in another form: the forces as
dimensional expressions in the drift angle β and the dimensional yaw rate, the motion as the 3×3
mass matrix of eq (4) solved by ``numpy.linalg.solve``, the rudder as a continuous ramp, integrated
by SciPy's adaptive RK45 (events at the headings that end a trial). It shares no code with
:mod:`adpilot.plant.ship.mmg` or the trials beyond the coefficient tables.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from adpilot.experiments.trials import run_trials
from adpilot.plant.actuator import RUDDER_PRESETS, RudderLimits
from adpilot.plant.ship.mmg import KVLCC2_MMG, KVLCC2_PARTICULARS, mmg_rates, self_propulsion_rps
from adpilot.plant.ship.nonlinear import NonlinearShip, nonlinear_hull

P = KVLCC2_PARTICULARS
C = KVLCC2_MMG


class Reference:
    """Y&Y eqs 4-26, dimensional, state (u, v_m, r)."""

    def __init__(self, p, c, n_p):
        self.p, self.c, self.n = p, c, n_p
        rho, L, d = p["water_density_kgpm3"], p["length_m"], p["draught_m"]
        m = rho * p["displacement_m3"]
        half = 0.5 * rho * L**2 * d
        mx, my, Jz = c["mx"] * half, c["my"] * half, c["Jz"] * half * L**2
        xG = p["xg_m"]
        IzG = m * p["radius_of_gyration_m"] ** 2
        self.M = np.array([[m + mx, 0.0, 0.0], [0.0, m + my, xG * m], [0.0, xG * m, IzG + xG**2 * m + Jz]])
        self.m, self.mx, self.my, self.xG = m, mx, my, xG

    def forces(self, u, vm, r, delta):
        p, c = self.p, self.c
        rho, L, d = p["water_density_kgpm3"], p["length_m"], p["draught_m"]
        U = math.hypot(u, vm)
        beta = math.atan(-vm / u)
        v_, r_ = -math.sin(beta), r * L / U  # v' = v_m / U = -sin(beta)
        q = 0.5 * rho * L * d * U**2
        XH = q * (-c["R0"] + c["Xvv"] * v_**2 + c["Xvr"] * v_ * r_ + c["Xrr"] * r_**2 + c["Xvvvv"] * v_**4)
        terms = (("v", 1, 0), ("r", 0, 1), ("vvv", 3, 0), ("vvr", 2, 1), ("vrr", 1, 2), ("rrr", 0, 3))
        YH = q * sum(c["Y" + k] * v_**i * r_**j for k, i, j in terms)
        NH = q * L * sum(c["N" + k] * v_**i * r_**j for k, i, j in terms)
        # propeller: the wake fraction in the drift at the propeller
        bP = beta - c["xP"] * r_
        c2 = c["C2_plus"] if bP > 0 else c["C2_minus"]
        wP = 1.0 - (1.0 - c["wP0"]) * (1.0 + (1.0 - math.exp(-c["C1"] * abs(bP))) * (c2 - 1.0))
        D = p["propeller_diameter_m"]
        J = u * (1.0 - wP) / (self.n * D)
        KT = c["k0"] + c["k1"] * J + c["k2"] * J**2
        XP = (1.0 - c["tP"]) * rho * self.n**2 * D**4 * KT
        # rudder: effective inflow and normal force
        eta = D / p["rudder_span_m"]
        uP = u * (1.0 - wP)
        uR = (
            c["epsilon"]
            * uP
            * math.sqrt(eta * (1 + c["kappa"] * (math.sqrt(1 + 8 * KT / (math.pi * J**2)) - 1)) ** 2 + 1 - eta)
        )
        bR = beta - c["lR"] * r_
        vR = U * (c["gammaR_plus"] if bR > 0 else c["gammaR_minus"]) * bR
        aR = delta - math.atan(vR / uR)
        FN = 0.5 * rho * p["rudder_area_m2"] * (uR**2 + vR**2) * c["f_alpha"] * math.sin(aR)
        xR, xH = c["xR"] * L, c["xH"] * L
        XR = -(1 - c["tR"]) * FN * math.sin(delta)
        YR = -(1 + c["aH"]) * FN * math.cos(delta)
        NR = -(xR + c["aH"] * xH) * FN * math.cos(delta)
        return XH + XP + XR, YH + YR, NH + NR

    def rates(self, u, vm, r, delta):
        X, Y, N = self.forces(u, vm, r, delta)
        m, mx, my, xG = self.m, self.mx, self.my, self.xG
        rhs = np.array([X + (m + my) * vm * r + xG * m * r**2, Y - (m + mx) * u * r, N - xG * m * u * r])
        return np.linalg.solve(self.M, rhs)

    def rhs(self, delta_of_t):
        def f(t, y):
            u, vm, r, psi, _x, _yy = y
            du, dv, dr = self.rates(u, vm, r, delta_of_t(t))
            return [du, dv, dr, r, u * math.cos(psi) - vm * math.sin(psi), u * math.sin(psi) + vm * math.cos(psi)]

        return f


def _ref():
    n = brentq(lambda n: Reference(P, C, n).forces(P["speed_mps"], 0.0, 0.0, 0.0)[0], 0.1, 20.0, xtol=1e-14)
    return Reference(P, C, n), n


def test_self_propulsion_point_solved_closed_form_matches_a_root_search():
    _, n = _ref()
    assert self_propulsion_rps(P, C) == pytest.approx(n, rel=1e-10)
    hull = nonlinear_hull("kvlcc2-mmg")
    assert hull.rps == pytest.approx(n, rel=1e-10)
    ud, vd, rd = mmg_rates(hull.packed(), P["speed_mps"], 0.0, 0.0, 0.0)
    assert abs(ud) < 1e-12 and vd == 0.0 and rd == 0.0  # straight and steady: the ship neither speeds up nor slows


def test_wake_fraction_at_zero_drift_is_wP0_and_the_rudder_arm_is_in_ship_lengths():
    # the pitfalls of open transcriptions: a precedence error in the C1/C2 formula gives w_P ≈ 0.09 at
    # beta_P = 0; x_R entered as -0.5 instead of -0.5 L makes the rudder's yaw moment ~L times too small
    hull = nonlinear_hull("kvlcc2-mmg")
    c = hull.packed()
    ref, _ = _ref()
    u = P["speed_mps"]
    for delta in (0.05, -0.2, 0.6):
        ud, vd, rd = mmg_rates(c, u, 0.0, 0.0, delta)
        assert np.allclose([ud, vd, rd], ref.rates(u, 0.0, 0.0, delta), rtol=1e-10, atol=1e-14)
    # the rudder moment: N_R / Y_R = (x_R + a_H x_H) / (1 + a_H), in metres
    _, Y, N = ref.forces(u, 0.0, 0.0, 0.1)
    _, Y0, N0 = ref.forces(u, 0.0, 0.0, 0.0)
    arm = (N - N0) / (Y - Y0)
    assert arm == pytest.approx((C["xR"] + C["aH"] * C["xH"]) / (1 + C["aH"]) * P["length_m"], rel=1e-12)
    assert arm < -0.4 * P["length_m"]


@pytest.mark.parametrize(
    "state", [(7.9, 0.0, 0.0, 0.0), (7.0, -0.8, 0.004, 0.3), (5.0, 1.2, -0.01, -0.6), (3.1, -1.1, 0.008, 0.61)]
)
def test_rates_equal_the_reference_equations(state):
    hull = nonlinear_hull("kvlcc2-mmg")
    ref, _ = _ref()
    got = mmg_rates(hull.packed(), *state)
    assert np.allclose(got, ref.rates(*state), rtol=1e-9, atol=1e-15)


def _ref_turn(ref, rate, delta_max, t_end):
    def delta(t):
        return min(rate * t, delta_max)

    def at(angle):
        ev = lambda t, y: y[3] - angle  # noqa: E731
        ev.terminal = angle > math.pi
        return ev

    sol = solve_ivp(
        ref.rhs(delta), (0.0, t_end), [P["speed_mps"], 0, 0, 0, 0, 0], rtol=1e-10, atol=1e-10,
        events=[at(math.pi / 2), at(math.pi), at(2.5 * math.pi)], dense_output=True, max_step=2.0,
    )  # fmt: skip
    y90, y180 = sol.y_events[0][0], sol.y_events[1][0]
    yend = sol.y_events[2][0]
    return {
        "advance_m": y90[4],
        "transfer_m": y90[5],
        "tactical_diameter_m": y180[5],
        "steady_speed_mps": math.hypot(yend[0], yend[1]),
        "steady_yaw_rate_degps": math.degrees(yend[2]),
    }


@pytest.mark.slow
def test_turning_circle_agrees_with_the_independent_computation_to_1_percent():
    ref, _ = _ref()
    rud = RUDDER_PRESETS["solas"]
    res = run_trials(NonlinearShip(nonlinear_hull("kvlcc2-mmg")), rud, name="kvlcc2-mmg")
    got = {r.name: r.measures for r in res.runs}["turning-35"]
    want = _ref_turn(ref, rud.max_rate_radps, rud.max_angle_rad, 5000.0)
    for k, v in want.items():
        assert got[k] == pytest.approx(v, rel=0.01), k
    # the numbers of the docs (docs/nonlinear.md): a real tanker's turn, not the linear model's
    assert 2.9 < got["advance_L"] < 3.2 and 3.0 < got["tactical_diameter_L"] < 3.3
    assert 0.3 < got["steady_speed_ratio"] < 0.5  # speed loss in the turn


def _ref_zigzag(ref, rate, angle, execute):
    """Integrate segment by segment, the rudder reversing when the heading passes ±execute."""
    y = np.array([P["speed_mps"], 0, 0, 0, 0, 0], float)
    t, d0, sign, peaks = 0.0, 0.0, 1.0, []
    for _ in range(3):
        target = sign * angle

        def delta(tt, t0=t, d_start=d0, tgt=target):
            step = rate * (tt - t0)
            return min(d_start + step, tgt) if tgt > d_start else max(d_start - step, tgt)

        ev = lambda tt, yy, s=sign: s * (yy[3] - s * execute)  # noqa: E731
        ev.terminal, ev.direction = True, 1.0
        peak = lambda tt, yy: yy[2]  # noqa: E731
        sol = solve_ivp(ref.rhs(delta), (t, t + 5000.0), y, rtol=1e-10, atol=1e-10, events=[ev, peak], max_step=1.0)
        if peaks or t > 0:
            # the extremum of this segment: where r = 0 (the heading turns back)
            ext = [yy[3] for yy in sol.y_events[1]]
            peaks.append(max(abs(e) for e in ext) - execute if ext else math.nan)
        t, y = sol.t_events[0][0], sol.y_events[0][0]
        d0, sign = delta(t), -sign
    return peaks


@pytest.mark.slow
def test_zigzag_overshoots_agree_with_the_independent_computation_to_1_percent():
    ref, _ = _ref()
    rud = RudderLimits.from_deg(35.0, 2.32, name="solas")
    res = run_trials(NonlinearShip(nonlinear_hull("kvlcc2-mmg")), rud, dt=0.05, name="kvlcc2-mmg")
    got = {r.name: r.measures for r in res.runs}
    for name, a in (("zigzag-10", 10.0), ("zigzag-20", 20.0)):
        want = _ref_zigzag(ref, rud.max_rate_radps, math.radians(a), math.radians(a))
        assert got[name]["first_overshoot_deg"] == pytest.approx(math.degrees(want[0] + math.radians(a)) - a, rel=0.01)
        assert got[name]["second_overshoot_deg"] == pytest.approx(math.degrees(want[1] + math.radians(a)) - a, rel=0.01)
    assert all(c["met"] for c in res.criteria)  # every IMO MSC.137(76) criterion


@pytest.mark.slow
def test_model_and_full_scale_are_froude_similar():
    full = run_trials(NonlinearShip(nonlinear_hull("kvlcc2-mmg")), RUDDER_PRESETS["solas"])
    lam = 7.0 / 320.0
    l7_rudder = RudderLimits.from_deg(35.0, 2.32 / math.sqrt(lam), name="solas-l7")
    model = run_trials(NonlinearShip(nonlinear_hull("kvlcc2-mmg-l7")), l7_rudder)
    for a, b in zip(full.runs, model.runs, strict=True):
        for k in (
            "advance_L",
            "tactical_diameter_L",
            "first_overshoot_deg",
            "second_overshoot_deg",
            "steady_speed_ratio",
        ):
            if k in a.measures:
                assert a.measures[k] == pytest.approx(b.measures[k], rel=1e-6), (a.name, k)
    assert nonlinear_hull("kvlcc2-mmg-l7").rps == pytest.approx(nonlinear_hull("kvlcc2-mmg").rps / math.sqrt(lam))


def test_linearisation_matches_the_small_rudder_response():
    """Central differences average the two sides of the MMG rudder's kink at beta = 0 (gamma_R 0.395 /
    0.640): the mean of the +0.5° and -0.5° responses matches the linear model to 1 %; one side alone
    differs by up to ~6 % (docs/nonlinear.md)."""
    from adpilot.plant.integrate import rk4_step

    for name in ("kvlcc2-mmg", "mariner-nl"):
        plant = NonlinearShip(nonlinear_hull(name))
        lin = plant.linearised
        _v0, d0 = plant.trim
        dd = math.radians(0.5)
        dt = 0.5
        ends = []
        for s in (1.0, -1.0):
            x = plant.initial_state(0.0)
            for _ in range(int(40.0 / dt)):
                x = rk4_step(lambda xx, uu, p=plant: p.derivatives(xx, uu), x, d0 + s * dd, dt)
            ends.append(x)
        xl = np.zeros(3)
        for _ in range(int(40.0 / dt)):
            xl = rk4_step(lambda xx, uu, m=lin: m.A @ xx + m.B * uu, xl, dd, dt)
        mean = 0.5 * (ends[0] - ends[1])
        assert mean[1] == pytest.approx(xl[1], rel=0.01), name  # the yaw rate after 40 s
        assert mean[2] == pytest.approx(xl[2], rel=0.01), name
        assert ends[0][1] == pytest.approx(xl[1], rel=0.08), name


def test_mariner_linearisation_equals_its_coefficients():
    # at the trim the Mariner's B is (m33 Yd - m23 Nd, m22 Nd - m32 Yd) U^2/L/det (and /L again for r)
    from adpilot.plant.ship.abkowitz import MARINER_COEFFICIENTS as c

    plant = NonlinearShip(nonlinear_hull("mariner-nl"))
    U, L = 7.7175, 160.93
    m22, m23, m32, m33 = (
        c["m"] - c["Yvdot"],
        c["m"] * c["xG"] - c["Yrdot"],
        c["m"] * c["xG"] - c["Nvdot"],
        c["Iz"] - c["Nrdot"],
    )
    det = m22 * m33 - m23 * m32
    B = plant.linearised.B
    assert B[0] == pytest.approx((m33 * c["Yd"] - m23 * c["Nd"]) * U**2 / L / det, rel=2e-3)
    assert B[1] == pytest.approx((m22 * c["Nd"] - m32 * c["Yd"]) * U**2 / L**2 / det, rel=2e-3)
    assert (
        plant.rudder_sign == -1.0
        and nonlinear_hull("kvlcc2-mmg")
        and NonlinearShip(nonlinear_hull("kvlcc2-mmg")).rudder_sign == 1.0
    )
    v0, d0 = plant.trim
    assert np.allclose(plant.rates(U, v0, 0.0, d0)[1:], 0.0, atol=1e-12) and 0.0 < d0 < math.radians(2.0)


def test_one_sided_linearisations_average_to_the_central_one():
    mmg = NonlinearShip(nonlinear_hull("kvlcc2-mmg")).linearised
    (Ap, Bp), (Am, Bm) = mmg.sided
    # a kink: the sides differ by several percent in the yaw damping, their mean is the central difference
    assert abs(Ap[1, 1] - Am[1, 1]) > 0.03 * abs(mmg.A[1, 1])
    np.testing.assert_allclose(0.5 * (Ap + Am), mmg.A, rtol=1e-3, atol=1e-9)
    np.testing.assert_allclose(0.5 * (Bp + Bm), mmg.B, rtol=1e-3, atol=1e-12)
    mariner = NonlinearShip(nonlinear_hull("mariner-nl")).linearised  # a smooth model: one linearisation
    for A, B in mariner.sided:
        np.testing.assert_allclose(A, mariner.A, rtol=1e-3, atol=1e-9)
        np.testing.assert_allclose(B, mariner.B, rtol=1e-3, atol=1e-12)


def test_mpc_predicts_each_leg_with_the_linearisation_of_its_side():
    from adpilot.control.base import Observation
    from adpilot.control.mpc import foh_model
    from adpilot.sim import RunSpec

    lin = NonlinearShip(nonlinear_hull("kvlcc2-mmg")).linearised
    ctrl = RunSpec.create("mpc", ship="kvlcc2-mmg", rudder="solas", dt_s=0.1, time_scale="ship").build_controller()
    T = ctrl.context.control_period_s
    for step, (A, B) in ((math.radians(-30.0), lin.sided[1]), (math.radians(20.0), lin.sided[0])):
        ctrl.act(
            Observation(
                0.0,
                0.0,
                0.0,
                0.0,
                step,
                0.0,
                step,
                0.0,
            )
        )
        F, _, _ = ctrl._model()
        np.testing.assert_allclose(F, foh_model(A, B, T)[0])
    # on the linear plant (no sides) the MPC is unchanged
    paper = RunSpec.create("mpc", rudder="fast").build_controller()
    assert paper.sided_models is None
