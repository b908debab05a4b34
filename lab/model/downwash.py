"""The air one vehicle blows onto another below it: a momentum-theory jet (docs/downwash.md).

Each rotor of the upper vehicle (the *source*) is an actuator disc of radius ``R`` carrying
``T_i``, a share of the vehicle's thrust. Its slipstream is a round jet along the source's
``-z_B`` (the thrust axis tilts it) whose dynamic pressure, at a distance ``s`` below the
rotor's plane and ``r`` from the jet's centre line, is (docs/downwash.md §2)

    q(s, r) = T_i f(s) h(s) / (pi b(s)^2) exp(-2 r^2 / b(s)^2)              [Pa]

    b(s)^2 = R^2 + (k s)^2                    the 1/e radius of the velocity profile
    f(s)   = (1 + s / sqrt(s^2 + R^2))^2 / 4  the slipstream's contraction (actuator disc)
    h(s)   = 1 - exp(-s^2 / R^2)              the jet forms below the disc plane

so that far below the jet carries the rotor's whole momentum flux, ``int rho U^2 dA =
T_i`` (``int q dA = T_i / 2``), spreading with the measured growth ``k`` of a rotor's jet;
the air density cancels. The rotors' jets drift together towards the source's thrust axis
as ``exp(-s / L)``, ``L`` a few vehicle diameters (they become one jet, §2).

On each rotor disc of the vehicle below (the *target*) the jet's pressure is integrated
exactly (its share inside the disc, a Poisson-mixture closed form, and its first moment):
the disc feels ``C_p int q dA`` along the jet, at the pressure's centroid. Summed over the
pairs of rotors this is a force and a moment about the target's O_B; an off-centre jet
turns the vehicle, and with an offset CG even a centred one does (:func:`moment_about_cg`).

Frames: F_I with z up (docs/conventions.md §2); positions of O_B in F_I [m]; attitudes as
``C_IB`` (body to inertial components, docs/conventions.md §5); rotor disc centres in F_B
[m]; thrusts [N]. The result is the force [N] and the moment about the target's O_B [N m],
both in F_I components; :func:`body_wrench` turns them into the ``ext_B`` wrench that
:func:`lab.model.dynamics.derivative` takes.

The ``@njit`` functions take plain float arrays so the compiled loop can call them; each is
also an ordinary Python function (``.py_func``, or ``NUMBA_DISABLE_JIT=1``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from lab.model.airframe import Airframe, Rotor
from lab.model.bounds import bounded, check_bounds
from lab.model.dynamics import G_EARTH
from lab.model.errors import ParameterError

#: k, the growth of a rotor jet's 1/e velocity radius per metre below it [-] (docs/downwash.md §3)
SPREAD = 0.2
#: L / D, the distance over which the rotors' jets drift together, in vehicle diameters
#: D (rotor tip to rotor tip) [-] (docs/downwash.md §3)
MERGE_DIAMETERS = 2.5
#: C_p, the share of the jet's dynamic pressure a rotor disc below turns into force [-],
#: fitted to Neural-Swarm2's Crazyflie pair (docs/downwash.md §3)
PRESSURE_COEFFICIENT = 1.66
#: the model's stated accuracy against its anchors, Neural-Swarm2's forces below a hovering
#: Crazyflie from 0.2 m to 1 m: within 15 % (docs/downwash.md §4)
ACCURACY = 0.15
#: the anchors: Neural-Swarm2's learned downwash force below a hovering Crazyflie, as
#: (separation below it [m], downward force [grams-force]) (docs/downwash.md §4)
ANCHORS_G = ((0.2, 8.0), (0.25, 8.0), (0.3, 8.0), (0.5, 5.9), (1.0, 2.2))
#: the packed parameters' layout: enabled (1 or 0), C_p, k, L / D
PARAMS_SIZE = 4
#: a jet narrower than 1/20 of a disc is widened to 1/20 of it (only its edge blurs, over
#: a twentieth of the disc's radius; this bounds the series of :func:`disc_share`)
_NARROWEST = 20.0


@dataclass(frozen=True)
class DownwashParams:
    """The downwash model's switch and constants (default: on, docs/downwash.md §3).

    Attributes:
        enabled: False turns the downwash off: every force and moment is exactly zero.
        pressure_coefficient: C_p, force on a disc per dynamic pressure and area [-],
            0 < C_p <= 2 (2 would stop the jet's whole momentum flux through the disc).
        spread: k, growth of the jet's 1/e velocity radius per metre below the rotor [-].
        merge_diameters: L / D, how far below the source (in its diameters) the rotors'
            jets have drifted a factor e closer to its thrust axis [-], > 0.
    """

    enabled: bool = True
    pressure_coefficient: float = bounded(
        "-", default=PRESSURE_COEFFICIENT, gt=0.0, le=2.0,
        why_high="a disc cannot take more than the jet's momentum flux",
    )  # fmt: skip
    spread: float = bounded("-", default=SPREAD, gt=0.0, input_le=10.0)
    merge_diameters: float = bounded("-", default=MERGE_DIAMETERS, gt=0.0, input_le=100.0)

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ParameterError("downwash.enabled", self.enabled, "must be true or false")
        check_bounds("downwash", self)

    def packed(self) -> np.ndarray:
        """The parameters as the compiled functions take them (:data:`PARAMS_SIZE` floats)."""
        return np.array(
            [1.0 if self.enabled else 0.0, self.pressure_coefficient, self.spread,
             self.merge_diameters]
        )  # fmt: skip


@dataclass(frozen=True)
class RotorDiscs:
    """Where a vehicle's rotor discs are and how big they are.

    Attributes:
        positions_B: disc centres in F_B [m], shape (n, 3), n >= 1; the discs' axis is z_B.
        radius: the discs' (propellers') radius [m], > 0.
    """

    positions_B: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        p = np.array(self.positions_B, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 1 or not np.all(np.isfinite(p)):
            raise ParameterError(
                "rotor discs", self.positions_B, "must be n >= 1 rows of x, y, z [m]"
            )
        r = self.radius
        if isinstance(r, bool) or not isinstance(r, int | float) or not math.isfinite(r) or r <= 0:
            raise ParameterError("rotor.radius", r, "must be a finite number > 0 m")
        p.setflags(write=False)
        object.__setattr__(self, "positions_B", p)
        object.__setattr__(self, "radius", float(r))

    @classmethod
    def of(cls, vehicle: Airframe | Rotor) -> RotorDiscs:
        """The discs of an airframe's (or a rotor model's) rotors (``radius`` must be given)."""
        rotor = vehicle.rotor if isinstance(vehicle, Airframe) else vehicle
        if rotor.radius is None:
            raise ParameterError(
                "rotor.radius", None, "the downwash needs the propeller radius in [rotor]"
            )
        return cls(rotor.disc_positions_B(), rotor.radius)

    @property
    def area(self) -> float:
        """The discs' total area [m^2]."""
        return self.positions_B.shape[0] * math.pi * self.radius**2


