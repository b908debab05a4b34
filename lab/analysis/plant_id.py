"""The plant model A(s) of the velocity architecture, identified from the simulator.

In the velocity-based L1 architecture (thesis 6.2.1) the "system" seen by the L1 block is
everything from its output u (a desired inertial velocity) to the measured velocity: the
baseline's velocity loop, the onboard attitude and climb-rate controllers and the vehicle.
The closed-loop analysis of thesis 6.3 needs a linear model A(s) of it.

Method (documented so a student can repeat it): fly the **nominal** vehicle (no payload, no
sensor noise) under the ``velocity_tracking`` stack, command a small velocity step on one
axis, record the measured velocity at the command rate, and fit

    A(s) = k e^(-T s) w_n^2 / (s^2 + 2 zeta w_n s + w_n^2)

by least squares on the step response (scipy). The dead time T is mostly the command
link's transport delay (the onboard ``command_delay``, 0.1 s by default) plus the lag of
the attitude commands; for the rational analysis of thesis 6.3 it enters
:meth:`PlantFit.tf` as a Pade approximant. The DC gain k is below 1 in x and y: the
baseline's velocity loop is proportional, and the rotor drag (about 0.58 1/s) takes part
of the commanded velocity (k = k_d / (k_d + d/m) with k_d = 2 zeta / tau_xy). A first-order
fit k e^(-T s) / (tau s + 1) is also returned for comparison. The small step keeps the
attitude commands far from their limits, so the fit describes the linear regime.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import control as ct
import numpy as np
from scipy.optimize import least_squares

from lab.control.onboard import OnboardParams
from lab.model.airframe import Airframe
from lab.schema.airframe import load_airframe
from lab.sim.flight import simulate
from lab.sim.reference import Reference
from lab.sim.scenario import Scenario
from lab.sim.sensors import SensorParams

#: order of the Pade approximant of the plant's dead time (phase right to about 40 rad/s)
PADE_ORDER = 3


@dataclass(frozen=True)
class VelocityStep(Reference):
    """Hover at 1 m; from t0 on, ask for ``speed`` [m/s] along one inertial axis."""

    axis: int = 0
    speed: float = 0.2
    t0: float = 0.5

    def sample(self, t: np.ndarray) -> np.ndarray:
        out = np.zeros((len(t), 7))
        out[:, 2] = 1.0
        out[t >= self.t0, 3 + self.axis] = self.speed
        return out


@dataclass(frozen=True)
class PlantFit:
    """An identified velocity plant.

    Attributes:
        axis: 0, 1, 2 for x, y, z.
        gain: DC gain k of the second-order fit [-].
        omega_n: natural frequency w_n of the second-order fit [rad/s].
        zeta: damping ratio of the second-order fit [-].
        delay: dead time T of the fit [s].
        tau_first_order: time constant of the first-order fit [s].
        rms_residual: RMS error of the second-order fit, relative to the step size.
        rms_residual_first_order: the same for the first-order fit.
        t: sample times of the identification flight after the step [s].
        response: measured velocity divided by the step size.
    """

    axis: int
    gain: float
    omega_n: float
    zeta: float
    delay: float
    tau_first_order: float
    rms_residual: float
    rms_residual_first_order: float
    t: np.ndarray
    response: np.ndarray

    def tf(self, pade_order: int = PADE_ORDER) -> ct.TransferFunction:
        """A(s) = k e^(-T s) w_n^2 / (s^2 + 2 zeta w_n s + w_n^2), the delay as a Pade
        approximant of ``pade_order`` (0: the delay left out)."""
        w, z = self.omega_n, self.zeta
        lag = ct.tf([self.gain * w * w], [1.0, 2.0 * z * w, w * w])
        if pade_order == 0 or self.delay <= 0.0:
            return lag
        return lag * ct.tf(*ct.pade(self.delay, pade_order))

    def tf_first_order(self) -> ct.TransferFunction:
        """The first-order fit k e^(-T s) / (tau s + 1) (same DC gain and dead time)."""
        lag = ct.tf([self.gain], [self.tau_first_order, 1.0])
        return lag * ct.tf(*ct.pade(self.delay, PADE_ORDER)) if self.delay > 0.0 else lag


def _step_2nd(t: np.ndarray, omega_n: float, zeta: float, delay: float = 0.0) -> np.ndarray:
    """Unit-step response of e^(-T s) w_n^2 / (s^2 + 2 zeta w_n s + w_n^2), any zeta > 0."""
    t = np.maximum(t - delay, 0.0)
    if zeta == 1.0:  # a double pole
        return 1.0 - np.exp(-omega_n * t) * (1.0 + omega_n * t)
    root = np.sqrt(complex(zeta * zeta - 1.0))
    p1, p2 = omega_n * (-zeta + root), omega_n * (-zeta - root)
    return np.real(1.0 + (p2 * np.exp(p1 * t) - p1 * np.exp(p2 * t)) / (p1 - p2))


def velocity_step_response(
    axis: int = 0,
    airframe: Airframe | None = None,
    speed: float = 0.2,
    duration: float = 6.0,
    onboard: OnboardParams | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Fly the identification experiment on ``axis``: the times after the velocity step [s]
    and the measured velocity divided by the step [-]."""
    af = airframe or load_airframe()
    ref = VelocityStep(axis=axis, speed=speed, t0=0.5)
    sc = Scenario(
        name="identify-velocity-plant",
        airframe=af,
        controller="velocity_tracking",
        reference=ref,
        duration=duration,
        sensor=SensorParams.noiseless(),
        onboard=onboard or OnboardParams(),
    )
    res = simulate(sc)
    sel = res.t >= ref.t0
    return res.t[sel] - ref.t0, res.meas[sel, 6 + axis] / speed


