"""viser 1.1's property casting, without rebuilding typing aliases on every assignment.

Every assignment to a viser handle's property (a chart's data, a trail's points, a
Markdown text, a button's state) casts the value against the property's type hint, and
viser 1.1 builds the aliases it compares the hint with (``npt.NDArray[np.float64]`` and
three more) anew each time: with 30 browsers that was about 0.8 ms of every browser's
slower frame, the largest single cost of the lab's display thread (cProfile, thread CPU
time). :func:`install` replaces the method by one that builds them once; what it returns
for each value is unchanged (``tests/app/test_viser_speedup.py`` compares the two).
viser is pinned below 1.2, whose internals this follows.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from viser import _assignable_props_api as props_api
from viser._assignable_props_api import AssignablePropsBase

_CASTS = (
    (npt.NDArray[np.float16], np.float16),
    (npt.NDArray[np.float32], np.float32),
    (npt.NDArray[np.float64], np.float64),
)
_UINT8 = npt.NDArray[np.uint8]

#: viser's own method, kept for the comparison test
original_cast = AssignablePropsBase._cast_value_recursive


def cast_value_recursive(self: Any, hint: Any, value: Any, prop_name: str) -> Any:
    """viser 1.1's ``AssignablePropsBase._cast_value_recursive``, with the aliases built
    once (same results)."""
    for alias, dtype in _CASTS:
        if hint == alias:
            return np.asarray(value).astype(dtype)
    if hint == _UINT8 and "color" in prop_name:
        return props_api.colors_to_uint8(value)
    if isinstance(value, np.ndarray):
        return value
    args = getattr(hint, "__args__", None)
    if (
        isinstance(value, tuple)
        and getattr(hint, "__origin__", None) is tuple
        and args is not None
        and len(args) == 2
        and args[1] is ...
    ):
        return tuple(self._cast_value_recursive(args[0], item, prop_name) for item in value)
    return value


def install() -> None:
    """Use :func:`cast_value_recursive` for every viser handle (idempotent)."""
    AssignablePropsBase._cast_value_recursive = cast_value_recursive  # type: ignore[method-assign]
