"""A fleet's stretch flown in one compiled call: :func:`fly_fleet`.

:class:`lab.sim.fleet.FleetFlight` flies its vehicles in lockstep, one chunk of
:data:`lab.sim.fleet.CHUNK_SECONDS` at a time; between two chunks come the downwash of
every vehicle on every other, held over the next chunk as each flight's external pulse, and
after each chunk the checks for a stop and a collision. When every vehicle's controller is
stepped by the kernel (:func:`lab.sim.batch_kernel.batchable`), :func:`fly_fleet` does all
of this in compiled code: per chunk the downwash (:func:`lab.model.downwash.downwash_into`),
each vehicle's chunk by the single flight's loop (:func:`lab.sim.kernel.advance`, called,
not inlined), then the checks. The fleet's Python side sets the stretch up once (each
flight's reference, noise and wind rows and its log, :meth:`lab.sim.flight.Flight.stretch`)
and keeps what was flown afterwards (:meth:`~lab.sim.flight.Flight.flown`).

The batch is the typed list of :mod:`lab.sim.batch_kernel` (per vehicle the eight
arguments of :func:`~lab.sim.kernel.advance`), each flight's plan carrying one pulse row
more, the last, for the downwash (rewritten at every chunk; inactive when the downwash is
zero). The numbers are those of the chunk-by-chunk loop in Python, bit for bit: the same
compiled functions in the same order, and the few sums the Python loop did in numpy done
by the helpers here, which that loop calls too (:func:`disc_centres_into`,
:func:`clearance`, :func:`body_components`, :func:`total_thrust`).
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any, NamedTuple

import numba
import numpy as np
from numba import njit, types
from numba.extending import intrinsic
from numba.typed import List

from lab.model.downwash import downwash_into
from lab.model.layout import PHI, PSI, THETA
from lab.model.rotation import C_IB
from lab.sim import kernel as K
from lab.sim.kernel import advance


def fma_exact(a: float, b: float, c: float) -> float:
    """``a b + c`` rounded once, in plain Python: exact rational arithmetic, then one
    rounding to the nearest float (what ``llvm.fma`` gives). The uncompiled path's
    :func:`fma` (``NUMBA_DISABLE_JIT=1``); non-finite inputs take the plain expression."""
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        return a * b + c
    return float(Fraction(a) * Fraction(b) + Fraction(c))


def _fma_intrinsic(typingctx: Any, a: Any, b: Any, c: Any) -> Any:
    """``a b + c`` rounded once in compiled code (LLVM's ``llvm.fma``: the machine's fused
    multiply-add, or its exact emulation)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        double = context.get_value_type(types.float64)
        fn = builder.module.declare_intrinsic("llvm.fma", [double] * 3)
        return builder.call(fn, args)

    return sig, codegen


#: ``a b + c`` rounded once: LLVM's fused multiply-add in compiled code, its exact Python
#: twin when nothing is compiled (an intrinsic cannot run as Python)
fma = fma_exact if numba.config.DISABLE_JIT else intrinsic(_fma_intrinsic)


@njit(cache=True)
def total_thrust(F: np.ndarray) -> float:
    """The rotors' total thrust [N]: the forces ``F`` summed in index order."""
    s = F[0]
    for r in range(1, F.shape[0]):
        s += F[r]
    return s


@njit(cache=True)
def body_components(C: np.ndarray, v_I: np.ndarray, out: np.ndarray) -> None:
    """``out = C^T v_I``: the body components of ``v_I`` (F_I) for the attitude ``C``
    (C_IB, 3 x 3), each a sum over the rows in order."""
    for j in range(3):
        out[j] = (C[0, j] * v_I[0] + C[1, j] * v_I[1]) + C[2, j] * v_I[2]


@njit(cache=True)
def disc_centres_into(x: np.ndarray, discs_B: np.ndarray, out: np.ndarray) -> None:
    """The rotor disc centres [m, F_I] of a vehicle in state ``x`` into ``out`` (n, 3):
    O_B plus C_IB times each disc centre in F_B (``discs_B``, n x 3), the rotation's
    products summed by fused multiply-adds (as numpy's matrix product on an FMA machine
    summed them: the clearances the lessons recorded stay the same numbers)."""
    C = C_IB(x[PHI], x[THETA], x[PSI])
    for q in range(discs_B.shape[0]):
        for c in range(3):
            rot = fma(discs_B[q, 2], C[c, 2], fma(discs_B[q, 1], C[c, 1], discs_B[q, 0] * C[c, 0]))
            out[q, c] = x[c] + rot


