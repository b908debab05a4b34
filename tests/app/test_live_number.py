"""A slider with a text box (lab.app.inputs.LiveNumber) against a viser server, without a
browser: what it applies, what it puts back, what it says."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import viser

from lab.app.inputs import (
    DRAG_PERIOD,
    RESTORE_PAUSE,
    TYPING_PAUSE,
    UNFINISHED_PAUSE,
    LiveNumber,
    Ticker,
)
from lab.app.pacing import NOTHING


@pytest.fixture(scope="module")
def gui() -> Iterator[viser.GuiApi]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server.gui
    server.stop()


class Flight:
    """A stand-in for the session: takes values in [0.2, 0.9], flies them to 3 decimals."""

    def __init__(self) -> None:
        self.value = 0.429
        self.tried: list[float] = []
        self.notes: list[tuple[str, str, str]] = []

    def apply(self, v: float) -> bool:
        self.tried.append(v)
        if not 0.2 <= v <= 0.9:
            self.notes.append(("Not applied", "the rotors cannot hover it", "red"))
            return False
        self.value = round(v, 3)
        return True

    def notify(self, title: str, body: str, color: str) -> None:
        self.notes.append((title, body, color))


@pytest.fixture
def number(gui: viser.GuiApi) -> tuple[LiveNumber, Flight]:
    f = Flight()
    n = LiveNumber(
        gui, Ticker(), "mass [kg]", 0.2, 0.9, 0.001, f.value, f.apply, f.notify,
        read=lambda: f.value,
    )  # fmt: skip
    return n, f


def type_text(n: LiveNumber, texts: list[str], t0: float = 0.0, gap: float = 0.15) -> float:
    """Key by key, as the browser sends them; returns the time of the last key."""
    t = t0
    for text in texts:
        n.box.value = text  # what the browser's box holds (viser stores it before callbacks)
        n._typed.offer(text, t)
        n.tick(t)
        t += gap
    return t - gap


def test_typed_text_is_flown_once_when_typing_pauses(number) -> None:
    n, f = number
    last = type_text(n, ["0", "0.", "0.4", "0.45"])
    assert f.tried == []  # nothing mid-typing
    n.tick(last + TYPING_PAUSE)
    assert f.tried == [0.45] and f.value == 0.45
    assert n.slider.value == 0.45 and n.box.value == "0.45" and not f.notes


def test_a_refused_value_puts_the_slider_and_the_box_back(number) -> None:
    n, f = number
    last = type_text(n, ["-", "-1"])
    n.tick(last + TYPING_PAUSE)
    assert f.tried == [-1.0] and f.value == 0.429
    assert n.slider.value == 0.429 and n.box.value == "0.429"
    assert f.notes == [("Not applied", "the rotors cannot hover it", "red")]


def test_text_that_is_no_number_says_so_and_unfinished_text_waits(number) -> None:
    n, f = number
    last = type_text(n, ["a", "ab", "abc"])
    n.tick(last + TYPING_PAUSE)
    assert f.tried == [] and n.box.value == "0.429"
    assert "'abc' is not a number" in f.notes[-1][1]
    last = type_text(n, [""], t0=10.0)  # cleared to type again
    n.tick(last + TYPING_PAUSE)
    assert n.box.value == "" and len(f.notes) == 1  # still waiting for the number
    n.tick(last + UNFINISHED_PAUSE)
    assert n.box.value == "0.429" and len(f.notes) == 2


def test_a_value_flown_otherwise_than_typed_is_shown_as_flown(number) -> None:
    n, f = number
    last = type_text(n, ["0.4567"])
    n.tick(last + TYPING_PAUSE)
    assert f.value == 0.457 and n.box.value == "0.457"
    title, body, _ = f.notes[-1]
    assert title == "Applied as 0.457: mass [kg]" and "You gave 0.4567" in body


def test_a_drag_flies_at_its_pace_and_a_refused_end_snaps_back(number) -> None:
    n, f = number
    for k, v in enumerate((0.5, 0.55, 0.6, 0.95)):  # the last one is out of range
        n.slider.value = v
        out = n._drag.offer(v, 0.03 * k)  # what the slider's callback does...
        if out is not NOTHING:
            n._try(float(out), dragged=True)  # ...flying a value it is handed at once
        assert (out == 0.5) if k == 0 else (out is NOTHING)
        n.tick(0.03 * k)
    assert f.tried == [0.5]
    n.tick(DRAG_PERIOD)  # the newest value, not the ones in between
    assert f.tried == [0.5, 0.95] and f.value == 0.5
    assert n.slider.value == 0.95  # left where the hand is while it may still move
    n.tick(DRAG_PERIOD + RESTORE_PAUSE)
    assert n.slider.value == 0.5 and n.box.value == "0.5"
