"""Hover equilibria (thesis Section 4.3.1, eqs. 4.42-4.48).

At a hover equilibrium the vehicle is at rest (v = 0, omega = 0) with zero roll and pitch and
any heading (4.47); the rotors must then supply (4.48)

    u_F = m g,      u_tau = -r_off^x C_BI F_gI = m g [r_off,y, -r_off,x, 0]

The rotor forces follow by inverting the allocation of eq. 4.36. A vehicle can hover only if
all four forces lie within the rotor limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lab.model.airframe import Rotor
from lab.model.dynamics import G_EARTH
from lab.model.errors import InfeasibleHoverError
from lab.model.mass_properties import MassProperties


@dataclass(frozen=True)
class HoverTrim:
    """The rotor forces that hold a vehicle in hover, and whether the rotors can give them.

    Attributes:
        forces: F_1..F_4 [N] from eq. 4.48 (not clipped).
        u_F: total thrust [N].
        u_tau: control torque about O_B, body frame [N m].
        feasible: all forces within [F_min, F_max].
        margin: smallest distance of a force to its nearest limit [N]; negative when
            infeasible (by how much the worst rotor is out of range).
        message: a sentence for the user.
    """

    forces: np.ndarray
    u_F: float
    u_tau: np.ndarray
    feasible: bool
    margin: float
    message: str


def hover_wrench(mass: MassProperties, gravity: float = G_EARTH) -> tuple[float, np.ndarray]:
    """(u_F, u_tau) of eq. 4.48 at zero roll and pitch."""
    mg = mass.m * gravity
    F_gB = np.array([0.0, 0.0, -mg])  # C_BI F_gI with phi = theta = 0, any psi
    u_tau = -np.cross(mass.r_off, F_gB)
    return mg, u_tau


def hover_trim(mass: MassProperties, rotor: Rotor, gravity: float = G_EARTH) -> HoverTrim:
    """Rotor forces of the hover equilibrium (eq. 4.48) and their feasibility."""
    u_F, u_tau = hover_wrench(mass, gravity)
    B = rotor.allocation_matrix()
    forces = np.linalg.solve(B, np.array([u_F, u_tau[0], u_tau[1], u_tau[2]]))
    lo = forces - rotor.F_min
    hi = rotor.F_max - forces
    margin = float(np.min(np.minimum(lo, hi)))
    feasible = margin >= 0.0
    if feasible:
        msg = (
            f"hover is feasible: rotor forces {np.round(forces, 3).tolist()} N within "
            f"[{rotor.F_min:.3g}, {rotor.F_max:.3g}] N (margin {margin:.3g} N)"
        )
    else:
        worst = int(np.argmin(np.minimum(lo, hi)))
        side = "above the maximum" if hi[worst] < lo[worst] else "below the minimum"
        msg = (
            f"this vehicle ({mass.m:.3g} kg) cannot hover: rotor {worst + 1} would need "
            f"{forces[worst]:.3g} N, "
            f"{abs(margin):.3g} N {side} thrust of one rotor "
            f"([{rotor.F_min:.3g}, {rotor.F_max:.3g}] N); the mass is too large or the CG "
            f"({np.round(mass.r_off, 3).tolist()} m) too far from the centre"
        )
    return HoverTrim(forces, u_F, u_tau, feasible, margin, msg)


def require_hover(mass: MassProperties, rotor: Rotor, gravity: float = G_EARTH) -> HoverTrim:
    """The hover trim, or :class:`InfeasibleHoverError` when the rotors cannot give it."""
    trim = hover_trim(mass, rotor, gravity)
    if not trim.feasible:
        raise InfeasibleHoverError("mass properties", mass, trim.message)
    return trim
