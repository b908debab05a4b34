"""L1 norms (thesis eq. 6.18) against closed forms and independent computations."""

from __future__ import annotations

import itertools
import math

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

from lab.analysis.l1_norm import L1NormResult, l1_norm, l1_norm_poly, l1_norm_value
from tests.analysis.l1_reference import modal_accuracy, modal_envelope, ode_l1
from tests.tolerance import roundoff

# Relative accuracy where l1_norm has nothing to truncate: no zero crossing, or crossings
# found by Newton's method (a crossing's error enters only to second order), and the rest
# closed-form integrals: round-off of sums of a few hundred terms.
EXACT = roundoff(1.0, 256)


def underdamped_closed_form(zeta: float) -> float:
    """||wn^2/(s^2 + 2 zeta wn s + wn^2)||_L1 for 0 < zeta < 1.

    The impulse response (wn/sqrt(1-zeta^2)) e^{-zeta wn t} sin(wd t) changes sign every
    half period pi/wd. The first lobe integrates to the step response at its first peak,
    1 + q with q = exp(-zeta pi / sqrt(1 - zeta^2)); each later lobe is q times the
    previous one. The geometric series gives (1 + q) / (1 - q).
    """
    q = math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta**2))
    return (1.0 + q) / (1.0 - q)


def block_ss(elements: list[list[control.TransferFunction]]) -> control.StateSpace:
    """A MIMO state-space model from SISO elements (block-diagonal A; no Slycot needed)."""
    p, m = len(elements), len(elements[0])
    parts = [[control.ss(g) for g in row] for row in elements]
    a = scipy.linalg.block_diag(*[e.A for row in parts for e in row])
    n = a.shape[0]
    b, c, d = np.zeros((n, m)), np.zeros((p, n)), np.zeros((p, m))
    k = 0
    for i, row in enumerate(parts):
        for j, e in enumerate(row):
            ns = e.A.shape[0]
            b[k : k + ns, j] = e.B[:, 0]
            c[i, k : k + ns] = e.C[0]
            d[i, j] = e.D[0, 0]
            k += ns
    return control.ss(a, b, c, d)


def random_stable_tf(rng: np.random.Generator, order: int) -> tuple[np.ndarray, np.ndarray]:
    """A random stable, strictly proper SISO transfer function with distinct poles."""
    poles: list[complex] = []
    while len(poles) < order:
        if order - len(poles) >= 2 and rng.random() < 0.5:
            re, im = -rng.uniform(0.05, 3.0), rng.uniform(0.2, 4.0)
            poles += [complex(re, im), complex(re, -im)]
        else:
            poles.append(complex(-rng.uniform(0.1, 5.0), 0.0))
    den = np.real(np.poly(poles))
    num = rng.normal(size=rng.integers(1, order + 1))
    return num, den


# --- closed forms ----------------------------------------------------------------------


@pytest.mark.parametrize(("k", "a"), [(1.0, 1.0), (3.0, 0.5), (-2.0, 4.0), (0.1, 100.0)])
def test_first_order(k: float, a: float) -> None:
    expected = pytest.approx(abs(k) / a, rel=EXACT, abs=0)
    assert l1_norm_value(control.tf([k], [1.0, a])) == expected
    assert l1_norm_value(([k], [1.0, a])) == expected
    assert l1_norm_poly([2 * k], [2.0, 2 * a]).value == expected
    assert l1_norm_value(control.ss(control.tf([k], [1.0, a]))) == expected


@pytest.mark.parametrize("k", [2.5, -0.7, 0.0])
def test_pure_gain(k: float) -> None:
    for sys in (k, ([k], [1.0]), control.tf([k], [1.0]), control.ss([], [], [], [[k]])):
        assert l1_norm_value(sys) == abs(k)


@pytest.mark.parametrize(("a", "b"), [(1.0, 2.0), (0.3, 7.0), (5.0, 5.5)])
def test_overdamped_equals_dc_gain(a: float, b: float) -> None:
    # Non-negative impulse response: the L1 norm is the DC gain.
    num, den = [a * b], np.polymul([1.0, a], [1.0, b])
    # no crossing to miss; the residues +-a b / (b - a) cancel: round-off of the envelope
    tol = roundoff(modal_envelope(num, den), 256)
    assert l1_norm_value((num, den)) == pytest.approx(1.0, rel=0, abs=tol)


