"""Independent answers for L1 norms, each with the accuracy it has.

- :func:`ode_l1` integrates ``x' = A x`` and ``integral |c x|`` with scipy's DOP853, piece
  by piece between the zero crossings, and estimates its own error by integrating again at
  a hundred times the tolerance;
- :func:`modal_accuracy` is how close :func:`lab.analysis.l1_norm.l1_norm` comes by
  construction for a system with distinct poles.
"""

from __future__ import annotations

import numpy as np
import scipy.integrate
import scipy.signal

from lab.analysis.l1_norm import _TAIL_RTOL
from tests.tolerance import roundoff

ODE_RTOL = 1e-11


def _integrate(a, b, c, t_end: float, rtol: float) -> float:
    """integral |c x| over [0, t_end] as sum |J(z_k+1) - J(z_k)| with J' = c x, stopping at
    each zero crossing z_k of c x (an event), so that every piece is smooth."""
    n = a.shape[0]

    def rhs(_t: float, z: np.ndarray) -> np.ndarray:
        return np.concatenate([a @ z[:n], [c[0] @ z[:n]]])

    def crossing(_t: float, z: np.ndarray) -> float:
        return float(c[0] @ z[:n])

    z0 = np.concatenate([b[:, 0], [0.0]])
    sol = scipy.integrate.solve_ivp(
        rhs, (0.0, t_end), z0, method="DOP853", rtol=rtol, atol=rtol * 1e-2, events=crossing
    )
    J = np.concatenate([[0.0], sol.y_events[0][:, -1], [sol.y[-1, -1]]])
    return float(np.sum(np.abs(np.diff(J))))


def ode_l1(num: np.ndarray, den: np.ndarray, t_end: float) -> tuple[float, float]:
    """||num/den||_L1 by ODE integration up to ``t_end`` [s], and a bound on its error.

    The error bound is the change when the tolerances are a hundred times looser: that run
    errs more, so the difference bounds the error of the finer one.
    """
    a, b, c, d = scipy.signal.tf2ss(num, den)
    fine = _integrate(a, b, c, t_end, ODE_RTOL)
    coarse = _integrate(a, b, c, t_end, 100 * ODE_RTOL)
    return fine + abs(float(d[0, 0])), abs(fine - coarse)


def modal_envelope(num: np.ndarray, den: np.ndarray) -> float:
    """Integral of the impulse response's envelope, sum_k |r_k| / alpha_k (distinct poles)."""
    r, p, _ = scipy.signal.residue(num, den)
    return float(np.sum(np.abs(r) / -p.real))


def modal_accuracy(num: np.ndarray, den: np.ndarray) -> float:
    """How far ``l1_norm`` of ``num/den`` (distinct poles) may be from the exact norm.

    ``l1_norm`` follows each mode until the integral of its envelope beyond is below
    ``_TAIL_RTOL`` of the total envelope integral; zero crossings later than that are not
    resolved, which costs at most twice the tail. Round-off of the modal sums is of the
    size of the envelope too.
    """
    envelope = modal_envelope(num, den)
    return 2.0 * _TAIL_RTOL * envelope + float(roundoff(envelope, 256))
