"""A payload suspended on a string below the airframe (thesis 7.4: 50 g, 55 cm, back-left leg).

Unlike a rigid payload it is not part of the airframe's mass properties: the bob is a point
mass with its own position and velocity in the simulator's truth state, pulled by gravity and
by the string. The string is modelled as stiff when taut (a spring-damper along it) and slack
when shorter than its length, so the bob can swing, bounce and tug; the airframe feels the
opposite string force at the attachment point. Nothing about it reaches the controllers'
model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lab.model.errors import ParameterError
from lab.model.mass_properties import RigidPayload


@dataclass(frozen=True, eq=False)
class SuspendedPayload:
    """A point mass hanging on a string from a body-frame attachment point.

    Attributes:
        mass: bob mass [kg], > 0.
        length: string length [m], > 0.
        attach_B: attachment point on the airframe, body frame [m].
        swing: initial swing angle from the vertical when attached [rad].
        azimuth: direction of the initial swing in the inertial x-y plane [rad].
        stiffness: string stiffness when taut [N/m]; default mass x (60 rad/s)^2, a string
            that stretches about 3 mm under the bob's weight.
        damping: string damping along its length [N s/m]; default 30 % of critical.
        name: a label for results and the 3D scene.
    """

    mass: float
    length: float
    attach_B: np.ndarray
    swing: float = 0.0
    azimuth: float = 0.0
    stiffness: float | None = None
    damping: float | None = None
    name: str = "pendulum"

    def __post_init__(self) -> None:
        for key in ("mass", "length"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ParameterError(f"pendulum.{key}", v, "must be a finite number")
            if v <= 0:
                raise ParameterError(f"pendulum.{key}", v, "must be > 0")
        att = np.array(self.attach_B, dtype=float).reshape(-1)
        if att.shape != (3,) or not np.all(np.isfinite(att)):
            raise ParameterError("pendulum.attach_B", self.attach_B, "must be 3 finite numbers [m]")
        if not math.isfinite(self.swing) or abs(self.swing) >= math.pi / 2:
            raise ParameterError("pendulum.swing", self.swing, "must be between -pi/2 and pi/2 rad")
        k = self.mass * 60.0**2 if self.stiffness is None else float(self.stiffness)
        c = 2 * 0.3 * math.sqrt(k * self.mass) if self.damping is None else float(self.damping)
        if not math.isfinite(k) or k <= 0:
            raise ParameterError("pendulum.stiffness", self.stiffness, "must be > 0 N/m")
        if not math.isfinite(c) or c < 0:
            raise ParameterError("pendulum.damping", self.damping, "must be >= 0 N s/m")
        object.__setattr__(self, "attach_B", att)
        object.__setattr__(self, "stiffness", k)
        object.__setattr__(self, "damping", c)

    def hanging_equivalent(self) -> RigidPayload:
        """The rigid point mass that loads the rotors like the bob hanging at rest.

        Used for hover-feasibility checks: at rest under the vehicle the bob pulls down at
        the attachment point with its weight, like a point mass straight below it.
        """
        return RigidPayload(
            self.mass, self.attach_B - np.array([0.0, 0.0, self.length]), name=self.name
        )

    def period(self, gravity: float = 9.81) -> float:
        """Small-swing period of the pendulum on a fixed support, 2 pi sqrt(L / g) [s]."""
        return 2 * math.pi * math.sqrt(self.length / gravity)

    def describe(self) -> dict[str, object]:
        return {
            "mass": self.mass,
            "length": self.length,
            "attach_B": self.attach_B.tolist(),
            "swing": self.swing,
            "azimuth": self.azimuth,
        }
