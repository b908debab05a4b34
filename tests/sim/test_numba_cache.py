"""The compiled loop's cache: keyed on the source, and loaded (not rebuilt) by every process."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lab import _numba_cache

LAB = Path(_numba_cache.__file__).parent

#: flies every controller stack briefly in a fresh process (and one through the Python path,
#: whose step calls the compiled step from Python) and reports, for each compiled function
#: of the lab, how many signatures were loaded from the cache and how many compiled
PROBE = """
import json, sys
import numba
from lab.sim.flight import simulate
from lab.sim.reference import Steps
from lab.sim.scenario import Scenario
ref = Steps((0, 0, 1), (0.05,), ((0.2, 0.0, 1.1),))
for controller in ("motors", "baseline", "l1_velocity", "l1_position", "l1_attitude",
                   "velocity_tracking"):
    kw = {"fixed_forces": (1.1, 1.1, 1.1, 1.1)} if controller == "motors" else {}
    simulate(Scenario(reference=ref, duration=0.1, controller=controller, **kw))
simulate(Scenario(reference=ref, duration=0.1, controller="l1_velocity"), compiled=False)
hits, misses = 0, 0
for name, module in list(sys.modules.items()):
    if not name.startswith("lab."):
        continue
    for obj in vars(module).values():
        if isinstance(obj, numba.core.registry.CPUDispatcher) and obj.__module__ == name:
            hits += sum(obj.stats.cache_hits.values())
            misses += sum(obj.stats.cache_misses.values())
print(json.dumps({"hits": hits, "misses": misses, "cache": numba.config.CACHE_DIR}))
"""


def _probe(env: dict[str, str]) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _listing(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): p.stat().st_size for p in folder.rglob("*") if p.is_file()}


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="nothing is compiled")
def test_a_second_process_loads_the_loop_from_the_cache_and_writes_nothing(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    first = _probe(env)  # fills the cache if this tree has never been compiled here
    # the second process reads a copy of the cache that no other process writes to (the
    # user's cache is shared with every process running the lab, e.g. the other test worker)
    cache = tmp_path / "l1lab" / Path(first["cache"]).name
    shutil.copytree(first["cache"], cache)
    before = _listing(cache)
    second = _probe({**env, "XDG_CACHE_HOME": str(tmp_path)})
    assert second["cache"] == str(cache)
    assert second["misses"] == 0, "the second process compiled instead of loading the cache"
    assert second["hits"] > 0
    assert _listing(cache) == before, "the cache grew although the code did not change"


def test_any_edit_of_a_compiled_module_changes_the_cache_directory(tmp_path):
    copy = tmp_path / "lab"
    for sub in _numba_cache.COMPILED:
        shutil.copytree(LAB / sub, copy / sub, ignore=shutil.ignore_patterns("__pycache__"))
    before = _numba_cache.source_digest(copy)
    assert before == _numba_cache.source_digest(LAB)
    target = copy / "control" / "l1.py"  # a callee of the loop, in another module
    target.write_text(target.read_text() + "\n# edited\n")
    assert _numba_cache.source_digest(copy) != before


def test_the_cache_lives_in_the_users_cache_folder(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    code = "import lab, numba; print(numba.config.CACHE_DIR)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    folder = Path(out.stdout.strip())
    assert folder.parent == tmp_path / "l1lab"
    assert folder.name == f"numba-{_numba_cache.source_digest(LAB)}"


def test_the_package_uses_the_keyed_cache():
    import lab

    assert os.environ["NUMBA_CACHE_DIR"]
    if lab.NUMBA_CACHE_DIR is not None:
        assert lab.NUMBA_CACHE_DIR.name == f"numba-{_numba_cache.source_digest(LAB)}"


def test_the_loops_argument_types_pickle_by_reference():
    """numba keys its cache on the argument types; each must unpickle to the class itself."""
    import pickle

    from lab.control.baseline import BaselineKernel
    from lab.control.onboard import OnboardKernel
    from lab.control.stacks import BuiltinKernel
    from lab.sim.kernel import FlightLog, FlightState, Plan
    from lab.sim.scenario import VolumeKernel

    for cls in (OnboardKernel, BaselineKernel, VolumeKernel, BuiltinKernel, Plan, FlightState,
                FlightLog):  # fmt: skip
        assert pickle.loads(pickle.dumps(cls)) is cls


def test_pruning_keeps_recent_caches_and_removes_only_old_surplus_ones(tmp_path):
    now = time.time()
    keep = tmp_path / "numba-current"
    keep.mkdir()
    ages = {f"numba-{i:02d}": i * 3600.0 * 12 for i in range(_numba_cache._KEEP + 4)}
    for name, age in ages.items():
        (tmp_path / name).mkdir()
        os.utime(tmp_path / name, (now - age, now - age))
    _numba_cache._prune(tmp_path, keep=keep)
    left = {d.name for d in tmp_path.iterdir()}
    newest = sorted(ages, key=ages.get)[: _numba_cache._KEEP]
    old_surplus = {n for n in ages if n not in newest and ages[n] > _numba_cache._FRESH_S}
    assert keep.name in left
    assert set(newest) <= left  # the most recent are kept whatever their age
    assert not (old_surplus & left)  # past the count, the stale ones go
    assert {n for n in ages if ages[n] <= _numba_cache._FRESH_S} <= left  # fresh ones stay
