"""Fill the compile cache once, on every core, before many processes need it.

The lab's compiled code (the flight loop and everything it calls, the batch of flights, the
mass-property filter, the wind's shaping filter, the downwash between vehicles, the fleet's
loop) takes a few minutes of one core to compile the first time after an install or an
edit; after that every process loads it from the cache in a few seconds
(:mod:`lab._numba_cache`). A process that starts while the cache is still empty compiles
everything itself. So a class's first ``l1lab grade`` (one process per submission), a test
run (one worker per core, and the command-line processes its tests start) or a sweep
started right after an install would each compile the same code several times over, and a
time limit meant for a student's code would count the compiler.

:func:`warm` compiles each group of :data:`GROUPS` in a process of its own, the groups in
parallel over the cores, so the cache is full before the work that needs it starts. Each
group is the smallest use of its code, not a benchmark: its numbers are thrown away.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np


def _flight() -> None:
    """The flight loop with each built-in controller stack, compiled and from Python, then
    in a batch (:mod:`lab.sim.batch_kernel`: it calls the loop, so it comes after it)."""
    from lab.sim.batch_kernel import fly_batch
    from lab.sim.flight import simulate
    from lab.sim.reference import Steps
    from lab.sim.scenario import Scenario

    ref = Steps((0.0, 0.0, 1.0), (0.02,), ((0.1, 0.0, 1.0),))
    flights = [
        Scenario(reference=ref, duration=0.03, controller=controller)
        for controller in ("baseline", "l1_velocity", "l1_position", "l1_attitude")
    ]
    for sc in flights:
        simulate(sc)
    simulate(flights[1], compiled=False)
    fly_batch(flights[:2])


def _model() -> None:
    """The model's functions the lab also calls from Python (the graders, the fleet, the
    app): the state derivative, the measured state and the rotations."""
    from lab.model import rotation
    from lab.model.dynamics import derivative, measured_state, pack_vehicle
    from lab.sim.scenario import Scenario

    frame = Scenario().airframe
    P = pack_vehicle(frame.mass, frame.rotor.arm_length, frame.rotor.gamma)
    x, out = np.zeros(12), np.zeros(12)
    derivative(x, np.full(4, 1.0), P, np.zeros(6), np.zeros(3), out)
    measured_state(x, out)
    for f in (rotation.C_BI, rotation.C_IB):
        f(0.1, 0.2, 0.3)
    rotation.S_matrix(0.1, 0.2)
    rotation.S_inverse(0.1, 0.2)
    rotation.cross_matrix(np.ones(3))


def _estimator() -> None:
    """The unscented filter of the ten mass properties, over a few hover samples."""
    from lab.control.interface import SensorSamples
    from lab.estimation.estimator import MassEstimator
    from lab.model.equilibrium import hover_trim
    from lab.sim.flight import vehicle_model
    from lab.sim.scenario import Scenario

    sc = Scenario()
    model = vehicle_model(sc)
    est = MassEstimator(keep_history=False)
    est.reset(model)
    n, rate = 4, model.sensor_rate
    y = np.zeros((n, 12))
    y[:, 2] = 1.0
    forces = np.tile(hover_trim(model.mass, sc.airframe.rotor).forces, (n, 1))
    est.observe(SensorSamples(np.arange(n) / rate, y, forces, rate))


def _wind() -> None:
    """The Dryden gusts' shaping filter."""
    from lab.sim.wind import WindParams, WindStream

    WindStream(WindParams(speed=2.0, turbulence="light"), 1e-3).draw(10)


def _downwash() -> None:
    """One vehicle's jet on another (the fleet's coupling)."""
    from lab.model.downwash import RotorDiscs, downwash
    from lab.sim.scenario import Scenario

    discs = RotorDiscs.of(Scenario().airframe)
    eye = np.eye(3)
    downwash(np.array([0.0, 0.0, 1.5]), eye, discs, 5.0, np.array([0.1, 0.0, 1.0]), eye, discs)


def _fleet() -> None:
    """A fleet of two, one in the other's downwash: its stretch in one compiled call
    (:mod:`lab.sim.fleet_kernel`, which calls the flight loop) and its chunks from Python
    (the helpers both share)."""
    import dataclasses

    from lab.sim.fleet import Fleet, FleetFlight
    from lab.sim.reference import Hold, Offset
    from lab.sim.scenario import Scenario

    upper = Scenario(reference=Hold((0.0, 0.0, 1.5)), duration=0.03)
    lower = dataclasses.replace(upper, seed=1, reference=Offset(upper.reference, (0, 0, -0.6)))
    for compiled in (True, False):
        flight = FleetFlight(Fleet((upper, lower)))
        flight.compiled = compiled
        flight.advance()


#: what is compiled, in groups that compile apart from each other (the flight first: it is
#: the longest, so it starts at once on a core of its own)
GROUPS: dict[str, Callable[[], None]] = {
    "flight": _flight,
    "estimator": _estimator,
    "wind": _wind,
    "model": _model,
    "downwash": _downwash,
    "fleet": _fleet,
}


@dataclass(frozen=True)
class Warmed:
    """One group: its wall time in its process [s] and how many of the lab's compiled
    functions' signatures it compiled (0: all loaded from the cache)."""

    group: str
    seconds: float
    compiled: int


def _compiled_count() -> int:
    """Signatures of the lab's compiled functions this process compiled (cache misses)."""
    import sys

    from numba.core.registry import CPUDispatcher

    count = 0
    for name, module in list(sys.modules.items()):
        if name.startswith("lab."):
            for obj in vars(module).values():
                if isinstance(obj, CPUDispatcher) and obj.__module__ == name:
                    count += sum(obj.stats.cache_misses.values())
    return count


def _run(group: str) -> Warmed:
    before = _compiled_count()  # a pool's process may have run another group before
    start = time.perf_counter()
    GROUPS[group]()
    return Warmed(group, time.perf_counter() - start, _compiled_count() - before)


#: written into the cache directory once every group is in it (the directory is keyed on
#: the source, so the mark is this code's)
MARK = "warmed"


def warm(workers: int | None = None) -> list[Warmed]:
    """Compile (or load) every group of :data:`GROUPS`, each in a fresh process, up to
    ``workers`` at once (default: the cores this process may use). Returns each group's
    time and count, in :data:`GROUPS`' order.

    With ``NUMBA_DISABLE_JIT=1`` nothing is compiled and nothing is run.
    """
    if os.environ.get("NUMBA_DISABLE_JIT") == "1":
        return []
    n = workers or len(os.sched_getaffinity(0))
    n = max(1, min(n, len(GROUPS)))
    # spawn: a fresh interpreter per group, whatever threads the caller runs (the lab's
    # server, a grader), and no compiled code inherited that would hide a cold cache
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=n, mp_context=ctx) as pool:
        done = list(pool.map(_run, GROUPS))
    cache = os.environ.get("NUMBA_CACHE_DIR")
    if cache and os.path.isdir(cache):
        Path(cache, MARK).touch()
    return done


def ensure_warm(workers: int | None = None) -> list[Warmed]:
    """:func:`warm`, unless it has filled this code's cache already (then nothing runs:
    the check is one file's existence)."""
    cache = os.environ.get("NUMBA_CACHE_DIR")
    if cache and Path(cache, MARK).exists():
        return []
    return warm(workers)
