"""Closed-loop L1 quantities of the velocity architecture (thesis Section 6.3, 6.4).

The polynomial closed forms are checked against python-control transfer-function
algebra of the thesis definitions (eqs. 6.28-6.33, 6.36, 6.47), the L1 norms against an
independent ODE integration, and the behaviour at low and high cutoffs as it really is
for the thesis definitions.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.signal
from hypothesis import given
from hypothesis import strategies as st

from lab.analysis.l1_closed_loop import (
    ReferenceSystem,
    VelocityL1Params,
    analyze_velocity_l1,
    default_frequencies,
    low_pass_filter,
    predictor,
    tuning_from_zeta_omega,
    zeta_omega_from_tuning,
)

s = control.tf("s")

# Commanded-to-actual velocity responses. first_order: the plausible lag of the brief;
# with_attitude_lag: the same plus the 0.12 s attitude lag of ardrone-dynamics.md;
# with_delay: plus a 2nd-order Pade approximation of a 0.1 s transport delay.
PLANTS = {
    "first_order": 1 / (0.4 * s + 1),
    "with_attitude_lag": 1 / ((0.4 * s + 1) * (0.12 * s + 1)),
    "with_delay": control.tf(*control.pade(0.1, 2)) / (0.4 * s + 1),
}
TUNED = {"omega_c": 1.8, "m": 2.1, "K": 0.5, "L": 0.1, "L0": 0.0}  # thesis x/y, 3rd order
NAMES = ("H", "F", "G", "H0", "H1", "HCF", "FHC_over_M")


def control_definitions(A: control.TransferFunction, p: VelocityL1Params) -> dict:
    """The thesis definitions written literally with python-control algebra."""
    C = control.tf(*low_pass_filter(p.omega_c, p.filter_order))
    M = control.tf(*predictor(p.m))
    den = C * A + (1 - C) * M
    H = A * M / den  # (6.28)
    F = control.feedback(1 / s, H * C * p.K)  # (6.29): 1/(s + H C K)
    return {
        "C": C,
        "M": M,
        "H": H,
        "F": F,
        "G": H * (1 - C) * F,  # (6.31)
        "H0": A / den,  # (6.32)
        "H1": (A - M) * C / den,  # (6.33)
        "HCF": H * C * F,  # (6.36)
        "FHC_over_M": F * H * C / M,  # (6.47)
    }


def ode_l1(num: np.ndarray, den: np.ndarray, t_end: float) -> float:
    """Independent L1 norm: x' = A x, J' = |c x| with scipy's DOP853, plus |D|."""
    a, b, c, d = scipy.signal.tf2ss(num, den)
    n = a.shape[0]

    def rhs(_t: float, z: np.ndarray) -> np.ndarray:
        return np.concatenate([a @ z[:n], [abs(c[0] @ z[:n])]])

    z0 = np.concatenate([b[:, 0], [0.0]])
    sol = scipy.integrate.solve_ivp(rhs, (0.0, t_end), z0, method="DOP853", rtol=1e-11, atol=1e-13)
    return float(sol.y[-1, -1]) + abs(float(d[0, 0]))


# --- thesis tuned values ---------------------------------------------------------------


@pytest.mark.parametrize("tau", [0.3, 0.4, 0.5])
def test_tuned_values_everything_finite_and_condition_holds(tau: float) -> None:
    res = analyze_velocity_l1(VelocityL1Params(1 / (tau * s + 1), **TUNED))
    for name in NAMES:
        tf = getattr(res, name)
        assert tf.stable, name
        assert tf.l1.finite and math.isfinite(tf.l1.value), name
    assert res.condition_holds
    assert 0.0 < res.G_l1 < 1.0 / TUNED["L"]
    assert res.condition_value == pytest.approx(res.G_l1 * TUNED["L"])
    assert res.margin == pytest.approx(1.0 - res.G_l1 * TUNED["L"])
    assert math.isfinite(res.rho_r) and math.isfinite(res.gamma_ratio)
    assert res.verdict.startswith("L1-norm condition holds: ||G||_L1 L = ")
    assert f"< 1 (margin {res.margin:.3g})" in res.verdict