@pytest.mark.parametrize("wn", [0.2, 1.0, 30.0])
def test_critically_damped_equals_dc_gain(wn: float) -> None:
    sys = control.tf([wn**2], [1.0, 2.0 * wn, wn**2])
    res = l1_norm(sys)
    assert res.finite
    # h >= 0: no crossing, I(inf) = -c A^-1 b in closed form
    assert res.value == pytest.approx(1.0, rel=EXACT, abs=0)
    assert "matrix-exponential" in res.reason  # the repeated-pole path was used
    assert l1_norm_value(control.ss(sys)) == pytest.approx(1.0, rel=EXACT, abs=0)


def test_triple_pole() -> None:
    # 1/(s+1)^3 has impulse response t^2 e^{-t} / 2 >= 0.
    assert l1_norm_value(([1.0], np.poly([-1.0] * 3))) == pytest.approx(1.0, rel=EXACT, abs=0)


def test_repeated_pole_with_sign_change() -> None:
    # (1 - s)/(s + 1)^2 -> h(t) = (2t - 1) e^{-t}; integral of |h| = 4 e^{-1/2} - 1.
    res = l1_norm(([-1.0, 1.0], [1.0, 2.0, 1.0]))
    assert res.value == pytest.approx(4.0 * math.exp(-0.5) - 1.0, rel=EXACT, abs=0)


def test_distinct_poles_with_sign_change() -> None:
    # (1 - s)/((s+1)(s+2)) = 2/(s+1) - 3/(s+2); one zero crossing at ln(3/2); norm 5/6.
    assert l1_norm_value(([-1.0, 1.0], [1.0, 3.0, 2.0])) == pytest.approx(5 / 6, rel=EXACT, abs=0)


@pytest.mark.parametrize("zeta", [0.01, 0.1, 0.3, 0.7])
@pytest.mark.parametrize("wn", [0.5, 4.0])
def test_underdamped_second_order(zeta: float, wn: float) -> None:
    expected = underdamped_closed_form(zeta)
    num, den = [wn**2], [1.0, 2.0 * zeta * wn, wn**2]
    # the crossings beyond the followed tail are not resolved (envelope 1 / zeta)
    tol = modal_accuracy(num, den) + roundoff(expected, 64)
    for sys in ((num, den), control.tf(num, den), control.ss(control.tf(num, den))):
        got = l1_norm_value(sys)
        assert got == pytest.approx(expected, rel=0, abs=tol)


def test_repeated_lightly_damped_pair() -> None:
    # 1/((s+a)^2 + b^2)^2 has h(t) = e^{-a t} (sin bt - bt cos bt) / (2 b^3); integrate
    # |h| with quad between its zeros (found by brentq), an independent computation.
    a, b = 0.1, math.sqrt(1.0 - 0.1**2)
    den = np.polymul([1.0, 2 * a, a * a + b * b], [1.0, 2 * a, a * a + b * b])

    def h(t: float) -> float:
        return math.exp(-a * t) * (math.sin(b * t) - b * t * math.cos(b * t)) / (2 * b**3)

    grid = np.linspace(0.0, 500.0, 50_001)
    vals = np.array([h(t) for t in grid])
    zeros = [
        scipy.optimize.brentq(h, grid[k], grid[k + 1])
        for k in np.flatnonzero(vals[1:-1] * vals[2:] < 0.0) + 1
    ]
    edges = [0.0, *zeros, 500.0]
    pieces = [scipy.integrate.quad(h, lo, hi) for lo, hi in itertools.pairwise(edges)]
    expected = sum(abs(value) for value, _ in pieces)
    quad_error = sum(error for _, error in pieces)  # quad's own error estimates
    res = l1_norm(([1.0], den))
    assert "matrix-exponential" in res.reason
    # the expm path follows the response for (ln 1e10 + 6 n) / alpha: a tail of e^-45 or so
    lab_error = roundoff(expected, 256) + 2 * math.exp(-45.0) * expected
    assert res.value == pytest.approx(expected, rel=0, abs=quad_error + lab_error)
    ode, ode_error = ode_l1(np.array([1.0]), den, 400.0)
    # the ODE run stops at 400 s: |h| <= (1 + b t) e^(-a t) / (2 b^3) integrates beyond to
    # (1 + b T + b / a) e^(-a T) / (2 b^3 a)
    T = 400.0
    cut = (1 + b * T + b / a) * math.exp(-a * T) / (2 * b**3 * a)
    assert res.value == pytest.approx(ode, rel=0, abs=ode_error + lab_error + cut)


