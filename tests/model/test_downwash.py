"""The downwash model against its anchors, closed forms of momentum theory, an independent
integral, and the symmetries and bounds any jet must have (docs/downwash.md)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate, optimize, stats
from scipy.spatial.transform import Rotation

from lab.model.airframe import Rotor
from lab.model.downwash import (
    ACCURACY,
    ANCHORS_G,
    PRESSURE_COEFFICIENT,
    SPREAD,
    DownwashParams,
    RotorDiscs,
    body_wrench,
    disc_share,
    downwash,
    downwash_into,
    moment_about_cg,
    stacked_force,
)
from lab.model.dynamics import state_derivative
from lab.model.errors import ParameterError
from lab.model.mass_properties import MassProperties
from lab.schema.airframe import load_airframe
from tests.tolerance import roundoff

G = 9.81
GRAM = G / 1000.0  # one gram-force [N]
CF = load_airframe("crazyflie21")
AR = load_airframe("ardrone2")
EYE = np.eye(3)
DOCS = Path(__file__).resolve().parents[2] / "docs"


def _wrench(dz, dxy=(0.0, 0.0), src=CF, dst=CF, C_s=EYE, C_t=EYE, thrust=None, params=None):
    T = src.mass.m * G if thrust is None else thrust
    return downwash(
        np.array([0.0, 0.0, dz]), C_s, RotorDiscs.of(src), T,
        np.array([dxy[0], dxy[1], 0.0]), C_t, RotorDiscs.of(dst), params,
    )  # fmt: skip


# ------------------------------------------------------------------ the anchors
@pytest.mark.parametrize(("dz", "grams"), ANCHORS_G)
def test_below_a_hovering_crazyflie_the_force_is_neural_swarm2s(dz, grams):
    """Neural-Swarm2's learned model: about -8 g 0.2-0.3 m below a hovering Crazyflie,
    -5.9 g at 0.5 m, -2.2 g at 1.0 m (docs/downwash.md §4), within the stated 15 %."""
    f = stacked_force(CF, CF, dz)
    assert f < 0.0
    assert abs(-f / GRAM - grams) <= ACCURACY * grams


def _published_form(dz: float) -> float:
    """gym-pybullet-drones' force on the axis [N], -C1 (r_p / (4 dz))^2 (docs/downwash.md §4)."""
    return -2267.18 * (0.0231 / (4.0 * dz)) ** 2


def _cells(text: str) -> list[float]:
    """The leading numbers of a table row's cells ("8.9 (33 % ...)" -> 8.9; "" -> nan)."""
    out = []
    for cell in text.rstrip().rstrip("|").split("|"):
        m = re.match(r"\s*(?:about\s+)?([0-9.]+)", cell)
        out.append(float(m.group(1)) if m else math.nan)
    return out


def test_the_table_of_the_docs_is_the_models():
    """docs/downwash.md §4 states the model's numbers: each, rounded as printed, is what
    the model (and the published form's formula) gives at that separation."""
    text = (DOCS / "downwash.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| ([0-9.]+) m \|(.*)$", text, re.MULTILINE)
    assert len(rows) >= 6
    for dz_text, rest in rows:
        dz = float(dz_text)
        _, cf, published, ar = _cells(rest)[:4]
        for stated, value in (
            (cf, -stacked_force(CF, CF, dz) / GRAM),
            (published, -_published_form(dz) / GRAM),
            (ar, -stacked_force(AR, AR, dz) / GRAM),
        ):
            digits = len(f"{stated}".split(".")[1]) if stated % 1 else 0
            assert abs(value - stated) <= 0.5 * 10.0**-digits + 1e-9, (dz, stated, value)


def test_the_anchors_are_the_docs_neural_swarm2_column():
    """``ANCHORS_G``, which the lesson prints beside its flights, is docs/downwash.md §4's
    Neural-Swarm2 column: every separation with a published figure, and only those."""
    text = (DOCS / "downwash.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| ([0-9.]+) m \|(.*)$", text, re.MULTILINE)
    printed = [(float(dz), _cells(rest)[0]) for dz, rest in rows]
    assert tuple((dz, g) for dz, g in printed if not math.isnan(g)) == ANCHORS_G