def test_rho_r_and_gamma_ratio_follow_their_definitions() -> None:
    p = VelocityL1Params(PLANTS["first_order"], **{**TUNED, "L0": 0.2}, r2_inf=2.0)
    res = analyze_velocity_l1(p)
    g = ode_l1(res.G.num, res.G.den, 150.0)
    hcf = ode_l1(res.HCF.num, res.HCF.den, 150.0)
    fhcm = ode_l1(res.FHC_over_M.num, res.FHC_over_M.den, 150.0)
    assert res.G_l1 == pytest.approx(g, rel=1e-7)
    # (6.36) and (6.47)
    assert res.rho_r == pytest.approx((p.K * hcf * 2.0 + g * 0.2) / (1.0 - g * p.L), rel=1e-7)
    assert res.gamma_ratio == pytest.approx(fhcm / (1.0 - g * p.L), rel=1e-7)


# --- polynomial forms against python-control -------------------------------------------


@pytest.mark.parametrize("plant", sorted(PLANTS))
@pytest.mark.parametrize("order", [1, 3])
@pytest.mark.parametrize(("omega_c", "m", "K"), [(1.8, 2.1, 0.5), (1.45, 1.65, 0.35), (4, 3, 1)])
def test_polynomials_match_python_control(
    plant: str, order: int, omega_c: float, m: float, K: float
) -> None:
    p = VelocityL1Params(PLANTS[plant], m=m, omega_c=omega_c, K=K, filter_order=order)
    res = analyze_velocity_l1(p)
    ref = control_definitions(PLANTS[plant], p)
    w = res.bode.omega
    for name in ("C", "M", *NAMES):
        mine = getattr(res, name)(1j * w)
        theirs = control.frequency_response(ref[name], w).complex
        np.testing.assert_allclose(mine, theirs, rtol=1e-9, err_msg=name)
    for name, fr in res.bode.items():
        theirs = control.frequency_response(ref[name], w)
        np.testing.assert_allclose(fr.magnitude, theirs.magnitude, rtol=1e-9, err_msg=name)
        dphase = np.angle(np.exp(1j * (fr.phase - theirs.phase)))
        np.testing.assert_allclose(dphase, 0.0, atol=1e-9, err_msg=name)
        assert np.all(np.abs(np.diff(fr.phase)) < np.pi)  # unwrapped


def test_lazy_control_objects_equal_the_polynomials() -> None:
    res = analyze_velocity_l1(VelocityL1Params(PLANTS["with_delay"], **TUNED))
    w = np.logspace(-1, 2, 50)
    for name in NAMES:
        tf = getattr(res, name)
        sys = tf.tf()
        assert isinstance(sys, control.TransferFunction)
        np.testing.assert_allclose(
            control.frequency_response(sys, w).complex, tf(1j * w), rtol=1e-12
        )
    np.testing.assert_allclose(
        np.sort_complex(control.poles(res.G.tf())), np.sort_complex(res.G.poles), rtol=1e-9
    )


def test_thesis_identities_6_34_and_6_35() -> None:
    res = analyze_velocity_l1(VelocityL1Params(PLANTS["with_attitude_lag"], **TUNED))
    z = 1j * np.logspace(-2, 2, 80) + 0.3
    np.testing.assert_allclose(res.M(z) * res.H0(z), res.H(z), rtol=1e-10)  # (6.34)
    lhs = res.M(z) * (res.C(z) + res.H1(z) * (1 - res.C(z)))
    np.testing.assert_allclose(lhs, res.H(z) * res.C(z), rtol=1e-10)  # (6.35)


@pytest.mark.parametrize("order", [1, 3])
@pytest.mark.parametrize("omega_c", [0.5, 1.8, 200.0])
def test_filter_dc_gain_and_steady_state_gains(order: int, omega_c: float) -> None:
    num, den = low_pass_filter(omega_c, order)
    assert np.polyval(num, 0.0) / np.polyval(den, 0.0) == pytest.approx(1.0)
    res = analyze_velocity_l1(VelocityL1Params(PLANTS["first_order"], omega_c=omega_c))
    assert res.C(0.0) == pytest.approx(1.0)
    assert res.H(0.0) == pytest.approx(1.0)  # C(0) = 1 makes H(0) = M(0) = 1
    assert res.F(0.0) == pytest.approx(1.0 / res.params.K)
    assert res.params.K * res.HCF(0.0) == pytest.approx(1.0)  # y_2 tracks r_2
    assert res.G(0.0) == pytest.approx(0.0)  # constant disturbances are rejected


def test_third_order_filter_is_eq_6_54() -> None:
    w = 1.8
    num, den = low_pass_filter(w, 3)
    sys = (3 * w**2 * s + w**3) / (s + w) ** 3
    np.testing.assert_allclose(num, sys.num[0][0])
    np.testing.assert_allclose(den, sys.den[0][0])


