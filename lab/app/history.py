"""A constant-length ring buffer of logged samples, resampled for live plots.

The live plots show the last ``span`` seconds on a fixed grid of times relative to now
(t - now <= 0), from a buffer that is pre-filled at every reset: the x-span of a uPlot chart
then never changes, which keeps charts in hidden tabs right (docs/viser-notes.md §6, §7).
"""

from __future__ import annotations

import numpy as np


class History:
    """The latest ``capacity`` samples (time [s] and ``n_columns`` values each).

    Args:
        n_columns: values per sample.
        capacity: samples kept; older ones are overwritten.
    """

    def __init__(self, n_columns: int, capacity: int) -> None:
        self.n_columns = n_columns
        self.capacity = capacity
        self._data = np.zeros((capacity, 1 + n_columns))
        self._t = np.zeros(capacity)  # the time column again, contiguous (for the windows)
        self._head = 0  # index of the next write
        self._grids: dict[tuple[float, int], np.ndarray] = {}

    def fill(self, t: float, row: np.ndarray, span: float) -> None:
        """Pre-fill the whole buffer with ``row`` held over [t - span, t] [s]."""
        self._data[:, 0] = np.linspace(t - span, t, self.capacity)
        self._data[:, 1:] = np.asarray(row, dtype=float)
        self._t[:] = self._data[:, 0]
        self._head = 0

    def extend(self, t: np.ndarray, rows: np.ndarray) -> None:
        """Append samples at times ``t`` (n,) with values ``rows`` (n, n_columns)."""
        n = len(t)
        if n == 0:
            return
        if n >= self.capacity:
            t, rows, n = t[-self.capacity :], rows[-self.capacity :], self.capacity
        idx = (self._head + np.arange(n)) % self.capacity
        self._data[idx, 0] = t
        self._data[idx, 1:] = rows
        self._t[idx] = t
        self._head = int((self._head + n) % self.capacity)

    @property
    def latest(self) -> np.ndarray:
        """The newest sample (time first)."""
        return self._data[(self._head - 1) % self.capacity].copy()

    def window(self, span: float, points: int) -> tuple[np.ndarray, np.ndarray]:
        """The last ``span`` seconds on ``points`` times relative to now.

        Returns:
            ``(grid, values)``: grid (points,) from -span to 0 [s]; values (points, n_columns),
            linearly interpolated (held before the oldest sample).
        """
        head, cap = self._head, self.capacity
        t = np.concatenate((self._t[head:], self._t[:head]))  # oldest first
        grid = self._grids.get((span, points))
        if grid is None:
            grid = self._grids[(span, points)] = np.linspace(-span, 0.0, points)
        at = t[-1] + grid
        # bracketing samples k-1, k of every grid time (in time order), then linear weights
        k = np.clip(np.searchsorted(t, at, side="right"), 1, cap - 1)
        t0, t1 = t[k - 1], t[k]
        gap = t1 - t0
        w = np.divide(at - t0, gap, out=np.ones_like(gap), where=gap > 0.0)
        w = np.clip(w, 0.0, 1.0)[:, None]
        rows0 = self._data[(k - 1 + head) % cap, 1:]
        rows1 = self._data[(k + head) % cap, 1:]
        return grid, rows0 + w * (rows1 - rows0)

    def sample(self, points: int) -> np.ndarray:
        """``points`` samples spread evenly over the buffer, oldest first (no interpolation),
        shape (points, 1 + n_columns)."""
        idx = np.linspace(0, self.capacity - 1, points).round().astype(int)
        return self._data[(idx + self._head) % self.capacity]
