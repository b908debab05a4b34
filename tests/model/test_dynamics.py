"""The dynamics against independent answers: textbook Newton-Euler, a CG-based derivation,
free fall, torque-free motion, and the hover equilibrium of eq. 4.48."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from lab.model.dynamics import (
    G_EARTH,
    control_affine_fields,
    kinetic_energy,
    momenta_inertial,
    state_derivative,
)
from lab.model.equilibrium import hover_trim
from lab.model.mass_properties import MassProperties
from tests.tolerance import assert_close, roundoff

ARM, GAMMA = 0.19, 0.016

angles = st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2), st.floats(-np.pi, np.pi))
vec = st.tuples(*(st.floats(-2.0, 2.0),) * 3)
small_vec = st.tuples(*(st.floats(-0.05, 0.05),) * 3)


def random_inertia(seed: int) -> np.ndarray:
    """A realisable full inertia about the CG: random principal moments and axes."""
    rng = np.random.default_rng(seed)
    moments = np.sort(rng.uniform(1.5e-3, 5e-3, 3))
    moments[2] = min(moments[2], moments[0] + moments[1])
    R = Rotation.random(random_state=seed).as_matrix()
    return R @ np.diag(moments) @ R.T


def cross(a: np.ndarray) -> np.ndarray:
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def textbook_derivative(x, forces, m, J, gravity=G_EARTH):
    """Newton-Euler about the CG for r_off = 0, written independently with scipy rotations."""
    phi, th, psi = x[3:6]
    R = Rotation.from_euler("ZYX", [psi, th, phi]).as_matrix()  # body -> inertial
    v, w = x[6:9], x[9:12]
    F = R.T @ np.array([0, 0, -m * gravity]) + np.array([0, 0, forces.sum()])
    tau = np.array(
        [
            ARM * (forces[1] - forces[3]),
            ARM * (forces[2] - forces[0]),
            GAMMA * (forces[0] - forces[1] + forces[2] - forces[3]),
        ]
    )
    v_dot = F / m - np.cross(w, v)
    w_dot = np.linalg.solve(J, tau - np.cross(w, J @ w))
    return np.concatenate([R @ v, euler_rates(x[3:6], w), v_dot, w_dot])


def euler_rates(euler: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(phi, theta, psi)_dot from the body rates, by the rotation-matrix kinematics.

    With R = R_z(psi) R_y(theta) R_x(phi) (scipy's matrices), R^T R_dot = w^x gives
    w = phi_dot e_x + theta_dot R_x^T e_y + psi_dot (R_y R_x)^T e_z: a 3x3 linear system,
    solved here instead of using the closed form of eq. 4.8.
    """
    phi, th, _ = euler
    Rx = Rotation.from_euler("x", phi).as_matrix()
    Ryx = Rotation.from_euler("YX", [th, phi]).as_matrix()
    columns = np.column_stack([[1.0, 0.0, 0.0], Rx.T @ [0.0, 1.0, 0.0], Ryx.T @ [0.0, 0.0, 1.0]])
    return np.linalg.solve(columns, w)


def derivative_scale(x: np.ndarray, forces: np.ndarray, mp: MassProperties) -> np.ndarray:
    """Size of the terms that make up each entry of x_dot (12), for round-off tolerances.

    Position rates sum |v|; Euler rates |omega| through S^-1 (entries up to 1/cos theta,
    itself that ill-conditioned); the accelerations M^-1 (gyroscopic + gravity + rotor)
    terms, entry by entry.
    """
    v, w = np.abs(x[6:9]), np.abs(x[9:12])
    sec = 1.0 / abs(np.cos(x[4]))
    M = mp.mass_matrix()
    nu = np.abs(x[6:12])
    r = np.linalg.norm(mp.r_off)
    total = float(np.sum(forces))
    terms = (
        2.0 * (np.abs(M) @ nu) * nu.max()
        + mp.m * G_EARTH * np.array([1, 1, 1, r, r, r])
        + total * np.array([1, 1, 1, ARM, ARM, GAMMA])
    )
    return np.concatenate(
        [
            np.full(3, v.sum()),
            np.full(3, w.sum() * (1.0 + 2.0 * sec) * sec),
            np.abs(np.linalg.inv(M)) @ terms,
        ]
    )


