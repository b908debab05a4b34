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
from tests.analysis.l1_reference import modal_accuracy, modal_envelope, ode_l1
from tests.tolerance import assert_close, polyval_condition, roundoff

EXACT = roundoff(1.0, 16)  # relative: a closed form of a few operations


def eval_tol(s: np.ndarray, *systems) -> np.ndarray:
    """Relative tolerance of comparing transfer functions evaluated at ``s``: the sum of
    their evaluation conditions (num, den pairs) times the round-off of a Horner sum."""
    kappa = sum(polyval_condition(num, den, s) for num, den in systems)
    return roundoff(1.0, 32) * kappa


def coefficients(sys: control.TransferFunction) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(sys.num[0][0]), np.asarray(sys.den[0][0])


s = control.tf("s")

# Commanded-to-actual velocity responses. first_order: the plausible lag of the brief;
# with_attitude_lag: the same plus a 0.12 s attitude lag (docs/vehicle-response.md §3);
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
    assert res.condition_value == pytest.approx(res.G_l1 * TUNED["L"], rel=EXACT, abs=0)
    assert res.margin == pytest.approx(1.0 - res.G_l1 * TUNED["L"], rel=0, abs=EXACT)
    assert math.isfinite(res.rho_r) and math.isfinite(res.gamma_ratio)
    assert res.verdict.startswith("L1-norm condition holds: ||G||_L1 L = ")
    assert f"< 1 (margin {res.margin:.3g})" in res.verdict


def test_rho_r_and_gamma_ratio_follow_their_definitions() -> None:
    p = VelocityL1Params(PLANTS["first_order"], **{**TUNED, "L0": 0.2}, r2_inf=2.0)
    res = analyze_velocity_l1(p)
    # each norm: the ODE's error estimate plus l1_norm's accuracy, plus the ODE's stop at
    # 150 s, where the slowest mode has decayed to exp(-alpha 150) of the envelope
    norms, errors = {}, {}
    for name in ("G", "HCF", "FHC_over_M"):
        tf = getattr(res, name)
        norms[name], ode_error = ode_l1(tf.num, tf.den, 150.0)
        alpha = -np.max(np.roots(tf.den).real)
        cut = np.exp(-alpha * 150.0) * modal_envelope(tf.num, tf.den)
        errors[name] = ode_error + modal_accuracy(tf.num, tf.den) + cut
    g, hcf, fhcm = norms["G"], norms["HCF"], norms["FHC_over_M"]
    assert res.G_l1 == pytest.approx(g, rel=0, abs=errors["G"])
    # (6.36) and (6.47), first order in the norms' errors
    den = 1.0 - g * p.L
    rho = (p.K * hcf * 2.0 + g * 0.2) / den
    d_rho = (p.K * 2.0 * errors["HCF"] + 0.2 * errors["G"]) / den + rho * p.L * errors["G"] / den
    assert res.rho_r == pytest.approx(rho, rel=0, abs=d_rho)
    gamma = fhcm / den
    d_gamma = errors["FHC_over_M"] / den + gamma * p.L * errors["G"] / den
    assert res.gamma_ratio == pytest.approx(gamma, rel=0, abs=d_gamma)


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
    rtol = {}
    for name in ("C", "M", *NAMES):
        mine = getattr(res, name)
        theirs = control.frequency_response(ref[name], w).complex
        # python-control's algebra keeps the factors the closed forms cancel: its
        # polynomials can be worse conditioned than ours
        rtol[name] = eval_tol(1j * w, (mine.num, mine.den), coefficients(ref[name]))
        assert_close(mine(1j * w), theirs, rtol[name] * np.abs(theirs), name)
    for name, fr in res.bode.items():
        theirs = control.frequency_response(ref[name], w)
        assert_close(fr.magnitude, theirs.magnitude, rtol[name] * theirs.magnitude, name)
        dphase = np.angle(np.exp(1j * (fr.phase - theirs.phase)))
        assert_close(dphase, 0.0, rtol[name], name)  # a relative error e turns it by <= e rad
        assert np.all(np.abs(np.diff(fr.phase)) < np.pi)  # unwrapped


def test_lazy_control_objects_equal_the_polynomials() -> None:
    res = analyze_velocity_l1(VelocityL1Params(PLANTS["with_delay"], **TUNED))
    w = np.logspace(-1, 2, 50)
    for name in NAMES:
        tf = getattr(res, name)
        sys = tf.tf()
        assert isinstance(sys, control.TransferFunction)
        value = tf(1j * w)
        tol = eval_tol(1j * w, (tf.num, tf.den), coefficients(sys)) * np.abs(value)
        assert_close(control.frequency_response(sys, w).complex, value, tol, tf.name)
    # roots of one polynomial by two routes; distinct, well separated poles
    poles = np.sort_complex(res.G.poles)
    tol = roundoff(np.abs(poles), 256)
    assert_close(np.sort_complex(control.poles(res.G.tf())), poles, tol, "poles of G")


def test_thesis_identities_6_34_and_6_35() -> None:
    res = analyze_velocity_l1(VelocityL1Params(PLANTS["with_attitude_lag"], **TUNED))
    z = 1j * np.logspace(-2, 2, 80) + 0.3

    def tol(*names: str) -> np.ndarray:
        return eval_tol(z, *((getattr(res, n).num, getattr(res, n).den) for n in names))

    want = res.H(z)
    assert_close(res.M(z) * res.H0(z), want, tol("M", "H0", "H") * np.abs(want), "(6.34)")
    lhs = res.M(z) * (res.C(z) + res.H1(z) * (1 - res.C(z)))
    want = res.H(z) * res.C(z)
    # 1 - C cancels where C is near 1: its terms, C itself, set the size
    scale = np.abs(res.M(z)) * (np.abs(res.C(z)) * (1 + np.abs(res.H1(z))) + np.abs(res.H1(z)))
    assert_close(lhs, want, tol("M", "C", "H1", "H") * np.maximum(scale, np.abs(want)), "(6.35)")


