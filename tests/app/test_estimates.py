"""The estimator beside a browser's flight, against the session object (no browser)."""

from __future__ import annotations

import numpy as np

from lab.app.estimates import OFF, estimate_markdown
from lab.app.session import FlightSession


def fly(s: FlightSession, seconds: float, tick: float = 0.05) -> None:
    for i in range(round(seconds / tick)):
        s.advance(tick, i * tick)


def test_the_estimator_follows_payloads_beside_any_controller() -> None:
    s = FlightSession()  # the live flight: velocity L1 in hover
    assert s.snapshot().estimate is None and s.flight.observer is None
    s.set_speed(4.0)
    s.set_estimating(True)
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
    assert estimate_markdown(None, truth) == OFF