@njit(cache=True)
def disc_share(a: float, tau: float, d: float) -> tuple[float, float]:
    """The share of a round Gaussian inside a disc, and of its first moment.

    For x ~ N(c, tau^2 I) in a plane, |c| = d from the centre of a disc of radius ``a``
    (lengths in one unit), returns ``(P, G)``: ``P = Pr(|x| <= a)`` and ``G = -dP/dmu``,
    mu = d^2 / (2 tau^2). The centroid of the share inside the disc is ``c (1 - G / P)``.

    ``P`` is the CDF of a non-central chi-square with 2 degrees of freedom, a Poisson
    mixture: ``P = Pr(N_x > N_mu)`` for independent Poisson counts of means x = a^2 /
    (2 tau^2) and mu, i.e. ``sum_(i>=1) q_i B_(i-1)`` with ``q_i = e^-x x^i / i!`` and
    ``B_k = Pr(N_mu <= k)``; then ``G = sum_(i>=1) q_i p_(i-1)``, ``p_j = e^-mu mu^j / j!``
    (docs/downwash.md §2). Every term is positive, so both keep their relative accuracy
    far out in the jet's tail. The first moment follows from ``E[x 1] = c P + tau^2
    grad_c P``.
    """
    if a <= 0.0:
        return 0.0, 0.0
    if tau < a / _NARROWEST:
        tau = a / _NARROWEST
    if d - a > 9.0 * tau:  # the jet passes the disc: below e^-40 of it is inside
        return 0.0, 0.0
    if a - d > 9.0 * tau:  # the disc holds the whole jet
        return 1.0, 0.0
    x = a * a / (2.0 * tau * tau)
    mu = d * d / (2.0 * tau * tau)
    # past i >= 2x the q_i fall by half or more per step: the terms left are below 2 q_i,
    # so the sum stops once q_i is below 1e-17 of what it holds (at most x + 12 sqrt(x) +
    # 40 terms, where q_i is below 1e-30 whatever x)
    n_max = int(x + 12.0 * math.sqrt(x)) + 40
    p = math.exp(-mu)  # p_(i-1)
    q = math.exp(-x)  # q_(i-1)
    B = 0.0  # B_(i-1)
    P = 0.0
    G = 0.0
    for i in range(1, n_max + 1):
        inv = 1.0 / i
        q *= x * inv
        B += p
        P += q * B
        G += q * p
        p *= mu * inv
        if i >= 2.0 * x and q <= 1e-17 * P:
            break
    return min(max(P, 0.0), 1.0), max(G, 0.0)