def identify_velocity_plant(
    axis: int = 0,
    airframe: Airframe | None = None,
    speed: float = 0.2,
    duration: float = 6.0,
    onboard: OnboardParams | None = None,
) -> PlantFit:
    """Fly the identification experiment on ``axis`` and fit A(s) (see the module docstring);
    ``onboard`` replaces the default vehicle response (delay, lags)."""
    t, y = velocity_step_response(axis, airframe, speed, duration, onboard)
    # the dead time makes the problem non-convex: start from a few delays, keep the best
    fit2 = min(
        (
            least_squares(
                lambda p: p[0] * _step_2nd(t, p[1], p[2], p[3]) - y,
                x0=[1.0, 5.0, 0.8, delay0],
                bounds=([0.1, 0.1, 0.05, 0.0], [2.0, 100.0, 10.0, 0.5]),
            )
            for delay0 in (0.02, 0.1, 0.2)
        ),
        key=lambda fit: fit.cost,
    )
    k, delay = float(fit2.x[0]), float(fit2.x[3])
    fit1 = least_squares(
        lambda p: k * (1.0 - np.exp(-np.maximum(t - delay, 0.0) / p[0])) - y,
        x0=[0.5],
        bounds=([1e-3], [10.0]),
    )
    return PlantFit(
        axis=axis,
        gain=k,
        omega_n=float(fit2.x[1]),
        zeta=float(fit2.x[2]),
        delay=delay,
        tau_first_order=float(abs(fit1.x[0])),
        rms_residual=float(np.sqrt(np.mean(fit2.fun**2))),
        rms_residual_first_order=float(np.sqrt(np.mean(fit1.fun**2))),
        t=t,
        response=y,
    )


@functools.cache
def plant_model(axis: int = 0, onboard: OnboardParams | None = None) -> ct.TransferFunction:
    """A(s) identified on the AR.Drone with the response to commands ``onboard`` (default:
    the lab's), cached per axis and response."""
    return identify_velocity_plant(axis, onboard=onboard).tf()


@functools.cache
def climb_response_time(onboard: OnboardParams | None = None) -> float:
    """Time from a climb-rate command reaching the vehicle to 63 % of it [s].

    The measure the AR.Drone sources give for the climb response (0.2-1.2 s): the
    identification experiment on z (a 0.2 m/s climb command from hover, no noise), minus the
    command link's ``command_delay``, which the measured figures leave out.
    """
    ob = onboard or OnboardParams()
    t, y = velocity_step_response(2, onboard=ob)
    reached = np.flatnonzero(y >= 1.0 - np.exp(-1.0))
    if not len(reached):
        return float("nan")
    return float(t[reached[0]]) - ob.command_delay


def default_plant_model(axis: int = 0) -> ct.TransferFunction:
    """A(s) identified on the default AR.Drone (cached for the session)."""
    return plant_model(axis, OnboardParams())
