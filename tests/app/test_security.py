"""What a browser sends is data: values outside the offered choices are refused, nothing is
executed, lessons are read only from the lessons folder, and the lab binds localhost."""

from __future__ import annotations

import asyncio
import time

import pytest

from lab.app.server import LabApp
from lab.cli import build_parser
from tests.app.virtual_browser import VirtualBrowser

pytestmark = pytest.mark.load


def test_the_lab_binds_localhost_unless_told_otherwise():
    assert build_parser().parse_args(["serve"]).host == "127.0.0.1"
    import inspect

    assert inspect.signature(LabApp).parameters["host"].default == "127.0.0.1"


async def crafted_client(app: LabApp) -> tuple[VirtualBrowser, str, bool]:
    vb = VirtualBrowser(f"ws://127.0.0.1:{app.port}")
    await vb.connect()
    deadline = time.monotonic() + 60
    while not {"controller", "lesson"} <= set(vb.uuid_by_label):
        assert time.monotonic() < deadline, "no GUI"
        await asyncio.sleep(0.05)
    # values no dropdown offers: code, a path outside the lessons folder, a lesson by path
    await vb.set_value("controller", "__import__('os').system('touch /tmp/l1lab-pwned')")
    await vb.set_value("lesson", "../README.md")
    await vb.set_value("lesson", "/etc/hostname.md")
    await vb.set_value("mass [kg]", float("nan"))
    await asyncio.sleep(1.5)
    session = next(iter(app.sessions.values()))
    controller, running = session.flight.scenario.controller, session.flight.running
    await vb.close()
    return vb, controller, running


def test_crafted_values_are_refused_and_nothing_runs():
    import os

    app = LabApp(port=0, verbose=False)
    try:
        vb, controller, running = asyncio.run(crafted_client(app))
        assert controller in ("baseline", "l1_velocity", "l1_position", "l1_attitude")
        assert running and app.error is None
        assert not os.path.exists("/tmp/l1lab-pwned")
        assert vb.notifications, "no refusal was shown"
        assert not any("README" in t or "hostname" in t for t in vb.texts.values())
    finally:
        app.stop()
