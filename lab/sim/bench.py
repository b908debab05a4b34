"""The speed benchmark: simulated seconds per wall-clock second (not a test).

The figure is the median over repeats of a 20 s hover-then-step flight with the full stack
(1 kHz RK4 truth, 200 Hz sensor and onboard controller, 70 Hz baseline). The first flight
includes compiling (or loading the cached compiled code) and is reported separately.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from lab.sim.flight import simulate
from lab.sim.reference import Steps
from lab.sim.scenario import Scenario


def benchmark_scenario(controller: str = "baseline") -> Scenario:
    """Hover at 1 m, step 1 m in x, y and z at t = 5 s; 20 s."""
    return Scenario(
        name="bench-hover-step",
        controller=controller,
        reference=Steps((0.0, 0.0, 1.0), (5.0,), ((1.0, 1.0, 2.0),)),
        duration=20.0,
        seed=0,
    )


@dataclass(frozen=True)
class BenchResult:
    """Benchmark figures.

    Attributes:
        realtime_factor: median simulated seconds per wall second.
        spread: (min, max) of the per-repeat factors.
        first_run_s: wall time of the first flight (compile or cache load included) [s].
        repeats: number of timed flights.
    """

    realtime_factor: float
    spread: tuple[float, float]
    first_run_s: float
    repeats: int


def run_benchmark(repeats: int = 15, controller: str = "baseline") -> BenchResult:
    """Time the benchmark flight ``repeats`` times after one warm-up flight."""
    sc = benchmark_scenario(controller)
    t0 = time.perf_counter()
    simulate(sc)
    first = time.perf_counter() - t0
    factors = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = simulate(sc)
        factors.append(res.t_final / (time.perf_counter() - t0))
    f = np.array(factors)
    return BenchResult(float(np.median(f)), (float(f.min()), float(f.max())), first, repeats)
