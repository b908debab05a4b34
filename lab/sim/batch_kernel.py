"""Many flights in one compiled call, in parallel over the cores: :func:`fly_batch`.

The flights of a batch are independent, so the compiled wrapper :func:`advance_many` flies
each with the compiled loop a single flight uses (:func:`lab.sim.kernel.advance`, called,
not inlined) in a ``prange`` loop: numba's threads each take a share of the flights, and
each flight's numbers are those of the same flight flown alone (its own arrays, the same
operations in the same order).

The batch is a numba typed list, one item per flight: the eight arguments of
:func:`~lab.sim.kernel.advance` (plan, state, the controller's compiled form, reference,
noise and wind rows, log), each flight's own arrays as :class:`~lab.sim.flight.Flight`
made them. Stacking the flights' arrays into one array per field (a structure of arrays)
was the other way, but a flight's arrays differ in length with its parameters (the
sensor's latency sizes the sample ring, the command delay the link, the payload events the
truth phases, the pushes, the controller's signals), the kernel views of the parameters
are named tuples, and the loop would need compiling again for the views of such stacks.
The list holds arrays of the very types the single flight's loop is compiled for.

Threads: the batch runs on numba's ``workqueue`` threading layer unless
``NUMBA_THREADING_LAYER`` says otherwise. GNU OpenMP (numba's choice here otherwise)
ends any forked child that starts a parallel region, and the lab forks pool workers
(:mod:`lab.sim.batch`) that may fly batches; ``workqueue`` survives a fork, but must not be
entered from two Python threads at once (the browser app's threads, a sweep): every call
goes through :func:`fly_many`, which holds a lock.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, NamedTuple

import numba
import numpy as np
from numba import njit, prange
from numba.core import config
from numba.typed import List

from lab.model.errors import ParameterError
from lab.sim.flight import Flight
from lab.sim.kernel import Stretch, advance
from lab.sim.result import Result
from lab.sim.scenario import Scenario

if not os.environ.get("NUMBA_THREADING_LAYER"):
    config.THREADING_LAYER = "workqueue"

#: held while a batch flies (see the module's docstring)
_LOCK = threading.Lock()


@njit(cache=True)
def _batch_of(
    n: int, plan: Any, state: Any, controller: Any, ref: Any, noise: Any, wind: Any, log: Any
) -> Any:
    """A batch (a typed list) holding one flight: the arguments of
    :func:`~lab.sim.kernel.advance` (compiled here, and cached, rather than by the typed
    list's own methods, which compile anew in every process)."""
    batch = List()
    batch.append((n, plan, state, controller, ref, noise, wind, log))
    return batch


@njit(cache=True)
def _add(
    batch: Any,
    n: int,
    plan: Any,
    state: Any,
    controller: Any,
    ref: Any,
    noise: Any,
    wind: Any,
    log: Any,
) -> None:
    """Add a flight (the arguments of :func:`~lab.sim.kernel.advance`) to ``batch``."""
    batch.append((n, plan, state, controller, ref, noise, wind, log))


@njit(parallel=True, cache=True, nogil=True)
def advance_many(batch: Any, written: np.ndarray) -> None:
    """Fly each flight of ``batch`` as :func:`~lab.sim.kernel.advance` flies it alone, in
    parallel; write the log rows flight ``i`` wrote into ``written[i]``.

    ``batch[i]`` holds the eight arguments of :func:`~lab.sim.kernel.advance` for flight
    ``i``, its controller a built-in one's compiled form (a flight of the batch never
    returns to Python at a command tick). The flights may differ in every parameter (their
    dt and durations too: each has its own plan and step count).
    """
    for i in prange(len(batch)):
        n, plan, state, controller, ref, noise, wind, log = batch[np.int64(i)]
        written[i] = advance(n, plan, state, controller, ref, noise, wind, log)


def batch_of(args: Sequence[tuple[Any, ...]]) -> Any:
    """The typed list of flights ``args`` (each the eight arguments of
    :func:`~lab.sim.kernel.advance`, of one set of types; at least one)."""
    batch = _batch_of(*args[0])
    for a in args[1:]:
        _add(batch, *a)
    return batch


def fly_many(args: Sequence[tuple[Any, ...]], threads: int | None = None) -> np.ndarray:
    """Fly each ``args[i]`` (the eight arguments of :func:`~lab.sim.kernel.advance`) in one
    parallel call on ``threads`` threads (default: numba's, one per core); return the log
    rows each wrote. Every flight's arguments must be of the same types (built-in
    controllers, arrays as :class:`~lab.sim.flight.Flight` makes them)."""
    written = np.zeros(len(args), dtype=np.int64)
    if not args:
        return written
    batch = batch_of(args)
    with _LOCK:
        before = numba.get_num_threads()
        numba.set_num_threads(min(threads or before, config.NUMBA_NUM_THREADS))
        try:
            advance_many(batch, written)
        finally:
            numba.set_num_threads(before)
    return written


def batchable(flight: Flight) -> bool:
    """Whether ``flight`` flies in one call of the loop: a built-in controller stepped by
    the kernel (or the fixed motor forces), nobody observing."""
    return (flight.kernel_steps or flight.controller is None) and flight.observer is None


class _Batch(NamedTuple):
    """Flights set up to fly: each flight, its stretch to the end (None: nothing to fly)."""

    flights: list[Flight]
    stretches: list[Stretch | None]


def _set_up(scenarios: Sequence[Scenario], check_hover: bool) -> _Batch:
    """Each scenario's :class:`~lab.sim.flight.Flight` and its stretch to the end."""
    flights = [Flight(sc, check_hover=check_hover) for sc in scenarios]
    for f in flights:
        if not batchable(f):
            raise ParameterError(
                "controller", f.scenario.controller, "a batch flies built-in controllers only"
            )
    return _Batch(flights, [f.stretch() for f in flights])


def _fly(batch: _Batch, threads: int | None) -> np.ndarray:
    """Fly every stretch of ``batch`` in one call; the log rows each wrote (0: none)."""
    flying = [(f, s) for f, s in zip(*batch, strict=True) if s is not None]
    written = fly_many(
        [(s.n, f.plan, f.state, f.ctrl_kernel, s.ref, s.noise, s.wind, s.logs)
         for f, s in flying], threads,
    )  # fmt: skip
    out = np.zeros(len(batch.flights), dtype=np.int64)
    out[[i for i, s in enumerate(batch.stretches) if s is not None]] = written
    return out


def _results(batch: _Batch, written: np.ndarray) -> list[Result]:
    for f, s, rows in zip(*batch, written, strict=True):
        if s is not None:
            f.flown(s, int(rows))
    return [f.take_result() for f in batch.flights]


def fly_batch(
    scenarios: Sequence[Scenario], check_hover: bool = True, threads: int | None = None
) -> list[Result]:
    """Fly every scenario to its end in one parallel call on ``threads`` threads (default:
    one per core); the results in input order, each bit-identical to
    :func:`lab.sim.flight.simulate` of the same scenario.

    Each flight is set up by :class:`~lab.sim.flight.Flight`, as a single flight is. Every
    scenario's controller must be a built-in one (or ``motors``): a controller written in
    Python is stepped between the loop's calls (:func:`lab.sim.batch.run_many` flies those
    in worker processes).

    Raises:
        ParameterError: a scenario's controller is not a built-in one.
    """
    batch = _set_up(scenarios, check_hover)
    return _results(batch, _fly(batch, threads))


def fly_batches(
    scenarios: Sequence[Scenario], size: int, threads: int | None = None
) -> Iterator[Result]:
    """:func:`fly_batch` of ``scenarios`` in batches of ``size``, the results one by one in
    input order: while a batch flies (the compiled call releases the interpreter), this
    thread sets up the next and hands out the last one's results, so the set-up in Python
    overlaps the flights."""
    parts = [scenarios[i : i + size] for i in range(0, len(scenarios), size)]
    if not parts:
        return
    with ThreadPoolExecutor(1, thread_name_prefix="l1lab-batch") as pool:
        batch = _set_up(parts[0], True)
        flying = pool.submit(_fly, batch, threads)
        for part in parts[1:]:
            following = _set_up(part, True)
            done, batch = batch, following
            written = flying.result()
            flying = pool.submit(_fly, batch, threads)
            yield from _results(done, written)
        yield from _results(batch, flying.result())
