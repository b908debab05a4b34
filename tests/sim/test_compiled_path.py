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
    np.testing.assert_allclose(compiled.x, py["x"], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(compiled.cmd, py["cmd"], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(compiled.forces, py["F"], rtol=1e-10, atol=1e-12)
    assert np.ptp(compiled.x[:, 0]) > 1e-3  # the flight did something
