"""A PD position controller written against the lab's controller interface.

Fly it instead of the thesis's controllers::

    l1lab run hover-disturbance-baseline --controller examples/pd_hover.py:PDHover

It reads only what every controller reads: the motion-capture measurement ``y``, the
reference ``r`` and its own model of the vehicle (nominal mass, gravity).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lab.control.interface import Command, Controller, Signal


@dataclass(frozen=True)
class PDHoverParams:
    """Gains of :class:`PDHover`.

    Attributes:
        kp: horizontal position gain [1/s^2].
        kd: horizontal velocity gain [1/s].
        kz: climb-rate gain on the height error [1/s].
        k_psi: yaw-rate gain on the heading error [1/s].
    """

    kp: float = 2.0
    kd: float = 2.5
    kz: float = 1.5
    k_psi: float = 0.7


class PDHover(Controller):
    """Desired acceleration a = kp (r - y) + kd (r_dot - y_dot), tilted into by a = g tan(tilt).

    The AR.Drone takes roll and pitch angles: pitching nose down (positive pitch) accelerates
    along the body's x axis, rolling positive along -y; the acceleration is rotated into the
    body's heading first. Height is held with the climb-rate command.
    """

    Params = PDHoverParams
    signals = (
        Signal("a_x", "m/s^2", "desired acceleration, x"),
        Signal("a_y", "m/s^2", "desired acceleration, y"),
        Signal("e_z", "m", "height error"),
    )

    def reset(self, model, period):
        self.g = model.gravity

    def step(self, t, y, r):
        p = self.params
        a = p.kp * (r.position - y.position) + p.kd * (r.velocity - y.velocity)
        psi = y.euler[2]
        ax_body = np.cos(psi) * a[0] + np.sin(psi) * a[1]
        ay_body = -np.sin(psi) * a[0] + np.cos(psi) * a[1]
        e_z = r.position[2] - y.position[2]
        command = Command(
            roll=-np.arctan2(ay_body, self.g),
            pitch=np.arctan2(ax_body, self.g),
            yaw_rate=p.k_psi * (r.psi - psi),
            climb_rate=p.kz * e_z,
        )
        return command, {"a_x": a[0], "a_y": a[1], "e_z": e_z}
