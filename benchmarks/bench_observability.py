"""Time one numeric observability report (rank of the 22-state augmented system, Ch. 5).

The observability lesson and the browser's Analysis tab evaluate the rank at many random
and hover states; this measures one evaluation after the numeric model is built, and the
build itself (the first call in a process).

Run: ``.venv/bin/python benchmarks/bench_observability.py [--repeats N]``. Prints the
build time and the median evaluation time in ms (budget: 50 ms per evaluation).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from lab.analysis import observability as ob
from lab.model.mass_properties import MassProperties


def main() -> None:
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()

    rng = np.random.default_rng(110)
    mass = MassProperties.from_cg_inertia(
        0.43, np.array([0.01, -0.005, 0.002]), np.diag([2.24e-3, 2.99e-3, 4.8e-3])
    )
    t0 = time.perf_counter()
    ob.observability_report(ob.random_state(rng), mass, 0.19, 0.016)
    build = time.perf_counter() - t0
    times = []
    for _ in range(args.repeats):
        x = ob.random_state(rng)
        t0 = time.perf_counter()
        ob.observability_report(x, mass, 0.19, 0.016)
        times.append(time.perf_counter() - t0)
    print(f"first report (builds the numeric model): {build:.2f} s")
    print(f"one report, median of {args.repeats}: {1e3 * statistics.median(times):.1f} ms")


if __name__ == "__main__":
    main()