@pytest.mark.parametrize(
    ("vehicle", "dz", "half_width"), [(CF, 0.5, 0.077), (CF, 1.0, 0.126), (AR, 1.0, 0.30)]
)
def test_the_force_halves_off_the_axis_where_the_docs_say(vehicle, dz, half_width):
    """docs/downwash.md §4: half the force on the axis at 7.7 cm (12.6 cm) aside 0.5 m (1 m)
    below a Crazyflie, at 30 cm aside 1 m below an AR.Drone; the width grows with depth."""
    on_axis = stacked_force(vehicle, vehicle, dz)
    found = optimize.brentq(
        lambda x: stacked_force(vehicle, vehicle, dz, x) - 0.5 * on_axis, 0.0, 1.0, xtol=1e-5
    )
    assert found == pytest.approx(half_width, abs=0.0006 if half_width < 0.2 else 0.006)


def test_the_model_is_well_posed_where_the_published_form_is_not():
    """gym-pybullet-drones' width beta = 0.16 dz - 0.11 crosses zero at dz = 0.6875 m: on
    the axis its force is 0/0 there, and just beside it jumps from -alpha to 0. The jet's
    force is finite and continuous through that point, along and across the axis."""
    beta = 0.16 * 0.6875 - 0.11
    assert abs(beta) < 1e-15
    for dz in (0.6875 - 1e-7, 0.6875, 0.6875 + 1e-7):
        for dxy in (0.0, 0.01, 0.05):
            f = stacked_force(CF, CF, dz, dxy)
            assert math.isfinite(f) and f < 0.0
    a, b = stacked_force(CF, CF, 0.6875 - 1e-7), stacked_force(CF, CF, 0.6875 + 1e-7)
    assert abs(a - b) < 1e-5 * abs(a)


def _sweep(dz, dxy):
    """The vertical force [N] on a level Crazyflie at each depth ``dz`` below a hovering one,
    ``dxy`` to the side (the compiled function itself, without the checks of the wrapper)."""
    discs = RotorDiscs.of(CF)
    params, out = DownwashParams().packed(), np.zeros(6)
    f = np.empty(len(dz))
    for k, z in enumerate(dz):
        downwash_into(params, np.array([0.0, 0.0, z]), EYE, discs.positions_B, discs.radius,
                      CF.mass.m * G, np.array([dxy, 0.0, 0.0]), EYE, discs.positions_B,
                      discs.radius, out)  # fmt: skip
        f[k] = out[2]
    return f


def test_the_force_is_finite_and_continuous_at_every_separation():
    """From 1e-9 m to 5 m below, on and off the axis: finite, never upward, and continuous:
    on a grid four times finer the largest step between neighbours is about four times
    smaller (a jump anywhere would stay as large)."""
    for dxy in (0.0, 0.03, 0.1):
        coarse = _sweep(np.linspace(1e-9, 5.0, 1001), dxy)
        fine = _sweep(np.linspace(1e-9, 5.0, 4001), dxy)
        assert np.all(np.isfinite(fine)) and np.all(fine <= 0.0)
        assert np.max(np.abs(np.diff(fine))) < 0.3 * np.max(np.abs(np.diff(coarse)))
    # the jet is born at the rotors' plane: at dz -> 0+ its force goes to zero
    tiny = _sweep(np.geomspace(1e-12, 1e-6, 7), 0.0)
    assert np.all(np.abs(tiny) < 1e-9) and np.all(np.abs(np.diff(tiny)) >= 0.0)


# ------------------------------------------------------------------ where it is zero
def test_above_the_source_and_beside_it_at_the_same_height_the_force_is_zero():
    for dz in (0.0, -1e-9, -0.3, -2.0):  # the target at or above the source's rotors
        for dxy in ((0.0, 0.0), (0.2, -0.1)):
            F, M = _wrench(dz, dxy)
            assert np.array_equal(F, np.zeros(3)) and np.array_equal(M, np.zeros(3))