@pytest.mark.parametrize("order", [1, 3])
@pytest.mark.parametrize("omega_c", [0.5, 1.8, 200.0])
def test_filter_dc_gain_and_steady_state_gains(order: int, omega_c: float) -> None:
    num, den = low_pass_filter(omega_c, order)
    exact = {"rel": EXACT, "abs": 0}
    assert np.polyval(num, 0.0) / np.polyval(den, 0.0) == pytest.approx(1.0, **exact)
    res = analyze_velocity_l1(VelocityL1Params(PLANTS["first_order"], omega_c=omega_c))
    assert res.C(0.0) == pytest.approx(1.0, **exact)
    assert res.H(0.0) == pytest.approx(1.0, **exact)  # C(0) = 1 makes H(0) = M(0) = 1
    assert res.F(0.0) == pytest.approx(1.0 / res.params.K, **exact)
    assert res.params.K * res.HCF(0.0) == pytest.approx(1.0, **exact)  # y_2 tracks r_2
    assert res.G(0.0) == pytest.approx(0.0, abs=EXACT)  # constant disturbances are rejected


def test_third_order_filter_is_eq_6_54() -> None:
    w = 1.8
    num, den = low_pass_filter(w, 3)
    sys = (3 * w**2 * s + w**3) / (s + w) ** 3
    np.testing.assert_allclose(num, sys.num[0][0], rtol=EXACT, atol=0)
    np.testing.assert_allclose(den, sys.den[0][0], rtol=EXACT, atol=0)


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
    # 1 - 0.99: the round-off of 1 (and of G L) stays in the difference
    assert below.condition_holds and below.margin == pytest.approx(0.01, rel=0, abs=EXACT)
    assert not above.condition_holds and above.margin == pytest.approx(-0.01, rel=0, abs=EXACT)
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
    assert omega_0 == pytest.approx(math.sqrt(1.05), rel=EXACT, abs=0)
    assert zeta == pytest.approx(2.1 / (2 * math.sqrt(1.05)), rel=EXACT, abs=0)
    ref = ReferenceSystem(2.1, 0.5)
    # (6.55) is F H K with C = 1, where H reduces to M: 1/(s + M K) * M K.
    M = control.tf([2.1], [1.0, 2.1])
    literal = control.feedback(1 / s, M * 0.5) * M * 0.5
    w = np.logspace(-2, 2, 60)
    want = control.frequency_response(literal, w).complex
    tol = eval_tol(1j * w, (ref.num, ref.den), coefficients(literal)) * np.abs(want)
    assert_close(control.frequency_response(ref.tf(), w).complex, want, tol, "(6.55)")
    assert analyze_velocity_l1(VelocityL1Params(PLANTS["first_order"])).reference == ref


@given(
    zeta=st.floats(0.05, 5.0),
    omega_0=st.floats(0.05, 50.0),
)
def test_zeta_omega_round_trip(zeta: float, omega_0: float) -> None:
    m, K = tuning_from_zeta_omega(zeta, omega_0)
    exact = {"rel": EXACT, "abs": 0}
    assert m == pytest.approx(2 * zeta * omega_0, **exact)
    assert K == pytest.approx(omega_0 / (2 * zeta), **exact)
    z2, w2 = zeta_omega_from_tuning(m, K)
    assert z2 == pytest.approx(zeta, **exact) and w2 == pytest.approx(omega_0, **exact)
    ref = ReferenceSystem.from_zeta_omega(zeta, omega_0)
    np.testing.assert_allclose(ref.den, [1.0, 2 * zeta * omega_0, omega_0**2], rtol=EXACT)


@given(m=st.floats(0.05, 50.0), K=st.floats(0.01, 20.0))
def test_m_K_round_trip(m: float, K: float) -> None:
    m2, K2 = tuning_from_zeta_omega(*zeta_omega_from_tuning(m, K))
    assert m2 == pytest.approx(m, rel=EXACT, abs=0) and K2 == pytest.approx(K, rel=EXACT, abs=0)


# --- inputs ----------------------------------------------------------------------------


def test_default_grid_and_custom_grid() -> None:
    w = default_frequencies()
    assert w.size == 200
    steps = np.diff(np.log10(w))
    # log10 of numbers up to 1e3 loses eps * 3 absolutely: relative to the step
    np.testing.assert_allclose(steps, steps[0], rtol=roundoff(3.0 / steps[0], 4))
    res = analyze_velocity_l1(VelocityL1Params(PLANTS["first_order"]))
    assert res.bode.omega.size == 200 and res.bode.G.magnitude.size == 200
    custom = analyze_velocity_l1(VelocityL1Params(PLANTS["first_order"]), omega=[0.1, 1.0])
    assert custom.bode.H.response.shape == (2,)
    db = 20 * np.log10(abs(custom.C(0.1j)))
    assert custom.bode.C.magnitude_db[0] == pytest.approx(db, rel=0, abs=roundoff(20.0, 16))


def test_plant_as_coefficient_pair_equals_transfer_function() -> None:
    a = analyze_velocity_l1(VelocityL1Params(([1.0], [0.4, 1.0]), **TUNED))
    b = analyze_velocity_l1(VelocityL1Params(PLANTS["first_order"], **TUNED))
    # the same polynomials up to the round-off of normalising them
    G = b.G
    assert a.G_l1 == pytest.approx(b.G_l1, rel=0, abs=roundoff(modal_envelope(G.num, G.den), 256))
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
