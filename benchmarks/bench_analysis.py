"""Time a full recompute of the closed-loop L1 analysis after one tuning change.

One recompute is what the live analysis panel does when a slider moves: the velocity
architecture's H, F, G, H0, H1 (thesis eqs. 6.28-6.33), ||G||_L1 and the L1-norm
condition (6.30), rho_r (6.36), gamma_1/gamma_0 (6.47) and Bode data of C, M, H, G and
H C F on 200 frequencies. The thesis tuned x/y values (third-order C, omega_c = 1.8,
m = 2.1, K = 0.5) are used on the plant 1/(0.4 s + 1); each repeat changes omega_c.

Run: ``.venv/bin/python benchmarks/bench_analysis.py [--repeats N]``. Prints median
times in ms (budget: 10 ms).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import control

from lab.analysis.l1_closed_loop import VelocityL1Params, analyze_velocity_l1

INFORMATIONAL = ("H", "F", "H0", "H1")


def main() -> None:
    """Run the benchmark and print the medians."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()

    base = VelocityL1Params(control.tf([1.0], [0.4, 1.0]), omega_c=1.8, m=2.1, K=0.5)
    analyze_velocity_l1(base)  # warm-up (imports, caches)

    required, everything = [], []
    for i in range(args.repeats):
        params = dataclasses.replace(base, omega_c=1.5 + 0.5 * (i % 7) / 7)
        t0 = time.perf_counter()
        res = analyze_velocity_l1(params)
        t1 = time.perf_counter()
        for name in INFORMATIONAL:  # the lazily computed L1 norms as well
            getattr(res, name).l1  # noqa: B018
        t2 = time.perf_counter()
        required.append((t1 - t0) * 1e3)
        everything.append((t2 - t0) * 1e3)

    print(f"repeats: {args.repeats}")
    print(
        "full recompute (H, F, G, H0, H1, ||G||, rho_r, gamma ratio, Bode x 200): "
        f"median {statistics.median(required):.2f} ms"
    )
    print(
        f"plus the L1 norms of H, F, H0, H1 (lazy): median {statistics.median(everything):.2f} ms"
    )


if __name__ == "__main__":
    main()
