"""Figures a lesson shows while it runs: the browser's live view of a search.

An experiment that chooses its flights one after another (the auto-tune lesson's SafeOpt)
calls :func:`show` after each step with a function that draws the state so far. Nothing is
drawn unless someone listens: inside :func:`report_figures` (the browser's Lesson tab) the
callback receives each figure; a headless run draws nothing extra.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar

from matplotlib.figure import Figure

#: ``callback(name, figure)`` of the lessons run in this thread (see report_figures)
FigureCallback = Callable[[str, Figure], None]
_observer: ContextVar[FigureCallback | None] = ContextVar("l1lab_live_figures", default=None)


@contextmanager
def report_figures(callback: FigureCallback) -> Iterator[None]:
    """Within the block, every :func:`show` of a lesson run by this thread calls
    ``callback(name, figure)``; the callback owns the figure."""
    token = _observer.set(callback)
    try:
        yield
    finally:
        _observer.reset(token)


def show(name: str, draw: Callable[[], Figure]) -> None:
    """Give the figure ``draw()`` to the listener under ``name`` (a later figure of the same
    name replaces it); without a listener ``draw`` is not called."""
    callback = _observer.get()
    if callback is not None:
        callback(name, draw())
