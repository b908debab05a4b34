"""The compiled loop's cache is keyed on the source, so an edit can never run stale code."""

from __future__ import annotations

import shutil
from pathlib import Path

from lab import _numba_cache

LAB = Path(_numba_cache.__file__).parent


def test_any_edit_of_a_compiled_module_changes_the_cache_directory(tmp_path):
    copy = tmp_path / "lab"
    for sub in _numba_cache.COMPILED:
        shutil.copytree(LAB / sub, copy / sub, ignore=shutil.ignore_patterns("__pycache__"))
    before = _numba_cache.source_digest(copy)
    assert before == _numba_cache.source_digest(LAB)
    target = copy / "control" / "l1.py"  # a callee of the loop, in another module
    target.write_text(target.read_text() + "\n# edited\n")
    assert _numba_cache.source_digest(copy) != before


def test_the_package_uses_the_keyed_cache():
    import os

    import lab

    assert os.environ["NUMBA_CACHE_DIR"]
    if lab.NUMBA_CACHE_DIR is not None:
        assert lab.NUMBA_CACHE_DIR.name == f"numba-{_numba_cache.source_digest(LAB)}"
