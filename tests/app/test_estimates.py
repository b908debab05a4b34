"""The estimator beside a browser's flight, against the session object (no browser)."""

from __future__ import annotations

import contextlib
import dataclasses
from types import SimpleNamespace

import numpy as np

from lab.app.estimates import OFF, WAITING, EstimatesPanel, estimate_markdown
from lab.app.session import FlightSession


def fly(s: FlightSession, seconds: float, tick: float = 0.05) -> None:
    for i in range(round(seconds / tick)):
        s.advance(tick, i * tick)


def test_the_estimator_follows_payloads_beside_any_controller() -> None:
    s = FlightSession()  # the live flight: velocity L1 in hover
    assert s.snapshot().estimate is None and s.flight.observer is None
    s.set_speed(4.0)
    s.set_estimating(True)
    assert s.snapshot().estimating and s.snapshot().estimate is None  # no sample yet
    fly(s, 1.0)
    leg = s.airframe.leg("aft_right")
    s.attach("clamp", 0.063, leg)
    fly(s, 2.5)  # 10 s of flight with the clamp
    snap = s.snapshot()
    est, truth = snap.estimate, snap.truth
    assert abs(est.m / truth.m - 1) < 0.05, (est.m, truth.m)  # 15 % heavier than nominal
    assert np.max(np.abs(est.r_off[:2] - truth.r_off[:2])) < 5e-3, (est.r_off, truth.r_off)
    assert abs(est.m - truth.m) <= 3 * est.m_std
    text = estimate_markdown(est, truth)
    assert "+-2 sigma" in text and f"{truth.m:.3f}" in text
    s.detach("clamp")
    fly(s, 2.5)
    est = s.snapshot().estimate
    assert abs(est.m / s.base.m - 1) < 0.05, (est.m, s.base.m)  # back to the bare vehicle
    s.reset()  # a new flight: the estimator starts again beside it
    assert s.flight.observer is s.estimates.estimator is not None
    s.set_estimating(False)
    assert s.snapshot().estimate is None and s.flight.observer is None
    assert not s.snapshot().estimating
    assert estimate_markdown(None, truth) == OFF


class FakeGui:
    """The few GUI calls the panel makes, without a browser."""

    def add_folder(self, label):
        return contextlib.nullcontext()

    def add_checkbox(self, label, initial, hint=""):
        return SimpleNamespace(value=initial, on_update=lambda fn: fn)

    def add_markdown(self, text):
        return SimpleNamespace(content=text)


def test_the_switch_keeps_a_click_against_an_older_snapshot_and_follows_the_session():
    s = FlightSession()
    panel = EstimatesPanel(FakeGui(), lambda action, what: action(s))
    off = s.snapshot()
    s.set_estimating(True)
    panel.show(s.snapshot())  # the session turned it on (another browser, a presenter)
    assert panel.switch.value is True and panel.table.content == WAITING
    fly(s, 0.5)
    on = s.snapshot()
    panel.show(on)
    assert on.estimate is not None and "+-2 sigma" in panel.table.content
    panel.switch.value = False  # this browser's click, not yet applied to the session
    panel.show(on)  # a snapshot from before it
    assert panel.switch.value is False
    panel.show(dataclasses.replace(on, estimating=False, estimate=None))
    assert panel.switch.value is False and panel.table.content == OFF
    panel.show(off)
    assert panel.switch.value is False
