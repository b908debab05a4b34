"""Many flights at once: sweeps and comparisons on every local core.

Flights are independent, so a batch is spread over worker processes (``fork``: the workers
inherit the compiled loop, so nothing is compiled twice). Results come back in input order
and are bit-identical to flying the same scenarios one by one.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from tqdm import tqdm

from lab.sim.flight import simulate
from lab.sim.result import Result
from lab.sim.scenario import Scenario


def _fly(job: tuple[Scenario, Callable[[Result], Any] | None]) -> Any:
    scenario, reduce = job
    res = simulate(scenario)
    return res if reduce is None else reduce(res)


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
        reduce: a module-level function applied to each result in the worker (so that only
            what is needed travels back, e.g. one cost number per flight).
        workers: processes to use (default: all cores; 1 runs in this process).
        progress: a label to show a progress bar on stderr (None: no bar).
        scheduler: run on a Dask cluster instead: a scheduler address
            (``"tcp://host:8786"``) or a ``distributed`` cluster object. Needs the optional
            ``cluster`` extra (``pip install -e '.[cluster]'``). Results are identical to the
            local ones: every flight is deterministic given its scenario and seed.
            Without it, the environment variable ``L1LAB_SCHEDULER`` is used if set
            (``l1lab run LESSON --scheduler ADDRESS`` sets it).
    """
    jobs = [(sc, reduce) for sc in scenarios]
    scheduler = scheduler if scheduler is not None else os.environ.get("L1LAB_SCHEDULER") or None
    if scheduler is not None:
        return _run_on_dask(jobs, scheduler, progress)
    workers = default_workers() if workers is None else max(1, workers)
    bar = tqdm(total=len(jobs), desc=progress, disable=progress is None, leave=False)
    try:
        if workers == 1 or len(jobs) <= 1:
            out = []
            for job in jobs:
                out.append(_fly(job))
                bar.update()
            return out
        simulate(scenarios[0])  # make sure the compiled loop is loaded before forking
        ctx = mp.get_context("fork")
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx) as pool:
            out = []
            chunk = max(1, len(jobs) // (4 * workers))
            for r in pool.map(_fly, jobs, chunksize=chunk):
                out.append(r)
                bar.update()
            return out
    finally:
        bar.close()


def _run_on_dask(
    jobs: list[tuple[Scenario, Any]], scheduler: str | Any, progress: str | None
) -> list[Any]:
    try:
        from distributed import Client, as_completed
    except ImportError:
        from lab.model.errors import ParameterError

        raise ParameterError(
            "scheduler", str(scheduler), "needs Dask: pip install -e '.[cluster]'"
        ) from None
    with Client(scheduler) as client:
        futures = client.map(_fly, jobs, pure=False)
        bar = tqdm(total=len(futures), desc=progress, disable=progress is None, leave=False)
        for _ in as_completed(futures):
            bar.update()
        bar.close()
        return client.gather(futures)


def _call(job: tuple[Callable[..., Any], tuple[Any, ...]]) -> Any:
    fn, args = job
    return fn(*args)


def run_jobs(
    fn: Callable[..., Any],
    arg_tuples: Sequence[tuple[Any, ...]],
    workers: int | None = None,
    progress: str | None = None,
) -> list[Any]:
    """Call ``fn(*args)`` for each tuple on the local cores; results in input order.

    For work that is more than one flight (an ILC set learns over ten flights in a row):
    ``fn`` must be a module-level function so the workers can find it.
    """
    workers = default_workers() if workers is None else max(1, workers)
    jobs = [(fn, a) for a in arg_tuples]
    bar = tqdm(total=len(jobs), desc=progress, disable=progress is None, leave=False)
    try:
        if workers == 1 or len(jobs) <= 1:
            out = []
            for job in jobs:
                out.append(_call(job))
                bar.update()
            return out
        ctx = mp.get_context("fork")
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx) as pool:
            out = []
            for r in pool.map(_call, jobs):
                out.append(r)
                bar.update()
            return out
    finally:
        bar.close()