@njit(cache=True)
def clearance(a: np.ndarray, b: np.ndarray, r_a: float, r_b: float) -> float:
    """The clearance [m] of two vehicles: the least distance between a disc centre of
    ``a`` and one of ``b`` (F_I, n x 3 each), less the radii ``r_a`` and ``r_b`` [m]
    (< 0: the discs overlap; NaN if a centre is)."""
    least = np.inf
    for p in range(a.shape[0]):
        for q in range(b.shape[0]):
            d0, d1, d2 = a[p, 0] - b[q, 0], a[p, 1] - b[q, 1], a[p, 2] - b[q, 2]
            d = np.sqrt((d0 * d0 + d1 * d1) + d2 * d2)
            if np.isnan(d):
                return d
            if d < least:
                least = d
    return (least - r_a) - r_b


class FleetPlan(NamedTuple):
    """What :func:`fly_fleet` reads and does not change.

    Attributes:
        params: the downwash model (:meth:`lab.model.downwash.DownwashParams.packed`).
        downwash: the downwash is on and there are two vehicles or more.
        discs_B: each vehicle's rotor disc centres in its F_B [m] (N, n, 3).
        radii: each vehicle's rotor radius [m] (N).
        chunk: the steps the downwash is held over (the lockstep).
        dt: the dynamics step [s].
    """

    params: np.ndarray
    downwash: bool
    discs_B: np.ndarray
    radii: np.ndarray
    chunk: int
    dt: float


class FleetRecord(NamedTuple):
    """What :func:`fly_fleet` writes.

    Attributes:
        t: each chunk's start time [s] (m; no rows: no record kept).
        wrench: the downwash on each vehicle over each chunk (m, N, 6): force [N, F_I],
            moment about its O_B [N m, F_I].
        written: the log rows each vehicle wrote (N).
        status: the number of chunks flown, the vehicle that stopped the fleet (-1: none),
            the pair that collided (-1, -1: none).
        clearance: the least clearance seen [m] (in: so far), the collision's time [s].
    """

    t: np.ndarray
    wrench: np.ndarray
    written: np.ndarray
    status: np.ndarray
    clearance: np.ndarray


@njit(cache=True)
def _observe(xs: Any, Fs: Any, pos: np.ndarray, Cs: np.ndarray, thrust: np.ndarray) -> None:
    """Each vehicle's O_B [m, F_I], attitude C_IB and total thrust [N] now (its state
    ``xs[v]``, its rotor forces ``Fs[v]``)."""
    for v in range(len(xs)):
        x = xs[v]
        for c in range(3):
            pos[v, c] = x[c]
        Cs[v] = C_IB(x[PHI], x[THETA], x[PSI])
        thrust[v] = total_thrust(Fs[v])


@njit(cache=True)
def _wrenches(
    fp: FleetPlan, pos: np.ndarray, Cs: np.ndarray, thrust: np.ndarray, out: np.ndarray
) -> None:
    """The downwash on each vehicle (N, 6: force [N, F_I], moment about its O_B [N m,
    F_I]), summed over every other vehicle in index order (zeros with it off)."""
    out[:] = 0.0
    if not fp.downwash:
        return
    n = out.shape[0]
    one = np.zeros(6)
    for j in range(n):  # target
        for i in range(n):  # source
            if i == j:
                continue
            downwash_into(
                fp.params, pos[i], Cs[i], fp.discs_B[i], fp.radii[i], thrust[i],
                pos[j], Cs[j], fp.discs_B[j], fp.radii[j], one,
            )  # fmt: skip
            for c in range(6):
                out[j, c] += one[c]


@njit(cache=True)
def _hold(pulses: np.ndarray, k: int, steps: int, dt: float, w: np.ndarray, C: np.ndarray) -> None:
    """Write the downwash ``w`` (force [N, F_I], moment [N m, F_I]) into the last pulse
    row, held from step ``k`` for ``steps`` steps, its moment in body components (the row
    inactive when ``w`` is zero)."""
    row = pulses[pulses.shape[0] - 1]
    row.k_start = 0
    row.k_end = 0
    for c in range(6):
        if w[c] != 0.0:
            row.k_start = k
            row.k_end = k + round(steps * dt / dt)
            break
    torque = np.zeros(3)
    body_components(C, w[3:], torque)
    for c in range(3):
        row.force_I[c] = w[c]
        row.torque_B[c] = torque[c]


@njit(cache=True)
def _fly_chunk(item: Any, done: int, steps: int, j0: int, written: int) -> int:
    """Fly one vehicle's next ``steps`` steps, ``done`` steps into its stretch (its first
    sample ``j0``, ``written`` log rows written so far); return the rows it writes."""
    _, plan, state, ctrl, ref, noise, wind, log = item
    n_samples = state.clock[0].n_samples
    part = K.FlightLog(
        log.t[written:], log.x[written:], log.meas[written:], log.ref[written:],
        log.cmd[written:], log.forces[written:], log.sig[written:],
    )  # fmt: skip
    return advance(steps, plan, state, ctrl, ref[done:], noise[n_samples - j0 :], wind[done:], part)


