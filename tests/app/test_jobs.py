"""Bounded headless work: per browser and in the whole lab (lab.app.jobs)."""

from __future__ import annotations

import threading

from lab.app.jobs import Jobs
from tests.app.conftest import wait_until


def test_jobs_are_bounded_per_browser_and_in_all() -> None:
    jobs = Jobs(workers=1, per_browser=1, total=2)
    gate = threading.Event()
    try:
        assert jobs.submit("lesson", "a", gate.wait, 30) is None
        assert "still running" in (jobs.submit("lesson", "a", gate.wait, 30) or "")
        assert jobs.submit("lesson", "b", gate.wait, 30) is None  # waits for the worker
        assert "for other browsers" in (jobs.submit("lesson", "c", gate.wait, 30) or "")
        assert jobs.submit("observability", "c", lambda: None) is None  # another kind
        assert jobs.held("lesson") == 2
    finally:
        gate.set()
    wait_until(lambda: jobs.held("lesson") == 0, 10, "the jobs' places to be freed")
    jobs.shutdown()