# --- where the condition holds and where it fails --------------------------------------


def test_high_cutoff_first_order_plant_still_holds() -> None:
    # True behaviour of the thesis definitions: for A = 1/(tau s + 1) the filter C -> 1
    # makes H -> M and 1 - C -> 0, so ||G||_L1 shrinks as omega_c grows; omega_c = 200
    # does NOT break the condition for this plant.
    norms = []
    for omega_c in (1.8, 5.0, 20.0, 200.0):
        res = analyze_velocity_l1(VelocityL1Params(PLANTS["first_order"], omega_c=omega_c))
        assert res.condition_holds
        norms.append(res.G_l1)
    assert all(a > b for a, b in itertools.pairwise(norms))
    assert norms[-1] < 1e-3


def test_high_cutoff_with_attitude_lag_makes_H_unstable() -> None:
    # With one more lag in the plant, C A + (1 - C) M gets a right-half-plane zero once
    # omega_c exceeds about 15.4 rad/s: H, H0, H1 (and F, G) become unstable.
    res = analyze_velocity_l1(VelocityL1Params(PLANTS["with_attitude_lag"], omega_c=200.0))
    assert not res.H.stable and not res.H0.stable and not res.H1.stable
    assert not res.condition_holds
    assert math.isinf(res.G_l1) and math.isinf(res.rho_r) and math.isinf(res.gamma_ratio)
    assert res.verdict.startswith("L1-norm condition fails: H(s) (eq. 6.28) is unstable")
    assert "omega_c" in res.verdict
    assert not res.H.l1.finite and "unstable" in res.H.l1.reason


def test_norm_blows_up_before_H_goes_unstable() -> None:
    plant = PLANTS["with_attitude_lag"]
    norms = [
        analyze_velocity_l1(VelocityL1Params(plant, omega_c=w)).G_l1
        for w in (10.0, 14.0, 15.0, 15.3)
    ]
    assert all(a < b for a, b in itertools.pairwise(norms))
    near = analyze_velocity_l1(VelocityL1Params(plant, omega_c=15.35))
    assert near.H.stable and near.F.stable and not near.condition_holds
    assert near.condition_value >= 1.0 and near.margin < 0.0
    assert near.verdict.startswith("L1-norm condition fails: ||G||_L1 L = ")
    assert ">= 1" in near.verdict
    assert not analyze_velocity_l1(VelocityL1Params(plant, omega_c=15.5)).H.stable


def test_low_cutoff_makes_F_unstable_and_smaller_K_fixes_it() -> None:
    plant = PLANTS["first_order"]
    res = analyze_velocity_l1(VelocityL1Params(plant, omega_c=0.3, K=0.5))
    assert res.H.stable and not res.F.stable and not res.G.stable
    assert not res.condition_holds and math.isinf(res.rho_r)
    assert res.verdict.startswith("L1-norm condition fails: F(s) (eq. 6.29) is unstable")
    assert "smaller K" in res.verdict
    # K = 0.2 stabilises F but ||G||_L1 = 11.9 is still too large for L = 0.1; K = 0.1
    # brings it to 8.0 and the condition holds.
    smaller = analyze_velocity_l1(VelocityL1Params(plant, omega_c=0.3, K=0.2))
    assert smaller.F.stable and smaller.G_l1 > 1.0 / smaller.params.L
    assert analyze_velocity_l1(VelocityL1Params(plant, omega_c=0.3, K=0.1)).condition_holds


def test_large_lipschitz_bound_fails_the_condition() -> None:
    p = VelocityL1Params(PLANTS["first_order"], **TUNED)
    g = analyze_velocity_l1(p).G_l1
    below = analyze_velocity_l1(dataclasses.replace(p, L=0.99 / g))
    above = analyze_velocity_l1(dataclasses.replace(p, L=1.01 / g))
    assert below.condition_holds and below.margin == pytest.approx(0.01)
    assert not above.condition_holds and above.margin == pytest.approx(-0.01)
    assert math.isinf(above.rho_r) and math.isinf(above.gamma_ratio)
    assert "fails" in above.verdict
    zero = analyze_velocity_l1(dataclasses.replace(p, L=0.0))
    assert zero.condition_holds and zero.margin == 1.0


