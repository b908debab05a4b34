"""Hover load limits (thesis Section 4.3.2, Fig. 4.2) on the Hummingbird of the thesis."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.figure import Figure

from lab.analysis import load_limits as ll
from lab.model.airframe import Rotor
from lab.model.equilibrium import hover_trim
from lab.model.mass_properties import MassProperties
from lab.schema.airframe import load_airframe
from tests.tolerance import roundoff

G = 9.81
J_CG = (2e-3, 2e-3, 4e-3)


@pytest.fixture(scope="module")
def rotor() -> Rotor:
    return load_airframe("hummingbird").rotor


@pytest.fixture(scope="module")
def grid(rotor: Rotor) -> np.ndarray:
    return np.linspace(-0.09, 0.09, 61)  # a little beyond the band closing at 0.0835 m


@pytest.fixture(scope="module")
def numeric(rotor: Rotor, grid: np.ndarray) -> ll.LoadLimitMap:
    return ll.max_mass_map(rotor, grid, grid, G)


def vehicle(m: float, rx: float, ry: float, rz: float = 0.0) -> MassProperties:
    return MassProperties.from_cg_inertia(m, (rx, ry, rz), J_CG)


def bisection_tol(rotor: Rotor) -> float:
    """How far a bisected mass may be off [kg]: ``max_mass_map`` halves brackets inside
    (0, 4 F_max / g] until they are ``rtol = 1e-12`` of their width; the margin's own
    round-off moves the crossing far less (its slope is g / 4 per kg)."""
    return 4.0 * rotor.F_max / G * 1e-12


def test_hummingbird_numbers_of_the_thesis(rotor: Rotor) -> None:
    assert (rotor.arm_length, rotor.k_f, rotor.omega_min, rotor.omega_max) == (
        0.175,
        6.11e-8,
        1200.0,
        7800.0,
    )
    # centre of Fig. 4.2: all four rotors at F_max, 4 * 6.11e-8 * 7800^2 / 9.81 = 1.516 kg
    _, m_max = ll.mass_limits_closed_form(rotor, 0.0, 0.0, G)
    exact = roundoff(1.0, 8)  # a few products and one division
    assert float(m_max) == pytest.approx(4 * 6.11e-8 * 7800**2 / 9.81, rel=exact, abs=0)
    assert float(m_max) == pytest.approx(1.516, abs=5e-4)  # as printed, three decimals
    # the band of hoverable masses closes at rho* = l (F_max - F_min) / (2 (F_max + F_min))
    F_lo, F_hi = rotor.F_min, rotor.F_max
    rho = rotor.arm_length * (F_hi - F_lo) / (2 * (F_hi + F_lo))
    assert ll.max_cg_offset(rotor) == pytest.approx(rho, rel=exact, abs=0)
    assert ll.max_cg_offset(rotor) == pytest.approx(0.08345, abs=5e-6)  # as the lab prints it


def test_trim_forces_follow_the_derived_formula(rotor: Rotor) -> None:
    # F1,3 = m g (1/4 +- r_x / (2 l)), F2,4 = m g (1/4 +- r_y / (2 l)); a CG forward (r_x > 0)
    # loads the front rotor 1, a CG to the left (r_y > 0) the left rotor 2. r_z plays no part.
    m, rx, ry, l = 0.8, 0.03, -0.02, rotor.arm_length
    trim = hover_trim(vehicle(m, rx, ry, 0.04), rotor, G)
    mg = m * G
    expected = mg * np.array(
        [0.25 + rx / (2 * l), 0.25 + ry / (2 * l), 0.25 - rx / (2 * l), 0.25 - ry / (2 * l)]
    )
    np.testing.assert_allclose(trim.forces, expected, rtol=0, atol=roundoff(mg, 16))


def test_numeric_map_equals_closed_form(rotor: Rotor, grid: np.ndarray, numeric) -> None:
    closed = ll.max_mass_closed_form(rotor, grid, grid, G)
    assert numeric.method == "bisection" and closed.method == "closed form"
    assert numeric.max_mass.shape == (grid.size, grid.size)
    np.testing.assert_array_equal(numeric.feasible, closed.feasible)
    assert 0 < np.count_nonzero(~closed.feasible) < grid.size**2  # the grid reaches past rho*
    tol = bisection_tol(rotor)
    np.testing.assert_allclose(numeric.max_mass, closed.max_mass, rtol=0, atol=tol, equal_nan=True)
    np.testing.assert_allclose(numeric.min_mass, closed.min_mass, rtol=0, atol=tol, equal_nan=True)


def test_numeric_map_through_hover_trim_itself(rotor: Rotor) -> None:
    """The batched bisection and one through hover_trim point by point agree."""
    axis = np.array([-0.085, -0.05, 0.0, 0.02, 0.07])
    slow = ll.max_mass_map(rotor, axis, axis[:3], G, use_hover_trim=True)
    fast = ll.max_mass_map(rotor, axis, axis[:3], G)
    tol = 2 * bisection_tol(rotor)  # two bisections, each within its tolerance
    np.testing.assert_allclose(slow.max_mass, fast.max_mass, rtol=0, atol=tol, equal_nan=True)
    np.testing.assert_allclose(slow.min_mass, fast.min_mass, rtol=0, atol=tol, equal_nan=True)


def test_contours_are_square(numeric, grid: np.ndarray, rotor: Rotor) -> None:
    """Fig. 4.2: the maximum mass depends only on max(|r_x|, |r_y|) (numeric map)."""
    centre = grid.size // 2
    on_axis = numeric.max_mass[centre]  # r_y = 0
    RX, RY = np.meshgrid(grid, grid)
    rho_index = np.maximum(np.abs(RX), np.abs(RY))
    expected = np.interp(rho_index, grid[centre:], on_axis[centre:])
    finite = numeric.feasible
    # rho_index falls on grid nodes, so np.interp returns bisected values: two bisections
    tol = 2 * bisection_tol(rotor)
    np.testing.assert_allclose(numeric.max_mass[finite], expected[finite], rtol=0, atol=tol)
    # symmetric in r_x <-> r_y and under sign changes
    np.testing.assert_allclose(
        numeric.max_mass, numeric.max_mass.T, rtol=0, atol=tol, equal_nan=True
    )
    mirrored = numeric.max_mass[::-1, ::-1]
    np.testing.assert_allclose(numeric.max_mass, mirrored, rtol=0, atol=tol, equal_nan=True)


def test_shape_matches_the_description_of_fig_4_2(numeric, grid: np.ndarray, rotor) -> None:
    # "the maximum mass decreases the further the center of mass is located from the
    # geometric center": largest at the centre, decreasing along every ray
    centre = grid.size // 2
    tol = 2 * bisection_tol(rotor)
    assert np.nanmax(numeric.max_mass) == pytest.approx(numeric.max_mass[centre, centre], abs=tol)
    assert numeric.max_mass[centre, centre] == pytest.approx(numeric.centre_max_mass, abs=tol)
    for row in (numeric.max_mass[centre, centre:], np.diag(numeric.max_mass)[centre:]):
        finite = row[np.isfinite(row)]
        assert np.all(np.diff(finite) < 0)
    # the lower thrust limit binds too: a minimum mass that grows with the offset
    mins = numeric.min_mass[centre, centre:]
    finite = mins[np.isfinite(mins)]
    assert finite[0] == pytest.approx(4 * rotor.F_min / G, rel=0, abs=bisection_tol(rotor))
    assert np.all(np.diff(finite) > 0)


@settings(max_examples=200, deadline=None)
@given(
    m=st.floats(0.01, 2.0),
    rx=st.floats(-0.1, 0.1),
    ry=st.floats(-0.1, 0.1),
    rz=st.floats(-0.05, 0.05),
)
def test_hover_feasibility_matches_the_limits(m: float, rx: float, ry: float, rz: float) -> None:
    rotor = load_airframe("hummingbird").rotor
    result = ll.hover_feasibility(vehicle(m, rx, ry, rz), rotor, G)
    lo, hi = ll.mass_limits_closed_form(rotor, rx, ry, G)
    if np.isnan(hi):
        assert not result.feasible
    elif min(abs(m - lo), abs(m - hi)) > roundoff(2.0, 64):  # off the edge by round-off
        assert result.feasible == bool(lo <= m <= hi)
        assert result.mass_margin == pytest.approx(float(hi) - m, rel=0, abs=roundoff(2.0, 16))


def test_feasibility_messages(rotor: Rotor) -> None:
    ok = ll.hover_feasibility(vehicle(0.5, 0.01, 0.0), rotor, G)
    assert ok.feasible and ok.mass_margin > 0 and "more payload" in ok.message
    np.testing.assert_allclose(rotor.k_f * ok.omega**2, ok.forces, rtol=roundoff(1.0, 4), atol=0)

    heavy = ll.hover_feasibility(vehicle(2.0, 0.0, 0.0), rotor, G)
    assert not heavy.feasible and "too heavy" in heavy.message
    assert heavy.mass_margin == pytest.approx(4 * rotor.F_max / G - 2.0, rel=0, abs=roundoff(2, 8))

    # an impossible CG: 0.1 m out no mass can hover (the far rotor would need negative thrust)
    far = ll.hover_feasibility(vehicle(0.5, 0.1, 0.0), rotor, G)
    assert not far.feasible and np.isnan(far.m_max) and np.isnan(far.mass_margin)
    assert far.limiting_rotor == 3 and far.forces[2] < 0
    assert "No mass can hover" in far.message and "0.08345" in far.message

    light = ll.hover_feasibility(vehicle(0.02, 0.0, 0.0), rotor, G)
    assert not light.feasible and "too light" in light.message


def test_figure(numeric, rotor: Rotor, tmp_path) -> None:
    fig = ll.figure_load_limits(numeric, mark=vehicle(0.7, 0.03, 0.01))
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert ax.get_aspect() == 1.0
    assert any("vehicle" in t.get_text() for t in ax.get_legend().get_texts())
    fig.savefig(tmp_path / "fig42.png")
    assert (tmp_path / "fig42.png").stat().st_size > 1000
    small = ll.max_mass_closed_form(rotor, [-0.05, 0.05], [-0.05, 0.0, 0.05])
    assert isinstance(ll.figure_load_limits(small, mark=(0.0, 0.0)), Figure)