@njit(cache=True)
def downwash_into(
    params: np.ndarray,
    source_r_I: np.ndarray, source_C_IB: np.ndarray, source_discs_B: np.ndarray,
    source_radius: float, source_thrust: float,
    target_r_I: np.ndarray, target_C_IB: np.ndarray, target_discs_B: np.ndarray,
    target_radius: float,
    out: np.ndarray,
) -> None:  # fmt: skip
    """Write the downwash of the source's jet on the target into ``out`` (6): the force
    [N] and the moment about the target's O_B [N m], both F_I components.

    Args:
        params: :meth:`DownwashParams.packed`; ``params[0] == 0`` writes zeros.
        source_r_I, target_r_I: positions of O_B in F_I [m] (3).
        source_C_IB, target_C_IB: attitudes, body to inertial components (3, 3).
        source_discs_B, target_discs_B: rotor disc centres in F_B [m] (n, 3).
        source_radius, target_radius: rotor radii [m].
        source_thrust: the source's total thrust [N] (along its z_B; shared equally by its
            rotors; below 0 counts as 0).
        out: 6 entries, overwritten.

    Each source rotor i blows a jet along ``e = -z_B`` of the source; target disc j, at
    ``s = (x_j - c_i) . e > 0`` below rotor i's plane, feels ``C_p T_i f h P / 2`` along
    ``e`` at the pressure's centroid (module docstring; docs/downwash.md §2); a tilted
    disc counts as the circle of its outline's area seen along the jet, at its centre's
    depth. A disc at or above the rotor's plane (``s <= 0``) feels nothing.
    """
    for k in range(6):
        out[k] = 0.0
    if params[0] == 0.0 or source_thrust <= 0.0:
        return
    Cs, Ct, rs, rt = source_C_IB, target_C_IB, source_r_I, target_r_I
    C_p = params[1]
    spread = params[2]
    merge = params[3]
    n_s = source_discs_B.shape[0]
    n_t = target_discs_B.shape[0]
    R = source_radius
    T_i = source_thrust / n_s
    # the jet's direction, -z_B of the source, in F_I
    ex, ey, ez = -Cs[0, 2], -Cs[1, 2], -Cs[2, 2]
    # the source's thrust centre o (the discs' centroid) in F_B
    ox, oy, oz = 0.0, 0.0, 0.0
    for i in range(n_s):
        ox += source_discs_B[i, 0] / n_s
        oy += source_discs_B[i, 1] / n_s
        oz += source_discs_B[i, 2] / n_s
    # vehicle diameter D, rotor tip to rotor tip (radial extent about the thrust centre)
    reach = 0.0
    for i in range(n_s):
        wx = source_discs_B[i, 0] - ox
        wy = source_discs_B[i, 1] - oy
        reach = max(reach, math.sqrt(wx * wx + wy * wy))
    L = merge * 2.0 * (reach + R)
    # the target's disc axis z_B in F_I, for the discs' area seen along the jet
    nx, ny, nz = Ct[0, 2], Ct[1, 2], Ct[2, 2]
    cos_t = abs(nx * ex + ny * ey + nz * ez)
    a = target_radius * math.sqrt(cos_t)  # the disc's projection as a circle of equal area
    fx, fy, fz, mx, my, mz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for i in range(n_s):
        # rotor i's centre c_i and its offset w_i from the thrust centre, F_I
        bx = source_discs_B[i, 0]
        by = source_discs_B[i, 1]
        bz = source_discs_B[i, 2]
        cx = rs[0] + Cs[0, 0] * bx + Cs[0, 1] * by + Cs[0, 2] * bz
        cy = rs[1] + Cs[1, 0] * bx + Cs[1, 1] * by + Cs[1, 2] * bz
        cz = rs[2] + Cs[2, 0] * bx + Cs[2, 1] * by + Cs[2, 2] * bz
        ux, uy, uz = bx - ox, by - oy, bz - oz
        wx = Cs[0, 0] * ux + Cs[0, 1] * uy + Cs[0, 2] * uz
        wy = Cs[1, 0] * ux + Cs[1, 1] * uy + Cs[1, 2] * uz
        wz = Cs[2, 0] * ux + Cs[2, 1] * uy + Cs[2, 2] * uz
        we = wx * ex + wy * ey + wz * ez
        wx, wy, wz = wx - we * ex, wy - we * ey, wz - we * ez  # across the jet only
        for j in range(n_t):
            px = target_discs_B[j, 0]
            py = target_discs_B[j, 1]
            pz = target_discs_B[j, 2]
            dx = Ct[0, 0] * px + Ct[0, 1] * py + Ct[0, 2] * pz
            dy = Ct[1, 0] * px + Ct[1, 1] * py + Ct[1, 2] * pz
            dz = Ct[2, 0] * px + Ct[2, 1] * py + Ct[2, 2] * pz
            # disc j's centre x_j = rt + (dx, dy, dz); its depth below rotor i
            s = (rt[0] + dx - cx) * ex + (rt[1] + dy - cy) * ey + (rt[2] + dz - cz) * ez
            if s <= 0.0:
                continue
            # the jet's centre at that depth: drifted from c_i towards the thrust axis
            drift = 1.0 - math.exp(-s / L)
            jx = cx - drift * wx + s * ex
            jy = cy - drift * wy + s * ey
            jz = cz - drift * wz + s * ez
            # from the disc's centre to the jet's centre (across the jet: s was matched)
            rx = jx - (rt[0] + dx)
            ry = jy - (rt[1] + dy)
            rz = jz - (rt[2] + dz)
            d = math.sqrt(rx * rx + ry * ry + rz * rz)
            b2 = R * R + spread * spread * s * s
            contraction = 1.0 + s / math.sqrt(s * s + R * R)
            f = 0.25 * contraction * contraction
            h = -math.expm1(-s * s / (R * R))
            P, G = disc_share(a, 0.5 * math.sqrt(b2), d)
            if P <= 0.0:
                continue
            F = 0.5 * C_p * T_i * f * h * P
            # the pressure's centroid, from O_B of the target: (dx, dy, dz) + r (1 - G / P)
            c = 1.0 - G / P
            ax = dx + c * rx
            ay = dy + c * ry
            az = dz + c * rz
            Fx, Fy, Fz = F * ex, F * ey, F * ez
            fx += Fx
            fy += Fy
            fz += Fz
            mx += ay * Fz - az * Fy
            my += az * Fx - ax * Fz
            mz += ax * Fy - ay * Fx
    out[0], out[1], out[2] = fx, fy, fz
    out[3], out[4], out[5] = mx, my, mz


