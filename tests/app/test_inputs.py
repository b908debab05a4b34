"""Inputs that keep their word, without a browser: the pacing of drags and typing, and
typed text read as numbers (lab.app.pacing, lab.app.inputs)."""

from __future__ import annotations

import threading

import pytest

from lab.app.inputs import parse_numbers, unfinished
from lab.app.pacing import NOTHING, Pacer
from lab.model.errors import ParameterError


def test_a_drag_flies_at_once_then_at_its_pace_and_ends_where_it_stops() -> None:
    p = Pacer(0.1, leading=True)
    assert p.offer(1.0, now=0.00) == 1.0  # the first value at once
    assert p.offer(1.1, now=0.02) is NOTHING
    assert p.offer(1.2, now=0.05) is NOTHING
    assert p.due(0.08) is NOTHING  # not yet 0.1 s since the last one handed on
    assert p.due(0.10) == 1.2  # the newest, not the first held
    assert p.offer(1.3, now=0.25) == 1.3  # a pause longer than the period: at once again
    assert p.due(1.0) is NOTHING and not p.pending


def test_typing_is_read_only_once_it_has_paused() -> None:
    p = Pacer(0.8, leading=False)
    for k, text in enumerate(("0", "0.", "0.4", "0.45")):  # 120 ms a key
        assert p.offer(text, now=0.12 * k) is NOTHING
        assert p.due(0.12 * k + 0.1) is NOTHING
    assert p.due(0.36 + 0.79) is NOTHING
    assert p.due(0.36 + 0.80) == "0.45" and not p.pending


def test_a_pacer_hands_each_value_on_once_across_threads() -> None:
    p = Pacer(0.0, leading=True)
    out: list[object] = []
    lock = threading.Lock()

    def offer(k: int) -> None:
        v = p.offer(k, now=float(k))
        if v is not NOTHING:
            with lock:
                out.append(v)

    threads = [threading.Thread(target=offer, args=(k,)) for k in range(50)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(out) == list(range(50))


@pytest.mark.parametrize(
    ("text", "n", "want"),
    [
        ("0.45", 1, (0.45,)),
        ("1e12", 1, (1e12,)),
        ("-0.05", 1, (-0.05,)),
        (" 0, 0, 1 ", 3, (0.0, 0.0, 1.0)),
        ("[0 -0.5 1.5]", 3, (0.0, -0.5, 1.5)),
    ],
)
def test_typed_text_is_read_exactly(text: str, n: int, want: tuple[float, ...]) -> None:
    assert parse_numbers(text, n, "x") == want


@pytest.mark.parametrize(
    ("text", "n", "why"),
    [
        ("abc", 1, "'abc' is not a number"),
        ("", 1, "needs a number"),
        ("1e", 1, "'1e' is not a number"),
        ("0, 1", 3, "needs 3 numbers separated by commas"),
    ],
)
def test_text_that_is_not_numbers_is_refused_saying_why(text: str, n: int, why: str) -> None:
    with pytest.raises(ParameterError) as e:
        parse_numbers(text, n, "payload mass [kg]")
    assert e.value.reason == why and e.value.name == "payload mass [kg]"


def test_text_on_its_way_to_a_number_is_recognised() -> None:
    for text in ("", " ", "-", "0.", "1e", "2.5e-", "-."):
        assert unfinished(text), text
    for text in ("0", "0.45", "-1", "1e3", "abc"):
        assert not unfinished(text), text


def test_a_pacer_can_wait_longer_once() -> None:
    p = Pacer(0.8, leading=False)
    p.offer("0.", now=0.0)
    assert p.peek() == "0." and p.due(1.0, period=4.0) is NOTHING and p.pending
    assert p.due(4.0, period=4.0) == "0."
