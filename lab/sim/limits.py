"""Whether a flight is at one of its limits now: a command at the onboard clip, a rotor at
its thrust limit.

The vehicle clips the four commands it receives (roll and pitch to ``tilt_max`` [rad], yaw
rate to ``yaw_rate_max`` [rad/s], climb rate to ``climb_rate_max`` [m/s];
:class:`~lab.control.onboard.OnboardParams`), and each rotor gives a thrust between
``F_min`` and ``F_max`` [N] (:class:`~lab.model.airframe.Rotor`). While a command is at its
clip, or a rotor at a limit, the controller asks for more than the vehicle can do: the
controller's loop is open there, and an adaptive controller keeps integrating an error it
cannot remove. A vehicle that can hover may still saturate in flight (a climb command pinned
at its limit, a rotor at its maximum thrust in a turn).

This module reads what a flight logs: the commands the position-level controller sent
(``cmd``, columns phi, theta, r, v_z, before the vehicle clips them) and the actual rotor
forces (``forces``, F_1..F_4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lab.control.onboard import OnboardParams
from lab.model.airframe import Rotor

#: the limits, in the order of :func:`at_limits`' columns
LIMITS = ("tilt", "climb rate", "yaw rate", "rotor thrust")
#: a rotor within this fraction of its thrust range from a limit counts as at the limit
ROTOR_BAND = 0.01
#: a command within this fraction of its limit counts as at the limit (rounding only)
COMMAND_BAND = 1e-6


@dataclass(frozen=True)
class VehicleLimits:
    """The command limits of the onboard controller and the thrust range of one rotor.

    Attributes:
        tilt_max: roll and pitch command limit [rad].
        climb_rate_max: climb-rate command limit [m/s].
        yaw_rate_max: yaw-rate command limit [rad/s].
        F_min: smallest thrust of one rotor [N].
        F_max: largest thrust of one rotor [N].
    """

    tilt_max: float
    climb_rate_max: float
    yaw_rate_max: float
    F_min: float
    F_max: float

    @classmethod
    def of(cls, onboard: OnboardParams, rotor: Rotor) -> VehicleLimits:
        """The limits of a flight's onboard controller and rotors."""
        return cls(
            onboard.tilt_max, onboard.climb_rate_max, onboard.yaw_rate_max, rotor.F_min, rotor.F_max
        )

    def describe(self, which: int) -> str:
        """One limit in words with its value (``which`` indexes :data:`LIMITS`)."""
        return (
            f"tilt command at its limit ({np.degrees(self.tilt_max):.3g} deg)",
            f"climb-rate command at its limit ({self.climb_rate_max:.3g} m/s)",
            f"yaw-rate command at its limit ({self.yaw_rate_max:.3g} rad/s)",
            f"rotor thrust at a limit ({self.F_min:.3g} or {self.F_max:.3g} N)",
        )[which]


def rotors_at_limit(forces: np.ndarray, limits: VehicleLimits) -> np.ndarray:
    """Which rotors are at a thrust limit, within :data:`ROTOR_BAND` of the range.

    Args:
        forces: rotor forces F_1..F_4 [N], shape (4,) or (n, 4).
        limits: the vehicle's limits.

    Returns:
        Booleans of the shape of ``forces``.
    """
    f = np.asarray(forces, dtype=float)
    band = ROTOR_BAND * (limits.F_max - limits.F_min)
    return (f >= limits.F_max - band) | (f <= limits.F_min + band)


def at_limits(cmd: np.ndarray, forces: np.ndarray, limits: VehicleLimits) -> np.ndarray:
    """Which limit each logged sample is at.

    Args:
        cmd: commands sent to the vehicle, (n, 4): phi, theta [rad], r [rad/s], v_z [m/s].
        forces: actual rotor forces, (n, 4) [N].
        limits: the vehicle's limits.

    Returns:
        (n, 4) booleans in :data:`LIMITS` order: roll or pitch command at ``tilt_max``,
        climb-rate command at ``climb_rate_max`` (either sign), yaw-rate command at
        ``yaw_rate_max``, any rotor at a thrust limit.
    """
    c = np.asarray(cmd, dtype=float).reshape(-1, 4)
    keep = 1.0 - COMMAND_BAND
    out = np.zeros((len(c), len(LIMITS)), dtype=bool)
    out[:, 0] = np.max(np.abs(c[:, 0:2]), axis=1) >= limits.tilt_max * keep
    out[:, 1] = np.abs(c[:, 3]) >= limits.climb_rate_max * keep
    out[:, 2] = np.abs(c[:, 2]) >= limits.yaw_rate_max * keep
    out[:, 3] = np.any(rotors_at_limit(np.reshape(forces, (-1, 4)), limits), axis=1)
    return out


def command_fractions(cmd: np.ndarray, limits: VehicleLimits) -> np.ndarray:
    """Each command as a fraction of its limit, (n, 3): tilt (the larger of roll and pitch,
    signed), climb rate, yaw rate. +-1 is the clip; beyond it the vehicle clips."""
    c = np.asarray(cmd, dtype=float).reshape(-1, 4)
    big = np.argmax(np.abs(c[:, 0:2]), axis=1)
    tilt = c[np.arange(len(c)), big]
    return np.stack(
        [tilt / limits.tilt_max, c[:, 3] / limits.climb_rate_max, c[:, 2] / limits.yaw_rate_max],
        axis=1,
    )
