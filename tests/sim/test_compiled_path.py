"""The compiled loop and the same code run as plain Python (NUMBA_DISABLE_JIT=1) agree."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from lab.sim.flight import simulate
from lab.sim.reference import Steps
from lab.sim.scenario import Scenario
from tests.tolerance import assert_close, roundoff

#: every built-in stack: the L1 blocks' records are read through numpy's record type when
#: uncompiled, where a field may not share a name with an ndarray attribute (``.T``)
CONTROLLERS = ("baseline", "l1_velocity", "l1_position", "l1_attitude")

SCRIPT = """
import json, sys, numpy as np
from lab.sim.flight import simulate
from lab.sim.reference import Steps
from lab.sim.scenario import Scenario
out = {}
for c in sys.argv[1:]:
    sc = Scenario(reference=Steps((0, 0, 1), (0.1,), ((1.0, -1.0, 1.5),)), duration=0.4,
                  seed=5, controller=c)
    r = simulate(sc)
    out[c] = {"x": r.x.tolist(), "cmd": r.cmd.tolist(), "F": r.forces.tolist()}
print(json.dumps(out))
"""


def test_compiled_and_interpreted_loops_agree():
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT, *CONTROLLERS],
        capture_output=True, text=True, env=env, check=True,
    )  # fmt: skip
    flown = json.loads(proc.stdout)
    for controller in CONTROLLERS:
        _agree(controller, flown[controller])


def _agree(controller: str, py: dict) -> None:
    ref = Steps((0, 0, 1), (0.1,), ((1.0, -1.0, 1.5),))
    sc = Scenario(reference=ref, duration=0.4, seed=5, controller=controller)
    compiled = simulate(sc)
    # the same operations; only the elementary functions (sin, exp, ...) may differ by an
    # ulp between LLVM and numpy: each of the 400 steps' few hundred operations of round-off
    # of the largest value, added up over the (stable) flight
    steps = round(sc.duration * sc.rates.dynamics)
    for name, ours, theirs in (("x", compiled.x, py["x"]), ("cmd", compiled.cmd, py["cmd"]),
                               ("F", compiled.forces, py["F"])):  # fmt: skip
        atol = roundoff(np.max(np.abs(ours)), 256 * steps)
        assert_close(ours, theirs, atol, f"{controller}: {name}")
    assert np.ptp(compiled.cmd[:, 1]) > 1e-2  # the controller answered the step (pitch [rad])


FLEET_SCRIPT = """
import json
from lab.sim.fleet import Fleet, simulate_fleet
from lab.sim.reference import Hold
from lab.sim.scenario import Scenario
upper = Scenario(reference=Hold((0.0, 0.0, 2.0)), duration=0.3, seed=1)
lower = Scenario(reference=Hold((0.1, 0.0, 1.4)), duration=0.3, seed=2)
f = simulate_fleet(Fleet((upper, lower), ("upper", "lower")))
print(json.dumps({"x": f.results[1].x.tolist(), "downwash": f.downwash.tolist(),
                  "clearance": f.min_clearance}))
"""


def test_a_fleet_flies_the_same_uncompiled():
    """A pair in each other's downwash, flown compiled (one call per stretch) and as plain
    Python: the fleet's own compiled helpers (the disc centres' fused multiply-adds among
    them) run uncompiled too, and the flights agree."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    proc = subprocess.run(
        [sys.executable, "-c", FLEET_SCRIPT], capture_output=True, text=True, env=env, check=True
    )
    py = json.loads(proc.stdout)
    namespace: dict = {}
    exec(FLEET_SCRIPT.replace("print(", "out = ("), namespace)
    ours = json.loads(namespace["out"])
    assert np.min(np.asarray(ours["downwash"])[:, 1, 2]) < -0.5  # the lower one is pushed
    for key in ("x", "downwash"):
        a, b = np.asarray(ours[key]), np.asarray(py[key])
        assert_close(a, b, roundoff(np.max(np.abs(a)), 256 * 300), key)
    assert ours["clearance"] == pytest.approx(py["clearance"], abs=1e-9)
