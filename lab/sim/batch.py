"""Many flights at once: sweeps and comparisons on every local core.

Flights are independent. A batch whose controllers are all built-in ones flies in this
process, :data:`BATCH_FLIGHTS` flights at a time in one compiled call that spreads them
over numba's threads (:func:`lab.sim.batch_kernel.fly_batch`); any other batch, and any
other work (:func:`run_jobs`), is spread over worker processes (``fork``: the workers
inherit the compiled loop, so nothing is compiled twice). Results come back in input order
and are bit-identical to flying the same scenarios one by one.

Each job runs its linear algebra on one thread (in a worker or, serially, in this process):
a flight's BLAS calls are tiny, and with OpenBLAS's default of one thread per core the
workers' idle BLAS threads spin on the cores the other workers need (on two cores that made
two workers slower than one).

On a Dask cluster (``scheduler``) the workers are processes of their own, started apart
from this one: they share none of its module state, environment or compiled code. So a job
carries everything its numbers depend on (the scenario and seed, a reducer's settings as a
frozen dataclass, never a module global set here), each runs its linear algebra on one
thread as a local worker does, and a worker whose lab or library versions differ from this
process's is refused (:func:`build_id`): serial, local and cluster runs give the same bytes.

A batch with a ``progress`` label shows a bar on stderr; inside :func:`report_progress` it
also tells a callback (the browser's progress bar) how far it is.
"""

from __future__ import annotations

import functools
import hashlib
import multiprocessing as mp
import os
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from contextvars import ContextVar
from importlib import metadata
from pathlib import Path
from typing import Any

from threadpoolctl import threadpool_limits
from tqdm import tqdm

from lab.control.registry import BUILTIN
from lab.sim.flight import simulate
from lab.sim.result import Result
from lab.sim.scenario import Scenario

#: ``callback(label, done, total)`` of the batches run in this thread (see report_progress)
ProgressCallback = Callable[[str, int, int], None]
_observer: ContextVar[ProgressCallback | None] = ContextVar("l1lab_progress", default=None)


@contextmanager
def report_progress(callback: ProgressCallback) -> Iterator[None]:
    """Within the block, every batch run by this thread calls ``callback(label, done, total)``:
    once with ``done = 0`` when it starts, then as each job finishes.

    The callback runs in the calling thread, between jobs; it must be quick.
    """
    token = _observer.set(callback)
    try:
        yield
    finally:
        _observer.reset(token)


class _Progress:
    """A tqdm bar on stderr (when labelled) and the observer of :func:`report_progress`."""

    def __init__(self, total: int, label: str | None) -> None:
        self.total, self.done, self.label = total, 0, label or "batch"
        self.bar = tqdm(total=total, desc=label, disable=label is None, leave=False)
        self.callback = _observer.get()
        if self.callback is not None:
            self.callback(self.label, 0, total)

    def update(self) -> None:
        self.done += 1
        self.bar.update()
        if self.callback is not None:
            self.callback(self.label, self.done, self.total)

    def close(self) -> None:
        self.bar.close()


@contextmanager
def progress_bar(total: int, label: str) -> Iterator[Callable[[], None]]:
    """A bar for work done one step at a time in this process (flights chosen one after
    another, each from the last): call the yielded function after each step. It shows like
    a batch's: on stderr, and to the callback of :func:`report_progress`."""
    bar = _Progress(total, label)
    try:
        yield bar.update
    finally:
        bar.close()


#: the flights flown in one compiled call (their logs are in memory together, about 2 MB
#: for each 20 s flight, with those of the batch set up meanwhile)
BATCH_FLIGHTS = 16


def _scheduler_of(scheduler: str | Any | None) -> str | Any | None:
    """The Dask cluster to run on: ``scheduler``, else ``L1LAB_SCHEDULER``'s (None: here)."""
    return scheduler if scheduler is not None else os.environ.get("L1LAB_SCHEDULER") or None


#: pools open in this process; a process forked meanwhile is a pool worker
_open_pools = 0


def _worker_signals() -> None:
    """Right after a pool worker is forked: Ctrl-C and SIGTERM are the parent's to handle
    (it ends its workers), so the worker ignores Ctrl-C and dies quietly on SIGTERM, even
    before its initializer runs."""
    if _open_pools:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


os.register_at_fork(after_in_child=_worker_signals)