def test_far_to_the_side_the_force_is_zero_and_far_below_it_fades_as_one_over_dz_squared():
    F, M = _wrench(1.0, (2.0, 0.0))  # 2 m aside at 1 m below: ten widths of the jet out
    assert np.array_equal(F, np.zeros(3)) and np.array_equal(M, np.zeros(3))
    f1, f10, f20 = (stacked_force(CF, CF, dz) for dz in (1.0, 10.0, 20.0))
    assert abs(f10) < 0.015 * abs(f1)  # (1 m / 10 m)^2, and a bit
    assert abs(stacked_force(CF, CF, 200.0)) < 1e-4 * abs(f1)
    # a momentum-conserving jet: q ~ T / (pi k^2 s^2) far below, so twice as far, a quarter
    assert f10 / f20 == pytest.approx(4.0, rel=0.01)


def test_far_below_the_force_is_the_merged_jets_closed_form():
    """Far below, the rotors' jets have merged into one carrying the thrust T, of 1/e
    velocity radius b = sqrt(R^2 + k^2 s^2); a disc small against it takes C_p q A with q =
    T f h / (pi b^2) exp(-2 r^2 / b^2) at its centre (docs/downwash.md §2)."""
    R, s = CF.rotor.radius, 8.0
    T = CF.mass.m * G
    b2 = R * R + (SPREAD * s) ** 2
    f = 0.25 * (1.0 + s / math.sqrt(s * s + R * R)) ** 2
    r = np.linalg.norm(CF.rotor.disc_positions_B()[0])  # the target's discs, off the axis
    q = T * f / (math.pi * b2) * math.exp(-2.0 * r * r / b2)  # h(s) = 1 to 1e-50 here
    A = RotorDiscs.of(CF).area
    expected = -PRESSURE_COEFFICIENT * q * A
    # left out: the jets' last drift, exp(-s / L) = 3e-11, and the discs' size against the
    # jet, (a / b)^2 = 2e-4
    assert stacked_force(CF, CF, s) == pytest.approx(expected, rel=5e-4)


# ------------------------------------------------------------------ symmetries
def _yaw(psi):
    return Rotation.from_euler("z", psi).as_matrix()


@settings(max_examples=25, deadline=None)
@given(
    st.floats(0.05, 2.0), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-3.1, 3.1),
    st.floats(-0.4, 0.4), st.floats(-0.4, 0.4), st.floats(-3.1, 3.1),
)  # fmt: skip
def test_turning_the_pair_about_the_vertical_turns_the_wrench(dz, x, y, psi, phi, theta, turn):
    """Turn the whole pair (positions, attitudes) about z_I: the force and the moment turn
    with it."""
    C_s = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()
    C_t = Rotation.from_euler("ZYX", [0.3 * psi, -theta, 0.5 * phi]).as_matrix()
    F, M = _wrench(dz, (x, y), C_s=C_s, C_t=C_t)
    Z = _yaw(turn)
    p = Z @ np.array([x, y, 0.0])
    F2, M2 = _wrench(dz, (p[0], p[1]), C_s=Z @ C_s, C_t=Z @ C_t)
    scale = max(np.abs(F).max(), 1e-12)
    lever = 0.5  # m: the target's offset and reach bound every arm of the moment
    # turned inputs round differently; the disc's share is a series of up to ~200 terms
    # whose exponent 2 d^2 / b^2 (up to ~40) amplifies a relative change of d 80-fold
    n = 200 * 80
    np.testing.assert_allclose(F2, Z @ F, rtol=0, atol=roundoff(scale, n))
    np.testing.assert_allclose(M2, Z @ M, rtol=0, atol=roundoff(scale * lever, n))