@pytest.mark.parametrize(
    ("num", "den", "expected"),
    [
        ([1.0, 2.0], [1.0, 1.0], 2.0),  # 1 + 1/(s+1)
        ([1.0, -1.0], [1.0, 1.0], 3.0),  # 1 - 2/(s+1)
        ([-2.0, 0.0], [1.0, 4.0], 4.0),  # -2 + 8/(s+4): |D| = 2 plus 8/4
    ],
)
def test_direct_feedthrough(num: list[float], den: list[float], expected: float) -> None:
    res = l1_norm((num, den))
    assert res.finite
    assert res.value == pytest.approx(expected, rel=EXACT, abs=0)
    assert "|D|" in res.reason
    assert l1_norm_value(control.ss(control.tf(num, den))) == pytest.approx(expected, rel=EXACT)


# --- MIMO, eq. 6.18 --------------------------------------------------------------------


def test_mimo_row_sum_of_element_norms() -> None:
    s = control.tf("s")
    g = control.tf(
        [[[1.0], [-2.0]], [[1.0], [3.0]]],
        [[[1.0, 1.0], [1.0, 4.0]], [[1.0, 2.0], [1.0, 1.0]]],
    )
    # Element norms [[1, 0.5], [0.5, 3]] -> row sums 1.5 and 3.5 -> 3.5 (first-order
    # elements: no crossings, exact up to round-off)
    exact = {"rel": EXACT, "abs": 0}
    assert l1_norm_value(g) == pytest.approx(3.5, **exact)
    elements = [[g[i, j] for j in range(2)] for i in range(2)]
    # Same system in state space: pole -1 appears twice (repeated eigenvalue of A).
    assert l1_norm_value(block_ss(elements)) == pytest.approx(3.5, **exact)
    # The column sums would give max(1.5, 3.5) too; the transpose distinguishes rows.
    gt = control.tf(
        [[[1.0], [1.0]], [[-2.0], [3.0]]],
        [[[1.0, 1.0], [1.0, 2.0]], [[1.0, 4.0], [1.0, 1.0]]],
    )
    assert l1_norm_value(gt) == pytest.approx(3.5, **exact)
    g3 = control.tf([[[1.0], [-2.0], [1.0]]], [[[1.0, 1.0], [1.0, 4.0], [1.0, 2.0]]])
    assert l1_norm_value(g3) == pytest.approx(2.0, **exact)  # one row: 1 + 0.5 + 0.5
    g4 = control.tf([[[1.0]], [[-2.0]], [[1.0]]], [[[1.0, 1.0]], [[1.0, 4.0]], [[1.0, 2.0]]])
    assert l1_norm_value(g4) == pytest.approx(1.0, **exact)  # three rows: max(1, .5, .5)
    # A row with an oscillating element: the max row is the second one here too.
    wn, zeta = 2.0, 0.1
    osc = wn**2 / (s**2 + 2 * zeta * wn * s + wn**2)
    g2 = control.combine_tf([[1 / (s + 1), 1 / (s + 2)], [osc, (s + 2) / (s + 1)]])
    expected = underdamped_closed_form(zeta) + 2.0
    tol = modal_accuracy([wn**2], [1.0, 2 * zeta * wn, wn**2]) + roundoff(expected, 256)
    assert l1_norm_value(g2) == pytest.approx(expected, rel=0, abs=tol)


