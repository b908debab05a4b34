"""What ``l1lab run SCENARIO`` loads: a scenario flight needs the model, the controllers, the
simulator and the scenario schema, not the libraries of the analysis, the lessons or the
figures (python-control, the lessons' schemas, matplotlib, sympy, scikit-learn), which take
seconds to import on a shared two-core machine. Checked in a fresh process by the modules it
ends with, not by a clock."""

from __future__ import annotations

import json
import subprocess
import sys

PROGRAM = """
import contextlib, io, json, sys
from lab import cli
sys.argv = ["l1lab", "run", "free-fall"]
with contextlib.redirect_stdout(io.StringIO()):
    try:
        cli.main()
    except SystemExit as exc:
        assert not exc.code, exc.code
print(json.dumps(sorted(m for m in sys.modules if "." not in m or m.startswith("lab."))))
"""

#: what a scenario flight must not load
HEAVY = ("control", "matplotlib", "sympy", "sklearn", "trimesh", "viser", "lab.schema.lesson")


def test_a_scenario_run_loads_no_analysis_lesson_or_figure_library():
    out = subprocess.run(
        [sys.executable, "-c", PROGRAM], capture_output=True, text=True, check=True, timeout=600
    )
    loaded = set(json.loads(out.stdout.strip().splitlines()[-1]))
    assert "lab.sim.flight" in loaded  # it flew
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))
