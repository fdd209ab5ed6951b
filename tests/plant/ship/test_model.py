import math

import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

from adpilot.plant.ship import (
    PAPER_SHIP,
    ShipModel,
    ShipParticulars,
    clarke_derivatives,
    state_space_closed_form,
    state_space_dimensional,
)

# paper-reading.md §1, checked values (about 7 figures)
A_REF = np.array([[-0.03031305, -1.922150, 0], [-0.001344677, -0.1030762, 0], [0, 1, 0]])
B_REF = np.array([0.09595095, -0.003695479, 0])


def test_paper_ship_matches_checked_values():
    d = clarke_derivatives(PAPER_SHIP)
    assert d.m == pytest.approx(0.01028807, rel=1e-6)
    assert d.Iz == pytest.approx(6.430041e-4, rel=1e-6)
    m = ShipModel()
    np.testing.assert_allclose(m.A, A_REF, rtol=2e-6, atol=0)
    np.testing.assert_allclose(m.B, B_REF, rtol=2e-6, atol=0)
    ev = np.sort(m.eigenvalues.real)
    np.testing.assert_allclose(ev, [-0.1292110, -0.004178310, 0.0], rtol=1e-6, atol=1e-12)
    n = m.nomoto
    assert n.K == pytest.approx(-0.44647, rel=1e-4)
    assert n.T1 == pytest.approx(239.33, rel=1e-4)
    assert n.T2 == pytest.approx(7.7393, rel=1e-4)
    assert n.T3 == pytest.approx(15.331, rel=1e-4)
    assert n.T == pytest.approx(n.T1 + n.T2 - n.T3)
    assert m.stable and m.stability_criterion > 0


def test_sign_convention_positive_rudder_turns_to_negative_heading():
    m = ShipModel()
    assert m.B[0] > 0 and m.B[1] < 0 and m.nomoto.K < 0
    assert m.rudder_sign == -1.0


def test_nomoto_matches_scipy_transfer_function():
    m = ShipModel()
    num, den = scipy.signal.ss2tf(m.A[:2, :2], m.B[:2, None], np.array([[0.0, 1.0]]), np.zeros((1, 1)))
    n = m.nomoto
    # K (1 + T3 s) / (T1 T2 s² + (T1 + T2) s + 1), normalised to a monic denominator
    k = 1.0 / (n.T1 * n.T2)
    np.testing.assert_allclose(den, [1.0, (n.T1 + n.T2) * k, k], rtol=1e-10)
    np.testing.assert_allclose(num[0][-2:], [n.K * n.T3 * k, n.K * k], rtol=1e-10)


def test_steady_turn_and_radius():
    m = ShipModel()
    delta = math.radians(-5.0)
    # steady state of the sway-yaw subsystem: 0 = A2 x + B2 δ
    x = np.linalg.solve(m.A[:2, :2], -m.B[:2] * delta)
    assert x[1] == pytest.approx(m.nomoto.K * delta, rel=1e-12)
    assert m.steady_yaw_rate_per_deg == pytest.approx(m.nomoto.K)
    assert m.turning_radius_m(delta) == pytest.approx(PAPER_SHIP.speed_mps / abs(x[1]))
    assert m.turning_radius_m(0.0) == math.inf


ships = st.builds(
    lambda L, bl, tb, cb, disp_frac, V, ar, xg, rg: ShipParticulars(
        length_m=L,
        beam_m=L * bl,
        draught_m=L * bl * tb,
        block_coefficient=cb,
        displacement_m3=disp_frac * cb * L * (L * bl) * (L * bl * tb),
        speed_mps=V,
        rudder_area_m2=ar * L * L * bl * tb,
        xg_m=xg * L,
        radius_of_gyration_m=rg * L,
    ),
    L=st.floats(5.0, 250.0),  # with B/L ≤ 0.25 and T/B ≤ 0.6: T ≤ 37.5 m, inside the plausible range
    bl=st.floats(0.08, 0.25),
    tb=st.floats(0.2, 0.6),
    cb=st.floats(0.35, 1.0),
    disp_frac=st.floats(0.8, 1.2),
    V=st.floats(0.5, 20.0),
    ar=st.floats(0.005, 0.04),
    xg=st.floats(-0.05, 0.05),
    rg=st.floats(0.15, 0.35),
)


@settings(max_examples=300, deadline=None)
@given(ships)
def test_two_constructions_agree(ship):
    A1, B1 = state_space_closed_form(ship)
    A2, B2 = state_space_dimensional(ship)
    scale_a = np.abs(A1).max()
    scale_b = np.abs(B1).max()
    assert np.abs(A1 - A2).max() <= 1e-10 * scale_a
    assert np.abs(B1 - B2).max() <= 1e-10 * scale_b
    # entry by entry, relative
    for i, j in [(0, 0), (0, 1), (1, 0), (1, 1)]:
        assert A1[i, j] == pytest.approx(A2[i, j], rel=1e-10)
    assert B1[0] == pytest.approx(B2[0], rel=1e-10)
    assert B1[1] == pytest.approx(B2[1], rel=1e-10)


@settings(max_examples=200, deadline=None)
@given(ships)
def test_stability_criterion_agrees_with_eigenvalues(ship):
    m = ShipModel(ship)
    c = m.stability_criterion
    if abs(c) < 1e-12 or not m.mass_matrix_positive_definite:
        return  # the theorem needs a positive-definite mass matrix
    assert m.stable == (c > 0)


def test_mass_matrix_check_flags_regressions_out_of_range():
    wide_barge = ShipParticulars(
        length_m=5.0,
        beam_m=1.40625,
        draught_m=1.0546875,
        block_coefficient=0.5,
        displacement_m3=3.7078857421875,
        speed_mps=1.0,
        rudder_area_m2=0.1648,
        radius_of_gyration_m=1.25,
    )
    assert not ShipModel(wide_barge).mass_matrix_positive_definite
    assert ShipModel().mass_matrix_positive_definite


def test_unstable_hull_is_reported_not_refused():
    # paper-reading.md §1: taking the mass as ρ·Cb·L·B·T makes the ship unstable
    p = PAPER_SHIP
    vol = p.block_coefficient * p.length_m * p.beam_m * p.draught_m
    m = ShipModel(ShipParticulars(**{**p.to_dict(), "displacement_m3": vol}))
    assert not m.stable
    assert m.stability_criterion < 0
    assert m.nomoto.T1 < 0
    assert m.summary()["stable"] is False
    assert m.turning_radius_m(0.1) == math.inf


def test_mass_sensitivity_of_K():
    # "1 % of mass moves K by about 13 %"
    p = PAPER_SHIP
    k0 = ShipModel(p).nomoto.K
    k1 = ShipModel(ShipParticulars(**{**p.to_dict(), "displacement_m3": 1.01 * p.displacement_m3})).nomoto.K
    assert 0.08 < abs(k1 / k0 - 1) < 0.2