# ---------------------------------------------------------------- Python-facing helpers
def _vector(name: str, value: object) -> np.ndarray:
    v = np.array(value, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ParameterError(name, value, "must be 3 finite numbers [m]")
    return v


def _rotation(name: str, value: object) -> np.ndarray:
    C = np.array(value, dtype=float)
    if C.shape != (3, 3) or not np.all(np.isfinite(C)):
        raise ParameterError(name, value, "must be a 3x3 rotation matrix (C_IB)")
    if not np.allclose(C @ C.T, np.eye(3), atol=1e-9) or np.linalg.det(C) <= 0.0:
        raise ParameterError(name, value, "must be a proper rotation (C C^T = 1, det C = +1)")
    return C


def downwash(
    source_r_I: np.ndarray,
    source_C_IB: np.ndarray,
    source: RotorDiscs,
    source_thrust: float,
    target_r_I: np.ndarray,
    target_C_IB: np.ndarray,
    target: RotorDiscs,
    params: DownwashParams | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The force [N] and the moment about the target's O_B [N m], F_I components, of the
    source's jet on the target (:func:`downwash_into`, with its inputs checked).

    Args:
        source_r_I, target_r_I: positions of O_B in F_I [m].
        source_C_IB, target_C_IB: attitudes, body to inertial components
            (:func:`lab.model.rotation.C_IB`).
        source, target: the vehicles' rotor discs (:meth:`RotorDiscs.of`).
        source_thrust: the source's total thrust [N], >= 0.
        params: the model's switch and constants (default: on, :class:`DownwashParams`).
    """
    params = DownwashParams() if params is None else params
    T = source_thrust
    if isinstance(T, bool) or not isinstance(T, int | float) or not math.isfinite(T) or T < 0:
        raise ParameterError("source_thrust", T, "must be a finite number >= 0 N")
    out = np.zeros(6)
    downwash_into(
        params.packed(),
        _vector("source_r_I", source_r_I), _rotation("source_C_IB", source_C_IB),
        np.ascontiguousarray(source.positions_B), source.radius, float(T),
        _vector("target_r_I", target_r_I), _rotation("target_C_IB", target_C_IB),
        np.ascontiguousarray(target.positions_B), target.radius,
        out,
    )  # fmt: skip
    return out[:3].copy(), out[3:].copy()


def moment_about_cg(
    force_I: np.ndarray, moment_O_I: np.ndarray, C_IB: np.ndarray, r_off_B: np.ndarray
) -> np.ndarray:
    """The moment [N m, F_I] about the CG of a force ``force_I`` [N] whose moment about
    O_B is ``moment_O_I``; the CG is ``r_off_B`` [m] from O_B in F_B (docs/conventions.md
    §8): ``M_cg = M_O - (C_IB r_off) x F``."""
    r_I = np.asarray(C_IB, dtype=float) @ np.asarray(r_off_B, dtype=float)
    return np.asarray(moment_O_I, dtype=float) - np.cross(r_I, force_I)


def body_wrench(force_I: np.ndarray, moment_O_I: np.ndarray, C_IB: np.ndarray) -> np.ndarray:
    """The wrench about O_B in body components, ``[C_BI F, C_BI M_O]`` (6): the ``ext_B``
    of :func:`lab.model.dynamics.derivative`."""
    C_BI = np.asarray(C_IB, dtype=float).T
    return np.concatenate([C_BI @ force_I, C_BI @ moment_O_I])


def stacked_force(
    source: Airframe,
    target: Airframe,
    dz: float,
    dxy: float = 0.0,
    thrust: float | None = None,
    gravity: float = G_EARTH,
    params: DownwashParams | None = None,
) -> float:
    """The vertical force [N] (negative: down) on ``target`` hovering level ``dz`` [m]
    below ``source`` and ``dxy`` [m] to the side (along x_I), both heading along x_I;
    ``thrust`` [N] defaults to the source's hover thrust ``m g`` (docs/downwash.md §4)."""
    T = source.mass.m * gravity if thrust is None else thrust
    eye = np.eye(3)
    f, _ = downwash(
        np.array([0.0, 0.0, dz]), eye, RotorDiscs.of(source), T,
        np.array([dxy, 0.0, 0.0]), eye, RotorDiscs.of(target), params,
    )  # fmt: skip
    return float(f[2])