@pytest.mark.parametrize("vehicle", [CF, AR], ids=["crazyflie", "ardrone"])
def test_the_mirror_image_of_the_pair_has_the_mirrored_wrench(vehicle):
    """Mirror the pair in the plane x = 0 (both vehicles level, their discs symmetric in
    it): the force mirrors as a vector, the moment as a pseudovector (M_x stays, M_y and
    M_z change sign)."""
    S = np.diag([-1.0, 1.0, 1.0])
    for dz, dx, dy in ((0.4, 0.07, 0.02), (1.0, 0.15, -0.05), (0.25, 0.02, 0.0)):
        F, M = _wrench(dz, (dx, dy), src=vehicle, dst=vehicle)
        Fm, Mm = _wrench(dz, (-dx, dy), src=vehicle, dst=vehicle)
        scale = np.abs(F).max()
        np.testing.assert_allclose(Fm, S @ F, rtol=0, atol=roundoff(scale, 2000))
        np.testing.assert_allclose(Mm, -(S @ M), rtol=0, atol=roundoff(scale, 2000))


def test_a_centred_level_pair_feels_no_moment_and_no_sideways_force():
    for vehicle in (CF, AR):
        F, M = _wrench(0.6, src=vehicle, dst=vehicle)
        assert F[2] < 0.0
        scale = abs(F[2])
        np.testing.assert_allclose(F[:2], 0.0, atol=roundoff(scale, 1000))
        np.testing.assert_allclose(M, 0.0, atol=roundoff(scale, 1000))


