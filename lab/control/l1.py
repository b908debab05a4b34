"""The L1 adaptive output-feedback block (thesis Section 6.1), one axis at a time.

Per axis (SISO; the thesis's MIMO forms are diagonal, so three of these side by side):

- output predictor (6.1), default M(s) = m / (s + m)::

      y_hat_dot = -m y_hat + m (u + sigma_hat)

- adaptation, either the projection law (6.4-6.6)::

      sigma_hat_dot = Gamma Proj(sigma_hat, -y_tilde),   y_tilde = y_hat - y

  (thesis-notes item 2: the printed P = 1/m is not what the Lyapunov equation gives; the
  thesis's own code integrates this form, i.e. m P = 1, and ``Gamma`` has that meaning), or
  the piecewise-constant law (6.7)::

      sigma_hat(i T) = -B_m^-1 (e^{A_m T} - 1)^-1 A_m e^{A_m T} y_tilde(i T)

- control law with the **minus** sign (thesis-notes item 1; eq. 6.8 prints a plus)::

      u = C(s) (r - sigma_hat)

  with C(s) = omega_c / (s + omega_c) or the third-order filter of eq. 6.54,
  C(s) = (3 omega_c^2 s + omega_c^3) / (s + omega_c)^3, both with C(0) = 1.

Everything is discretised **exactly** at the L1 loop rate: the predictor and the filter by
zero-order hold of their state-space forms (scipy ``expm``), so the discrete block has the
same step response at the sample times as the continuous one. The adaptation law is
integrated semi-implicitly (sigma_hat first, then the predictor with it), which is stable for
the thesis's large adaptation rates (:func:`max_stable_gamma`). With Gamma = 1000 the
adaptation loop is lightly damped (about 46 rad/s, zeta 0.02 for m = 2.1), so measurement
noise makes sigma_hat chatter; the low-pass filter C(s) keeps that chatter out of u.
Parameters can change between steps (the app does this live): :func:`pack_l1_axis` is cheap
and the state carries over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.linalg import expm

from lab.model.errors import ParameterError

LAW_PROJECTION = 0
LAW_PIECEWISE = 1
_LAWS = {"projection": LAW_PROJECTION, "piecewise": LAW_PIECEWISE}

#: smallest m T (predictor pole times sample time) the sampled predictor can follow: below
#: it 1 - e^(-m T) loses its digits and the piecewise-constant gain 1 / (1 - e^(-m T)) blows up
MIN_POLE_STEP = 1e-9

# packed axis parameters (one row per axis)
L1P_LAW = 0
L1P_GAMMA = 1
L1P_SIGMA_MAX = 2
L1P_EPS = 3
L1P_PHI = 4  # e^{-m T}: predictor state transition over one sample
L1P_PW_GAIN = 5  # -e^{-mT} / (1 - e^{-mT}): the piecewise-constant law's gain on y_tilde
L1P_NF = 6  # filter order
L1P_AD = 7  # 3x3 filter transition (row-major, padded)
L1P_BD = 16  # 3 filter input column
L1P_CD = 19  # 3 filter output row
L1P_XSS = 22  # 3 steady-state filter state per unit input
L1P_T = 25  # sample time [s]
L1P_SIZE = 26

# axis state
L1S_YHAT = 0
L1S_SIGMA = 1
L1S_XF = 2  # 3 filter states
L1S_U = 5
L1S_INIT = 6
L1S_YTILDE = 7
L1S_SIZE = 8


@dataclass(frozen=True)
class L1AxisParams:
    """Tuning of one L1 axis.

    Attributes:
        omega_c: low-pass filter cutoff [rad/s], > 0.
        m: predictor pole (M(s) = m / (s + m)) [1/s], > 0 for a stable predictor.
        Gamma: adaptation rate of the projection law [-], > 0.
        sigma_max: projection bound on |sigma_hat| (units of the axis' signal), > 0.
        epsilon: projection tolerance epsilon_sigma [-], > 0.
        law: "projection" (6.4-6.6) or "piecewise" (6.7).
        filter_order: 1 (omega_c / (s + omega_c)) or 3 (eq. 6.54).
    """

    omega_c: float = 1.8
    m: float = 2.1
    Gamma: float = 1000.0
    sigma_max: float = 200.0
    epsilon: float = 0.1
    law: str = "projection"
    filter_order: int = 3

    def __post_init__(self) -> None:
        for name, what in (
            ("omega_c", "the filter cutoff must be > 0 rad/s"),
            ("Gamma", "the adaptation rate must be > 0"),
            ("sigma_max", "the projection bound must be > 0"),
            ("epsilon", "the projection tolerance must be > 0"),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ParameterError(f"l1.{name}", v, "must be a finite number")
            if v <= 0:
                raise ParameterError(f"l1.{name}", v, what)
        if (
            isinstance(self.m, bool)
            or not isinstance(self.m, int | float)
            or not math.isfinite(self.m)
        ):
            raise ParameterError("l1.m", self.m, "must be a finite number")
        if self.m <= 0:
            raise ParameterError(
                "l1.m",
                self.m,
                f"the predictor M(s) = m/(s+m) has its pole at s = {-self.m:g}; it must be "
                "stable (m > 0)",
            )
        if self.law not in _LAWS:
            raise ParameterError("l1.law", self.law, f"choose one of {sorted(_LAWS)}")
        if self.filter_order not in (1, 3):
            raise ParameterError(
                "l1.filter_order",
                self.filter_order,
                "supported filter orders are 1 and 3 (eq. 6.54)",
            )


def filter_state_space(omega_c: float, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Controllable-form (A, B, C) of C(s); D = 0 (both filters are strictly proper)."""
    w = omega_c
    if order == 1:
        return np.array([[-w]]), np.array([1.0]), np.array([w])
    # (3 w^2 s + w^3) / (s^3 + 3 w s^2 + 3 w^2 s + w^3)
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-(w**3), -3 * w**2, -3 * w]])
    return A, np.array([0.0, 0.0, 1.0]), np.array([w**3, 3 * w**2, 0.0])


