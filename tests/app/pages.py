"""What the browser tests do with a page: tabs, dropdowns, boxes, charts, scene, screenshots.

Selectors follow viser 1.1's DOM (see docs/viser-notes.md); every wait has a deadline.
"""

from __future__ import annotations

import os
from pathlib import Path

from playwright.sync_api import Locator, Page

from tests.app.conftest import Browser, row_input, wait_until

SCREENSHOT_DIR = Path(os.environ.get("SCREENSHOT_DIR", Path(__file__).parent / "screenshots"))

_POSE_JS = "name => { const p = window.__viserMutable.nodePoseData[name];"
_POSE_JS += " return p ? {position: Array.from(p.position), wxyz: Array.from(p.wxyz)} : null; }"

#: the browser's copy of every mounted uPlot chart: title, series labels, last values
UPLOTS_JS = """() => {
  const u = window.__viserTestpoints?.uplots; if (!u) return [];
  return Object.values(u).filter(e => e.chart).map(e => {
    const c = e.chart;
    return {title: c.root.querySelector('.u-title')?.textContent ?? '',
            labels: c.series.map(s => s.label), len: c.data[0].length,
            xmin: c.scales.x.min, xmax: c.scales.x.max,
            last: c.data.map(d => d[d.length - 1]),
            mean: c.data.slice(1).map(d => d.slice(-100).reduce((a, b) => a + b, 0) / 100)};
  });
}"""


def browser_pose(page: Page, name: str) -> dict[str, list[float]] | None:
    """The pose the browser has applied to scene node ``name``."""
    return page.evaluate(_POSE_JS, name)


def scene_nodes(page: Page) -> set[str]:
    """Names in the browser's scene tree."""
    return set(page.evaluate("() => Object.keys(window.__viserSceneTree.getState())"))


def chart(page: Page, title_start: str) -> dict | None:
    """The browser's copy of the uPlot chart whose title starts with ``title_start``."""
    for c in page.evaluate(UPLOTS_JS):
        if c["title"].startswith(title_start):
            return c
    return None


def hide_notifications(page: Page, hidden: bool = True) -> None:
    """Hide toasts for a screenshot (the SwiftShader warning covers the scene).

    They are hidden with a style sheet, not removed: removing Mantine's nodes under React
    crashes the page when a toast later closes ("removeChild ... not a child").
    """
    page.evaluate(
        """hidden => {
          let s = document.getElementById('l1lab-hide-toasts');
          if (hidden && !s) {
            s = document.createElement('style'); s.id = 'l1lab-hide-toasts';
            s.textContent = '.mantine-Notification-root { visibility: hidden !important; }';
            document.head.appendChild(s);
          } else if (!hidden && s) { s.remove(); }
        }""",
        hidden,
    )


def tab(page: Page, name: str) -> None:
    """Show a tab (content in an inactive tab cannot be clicked; see docs/viser-notes.md).

    The page is brought to the front first: a background browser tab stops rendering, and
    viser applies its messages in the render loop.
    """
    page.bring_to_front()
    page.get_by_role("tab", name=name, exact=True).click()


def choose(page: Page, label: str, option: str) -> None:
    """Pick ``option`` in the viser dropdown labelled ``label`` (a Mantine Select)."""
    page.get_by_label(label, exact=True).click()
    page.get_by_role("option", name=option, exact=True).click()


def slider_box(page: Page, label: str) -> Locator:
    """The text box under the slider labelled exactly ``label`` (lab.app.inputs)."""
    return row_input(page, label, below=True)


def screenshot(page: Page, name: str) -> Path:
    """Save a full-page screenshot into SCREENSHOT_DIR (kept by CI)."""
    SCREENSHOT_DIR.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOT_DIR / name
    page.bring_to_front()
    hide_notifications(page)
    try:
        page.screenshot(path=str(path))
    finally:
        hide_notifications(page, hidden=False)
    return path


def ensure_playing(b: Browser) -> None:
    if not b.session.playing:
        tab(b.page, "Fly")
        b.page.get_by_role("button", name="Play").click()
        wait_until(lambda: b.session.playing, 30, "the lab to play")