def test_zero_gain_gives_marginal_F() -> None:
    res = analyze_velocity_l1(VelocityL1Params(PLANTS["first_order"], K=0.0))
    assert not res.F.stable and "imaginary axis" in res.F.stability
    assert res.reference is None


# --- reference system, eqs. 6.55-6.56 --------------------------------------------------


def test_reference_system_of_thesis_tuning() -> None:
    zeta, omega_0 = zeta_omega_from_tuning(2.1, 0.5)
    assert omega_0 == pytest.approx(math.sqrt(1.05))
    assert zeta == pytest.approx(2.1 / (2 * math.sqrt(1.05)))
    ref = ReferenceSystem(2.1, 0.5)
    # (6.55) is F H K with C = 1, where H reduces to M: 1/(s + M K) * M K.
    M = control.tf([2.1], [1.0, 2.1])
    literal = control.feedback(1 / s, M * 0.5) * M * 0.5
    w = np.logspace(-2, 2, 60)
    np.testing.assert_allclose(
        control.frequency_response(ref.tf(), w).complex,
        control.frequency_response(literal, w).complex,
        rtol=1e-10,
    )
    assert analyze_velocity_l1(VelocityL1Params(PLANTS["first_order"])).reference == ref


@given(
    zeta=st.floats(0.05, 5.0),
    omega_0=st.floats(0.05, 50.0),
)
def test_zeta_omega_round_trip(zeta: float, omega_0: float) -> None:
    m, K = tuning_from_zeta_omega(zeta, omega_0)
    assert m == pytest.approx(2 * zeta * omega_0) and K == pytest.approx(omega_0 / (2 * zeta))
    z2, w2 = zeta_omega_from_tuning(m, K)
    assert z2 == pytest.approx(zeta, rel=1e-12) and w2 == pytest.approx(omega_0, rel=1e-12)
    ref = ReferenceSystem.from_zeta_omega(zeta, omega_0)
    np.testing.assert_allclose(ref.den, [1.0, 2 * zeta * omega_0, omega_0**2], rtol=1e-12)


@given(m=st.floats(0.05, 50.0), K=st.floats(0.01, 20.0))
def test_m_K_round_trip(m: float, K: float) -> None:
    m2, K2 = tuning_from_zeta_omega(*zeta_omega_from_tuning(m, K))
    assert m2 == pytest.approx(m, rel=1e-12) and K2 == pytest.approx(K, rel=1e-12)


# --- inputs ----------------------------------------------------------------------------


def test_default_grid_and_custom_grid() -> None:
    w = default_frequencies()
    assert w.size == 200
    np.testing.assert_allclose(np.diff(np.log10(w)), np.diff(np.log10(w))[0])
    res = analyze_velocity_l1(VelocityL1Params(PLANTS["first_order"]))
    assert res.bode.omega.size == 200 and res.bode.G.magnitude.size == 200
    custom = analyze_velocity_l1(VelocityL1Params(PLANTS["first_order"]), omega=[0.1, 1.0])
    assert custom.bode.H.response.shape == (2,)
    assert custom.bode.C.magnitude_db[0] == pytest.approx(20 * np.log10(abs(custom.C(0.1j))))


def test_plant_as_coefficient_pair_equals_transfer_function() -> None:
    a = analyze_velocity_l1(VelocityL1Params(([1.0], [0.4, 1.0]), **TUNED))
    b = analyze_velocity_l1(VelocityL1Params(PLANTS["first_order"], **TUNED))
    assert a.G_l1 == pytest.approx(b.G_l1, rel=1e-12)
    assert a.verdict == b.verdict


@pytest.mark.parametrize(
    "changes",
    [{"m": 0.0}, {"omega_c": -1.0}, {"filter_order": 2}, {"L": -0.1}, {"r2_inf": math.nan}],
)
def test_invalid_parameters_raise(changes: dict) -> None:
    with pytest.raises(ValueError):
        VelocityL1Params(PLANTS["first_order"], **changes)


def test_invalid_plants_raise() -> None:
    with pytest.raises(ValueError, match="proper"):
        VelocityL1Params(([1.0, 0.0, 0.0], [1.0, 1.0]))
    with pytest.raises(ValueError, match="SISO"):
        VelocityL1Params(control.tf([[[1.0], [1.0]]], [[[1.0, 1.0], [1.0, 2.0]]]))
    with pytest.raises(TypeError):
        VelocityL1Params("1/(s+1)")  # type: ignore[arg-type]
