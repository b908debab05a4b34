"""When a changing input's value is handed on: at a drag's pace, or once typing has paused.

A browser sends an input's value on every change: every step of a dragged slider (tens per
second), every keystroke in a box ("0.45" arrives as 0, 0.4, 0.45). :class:`Pacer` decides
which of these values to act on:

- ``leading`` (a dragged slider): the first value at once, then at most one per ``period``
  [s], and the last one when the changes stop, so a drag flies live and ends where it stops;
- trailing (a typed box): a value only once it has stood unchanged for ``period`` [s], so
  nothing is acted on mid-typing.

The pacer holds no thread of its own: :meth:`Pacer.offer` is called with each new value and
:meth:`Pacer.due` from a periodic tick (the lab's display thread); either returns the value
to act on now, or :data:`NOTHING`. No viser here.
"""

from __future__ import annotations

import threading
from typing import Final

#: returned when there is nothing to act on (values may be any object, None included)
NOTHING: Final = object()


class Pacer:
    """Thread-safe pacing of one input's values (see the module docstring).

    Args:
        period: [s] the drag's minimum spacing (``leading``) or the typing pause (trailing).
        leading: act on the first value of a burst at once.
    """

    def __init__(self, period: float, leading: bool) -> None:
        self.period = period
        self.leading = leading
        self._lock = threading.Lock()
        self._value: object = NOTHING
        self._changed_at = -1e18  # when the pending value arrived
        self._acted_at = -1e18  # when a value was last handed on

    @property
    def pending(self) -> bool:
        """A value waits to be handed on."""
        return self._value is not NOTHING

    @property
    def last_change(self) -> float:
        """When the latest value arrived (or was handed on) [s]."""
        return max(self._changed_at, self._acted_at)

    def offer(self, value: object, now: float) -> object:
        """A new value arrived at ``now`` [s]: the value to act on now, or NOTHING."""
        with self._lock:
            if self.leading and now - self._acted_at >= self.period:
                self._value = NOTHING
                self._acted_at = now
                return value
            self._value = value
            self._changed_at = now
            return NOTHING

    def peek(self) -> object:
        """The pending value (NOTHING if none), left pending."""
        return self._value

    def due(self, now: float, period: float | None = None) -> object:
        """The pending value if its time has come at ``now`` [s], else NOTHING.

        Args:
            period: this once, a longer (or shorter) period than the pacer's own [s].
        """
        with self._lock:
            if self._value is NOTHING:
                return NOTHING
            since = (now - self._acted_at) if self.leading else (now - self._changed_at)
            if since < (self.period if period is None else period):
                return NOTHING
            value, self._value = self._value, NOTHING
            self._acted_at = now
            return value

    def cancel(self) -> None:
        """Forget the pending value."""
        with self._lock:
            self._value = NOTHING
