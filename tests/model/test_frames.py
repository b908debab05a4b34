"""Frame and sign conventions, pinned (docs/conventions.md; eq. 4.6 maps inertial to body:
docs/thesis-errata.md §3)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from lab.model.dynamics import G_EARTH, state_derivative
from lab.model.rotation import (
    C_BI,
    C_IB,
    S_inverse,
    S_matrix,
    cross_matrix,
    euler_to_quaternion_wxyz,
)
from tests.tolerance import roundoff

eul = st.tuples(st.floats(-1.5, 1.5), st.floats(-1.4, 1.4), st.floats(-3.1, 3.1))


@settings(max_examples=50, deadline=None)
@given(eul)
def test_C_IB_is_scipys_intrinsic_zyx_rotation(e):
    phi, th, psi = e
    R = Rotation.from_euler("ZYX", [psi, th, phi]).as_matrix()
    # entries of size <= 1 from sines and cosines through a few dozen products and sums
    tol = roundoff(1.0, 32)
    np.testing.assert_allclose(C_IB(phi, th, psi), R, rtol=0, atol=tol)
    np.testing.assert_allclose(C_BI(phi, th, psi), R.T, rtol=0, atol=tol)
    q = euler_to_quaternion_wxyz(phi, th, psi)
    np.testing.assert_allclose(
        Rotation.from_quat(q, scalar_first=True).as_matrix(), R, rtol=0, atol=tol
    )


@settings(max_examples=50, deadline=None)
@given(eul)
def test_S_and_its_inverse(e):
    phi, th, _ = e
    # entries of S^-1 reach 1/cos(theta) (5.9 at 1.4 rad): the product's terms are that big
    tol = roundoff(1.0 / np.cos(th), 16)
    np.testing.assert_allclose(S_matrix(phi, th) @ S_inverse(phi, th), np.eye(3), rtol=0, atol=tol)


def test_cross_matrix():
    a, b = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.7, -1.1])
    np.testing.assert_allclose(cross_matrix(a) @ b, np.cross(a, b), rtol=0, atol=roundoff(2.2, 4))
    assert np.array_equal(cross_matrix(a).T, -cross_matrix(a))


def _hover_accel_I(phi, theta, psi, mass):
    """Inertial acceleration of a vehicle at rest at this attitude with hover thrust."""
    x = np.array([0, 0, 1.0, phi, theta, psi, 0, 0, 0, 0, 0, 0])
    F = np.full(4, mass.m * G_EARTH / 4)
    xd = state_derivative(x, F, mass, 0.19, 0.016)
    return C_IB(phi, theta, psi) @ xd[6:9]


def test_yawed_90_deg_vehicle_pitching_nose_down_accelerates_along_its_nose(ardrone):
    psi, theta = np.pi / 2, 0.1
    nose_I = C_IB(0.0, theta, psi) @ np.array([1.0, 0.0, 0.0])
    assert nose_I[2] < 0  # positive pitch is nose down
    assert nose_I[1] > 0.99  # yawed 90 deg: the nose points along +y_I
    a = _hover_accel_I(0.0, theta, psi, ardrone.mass)
    assert a[1] > 0.9  # accelerates along +y_I, its nose direction
    assert abs(a[0]) <= roundoff(G_EARTH, 32)  # zero up to cos(pi/2) and round-off of g


def test_positive_roll_tilts_the_thrust_towards_minus_y(ardrone):
    a = _hover_accel_I(0.1, 0.0, 0.0, ardrone.mass)
    assert a[1] < -0.9 and abs(a[0]) <= roundoff(G_EARTH, 32)


@pytest.mark.parametrize(
    ("rotor", "axis", "sign"),
    [(0, 1, -1.0), (2, 1, 1.0), (1, 0, 1.0), (3, 0, -1.0)],
)
def test_rotor_layout_is_plus_as_printed(ardrone, rotor, axis, sign):
    """Eq. 4.36: extra thrust on rotor 1 (front, +x) pitches nose-up (negative tau_y), etc."""
    F = np.zeros(4)
    F[rotor] = 1.0
    x = np.zeros(12)
    xd = state_derivative(x, F, ardrone.mass, 0.19, 0.016, gravity=0.0)
    w_dot = xd[9:12]
    assert np.sign(w_dot[axis]) == sign
    assert np.array_equal(ardrone.rotor.positions_B()[0], [0.19, 0, 0])
