"""No browser can break another's lab: a failing flight is reset with a message to its own
browser while the others fly on. Virtual browsers (viser's protocol, no rendering) stand in
for Chromium, which adds nothing here."""

from __future__ import annotations

import asyncio

import pytest

from lab.app.server import LabApp
from tests.app.virtual_browser import VirtualBrowser, wait_for

pytestmark = [
    pytest.mark.load,
    # a browser that has gone still gets the display thread's updates until viser reports it
    pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection"),
]


async def connect(app: LabApp, n: int) -> list[VirtualBrowser]:
    browsers = [VirtualBrowser(f"ws://127.0.0.1:{app.port}") for _ in range(n)]
    for vb in browsers:
        await vb.connect()
    await wait_for(lambda: len(app.views) == n, 60, f"{n} views")
    await wait_for(lambda: all("mass [kg]" in vb.uuid_by_label for vb in browsers), 60, "GUIs")
    return browsers


async def inject_failure(app: LabApp, formation: str | None = None) -> dict[str, object]:
    browsers = await connect(app, 4)
    try:
        ids = sorted(app.views)
        victim = app.sessions[ids[0]]
        if formation is not None:  # a vehicle of a formation, not the one plotted, fails
            victim.set_formation(formation)
        broken = victim._flights()[-1]

        def fail(seconds=None):
            raise RuntimeError("injected failure")

        # this flight raises on its next step, whichever way it is flown: alone (advance)
        # or in a fleet's compiled stretch, which sets each flight's stretch up in Python
        broken.advance = fail
        broken.stretch = fail
        others = [app.sessions[i] for i in ids[1:]]
        t_others = [s.flight.t for s in others]
        await wait_for(lambda: app.failures >= 1, 30, "the failure to be caught")
        await wait_for(lambda: broken not in victim._flights(), 30, "a fresh flight for the victim")
        t_victim = victim.flight.t
        frames = [vb.frames for vb in browsers]
        await asyncio.sleep(1.0)
        return {
            "notes": [list(vb.notifications) for vb in browsers],
            "others_flew": [s.flight.t > t0 + 0.5 for s, t0 in zip(others, t_others, strict=True)],
            "victim_flies": victim.flight.running and victim.flight.t > t_victim,
            "victim_alone": victim.formation is None,
            "frames": [vb.frames > f for vb, f in zip(browsers, frames, strict=True)],
        }
    finally:
        for vb in browsers:
            await vb.close()


@pytest.mark.parametrize(
    "formation",
    # the stack's case in the slow tier: a stack's chunks need the cores the others fly on
    [None, pytest.param("stack of two", marks=pytest.mark.slow)],
)
def test_a_failing_flight_is_reset_with_a_message_and_the_others_fly_on(
    formation: str | None,
) -> None:
    app = LabApp(port=0, verbose=False)
    try:
        out = asyncio.run(inject_failure(app, formation))
        failures, error = app.failures, app.error
    finally:
        app.stop()
    assert failures == 1 and error is None
    assert out["victim_flies"] and all(out["others_flew"]) and all(out["frames"])
    assert out["victim_alone"]  # a formation's failure gives one vehicle back
    victim_notes, *other_notes = out["notes"]
    assert any("The flight failed" in n and "injected failure" in n for n in victim_notes)
    assert not any("failed" in n for notes in other_notes for n in notes)
