"""The compiled loop and the same code run as plain Python (NUMBA_DISABLE_JIT=1) agree."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

from lab.sim.flight import simulate
from lab.sim.reference import Steps
from lab.sim.scenario import Scenario
from tests.tolerance import assert_close, roundoff

SCRIPT = """
import json, numpy as np
from lab.sim.flight import simulate
from lab.sim.reference import Steps
from lab.sim.scenario import Scenario
sc = Scenario(reference=Steps((0, 0, 1), (0.1,), ((1.0, -1.0, 1.5),)), duration=0.4, seed=5)
r = simulate(sc)
print(json.dumps({"x": r.x.tolist(), "cmd": r.cmd.tolist(), "F": r.forces.tolist()}))
"""


def test_compiled_and_interpreted_loops_agree():
    sc = Scenario(reference=Steps((0, 0, 1), (0.1,), ((1.0, -1.0, 1.5),)), duration=0.4, seed=5)
    compiled = simulate(sc)
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, check=True
    )
    py = json.loads(proc.stdout)
    # the same operations; only the elementary functions (sin, exp, ...) may differ by an
    # ulp between LLVM and numpy: each of the 400 steps' few hundred operations of round-off
    # of the largest value, added up over the (stable) flight
    steps = round(sc.duration * sc.rates.dynamics)
    for name, ours, theirs in (("x", compiled.x, py["x"]), ("cmd", compiled.cmd, py["cmd"]),
                               ("F", compiled.forces, py["F"])):  # fmt: skip
        atol = roundoff(np.max(np.abs(ours)), 256 * steps)
        assert_close(ours, theirs, atol, name)
    assert np.ptp(compiled.x[:, 0]) > 1e-3  # the flight did something
