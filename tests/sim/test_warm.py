"""``l1lab warm``: after it, every compiled function of the lab is in the compile cache."""

from __future__ import annotations

import importlib
import os
import pkgutil
import sys
from pathlib import Path

import pytest

import lab
from lab import _numba_cache
from lab.sim.warm import GROUPS, ensure_warm, warm

pytestmark = pytest.mark.skipif(
    os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="nothing is compiled"
)


def _dispatchers() -> set[str]:
    """``module.function`` of each compiled function the loop calls (not inlined into its
    callers), in the form the cache names its index files."""
    from numba.core.registry import CPUDispatcher

    for sub in _numba_cache.COMPILED:
        pkg = importlib.import_module(f"lab.{sub}")
        for info in pkgutil.iter_modules(pkg.__path__):
            importlib.import_module(f"lab.{sub}.{info.name}")
    out = set()
    for name, module in list(sys.modules.items()):
        if not name.startswith("lab."):
            continue
        for obj in vars(module).values():
            if isinstance(obj, CPUDispatcher) and obj.__module__ == name:
                if obj.targetoptions.get("inline", "never") == "never":
                    out.add(f"{name.rsplit('.', 1)[1]}.{obj.__name__}")
    return out


def test_after_warm_every_compiled_function_is_cached_and_a_second_warm_compiles_nothing():
    first = warm()
    assert [w.group for w in first] == list(GROUPS)
    cache = Path(os.environ["NUMBA_CACHE_DIR"])
    assert lab.NUMBA_CACHE_DIR is None or cache == lab.NUMBA_CACHE_DIR
    cached = {p.name.split("-")[0] for p in cache.rglob("*.nbi")}
    missing = _dispatchers() - cached
    assert not missing, f"no group of lab.sim.warm compiles {sorted(missing)}"
    again = warm()
    assert [(w.group, w.compiled) for w in again] == [(g, 0) for g in GROUPS]
    assert ensure_warm() == [], "a warmed cache is warmed again"
