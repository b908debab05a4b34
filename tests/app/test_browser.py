"""End-to-end tests of the browser lab in headless Chromium.

One lab server and one page per module (``conftest.py``). Everything is checked with
deadlines and polling, never with rates: headless SwiftShader on 2 shared cores applies only
a few display updates per second (viser-notes P12).
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from playwright.sync_api import Page, expect

from lab.app.server import PLOT_POINTS, LabApp
from lab.sim.reference import Hold
from lab.sim.scenario import Scenario
from tests.app.conftest import wait_until

pytestmark = pytest.mark.browser

SCREENSHOT_DIR = Path(os.environ.get("SCREENSHOT_DIR", Path(__file__).parent / "screenshots"))

_POSE_JS = "name => { const p = window.__viserMutable.nodePoseData[name];"
_POSE_JS += " return p ? {position: Array.from(p.position), wxyz: Array.from(p.wxyz)} : null; }"


def browser_pose(page: Page, name: str) -> dict[str, list[float]] | None:
    """The pose the browser has applied to scene node ``name``."""
    return page.evaluate(_POSE_JS, name)


def ensure_playing(page: Page, app: LabApp) -> None:
    """Press Play in the browser if the lab is paused."""
    if not app.playing:
        page.get_by_role("button", name="Play").click()
        wait_until(lambda: app.playing, 30, "the lab to play")


def test_page_loads_with_gui_and_scene(page: Page, app: LabApp) -> None:
    for label in ("Play", "Pause", "Reset"):
        expect(page.get_by_role("button", name=label)).to_be_visible()
    expect(page.get_by_text("position vs reference").first).to_be_visible()
    page.wait_for_function(
        "() => { const r = window.__viserTestpoints?.rendererInfo?.render;"
        " return r && r.calls > 0 && r.triangles > 0; }",
        timeout=60_000,
    )
    names = set(page.evaluate("() => Object.keys(window.__viserSceneTree.getState())"))
    missing = {*app.scene.node_names, "/ground", "/reference"} - names
    assert not missing, f"scene nodes missing in the browser: {sorted(missing)}"
    tree = page.evaluate(
        "() => { const s = window.__viserSceneTree.getState();"
        " return Object.fromEntries(Object.entries(s).map(([k, v]) => [k, v.message?.type])); }"
    )
    assert tree["/quad/body"] == "GlbMessage"
    assert tree["/quad/rotor1/blades"] == "GlbMessage"
    assert tree["/reference"] == "IcosphereMessage"


def test_quad_pose_streams_while_playing(page: Page, app: LabApp) -> None:
    ensure_playing(page, app)
    wait_until(lambda: browser_pose(page, "/quad") is not None, 30, "a /quad pose in the browser")
    first = browser_pose(page, "/quad")
    rotor_first = browser_pose(page, "/quad/rotor1")
    frames0 = app.frames

    def moved() -> bool:
        now = browser_pose(page, "/quad")
        return now is not None and (
            max(abs(a - b) for a, b in zip(now["position"], first["position"], strict=True)) > 1e-5
            or max(abs(a - b) for a, b in zip(now["wxyz"], first["wxyz"], strict=True)) > 1e-6
        )

    wait_until(moved, 30, "the browser's /quad pose to change")
    wait_until(
        lambda: browser_pose(page, "/quad/rotor1")["wxyz"] != rotor_first["wxyz"],
        30,
        "rotor 1 to spin in the browser",
    )
    assert app.frames > frames0
    pose = browser_pose(page, "/quad")
    assert all(math.isfinite(v) for v in pose["position"] + pose["wxyz"])
    assert abs(np.linalg.norm(pose["wxyz"]) - 1.0) < 1e-6


def test_pause_freezes_time_and_play_resumes(page: Page, app: LabApp) -> None:
    ensure_playing(page, app)
    page.get_by_role("button", name="Pause").click()
    wait_until(lambda: not app.playing, 30, "the pause click to reach Python")
    expect(page.get_by_text("paused")).to_be_visible(timeout=30_000)
    with app.lock:
        t_paused = app.flight.t
    time.sleep(1.0)
    with app.lock:
        assert app.flight.t == t_paused
    page.get_by_role("button", name="Play").click()  # Playwright waits until it is enabled
    wait_until(lambda: app.playing, 30, "the play click to reach Python")
    wait_until(lambda: app.flight.t > t_paused + 0.2, 30, "simulated time to advance again")
    expect(page.get_by_text("flying")).to_be_visible(timeout=30_000)


def test_reset_brings_time_back_to_zero(page: Page, app: LabApp) -> None:
    ensure_playing(page, app)
    wait_until(lambda: app.flight.t > 1.0, 30, "the flight to pass t = 1 s")
    resets0 = app.resets
    page.get_by_role("button", name="Reset").click()
    wait_until(lambda: app.resets > resets0, 30, "the reset click to reach Python")
    with app.lock:
        t_after = app.flight.t
    assert t_after < 1.0, f"t = {t_after} s just after the reset"
    assert app.last_stop_reason is None  # a reset is not a crash


def test_uplot_mounted_with_live_data(page: Page, app: LabApp) -> None:
    ensure_playing(page, app)
    js = (
        "() => { const u = window.__viserTestpoints?.uplots; if (!u) return null;"
        " const c = Object.values(u)[0]?.chart; if (!c) return null;"
        " return {n: c.data.length, len: c.data[0].length,"
        " labels: c.series.map(s => s.label),"
        " xmin: c.scales.x.min, xmax: c.scales.x.max,"
        " last: c.data.map(d => d[d.length - 1])}; }"
    )
    page.wait_for_function(f"() => ({js})() !== null", timeout=60_000)
    info = page.evaluate(js)
    assert info["n"] == 5
    assert info["len"] == PLOT_POINTS
    assert info["labels"][1:] == ["x [m]", "x_des", "z [m]", "z_des"]
    assert info["xmin"] <= -9.0 and info["xmax"] >= -0.5
    assert all(v is not None and math.isfinite(v) for v in info["last"])
    # the reference z of the hover-step scenario is 1 m
    assert info["last"][4] == pytest.approx(1.0)
    # live: the browser's copy follows the server's pushes
    first = info["last"]
    wait_until(lambda: page.evaluate(js)["last"] != first, 30, "the uPlot data to change")


def test_screenshot(page: Page, app: LabApp) -> None:
    ensure_playing(page, app)
    # after the step at t = 3 s the vehicle flies towards x = 1 m
    wait_until(lambda: app.flight.t > 5.0, 60, "the flight to pass t = 5 s")
    time.sleep(1.0)
    # P11: the "Software WebGL rendering detected" toast covers the scene
    page.evaluate(
        "() => document.querySelectorAll('.mantine-Notification-root').forEach(n => n.remove())"
    )
    SCREENSHOT_DIR.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOT_DIR / "lab.png"
    page.screenshot(path=str(path))
    assert path.is_file()
    with Image.open(path) as img:
        scene = img.convert("RGB").crop((0, 0, 900, 800))
        colors = scene.getcolors(maxcolors=1 << 20)
    assert colors is not None and len(colors) > 50, "the 3D view looks blank"
    assert app.error is None


def test_stop_reason_shown_then_reset() -> None:
    """A flight that falls (rotors off) stops on the ground, shows why, and restarts."""
    falling = Scenario(
        name="rotors-off",
        controller="motors",
        fixed_forces=(0.0, 0.0, 0.0, 0.0),
        reference=Hold(position=(0.0, 0.0, 1.0)),
        duration=60.0,
    )
    lab = LabApp(host="127.0.0.1", port=0, verbose=False, scenario=falling)
    try:
        wait_until(lambda: lab.last_stop_reason is not None, 30, "the flight to stop")
        assert "ground" in lab.last_stop_reason
        wait_until(lambda: "stopped" in lab.status.content, 30, "the stop reason in the status")
        wait_until(lambda: lab.resets >= 1, 30, "the automatic reset")
        assert lab.error is None
    finally:
        lab.stop()
