"""Tolerances derived from the accuracy of what a test compares.

Round-off. A floating-point result computed with ``n`` operations (additions, products,
one step of a recursion, ...) on numbers of size ``scale`` lies within
``gamma_n * scale`` of the exact value, ``gamma_n = n u / (1 - n u)`` with the unit
round-off ``u = eps / 2`` (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd
ed., §3.1; for a dot product ``|fl(x.y) - x.y| <= gamma_n |x|.|y|``). Two computations of
one quantity therefore differ by at most about ``n eps scale``: :func:`roundoff`.

``scale`` is the size of the terms that are summed, not of the result: when terms cancel
(a prediction error ``y_hat - y``, an equilibrium where forces balance) the error is set by
the terms. ``condition`` multiplies in the conditioning of a solve or an inverse.

The bounds are worst cases; typical errors are smaller by about ``sqrt(n)``, so a test at
such a tolerance does not flake across machines, BLAS builds or library versions, and any
real mistake (a sign, a wrong matrix, a shifted sample) is many orders of magnitude larger.
"""

from __future__ import annotations

import numpy as np

EPS = float(np.finfo(float).eps)
"""Machine epsilon of float64, 2.22e-16 (twice the unit round-off)."""


def roundoff(scale: float | np.ndarray, n_ops: float, condition: float = 1.0) -> float | np.ndarray:
    """The largest round-off difference of two ``n_ops``-operation computations of a value.

    Args:
        scale: size of the terms that make up the value (same units as the value).
        n_ops: number of floating-point operations each term passes through (the length of
            a sum, the steps of a recursion times the operations per step).
        condition: condition number of the problem solved (1 for sums and products).

    Returns:
        ``n_ops * eps * condition * scale``, an absolute tolerance.
    """
    return n_ops * EPS * condition * np.abs(scale)


def rk4_error(omega: float, h: float, duration: float) -> float:
    """Leading-order relative global error of classical Runge-Kutta 4 on a smooth motion.

    One step of RK4 on ``x' = i omega x`` errs by ``(omega h)^5 / 120`` (the first Taylor
    term it drops); over ``duration / h`` steps the error grows to ``(omega h)^4 omega T /
    120``. The factor 1/120 is left out, as allowance for the other terms of a nonlinear
    motion: the returned ``(omega h)^4 omega T`` is an upper estimate.

    Args:
        omega: fastest rate of the motion [rad/s] (largest body rate, or frequency).
        h: integration step [s].
        duration: length of the flight [s].
    """
    return (omega * h) ** 4 * omega * duration


def rk4_energy_error(omega: float, h: float, duration: float) -> float:
    """Leading-order relative drift of an invariant like the energy under RK4.

    On ``x' = i omega x`` RK4 errs in phase by ``(omega h)^5 / 120`` per step but in
    amplitude only by ``(omega h)^6 / 144``, so a quadratic invariant drifts one order
    later than the state: ``(omega h)^5 omega T`` (again without the small constant).
    """
    return (omega * h) ** 5 * omega * duration


def assert_close(actual: object, desired: object, atol: float | np.ndarray, what: str = "") -> None:
    """Assert ``|actual - desired| <= atol`` entry by entry; ``atol`` may be an array.

    (``numpy.testing.assert_allclose`` takes a scalar tolerance only.)
    """
    a, d = np.asarray(actual), np.asarray(desired)  # real or complex
    err = np.abs(a - d)
    tol = np.broadcast_to(np.asarray(atol, dtype=float), err.shape)
    bad = ~(err <= tol)
    if np.any(bad):
        i = np.unravel_index(np.argmax(np.where(bad, err - tol, -np.inf)), err.shape)
        raise AssertionError(
            f"{what or 'values'}: {int(bad.sum())} of {err.size} entries off by more than "
            f"their tolerance; worst at {tuple(int(k) for k in i)}: {a[i]!r} vs {d[i]!r}, "
            f"error {err[i]:.3g} > {tol[i]:.3g}"
        )


def assert_mass_close(actual: object, desired: object, *parts: object, n_ops: int = 16) -> None:
    """Assert two sets of mass properties agree to the round-off of building them.

    ``parts`` are the bodies summed or removed to get them (``MassProperties`` or
    ``RigidPayload``; default: ``desired`` alone). The tolerances follow the size of the
    parts, not of the result: removing a payload cancels its terms.
    """
    bodies = parts or (desired,)
    mass = sum(float(getattr(b, "m", getattr(b, "mass", 0.0))) for b in bodies)
    moment = sum(_first_moment(b) for b in bodies)
    inertia = sum(_inertia(b) for b in bodies)
    m_a, m_d = float(actual.m), float(desired.m)  # type: ignore[attr-defined]
    assert abs(m_a - m_d) <= roundoff(mass, n_ops), f"m: {m_a!r} vs {m_d!r}"
    assert_close(actual.r_off, desired.r_off, roundoff(moment / min(m_a, m_d), n_ops), "r_off")  # type: ignore[attr-defined]
    assert_close(actual.J, desired.J, roundoff(inertia, n_ops), "J")  # type: ignore[attr-defined]


def _first_moment(body: object) -> float:
    if hasattr(body, "first_moment"):
        return float(np.linalg.norm(body.first_moment))
    return float(body.mass * np.linalg.norm(body.position_B))  # type: ignore[attr-defined]


def _inertia(body: object) -> float:
    J = body.J if hasattr(body, "J") else body.inertia_about_origin()  # type: ignore[attr-defined]
    return float(np.max(np.abs(J)))


def polyval_condition(num: np.ndarray, den: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Relative condition number of evaluating ``num(s) / den(s)`` from its coefficients.

    Horner's rule errs by about ``n eps sum_k |a_k| |s|^k`` (Higham §5.1), so relative to
    the value: ``sum |a_k| |s|^k / |a(s)|`` for the numerator plus the same for the
    denominator. It is large where the value is the cancellation of large terms (near a
    zero or pole, or at high frequency for coefficients of mixed sign).
    """
    s = np.asarray(s, dtype=complex)
    total = np.zeros(s.shape)
    for poly in (np.atleast_1d(num), np.atleast_1d(den)):
        terms = np.polyval(np.abs(poly), np.abs(s))
        total = total + terms / np.maximum(np.abs(np.polyval(poly, s)), np.finfo(float).tiny)
    return total