# ------------------------------------------------------------------ scaling
def test_the_force_is_proportional_to_the_sources_thrust():
    T = CF.mass.m * G
    for dz, dxy in ((0.3, (0.0, 0.0)), (0.8, (0.05, 0.02))):
        F1, M1 = _wrench(dz, dxy, thrust=T)
        F2, M2 = _wrench(dz, dxy, thrust=2.5 * T)
        np.testing.assert_allclose(F2, 2.5 * F1, rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose(M2, 2.5 * M1, rtol=1e-12, atol=1e-18)
    F0, M0 = _wrench(0.3, thrust=0.0)
    assert np.array_equal(F0, np.zeros(3)) and np.array_equal(M0, np.zeros(3))


def test_the_force_is_proportional_to_the_targets_disc_area_while_its_discs_are_small():
    """Below ~ten rotor radii a Crazyflie's disc is small against the jet: doubling its
    area doubles the force, to the order (a / b)^2 the disc's size adds."""
    discs = RotorDiscs.of(CF)
    big = RotorDiscs(discs.positions_B, discs.radius * math.sqrt(2.0))
    T = CF.mass.m * G
    for dz in (2.0, 4.0):
        f1 = downwash(np.array([0, 0, dz]), EYE, discs, T, np.zeros(3), EYE, discs)[0][2]
        f2 = downwash(np.array([0, 0, dz]), EYE, discs, T, np.zeros(3), EYE, big)[0][2]
        b = SPREAD * dz
        assert f2 / f1 == pytest.approx(2.0, rel=4.0 * (big.radius / b) ** 2)


def test_far_below_the_sources_disc_size_does_not_matter_near_it_the_slipstream_does():
    """Far below, the jet carries the thrust whatever made it (momentum flux T). Near the
    discs its dynamic pressure is the slipstream's, 2 rho v_h^2 f with v_h = sqrt(T / (2
    rho A)) (ideal momentum theory): T / A, four times a disc's pressure at hover."""
    discs = RotorDiscs.of(CF)
    small = RotorDiscs(discs.positions_B, 0.5 * discs.radius)
    T = CF.mass.m * G
    pin = RotorDiscs(np.zeros((1, 3)), 1e-4)  # a pinhole target: it samples q at a point

    def f(src, dz, at):
        return downwash(np.array([0, 0, dz]), EYE, src, T, at, EYE, pin)[0][2]

    assert f(small, 20.0, np.zeros(3)) == pytest.approx(f(discs, 20.0, np.zeros(3)), rel=1e-3)
    # 6 rotor radii under a one-rotor source: there f h = 0.97, b^2 = 2.44 R^2
    rho, R = 1.225, discs.radius
    one = RotorDiscs(np.zeros((1, 3)), R)
    s = 6.0 * R
    v_h = math.sqrt(T / (2.0 * rho * math.pi * R * R))
    fh = 0.25 * (1.0 + s / math.sqrt(s * s + R * R)) ** 2 * -math.expm1(-s * s / (R * R))
    q = 2.0 * rho * v_h**2 * fh * R * R / (R * R + (SPREAD * s) ** 2)
    expected = -PRESSURE_COEFFICIENT * q * math.pi * 1e-8
    got = f(one, s, np.zeros(3))
    # the pinhole's own size: its share 1 - exp(-2 a^2 / b^2) falls a^2 / b^2 = 8e-6 short
    assert got == pytest.approx(expected, rel=2e-5)


def test_the_model_has_no_length_scale_of_its_own():
    """Momentum theory has no length but the vehicles': scale every length by lam and the
    force stays, the moment scales by lam (the air density cancels)."""
    discs = RotorDiscs.of(AR)
    C_s = Rotation.from_euler("ZYX", [0.3, 0.1, -0.2]).as_matrix()
    C_t = Rotation.from_euler("ZYX", [-0.5, 0.05, 0.15]).as_matrix()
    r_s, r_t = np.array([0.0, 0.0, 0.9]), np.array([0.12, -0.05, 0.0])
    F, M = downwash(r_s, C_s, discs, 4.2, r_t, C_t, discs)
    for lam in (0.1, 3.0):
        d = RotorDiscs(lam * discs.positions_B, lam * discs.radius)
        F2, M2 = downwash(lam * r_s, C_s, d, 4.2, lam * r_t, C_t, d)
        np.testing.assert_allclose(F2, F, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(M2, lam * M, rtol=1e-9, atol=1e-15)


# ------------------------------------------------------------------ the moment
def test_an_off_centre_jet_pitches_the_vehicle_away_from_it():
    """The target 10 cm forward (+x) of the source's axis: the jet presses its back half
    more, so the moment about O_B is about -y (nose up, docs/conventions.md §6), and the
    dynamics turn it that way."""
    for vehicle, dx in ((CF, 0.05), (AR, 0.1)):
        F, M = _wrench(0.5, (dx, 0.0), src=vehicle, dst=vehicle)
        assert F[2] < 0.0
        assert M[1] < 0.0
        assert abs(M[0]) < 1e-12 and abs(M[2]) < 1e-12
        x = np.zeros(12)
        ext = body_wrench(F, M, EYE)
        xd = state_derivative(x, np.zeros(4), vehicle.mass, vehicle.rotor.arm_length,
                              vehicle.rotor.gamma, gravity=0.0, ext_B=ext)  # fmt: skip
        assert xd[10] < 0.0  # q_dot, about y_B


def test_a_centred_jet_on_an_offset_cg_pitches_the_vehicle_about_its_cg():
    """A centred jet has no moment about O_B; with the CG 2 cm forward of O_B its force acts
    behind the CG: about the CG the moment is -r_off x F (nose up), and the dynamics, which
    take the wrench about O_B, turn the vehicle that way."""
    F, M = _wrench(0.5, src=AR, dst=AR)
    r_off = np.array([0.02, 0.0, 0.0])
    M_cg = moment_about_cg(F, M, EYE, r_off)
    np.testing.assert_allclose(M_cg, -np.cross(r_off, F), rtol=0, atol=roundoff(abs(F[2]), 100))
    assert M_cg[1] < 0.0
    mass = MassProperties.from_cg_inertia(AR.mass.m, r_off, np.diag([2.24e-3, 2.99e-3, 4.8e-3]))
    xd = state_derivative(np.zeros(12), np.zeros(4), mass, AR.rotor.arm_length,
                          AR.rotor.gamma, gravity=0.0, ext_B=body_wrench(F, M, EYE))  # fmt: skip
    assert xd[10] < 0.0


def test_moment_about_cg_turns_with_the_vehicle():
    C = Rotation.from_euler("ZYX", [1.0, 0.2, -0.1]).as_matrix()
    F, M, r = np.array([0.1, -0.2, -1.0]), np.array([0.01, 0.02, 0.0]), np.array([0.0, 0.03, 0])
    np.testing.assert_allclose(moment_about_cg(F, M, C, r), M - np.cross(C @ r, F), atol=1e-15)


# ------------------------------------------------------------------ bounds and the switch
angle = st.floats(-0.6, 0.6)


@settings(max_examples=80, deadline=None)
@given(
    st.floats(0.005, 0.15), st.floats(0.005, 0.15), st.floats(1.02, 3.0), st.floats(1.02, 3.0),
    st.tuples(st.floats(-3.1, 3.1), angle, angle), st.tuples(st.floats(-3.1, 3.1), angle, angle),
    st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-0.5, 3.0)),
    st.floats(0.01, 50.0), st.sampled_from(["plus", "x"]),
)  # fmt: skip
def test_any_pair_feels_a_finite_wrench_bounded_by_the_jets_momentum_flux(
    R_s, R_t, spacing_s, spacing_t, att_s, att_t, offset, T, layout
):
    """Whatever the sizes, attitudes and positions (discs that do not overlap, tilts to
    34 degrees): finite; the force along the jet and at most its momentum flux, T; the
    moment at most the force times the target's reach; nothing when the target is above."""
    rotor_s = Rotor(spacing_s * R_s * math.sqrt(2), 1e-7, 0.01, 0.0, 1e4, 0.0, R_s, layout)
    rotor_t = Rotor(spacing_t * R_t * math.sqrt(2), 1e-7, 0.01, 0.0, 1e4, 0.0, R_t, "plus")
    src, dst = RotorDiscs.of(rotor_s), RotorDiscs.of(rotor_t)
    C_s = Rotation.from_euler("ZYX", att_s).as_matrix()
    C_t = Rotation.from_euler("ZYX", att_t).as_matrix()
    r_t = np.array([offset[0], offset[1], -offset[2]])
    F, M = downwash(np.zeros(3), C_s, src, T, r_t, C_t, dst)
    assert np.all(np.isfinite(F)) and np.all(np.isfinite(M))
    f = np.linalg.norm(F)
    assert f <= T * (1.0 + 1e-12)
    e = -C_s[:, 2]
    np.testing.assert_allclose(np.cross(F, e), 0.0, atol=roundoff(max(f, 1e-300), 100))
    if f > 0.0:
        assert F @ e > 0.0  # along the jet, away from the source
    reach = np.linalg.norm(dst.positions_B, axis=1).max() + dst.radius
    assert np.linalg.norm(M) <= f * reach * (1.0 + 1e-9) + 1e-300
    # the same target lifted above the source's rotor plane feels nothing
    up = np.array([offset[0], offset[1], abs(offset[2]) + 0.5 + reach])
    F_up, M_up = downwash(np.zeros(3), EYE, src, T, up, C_t, dst)
    assert np.array_equal(F_up, np.zeros(3)) and np.array_equal(M_up, np.zeros(3))


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 2.0), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(0.0, 10.0))
def test_switched_off_the_model_returns_exactly_zero(dz, x, y, T):
    """The switch: with the downwash off nothing pushes anything (a fleet's momentum is
    then the vehicles' own, bit for bit)."""
    off = DownwashParams(enabled=False)
    F, M = _wrench(dz, (x, y), src=AR, dst=CF, thrust=T, params=off)
    assert np.array_equal(F, np.zeros(3)) and np.array_equal(M, np.zeros(3))


