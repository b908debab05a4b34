"""The lab's worker threads for slow work (headless lessons, observability), with bounds.

Thirty browsers pressing "Run lesson" would otherwise queue thirty lessons of up to a
minute each behind two workers. :class:`Jobs` keeps at most ``per_browser`` jobs of one
kind per browser (waiting or running) and ``total`` of that kind in the whole lab; past
either bound a job is refused with a sentence for the browser. No viser here.
"""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

#: headless lessons waiting or running per browser, and in the whole lab
LESSONS_PER_BROWSER = 1
LESSONS_TOTAL = 4


class Jobs:
    """Bounded work queues over one thread pool.

    Args:
        workers: worker threads.
        per_browser: jobs of one kind a browser may have waiting or running.
        total: jobs of one kind the lab may have waiting or running.
    """

    def __init__(
        self,
        workers: int = 2,
        per_browser: int = LESSONS_PER_BROWSER,
        total: int = LESSONS_TOTAL,
    ) -> None:
        self.pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="l1lab-job")
        self.per_browser = per_browser
        self.total = total
        self._lock = threading.Lock()
        self._held: dict[str, dict[object, int]] = {}

    def held(self, kind: str, owner: object | None = None) -> int:
        """Jobs of ``kind`` waiting or running (of ``owner``, or in all)."""
        with self._lock:
            counts = self._held.get(kind, {})
            return counts.get(owner, 0) if owner is not None else sum(counts.values())

    def submit(self, kind: str, owner: object, fn: Callable[..., Any], *args: Any) -> str | None:
        """Queue ``fn(*args)`` as a job of ``kind`` for ``owner`` (a browser).

        Returns:
            None if queued, else why not (a sentence for the browser).
        """
        with self._lock:
            counts = self._held.setdefault(kind, {})
            if counts.get(owner, 0) >= self.per_browser:
                return f"Your {kind} is still running; wait for it to finish."
            if sum(counts.values()) >= self.total:
                return (
                    f"The lab is running {self.total} {kind}s for other browsers, as many as "
                    "it runs at once; try again in a minute."
                )
            counts[owner] = counts.get(owner, 0) + 1

        def release() -> None:
            with self._lock:
                counts[owner] -= 1
                if counts[owner] <= 0:
                    del counts[owner]

        def run() -> None:
            try:
                fn(*args)
            except Exception:  # a job's failure is its own: log it, free its place
                traceback.print_exc()
            finally:
                release()

        try:
            self.pool.submit(run)
        except RuntimeError:  # shutting down
            release()
            return "The lab is stopping."
        return None

    def background(self, fn: Callable[..., Any], *args: Any) -> Future | None:
        """Run a short housekeeping job (unbounded; None when the lab is stopping)."""
        try:
            return self.pool.submit(fn, *args)
        except RuntimeError:
            return None

    def shutdown(self) -> None:
        self.pool.shutdown(wait=False, cancel_futures=True)