def zoh(A: np.ndarray, B: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation via the augmented matrix exponential."""
    n = A.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = A
    aug[:n, n] = B
    E = expm(aug * T)
    return E[:n, :n], E[:n, n]


def max_stable_gamma(m: float, T: float) -> float:
    """Largest adaptation rate for which the sampled projection law is stable.

    Between samples sigma_hat is updated first (Euler, ``sigma += T Gamma Proj(...)``) and the
    predictor then advanced exactly with the new sigma_hat. Against a plant equal to the
    predictor the pair (y_tilde, sigma_hat) then obeys
    ``z^2 - (1 + phi - Gamma T (1 - phi)) z + phi = 0`` with ``phi = e^{-m T}``, stable while
    ``Gamma T (1 - phi) < 2 (1 + phi)``. (Updating the predictor first with the old
    sigma_hat would give a root product of ``phi + Gamma T (1 - phi)``, unstable for the
    thesis's Gamma = 1000 at 70 Hz.)
    """
    phi = math.exp(-m * T)
    return 2.0 * (1.0 + phi) / (T * (1.0 - phi))


def pack_l1_axis(p: L1AxisParams, T: float) -> np.ndarray:
    """The packed row the compiled loop reads, for sample time ``T`` [s].

    Raises:
        ParameterError: if ``Gamma`` is too large for the sample time (see
            :func:`max_stable_gamma`).
    """
    if p.m * T < MIN_POLE_STEP:
        raise ParameterError(
            "l1.m",
            p.m,
            f"too small for the L1 loop rate {1 / T:.4g} Hz: over one sample the predictor "
            f"moves by 1 - e^(-m T), which rounds to nothing; use m >= {MIN_POLE_STEP / T:.3g} 1/s",
        )
    if p.law == "projection" and p.Gamma >= max_stable_gamma(p.m, T):
        raise ParameterError(
            "l1.Gamma",
            p.Gamma,
            f"too large for the L1 loop rate {1 / T:.0f} Hz with m = {p.m:g}: the sampled "
            f"adaptation would oscillate without bound; use Gamma < {max_stable_gamma(p.m, T):.4g}",
        )
    row = np.zeros(L1P_SIZE)
    row[L1P_LAW] = _LAWS[p.law]
    row[L1P_GAMMA] = p.Gamma
    row[L1P_SIGMA_MAX] = p.sigma_max
    row[L1P_EPS] = p.epsilon
    phi = math.exp(-p.m * T)
    row[L1P_PHI] = phi
    row[L1P_PW_GAIN] = -phi / (1.0 - phi)
    A, B, C = filter_state_space(p.omega_c, p.filter_order)
    Ad, Bd = zoh(A, B, T)
    n = A.shape[0]
    row[L1P_NF] = n
    pad = np.zeros((3, 3))
    pad[:n, :n] = Ad
    row[L1P_AD : L1P_AD + 9] = pad.ravel()
    row[L1P_BD : L1P_BD + n] = Bd
    row[L1P_CD : L1P_CD + n] = C
    row[L1P_XSS : L1P_XSS + n] = np.linalg.solve(np.eye(n) - Ad, Bd)
    row[L1P_T] = T
    return row


@njit(cache=True)
def projection(theta: float, y: float, theta_max: float, eps: float) -> float:
    """Proj(theta, y) of eq. 6.5 with f of eq. 6.6, for a scalar parameter."""
    f = ((eps + 1.0) * theta * theta - theta_max * theta_max) / (eps * theta_max * theta_max)
    grad = 2.0 * (eps + 1.0) * theta / (eps * theta_max * theta_max)
    if f < 0.0 or grad * y <= 0.0:
        return y
    return y - y * f  # the unit-gradient direction is +-1 in one dimension


@njit(cache=True)
def l1_axis_step(P: np.ndarray, S: np.ndarray, r: float, y: float) -> float:
    """One sample of one L1 axis: reference ``r`` and measured output ``y`` in, u out.

    Order within a sample: compare prediction and measurement, adapt sigma_hat, filter
    r - sigma_hat into u (held until the next sample), then advance the predictor with
    the held u + sigma_hat to the next sample time.
    """
    n = int(P[L1P_NF])
    if S[L1S_INIT] == 0.0:
        S[L1S_YHAT] = y
        S[L1S_SIGMA] = 0.0
        for i in range(n):
            S[L1S_XF + i] = P[L1P_XSS + i] * r
        S[L1S_INIT] = 1.0
    y_tilde = S[L1S_YHAT] - y
    S[L1S_YTILDE] = y_tilde
    if P[L1P_LAW] == LAW_PIECEWISE:
        sigma = P[L1P_PW_GAIN] * y_tilde
    else:
        sigma = S[L1S_SIGMA] + P[L1P_T] * P[L1P_GAMMA] * projection(
            S[L1S_SIGMA], -y_tilde, P[L1P_SIGMA_MAX], P[L1P_EPS]
        )
        lim = P[L1P_SIGMA_MAX]
        if sigma > lim:
            sigma = lim
        elif sigma < -lim:
            sigma = -lim
    S[L1S_SIGMA] = sigma
    # u = C(s)(r - sigma_hat): output of the filter state, then advance the filter (ZOH)
    v = r - sigma
    u = 0.0
    for i in range(n):
        u += P[L1P_CD + i] * S[L1S_XF + i]
    xn0 = 0.0
    xn1 = 0.0
    xn2 = 0.0
    for j in range(n):
        xn0 += P[L1P_AD + j] * S[L1S_XF + j]
        if n > 1:
            xn1 += P[L1P_AD + 3 + j] * S[L1S_XF + j]
            xn2 += P[L1P_AD + 6 + j] * S[L1S_XF + j]
    S[L1S_XF] = xn0 + P[L1P_BD] * v
    if n > 1:
        S[L1S_XF + 1] = xn1 + P[L1P_BD + 1] * v
        S[L1S_XF + 2] = xn2 + P[L1P_BD + 2] * v
    S[L1S_U] = u
    # predictor M(s) = m/(s+m), exact over one sample with u + sigma_hat held
    phi = P[L1P_PHI]
    S[L1S_YHAT] = phi * S[L1S_YHAT] + (1.0 - phi) * (u + sigma)
    return u
