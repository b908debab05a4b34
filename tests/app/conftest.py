"""Fixtures of the browser tests: one lab server and one headless Chromium page per module.

Chromium is Debian's (``/usr/bin/chromium``, or the path in the ``CHROMIUM`` environment
variable), driven by Playwright's sync API with software WebGL (SwiftShader). A missing
Chromium fails the tests: it is never a reason to skip them.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator

import pytest
from playwright.sync_api import Page, sync_playwright

from lab.app.server import LabApp

#: viser-notes section 1: software WebGL through SwiftShader; never pass --use-gl (P2)
CHROME_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
]
VIEWPORT = {"width": 1280, "height": 800}
#: generous deadlines: the 2-core machine is shared and SwiftShader is slow (P12, P19) [s]
STARTUP_TIMEOUT = 90.0


def wait_until(predicate: Callable[[], object], timeout: float, what: str) -> None:
    """Poll ``predicate`` every 50 ms until it is truthy; fail after ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:.0f} s waiting for: {what}")
        time.sleep(0.05)


def chromium_executable() -> str:
    """Path of the Chromium binary; fails the test (never skips) when there is none."""
    wanted = os.environ.get("CHROMIUM", "/usr/bin/chromium")
    path = shutil.which(wanted) or wanted
    if not (os.path.isfile(path) and os.access(path, os.X_OK)):
        pytest.fail(
            f"Chromium not found at {wanted!r}. The browser tests need it: install Debian's "
            "chromium (`make chromium`, i.e. scripts/ensure-chromium, or `apt-get install "
            "chromium`) or set CHROMIUM=/path/to/chromium.",
            pytrace=False,
        )
    return path


@pytest.fixture(scope="module")
def app() -> Iterator[LabApp]:
    """A running lab on a free loopback port."""
    lab = LabApp(host="127.0.0.1", port=0, verbose=False)
    try:
        yield lab
    finally:
        lab.stop()


@pytest.fixture(scope="module")
def page(app: LabApp) -> Iterator[Page]:
    """One headless Chromium page showing the lab, once its scene replay has arrived."""
    executable = chromium_executable()
    with (
        sync_playwright() as pw,
        tempfile.TemporaryDirectory(prefix="l1lab-chromium-") as user_dir,
    ):
        # P1: the profile directory goes to launch_persistent_context, not to args
        context = pw.chromium.launch_persistent_context(
            user_dir,
            executable_path=executable,
            headless=True,
            args=CHROME_ARGS,
            viewport=VIEWPORT,
        )
        try:
            pg = context.pages[0] if context.pages else context.new_page()
            pg.set_default_timeout(30_000)
            pg.goto(app.url)
            pg.wait_for_function(
                "names => { const t = window.__viserSceneTree;"
                " if (!t) return false; const s = t.getState();"
                " return names.every(n => n in s); }",
                arg=list(app.scene.node_names),
                timeout=STARTUP_TIMEOUT * 1000,
            )
            # P3: connected is not registered; the server counts a client after its camera
            wait_until(
                lambda: len(app.server.get_clients()) >= 1, STARTUP_TIMEOUT, "client registration"
            )
            yield pg
        finally:
            context.close()