# ------------------------------------------------------------------ the disc integral
@pytest.mark.parametrize("a", [0.1, 0.5, 1.0, 2.0, 4.0])
@pytest.mark.parametrize("d", [0.0, 0.3, 1.0, 2.5, 4.5, 7.0])
def test_the_share_inside_a_disc_is_the_non_central_chi_square(a, d):
    """P(|x| <= a) for x ~ N(c, tau^2 I), |c| = d: scipy's non-central chi-square with two
    degrees of freedom; the centroid factor against a direct integral of the first moment."""
    tau = 0.5
    P, G = disc_share(a, tau, d)
    expected = stats.ncx2.cdf(a * a / tau**2, 2, d * d / tau**2) if d > 0 else stats.chi2.cdf(
        a * a / tau**2, 2)  # fmt: skip
    assert P == pytest.approx(expected, rel=1e-9)  # relative: far into the tails too
    if d > 0.0 and P > 1e-9:

        def density(r, t):
            x, y = r * math.cos(t), r * math.sin(t)
            return math.exp(-((x - d) ** 2 + y * y) / (2 * tau * tau)) / (2 * math.pi * tau**2)

        first, _ = integrate.dblquad(lambda r, t: density(r, t) * r * r * math.cos(t),
                                     0, 2 * math.pi, 0, a, epsabs=1e-13)  # fmt: skip
        assert d * (1.0 - G / P) * P == pytest.approx(first, abs=1e-9)