@njit(cache=True)
def _stopped(clocks: Any, status: np.ndarray) -> bool:
    """Whether a vehicle stopped for its own reason (the first one in order stops the
    others: ``STOP_FLEET``); its index in ``status[1]``. ``clocks[v]``: vehicle v's."""
    for v in range(len(clocks)):
        code = clocks[v][0].stop
        if code != K.STOP_RUNNING and code != K.STOP_DONE:
            status[1] = v
            for u in range(len(clocks)):
                other = clocks[u][0]
                if other.stop == K.STOP_RUNNING:
                    other.stop = K.STOP_FLEET
            return True
    return False


@njit(cache=True)
def least_gap(centres: np.ndarray, radii: np.ndarray) -> tuple[int, int, float]:
    """The pair ``(i, j)`` of vehicles of least clearance and that clearance [m]: the
    first least of the (N, N) clearances read row by row (its diagonal infinite; NaN
    comes first), ``centres`` each vehicle's disc centres (N, n, 3)."""
    n = centres.shape[0]
    gap = np.full((n, n), np.inf)
    for i in range(n):
        for j in range(i + 1, n):
            gap[i, j] = gap[j, i] = clearance(centres[i], centres[j], radii[i], radii[j])
    bi, bj, best = 0, 0, gap[0, 0]
    for i in range(n):
        for j in range(n):
            if not np.isnan(best) and (gap[i, j] < best or np.isnan(gap[i, j])):
                bi, bj, best = i, j, gap[i, j]
    return bi, bj, best


@njit(cache=True)
def _collided(xs: Any, clocks: Any, fp: FleetPlan, centres: np.ndarray, rec: FleetRecord) -> bool:
    """Check the clearances now (the states ``xs[v]``): keep the least seen; on an
    overlap record the pair and the time and stop every flight (``STOP_COLLISION``)."""
    for v in range(len(xs)):
        disc_centres_into(xs[v], fp.discs_B[v], centres[v])
    i, j, gap = least_gap(centres, fp.radii)
    if gap < rec.clearance[0]:
        rec.clearance[0] = gap
    if not gap < 0.0:
        return False
    rec.status[2], rec.status[3] = min(i, j), max(i, j)
    rec.clearance[1] = clocks[0][0].step * fp.dt
    for v in range(len(clocks)):
        clocks[v][0].stop = K.STOP_COLLISION
    return True


@njit(cache=True)
def _views(batch: Any) -> tuple[Any, Any, Any]:
    """The vehicles' states, rotor forces and clocks, each a typed list (reading them
    from the batch's items at every chunk would count a reference to every array of an
    item at every read)."""
    xs, Fs, clocks = List(), List(), List()
    for v in range(len(batch)):
        state = batch[v][2]
        xs.append(state.x)
        Fs.append(state.F_act)
        clocks.append(state.clock)
    return xs, Fs, clocks


@njit(cache=True)
def fly_fleet(batch: Any, fp: FleetPlan, rec: FleetRecord) -> None:
    """Fly the fleet's stretch, ``batch[v]`` vehicle ``v``'s arguments of
    :func:`~lab.sim.kernel.advance` for the whole stretch (the same step count for all),
    chunk by chunk as :meth:`lab.sim.fleet.FleetFlight.advance` does; write what happened
    into ``rec``. Every vehicle is flying at the start."""
    n_v = len(batch)
    xs, Fs, clocks = _views(batch)
    first = clocks[0]
    n, k0 = batch[0][0], first[0].step
    j0 = np.empty(n_v, dtype=np.int64)
    for v in range(n_v):
        j0[v] = clocks[v][0].n_samples
    pos, Cs, thrust = np.empty((n_v, 3)), np.empty((n_v, 3, 3)), np.empty(n_v)
    w = np.zeros((n_v, 6))
    centres = np.empty((n_v, fp.discs_B.shape[1], 3))
    m = 0
    while first[0].step - k0 < n:
        k = first[0].step
        done = k - k0
        steps = min(fp.chunk, n - done)
        _observe(xs, Fs, pos, Cs, thrust)
        _wrenches(fp, pos, Cs, thrust, w)
        if m < rec.t.shape[0]:
            rec.t[m] = k * fp.dt
            rec.wrench[m] = w
        m += 1
        for v in range(n_v):
            item = batch[v]
            _hold(item[1].pulses, k, steps, fp.dt, w[v], Cs[v])
            rec.written[v] += _fly_chunk(item, done, steps, j0[v], rec.written[v])
        if _stopped(clocks, rec.status) or _collided(xs, clocks, fp, centres, rec):
            break
    rec.status[0] = m
