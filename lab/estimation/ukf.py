"""The compiled unscented Kalman filter on the augmented model of thesis eq. 5.8.

The filter's state is ``z = [theta (10), x (12)]``: the coordinates of the ten mass
properties (:mod:`lab.estimation.parameters`) first, then the 12 states of eq. 4.39. The
parameters come first so that the lower Cholesky factor of the covariance leaves them
unchanged in the sigma points that spread the states: of the 2n + 1 = 45 sigma points only
the 20 that spread the parameters need a vehicle of their own.

One step per sensor sample (docs/estimation.md §3):

- **predict**: every sigma point is flown over the sample period by the lab's own dynamics
  (:func:`lab.model.dynamics.rk4_step`, eqs. 4.33-4.41, on a vehicle record packed from
  its parameters), with the rotor forces the onboard controller commanded over that period
  held (they are constant over it when the onboard loop runs at the sensor's rate); the
  parameters are constant, plus a random walk. Then the weighted mean and covariance plus
  the process noise;
- **update**: the sigma points' predicted measurements (:func:`lab.model.dynamics.
  measured_state`, the sensor's one definition) give the innovation covariance and the
  gain; the heading's innovation is wrapped to [-pi, pi).

Everything is compiled with numba and allocation-free in the loop; the caller owns the
work arrays (:class:`UKFWork`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from lab.estimation.parameters import N_THETA, pack_theta
from lab.model.dynamics import VEHICLE, measured_state, rk4_step
from lab.model.records import records
from lab.model.rotation import wrap_angle

#: size of the filter's state: theta (10) and the 12 states of eq. 4.39
N_Z = N_THETA + 12
#: where the vehicle's state starts in z
I_X = N_THETA
#: the heading's index in the measurement (wrapped innovation)
PSI = 5


class UKFConfig(NamedTuple):
    """What the filter reads and does not change.

    Attributes:
        n_sub: Runge-Kutta steps per sample period.
        channels: the measurement channels used (indices into the 12-sample).
        r: their noise variances.
        q: the process noise's intensity per second (diagonal of z's, n).
        scales: the parametrisation's [m_0, l, J_0].
        wm: the sigma points' mean weights; wc: their covariance weights.
        spread: sqrt(n + lambda), the sigma points' distance in standard deviations.
    """

    n_sub: int
    channels: np.ndarray
    r: np.ndarray
    q: np.ndarray
    scales: np.ndarray
    wm: np.ndarray
    wc: np.ndarray
    spread: float


class UKFWork(NamedTuple):
    """Scratch arrays of the filter (allocated once per estimator).

    Attributes:
        chi: the sigma points (2n + 1, n).
        vehicles: a vehicle record per sigma point (:data:`~lab.model.dynamics.VEHICLE`;
            the rotor geometry, drag and gravity filled in, the mass properties per step).
        Y: the sigma points' predicted measurements (2n + 1, 12).
        m6: (6, 6) scratch for the mass matrix.
        rk: (6, 12) scratch for the Runge-Kutta step.
        ext: the external wrench of the estimator's model: none (6).
        calm: the wind of the estimator's model: still air (3, inertial frame, m/s).
        out12: one predicted measurement (12).
    """

    chi: np.ndarray
    vehicles: np.ndarray
    Y: np.ndarray
    m6: np.ndarray
    rk: np.ndarray
    ext: np.ndarray
    calm: np.ndarray
    out12: np.ndarray


def new_work(template: np.void) -> UKFWork:
    """Work arrays, every vehicle record a copy of ``template`` (a packed vehicle)."""
    n_sig = 2 * N_Z + 1
    return UKFWork(
        chi=np.zeros((n_sig, N_Z)),
        vehicles=records(VEHICLE, fill=[template] * n_sig),
        Y=np.zeros((n_sig, 12)),
        m6=np.zeros((6, 6)),
        rk=np.zeros((6, 12)),
        ext=np.zeros(6),
        calm=np.zeros(3),
        out12=np.zeros(12),
    )


def weights(
    n: int, alpha: float, beta: float, kappa: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """The scaled unscented transform's mean and covariance weights (2n + 1 each) and the
    spread sqrt(n + lambda) of the sigma points, lambda = alpha^2 (n + kappa) - n."""
    lam = alpha * alpha * (n + kappa) - n
    wm = np.full(2 * n + 1, 0.5 / (n + lam))
    wc = wm.copy()
    wm[0] = lam / (n + lam)
    wc[0] = wm[0] + 1.0 - alpha * alpha + beta
    return wm, wc, float(np.sqrt(n + lam))


@njit(cache=True)
def sigma_points(z: np.ndarray, P: np.ndarray, spread: float, chi: np.ndarray) -> None:
    """z and z +- spread * (columns of the lower Cholesky factor of P) into ``chi``."""
    n = z.shape[0]
    S = np.linalg.cholesky(P)
    for i in range(n):
        chi[0, i] = z[i]
    for j in range(n):
        for i in range(n):
            d = spread * S[i, j]
            chi[1 + j, i] = z[i] + d
            chi[1 + n + j, i] = z[i] - d


@njit(cache=True)
def mean_and_covariance(
    chi: np.ndarray, wm: np.ndarray, wc: np.ndarray, z: np.ndarray, P: np.ndarray
) -> None:
    """The weighted mean of the sigma points into ``z``; their weighted covariance is
    added to ``P``."""
    n_sig, n = chi.shape
    for i in range(n):
        s = 0.0
        for k in range(n_sig):
            s += wm[k] * chi[k, i]
        z[i] = s
    for k in range(n_sig):
        w = wc[k]
        for i in range(n):
            di = chi[k, i] - z[i]
            for j in range(i + 1):
                P[i, j] += w * di * (chi[k, j] - z[j])
    for i in range(n):
        for j in range(i):
            P[j, i] = P[i, j]


@njit(cache=True)
def predict(
    z: np.ndarray, P: np.ndarray, F: np.ndarray, dt: float, c: UKFConfig, w: UKFWork
) -> None:
    """Propagate (z, P) over ``dt`` [s] with the rotor forces ``F`` [N] held."""
    n = z.shape[0]
    chi = w.chi
    sigma_points(z, P, c.spread, chi)
    pack_theta(chi[0, :N_THETA], c.scales, w.vehicles[0], w.m6)
    h = dt / c.n_sub
    for s in range(chi.shape[0]):
        column = (s - 1) % n
        own = s > 0 and column < N_THETA  # the parameters differ from the mean's
        if own:
            pack_theta(chi[s, :N_THETA], c.scales, w.vehicles[s], w.m6)
        vehicle = w.vehicles[s] if own else w.vehicles[0]
        x = chi[s, I_X:]
        for _ in range(c.n_sub):
            rk4_step(x, F, vehicle, w.ext, w.calm, h, w.rk)
    for i in range(n):
        for j in range(n):
            P[i, j] = 0.0
        P[i, i] = c.q[i] * dt
    mean_and_covariance(chi, c.wm, c.wc, z, P)


@njit(cache=True)
def update(z: np.ndarray, P: np.ndarray, y: np.ndarray, c: UKFConfig, w: UKFWork) -> None:
    """Correct (z, P) with the measurement ``y`` (12; only the configured channels count)
    from the sigma points of the last :func:`predict`."""
    chi, Y = w.chi, w.Y
    wm, wc, channels = c.wm, c.wc, c.channels
    n_sig, n = chi.shape
    m = channels.shape[0]
    for s in range(n_sig):
        measured_state(chi[s, I_X:], w.out12)
        for a in range(m):
            Y[s, a] = w.out12[channels[a]]
    y_hat = np.zeros(m)
    for a in range(m):
        acc = 0.0
        for s in range(n_sig):
            acc += wm[s] * Y[s, a]
        y_hat[a] = acc
    Syy = np.zeros((m, m))
    Pzy = np.zeros((n, m))
    for s in range(n_sig):
        for a in range(m):
            da = wc[s] * (Y[s, a] - y_hat[a])
            for b in range(m):
                Syy[a, b] += da * (Y[s, b] - y_hat[b])
            for i in range(n):
                Pzy[i, a] += (chi[s, i] - z[i]) * da
    nu = np.zeros(m)
    for a in range(m):
        Syy[a, a] += c.r[a]
        nu[a] = y[channels[a]] - y_hat[a]
        if channels[a] == PSI:
            nu[a] = wrap_angle(nu[a])
    K = np.linalg.solve(Syy, Pzy.T).T  # Pzy Syy^-1 (Syy symmetric)
    for i in range(n):
        for a in range(m):
            z[i] += K[i, a] * nu[a]
    KS = K @ Syy
    for i in range(n):
        for j in range(i + 1):
            acc = 0.0
            for a in range(m):
                acc += KS[i, a] * K[j, a]
            P[i, j] -= acc
            P[j, i] = P[i, j]
    z[I_X + PSI] = wrap_angle(z[I_X + PSI])


@njit(cache=True)
def run(
    z: np.ndarray,
    P: np.ndarray,
    ys: np.ndarray,
    forces: np.ndarray,
    dts: np.ndarray,
    c: UKFConfig,
    w: UKFWork,
    z_out: np.ndarray,
    P_out: np.ndarray,
) -> None:
    """One predict and update per sample: sample k follows the previous one by ``dts[k]``
    [s] under the rotor forces ``forces[k]``. The estimate after each sample goes to
    ``z_out[k]`` (n) and ``P_out[k]`` (n, n)."""
    for k in range(ys.shape[0]):
        predict(z, P, forces[k], dts[k], c, w)
        update(z, P, ys[k], c, w)
        z_out[k] = z
        P_out[k] = P