def cg_based_derivative(x, forces, mp: MassProperties, gravity=G_EARTH):
    """Newton at the CG, Euler about the CG, then moved to O_B: independent of eq. 4.33."""
    phi, th, psi = x[3:6]
    R = Rotation.from_euler("ZYX", [psi, th, phi]).as_matrix()
    v, w = x[6:9], x[9:12]
    r = mp.r_off
    F_rot = np.array([0, 0, forces.sum()])
    tau_O = np.array(
        [
            ARM * (forces[1] - forces[3]),
            ARM * (forces[2] - forces[0]),
            GAMMA * (forces[0] - forces[1] + forces[2] - forces[3]),
        ]
    )
    F_g = R.T @ np.array([0, 0, -mp.m * gravity])
    # torque of the rotor forces about the CG; gravity acts at the CG
    tau_cg = tau_O - np.cross(r, F_rot)
    J_cg = mp.J_cg
    w_dot = np.linalg.solve(J_cg, tau_cg - np.cross(w, J_cg @ w))
    v_cg = v + np.cross(w, r)
    a_cg_body = (F_rot + F_g) / mp.m  # = d/dt|_B v_cg + w x v_cg
    v_dot = a_cg_body - np.cross(w, v_cg) - np.cross(w_dot, r)
    eul_dot = textbook_derivative(x, forces, mp.m, J_cg, gravity)[3:6]
    return np.concatenate([R @ v, eul_dot, v_dot, w_dot])


@settings(max_examples=60, deadline=None)
@given(angles, vec, vec, st.tuples(*(st.floats(0.0, 2.0),) * 4), st.integers(0, 10_000))
def test_zero_offset_diagonal_J_is_textbook_newton_euler(eul, v, w, forces, seed):
    J = np.diag(np.random.default_rng(seed).uniform(1.5e-3, 3e-3, 3))
    mp = MassProperties(0.43, np.zeros(3), J)
    x = np.concatenate([[0.1, -0.2, 1.0], eul, v, w])
    F = np.array(forces)
    ours = state_derivative(x, F, mp, ARM, GAMMA)
    ref = textbook_derivative(x, F, 0.43, J)
    assert_close(ours, ref, roundoff(derivative_scale(x, F, mp), 64))


@settings(max_examples=60, deadline=None)
@given(angles, vec, vec, st.tuples(*(st.floats(0.0, 2.0),) * 4), small_vec, st.integers(0, 10_000))
def test_offset_cg_full_J_matches_cg_based_derivation(eul, v, w, forces, r_off, seed):
    mp = MassProperties.from_cg_inertia(0.5, r_off, random_inertia(seed))
    x = np.concatenate([[0.0, 0.0, 1.0], eul, v, w])
    F = np.array(forces)
    ours = state_derivative(x, F, mp, ARM, GAMMA)
    ref = cg_based_derivative(x, F, mp)
    assert_close(ours, ref, roundoff(derivative_scale(x, F, mp), 64))


@settings(max_examples=40, deadline=None)
@given(angles, small_vec, st.integers(0, 10_000))
def test_free_fall_at_any_attitude_and_cg_offset(eul, r_off, seed):
    """No thrust, at rest: every point falls with g, nothing rotates (eq. 4.38)."""
    mp = MassProperties.from_cg_inertia(0.5, r_off, random_inertia(seed))
    x = np.concatenate([[0.0, 0.0, 1.0], eul, np.zeros(6)])
    xd = state_derivative(x, np.zeros(4), mp, ARM, GAMMA)
    phi, th, psi = eul
    R = Rotation.from_euler("ZYX", [psi, th, phi]).as_matrix()
    # the zeros come out of cancelling terms: m g |r_off| / J is up to 300 rad/s^2 here
    tol = roundoff(derivative_scale(x, np.zeros(4), mp), 64)
    assert_close(R @ xd[6:9], [0, 0, -G_EARTH], 3 * tol[6:9].max(), "inertial acceleration")
    assert_close(xd[9:12], 0.0, tol[9:12], "angular acceleration")
    assert np.all(xd[:6] == 0.0)  # at rest: nothing moves yet