def test_mimo_unstable_element_names_it() -> None:
    g = control.tf([[[1.0], [1.0]]], [[[1.0, 1.0], [1.0, -0.5]]])
    res = l1_norm(g)
    assert not res.finite and res.value == math.inf
    assert "element (0, 1)" in res.reason and "unstable" in res.reason


# --- inequalities on random systems ----------------------------------------------------


def test_submultiplicative_and_triangle_on_random_systems() -> None:
    rng = np.random.default_rng(6)
    for _ in range(40):
        n1, d1 = random_stable_tf(rng, int(rng.integers(1, 5)))
        n2, d2 = random_stable_tf(rng, int(rng.integers(1, 5)))
        a, b = l1_norm_value((n1, d1)), l1_norm_value((n2, d2))
        err_a, err_b = modal_accuracy(n1, d1), modal_accuracy(n2, d2)
        n12, d12 = np.polymul(n1, n2), np.polymul(d1, d2)
        prod = l1_norm_value((n12, d12))
        # each norm may be off by its accuracy: the inequalities hold up to those
        assert prod <= a * b + err_a * b + a * err_b + modal_accuracy(n12, d12)
        n_sum = np.polyadd(np.polymul(n1, d2), np.polymul(n2, d1))
        total = l1_norm_value((n_sum, d12))
        assert total <= a + b + err_a + err_b + modal_accuracy(n_sum, d12)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), order=st.integers(1, 6))
def test_norm_bounds_dc_gain_and_peak_gain(seed: int, order: int) -> None:
    # ||G||_L1 >= sup_w |G(jw)| >= |G(0)|: |G(jw)| = |int g(t) e^{-jwt} dt| <= int |g|.
    num, den = random_stable_tf(np.random.default_rng(seed), order)
    value = l1_norm_value((num, den))
    w = np.concatenate([[0.0], np.logspace(-3, 3, 400)])
    peak = float(np.abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w)).max())
    # a grid's peak is below the supremum; both sides within their accuracy
    assert value >= peak - modal_accuracy(num, den) - roundoff(peak, 64)


def test_random_systems_against_ode_integration() -> None:
    rng = np.random.default_rng(1)
    for _ in range(6):
        num, den = random_stable_tf(rng, int(rng.integers(2, 6)))
        slowest = float(-np.roots(den).real.max())
        # the ODE stops at 40 time constants of the slowest pole: e^-40 of the envelope left
        expected, ode_error = ode_l1(num, den, 40.0 / slowest)
        tol = ode_error + modal_accuracy(num, den) + math.exp(-40.0) * modal_envelope(num, den)
        assert l1_norm_value(control.tf(num, den)) == pytest.approx(expected, rel=0, abs=tol)
        assert l1_norm_value(control.ss(control.tf(num, den))) == pytest.approx(
            expected, rel=0, abs=tol
        )


# --- infinite norms --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("num", "den", "word"),
    [
        ([1.0], [1.0, -1.0], "right half-plane"),
        ([1.0], [1.0, 0.0], "imaginary axis"),
        ([1.0], [1.0, 0.0, 1.0], "imaginary axis"),
        ([1.0, 3.0], [1.0, -0.2, 4.0], "right half-plane"),
    ],
)
def test_unstable_is_infinite(num: list[float], den: list[float], word: str) -> None:
    res = l1_norm(control.tf(num, den))
    assert res == L1NormResult(math.inf, False, res.reason)
    assert "unstable" in res.reason and word in res.reason
    assert math.isinf(l1_norm_value(control.ss(control.tf(num, den))))


def test_improper_is_infinite() -> None:
    res = l1_norm(([1.0, 0.0, 0.0], [1.0, 1.0]))
    assert res.value == math.inf and not res.finite
    assert "improper" in res.reason


def test_bad_inputs() -> None:
    with pytest.raises(ValueError, match="continuous-time"):
        l1_norm(control.tf([1.0], [1.0, 0.5], 0.1))
    with pytest.raises(TypeError):
        l1_norm("1/(s+1)")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="zero"):
        l1_norm(([1.0], [0.0]))