def _worker_init(parent: int) -> None:
    """In each worker process: one BLAS/OpenMP thread (see the module docstring); a worker
    whose parent dies is ended by the kernel (Linux), so no worker outlives its run."""
    threadpool_limits(1)
    if sys.platform.startswith("linux"):
        import ctypes

        PR_SET_PDEATHSIG = 1
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != parent:  # the parent died before the call
            os._exit(1)


def _load_compiled() -> None:
    """Load the compiled loop in this process (a 10 ms flight), so forked workers inherit it."""
    simulate(Scenario(duration=0.01))


@contextmanager
def _pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A pool of forked workers that inherit the compiled loop. If the block is left by an
    exception (Ctrl-C, SIGTERM, a failed job), the workers are ended at once, not waited for."""
    global _open_pools
    pool = ProcessPoolExecutor(
        max_workers=workers,
        mp_context=mp.get_context("fork"),
        initializer=_worker_init,
        initargs=(os.getpid(),),
    )
    _open_pools += 1
    try:
        yield pool
    except BaseException:
        processes = list(getattr(pool, "_processes", {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in processes:
            p.terminate()
        for p in processes:
            p.join(timeout=5)
        raise
    finally:
        _open_pools -= 1
    pool.shutdown(wait=True)


def _fly(job: tuple[Scenario, Callable[[Result], Any] | None]) -> Any:
    scenario, reduce = job
    res = simulate(scenario)
    return res if reduce is None else reduce(res)


def _call(job: tuple[Callable[..., Any], tuple[Any, ...]]) -> Any:
    fn, args = job
    return fn(*args)


def default_workers() -> int:
    """All local cores."""
    return max(1, os.cpu_count() or 1)


def run_many(
    scenarios: Sequence[Scenario],
    reduce: Callable[[Result], Any] | None = None,
    workers: int | None = None,
    progress: str | None = None,
    scheduler: str | Any | None = None,
) -> list[Any]:
    """Fly every scenario; return the results (or ``reduce(result)``) in input order.

    Args:
        scenarios: the flights.
        reduce: applied to each result in the worker (so that only what is needed travels
            back, e.g. one cost number per flight): a module-level function, or an instance
            of a module-level class (a frozen dataclass carrying the reducer's settings).
            It may depend on nothing but its arguments: a worker started by a Dask cluster
            shares no module state with this process.
        workers: cores to use (default: all; 1 runs in this process): numba threads for a
            batch of built-in controllers (flown in this process), else worker processes.
        progress: a label to show a progress bar on stderr (None: no bar).
        scheduler: run on a Dask cluster instead: a scheduler address
            (``"tcp://host:8786"``) or a ``distributed`` cluster object. Needs the optional
            ``cluster`` extra (``pip install -e '.[cluster]'``). Results are identical to the
            local ones: every flight is deterministic given its scenario and seed, and a
            cluster whose workers run another lab is refused (:func:`build_id`).
            Without it, the environment variable ``L1LAB_SCHEDULER`` is used if set
            (``l1lab run LESSON --scheduler ADDRESS`` sets it).
    """
    if _scheduler_of(scheduler) is None and all(
        sc.controller in BUILTIN or sc.controller == "motors" for sc in scenarios
    ):
        return _run_batched(scenarios, reduce, workers, progress)
    jobs = [(sc, reduce) for sc in scenarios]
    return _run(_fly, jobs, workers, progress, scheduler, chunked=True)


def _run_batched(
    scenarios: Sequence[Scenario],
    reduce: Callable[[Result], Any] | None,
    workers: int | None,
    progress: str | None,
) -> list[Any]:
    """:func:`run_many` of built-in controllers' flights: :data:`BATCH_FLIGHTS` at a time
    in one compiled call on ``workers`` threads (default: all cores), each result reduced
    here while the next batch flies (:func:`lab.sim.batch_kernel.fly_batches`)."""
    from lab.sim.batch_kernel import fly_batches

    threads = default_workers() if workers is None else max(1, workers)
    bar = _Progress(len(scenarios), progress)
    out = []
    try:
        with threadpool_limits(1):  # as in a worker, whatever this process was given
            for res in fly_batches(scenarios, BATCH_FLIGHTS, threads):
                out.append(res if reduce is None else reduce(res))
                bar.update()
        return out
    finally:
        bar.close()


def run_jobs(
    fn: Callable[..., Any],
    arg_tuples: Sequence[tuple[Any, ...]],
    workers: int | None = None,
    progress: str | None = None,
    scheduler: str | Any | None = None,
) -> list[Any]:
    """Call ``fn(*args)`` for each tuple on the local cores (or a Dask cluster: ``scheduler``
    and ``L1LAB_SCHEDULER`` as for :func:`run_many`); results in input order.

    For work that is more than one flight (an ILC set learns over ten flights in a row):
    ``fn`` must be a module-level function so the workers can find it, and depend on its
    arguments alone.
    """
    jobs = [(fn, a) for a in arg_tuples]
    return _run(_call, jobs, workers, progress, scheduler, chunked=False)


def _run(
    call: Callable[[Any], Any],
    jobs: list[Any],
    workers: int | None,
    progress: str | None,
    scheduler: str | Any | None,
    chunked: bool,
) -> list[Any]:
    """``call(job)`` for every job: on the Dask cluster ``scheduler`` (or that of
    ``L1LAB_SCHEDULER``), in this process (one worker or one job), or on a pool of
    ``workers`` forked processes (``chunked``: several short jobs at a time)."""
    scheduler = _scheduler_of(scheduler)
    if scheduler is not None:
        return _run_on_dask(call, jobs, scheduler, progress)
    workers = default_workers() if workers is None else max(1, workers)
    bar = _Progress(len(jobs), progress)
    try:
        if workers == 1 or len(jobs) <= 1:
            out = []
            with threadpool_limits(1):  # as in a worker, whatever this process was given
                for job in jobs:
                    out.append(call(job))
                    bar.update()
            return out
        _load_compiled()
        with _pool(min(workers, len(jobs))) as pool:
            out = []
            chunk = max(1, len(jobs) // (4 * workers)) if chunked else 1
            for r in pool.map(call, jobs, chunksize=chunk):
                out.append(r)
                bar.update()
            return out
    finally:
        bar.close()


# ----------------------------------------------------------------- on a Dask cluster
#: the distributions whose code, besides the lab's own, computes a flight's numbers
_COMPUTING = ("numpy", "numba", "llvmlite", "scipy", "control")


@functools.cache
def build_id() -> str:
    """What, besides a job, decides the numbers a process computes: a hash of the lab's
    source (every module of the package), the versions of the libraries that compute with
    it, and whether the flight loop runs compiled (``NUMBA_DISABLE_JIT``: the same
    operations, but the elementary functions may round differently)."""
    from numba.core import config

    h = hashlib.sha256()
    for dist in _COMPUTING:
        try:
            h.update(f"{dist}=={metadata.version(dist)};".encode())
        except metadata.PackageNotFoundError:
            h.update(f"{dist} missing;".encode())
    root = Path(__file__).resolve().parents[1]
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16] + ("-uncompiled" if config.DISABLE_JIT else "-compiled")


class _OtherBuild(Exception):
    """A Dask worker runs another lab (or library versions) than the process that sent it
    the job: its numbers could differ from a local run's."""


def _on_worker(task: tuple[Callable[[Any], Any], Any, str]) -> Any:
    """A job on a Dask worker, run as a local pool worker runs it: refused if the worker's
    :func:`build_id` is not the sender's, its linear algebra on one thread."""
    call, job, sender = task
    if build_id() != sender:
        raise _OtherBuild(build_id())
    with threadpool_limits(1):
        return call(job)


def _run_on_dask(
    call: Callable[[Any], Any], jobs: list[Any], scheduler: str | Any, progress: str | None
) -> list[Any]:
    from lab.model.errors import ParameterError

    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ParameterError(
            "scheduler", str(scheduler), "needs Dask: pip install -e '.[cluster]'"
        ) from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ParameterError(
            "scheduler", str(scheduler), f"cannot reach the Dask scheduler ({exc})"
        ) from None
    sender = build_id()
    with client:
        futures = client.map(_on_worker, [(call, job, sender) for job in jobs], pure=False)
        bar = _Progress(len(futures), progress)
        try:
            for _ in as_completed(futures):
                bar.update()
            return client.gather(futures)
        except _OtherBuild as exc:
            raise ParameterError(
                "scheduler",
                str(scheduler),
                f"its workers run another lab or other library versions (build {exc.args[0]}, "
                f"here {sender}): their numbers could differ from a local run's; install this "
                f"lab, with constraints.txt, where the workers run",
            ) from None
        finally:
            bar.close()