@pytest.mark.parametrize("psi", [0.0, 0.7, -2.0])
def test_eq_4_48_inputs_hold_an_offset_cg_vehicle_at_rest(ardrone, psi):
    mp = MassProperties.from_cg_inertia(0.49, (0.03, -0.025, -0.02), random_inertia(3))
    trim = hover_trim(mp, ardrone.rotor)
    assert trim.feasible
    x = np.array([0, 0, 1.0, 0, 0, psi, 0, 0, 0, 0, 0, 0])
    xd = state_derivative(x, trim.forces, mp, ardrone.rotor.arm_length, ardrone.rotor.gamma)
    assert_close(xd, 0.0, roundoff(derivative_scale(x, trim.forces, mp), 64), "x_dot at trim")
    # the closed form of eq. 4.48: u_tau = m g [r_y, -r_x, 0]
    mg = mp.m * G_EARTH
    np.testing.assert_allclose(
        trim.u_tau, [mg * -0.025, -mg * 0.03, 0.0], rtol=0, atol=roundoff(mg * 0.03, 16)
    )
    # the CG forward and to the right: the front and right rotors work harder
    assert trim.forces[0] > trim.forces[2] and trim.forces[3] > trim.forces[1]


def test_control_affine_fields_reproduce_the_derivative(ardrone):
    mp = MassProperties.from_cg_inertia(0.45, (0.01, 0.02, -0.01), random_inertia(7))
    x = np.array([0.3, 0.1, 1.2, 0.1, -0.2, 0.5, 0.3, -0.1, 0.2, 0.4, -0.3, 0.2])
    u = np.array([1.0, 1.2, 0.9, 1.1])
    f0, Fi = control_affine_fields(x, mp, ARM, GAMMA)
    tol = roundoff(derivative_scale(x, u, mp), 64)
    assert_close(f0 + Fi @ u, state_derivative(x, u, mp, ARM, GAMMA), tol, "f0 + sum g_i u_i")
    # inputs enter only the velocity rows, as M^-1 g_i (eq. 4.41)
    assert np.all(Fi[:6] == 0.0)
    g1 = np.array([0, 0, 1, 0, -ARM, GAMMA])
    M = mp.mass_matrix()
    # an explicit inverse against a solve: both within cond(M) round-offs of M^-1 g_1
    tol_g = roundoff(np.abs(np.linalg.inv(M)) @ np.abs(g1), 36, np.linalg.cond(M))
    assert_close(Fi[6:, 0], np.linalg.solve(M, g1), tol_g, "M^-1 g_1")


def test_kinetic_energy_and_momenta_helpers_agree_with_point_masses():
    """p and h from eqs. 4.20/4.23 equal the sums over an explicit cloud of point masses."""
    rng = np.random.default_rng(1)
    pts = rng.normal(0, 0.1, (12, 3))
    masses = rng.uniform(0.01, 0.05, 12)
    m = masses.sum()
    c = (masses[:, None] * pts).sum(0) / m
    J = sum(mi * (p @ p * np.eye(3) - np.outer(p, p)) for mi, p in zip(masses, pts, strict=True))
    mp = MassProperties(m, c, J)
    x = np.concatenate([[0.5, -1.0, 2.0], [0.2, -0.3, 1.0], rng.normal(0, 1, 6)])
    R = Rotation.from_euler("ZYX", x[[5, 4, 3]]).as_matrix()
    v, w = x[6:9], x[9:12]
    vel_pts = v + np.cross(w, pts)  # body components
    T = 0.5 * sum(mi * vp @ vp for mi, vp in zip(masses, vel_pts, strict=True))
    p_I = R @ (masses[:, None] * vel_pts).sum(0)
    pos_I = x[:3] + pts @ R.T
    h_I = sum(
        np.cross(pi, mi * (R @ vp)) for mi, pi, vp in zip(masses, pos_I, vel_pts, strict=True)
    )
    # round-off of sums over 12 points of products of a few terms each
    n = 12 * 16
    speed = np.linalg.norm(vel_pts, axis=1)
    assert kinetic_energy(x, mp) == pytest.approx(T, rel=0, abs=roundoff(masses @ speed**2, n))
    p_ours, h_ours = momenta_inertial(x, mp)
    np.testing.assert_allclose(p_ours, p_I, rtol=0, atol=roundoff(masses @ speed, n))
    lever = np.linalg.norm(pos_I, axis=1)
    np.testing.assert_allclose(h_ours, h_I, rtol=0, atol=roundoff(masses @ (lever * speed), n))
