"""The plant model A(s) of the velocity architecture, identified from the simulator.

In the velocity-based L1 architecture (thesis 6.2.1) the "system" seen by the L1 block is
everything from its output u (a desired inertial velocity) to the measured velocity: the
baseline's velocity loop, the onboard attitude and climb-rate controllers and the vehicle.
The closed-loop analysis of thesis 6.3 needs a linear model A(s) of it.

Method (documented so a student can repeat it): fly the **nominal** vehicle (no payload, no
sensor noise) under the ``velocity_tracking`` stack, command a small velocity step on one
axis, record the measured velocity at the command rate, and fit

    A(s) = k / ((tau_1 s + 1)(tau_2 s + 1))

by least squares on the step response (scipy). The DC gain k is below 1: the baseline's
velocity loop is proportional, and the rotor drag (about 0.58 1/s) takes part of the
commanded velocity (k = k_d / (k_d + d/m) with k_d = 2 zeta / tau_xy). A first-order fit
k / (tau s + 1) is also returned for comparison. The small step keeps the attitude
commands far from their limits, so the fit describes the linear regime.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import control as ct
import numpy as np
from scipy.optimize import least_squares

from lab.model.airframe import Airframe, load_airframe
from lab.sim.flight import simulate
from lab.sim.reference import Reference
from lab.sim.scenario import Scenario
from lab.sim.sensors import SensorParams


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
        tau: (tau_1, tau_2) of the second-order fit [s].
        tau_first_order: time constant of the first-order fit [s].
        rms_residual: RMS error of the second-order fit, relative to the step size.
        rms_residual_first_order: the same for the first-order fit.
        t: sample times of the identification flight after the step [s].
        response: measured velocity divided by the step size.
    """

    axis: int
    gain: float
    tau: tuple[float, float]
    tau_first_order: float
    rms_residual: float
    rms_residual_first_order: float
    t: np.ndarray
    response: np.ndarray

    def tf(self) -> ct.TransferFunction:
        """A(s) = k / ((tau_1 s + 1)(tau_2 s + 1))."""
        t1, t2 = self.tau
        return ct.tf([self.gain], np.polymul([t1, 1.0], [t2, 1.0]))

    def tf_first_order(self) -> ct.TransferFunction:
        """The first-order fit k / (tau s + 1) (same DC gain)."""
        return ct.tf([self.gain], [self.tau_first_order, 1.0])


def _step_2nd(t: np.ndarray, t1: float, t2: float) -> np.ndarray:
    if abs(t1 - t2) < 1e-6:
        t2 = t1 + 1e-6
    return 1.0 - (t1 * np.exp(-t / t1) - t2 * np.exp(-t / t2)) / (t1 - t2)


def identify_velocity_plant(
    axis: int = 0, airframe: Airframe | None = None, speed: float = 0.2, duration: float = 6.0
) -> PlantFit:
    """Fly the identification experiment on ``axis`` and fit A(s) (see the module docstring)."""
    af = airframe or load_airframe()
    ref = VelocityStep(axis=axis, speed=speed, t0=0.5)
    sc = Scenario(
        name="identify-velocity-plant",
        airframe=af,
        controller="velocity_tracking",
        reference=ref,
        duration=duration,
        sensor=SensorParams.noiseless(),
    )
    res = simulate(sc)
    sel = res.t >= ref.t0
    t = res.t[sel] - ref.t0
    y = res.meas[sel, 6 + axis] / speed
    fit2 = least_squares(
        lambda p: p[0] * _step_2nd(t, p[1], p[2]) - y,
        x0=[1.0, 0.4, 0.05],
        bounds=([0.1, 1e-3, 1e-3], [2.0, 10.0, 10.0]),
    )
    k = float(fit2.x[0])
    fit1 = least_squares(
        lambda p: k * (1.0 - np.exp(-t / p[0])) - y, x0=[0.5], bounds=([1e-3], [10.0])
    )
    t1, t2 = sorted(fit2.x[1:], reverse=True)
    return PlantFit(
        axis=axis,
        gain=k,
        tau=(float(t1), float(t2)),
        tau_first_order=float(abs(fit1.x[0])),
        rms_residual=float(np.sqrt(np.mean(fit2.fun**2))),
        rms_residual_first_order=float(np.sqrt(np.mean(fit1.fun**2))),
        t=t,
        response=y,
    )


@functools.cache
def default_plant_model(axis: int = 0) -> ct.TransferFunction:
    """A(s) identified on the default AR.Drone (cached for the session)."""
    return identify_velocity_plant(axis).tf()
