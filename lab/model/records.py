"""Named records for the compiled loop: numpy structured arrays, read by field name.

The compiled loop keeps its parameters and states in structured arrays (the vehicle, the
clocks, the controllers' states) so that it reads ``P.m`` and ``state.sigma_hat`` instead
of indexing flat arrays with integer constants. numba compiles a field access to a load at
a fixed offset (as fast as an index) and caches functions taking such arrays on disk.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def records(dtype: np.dtype, n: int | tuple[int, ...] = 1, fill: Any = None) -> np.recarray:
    """``n`` zeroed records of a structured ``dtype`` (or ``fill``'s, converted) as a
    ``np.recarray``: fields by name, ``arr[i].field`` too.

    A recarray is an ordinary array to numba, and its records keep attribute access when
    the loop runs as plain Python (``NUMBA_DISABLE_JIT=1``).
    """
    arr = np.zeros(n, dtype) if fill is None else np.array(fill, dtype=dtype)
    return arr.view(np.recarray)