def test_the_share_is_exact_at_its_limits():
    assert disc_share(1.0, 0.5, 0.0)[0] == pytest.approx(1.0 - math.exp(-2.0), abs=1e-15)
    assert disc_share(1.0, 0.01, 0.5) == (1.0, 0.0)  # the jet well inside the disc
    assert disc_share(1.0, 0.01, 1.5) == (0.0, 0.0)  # the jet well outside it
    assert disc_share(0.0, 0.5, 0.0) == (0.0, 0.0)


def test_the_compiled_and_the_plain_python_model_agree():
    discs = RotorDiscs.of(CF)
    C_s = Rotation.from_euler("ZYX", [0.3, 0.2, -0.1]).as_matrix()
    args = (DownwashParams().packed(), np.array([0.0, 0.0, 0.4]), C_s, discs.positions_B,
            discs.radius, 0.3, np.array([0.05, 0.02, 0.0]), EYE, discs.positions_B,
            discs.radius)  # fmt: skip
    a, b = np.zeros(6), np.zeros(6)
    downwash_into(*args, a)
    downwash_into.py_func(*args, b)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-18)
    assert a[2] < 0.0


# ------------------------------------------------------------------ inputs
def test_the_airframes_give_their_discs():
    cf = RotorDiscs.of(CF)
    # the Crazyflie's discs are its X's motor mounts, 46 mm out at 45 degrees
    legs = np.array([CF.leg(k) for k in ("front_left", "back_left", "aft_right", "front_right")])
    np.testing.assert_allclose(cf.positions_B[:, :2], legs[:, :2], atol=1e-4)
    assert cf.radius == 0.0231
    ar = RotorDiscs.of(AR)
    np.testing.assert_array_equal(ar.positions_B, AR.rotor.positions_B())
    assert ar.area == pytest.approx(4 * math.pi * 0.01)


def test_bad_inputs_are_refused_with_their_name():
    no_radius = Rotor(0.19, 1e-7, 0.016, 700.0, 4300.0)
    with pytest.raises(ParameterError, match=r"rotor\.radius"):
        RotorDiscs.of(no_radius)
    with pytest.raises(ParameterError, match=r"rotor\.radius"):
        Rotor(0.19, 1e-7, 0.016, 700.0, 4300.0, radius=-0.1)
    with pytest.raises(ParameterError, match=r"rotor\.disc_layout"):
        Rotor(0.19, 1e-7, 0.016, 700.0, 4300.0, radius=0.1, disc_layout="h")
    with pytest.raises(ParameterError, match=r"downwash\.pressure_coefficient"):
        DownwashParams(pressure_coefficient=2.5)
    with pytest.raises(ParameterError, match=r"downwash\.enabled"):
        DownwashParams(enabled=1)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"source_thrust"):
        _wrench(0.5, thrust=-1.0)
    with pytest.raises(ParameterError, match="target_C_IB"):
        _wrench(0.5, C_t=2.0 * EYE)
