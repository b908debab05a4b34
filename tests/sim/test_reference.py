"""References: the settling hover before a measured run (:class:`lab.sim.reference.Settled`)."""

from __future__ import annotations

import numpy as np
import pytest

from lab.lessons.result import Track
from lab.model.errors import ParameterError
from lab.sim.flight import simulate
from lab.sim.reference import Path, Settled
from lab.sim.scenario import Scenario

LINE = Path((0.0, 4.0), ((0.0, 0.0, 1.0), (2.0, -1.0, 1.5)))


def test_settled_hovers_at_the_start_at_rest_then_flies_the_base_later():
    ref = Settled(LINE, 3.0)
    before = ref.sample(np.array([0.0, 1.0, 2.999]))
    assert np.allclose(before[:, :3], [0.0, 0.0, 1.0])
    assert np.all(before[:, 3:6] == 0.0)
    t = np.linspace(0.0, 4.0, 9)
    assert np.allclose(ref.sample(t + 3.0), LINE.sample(t))
    # on the way: the desired velocity is the path's (2 m in x over 4 s is not constant
    # for a clamped spline, but it is the base's own)
    assert ref.sample(np.array([5.0]))[0, 3] == pytest.approx(LINE.sample(np.array([2.0]))[0, 3])


def test_settled_with_no_hover_is_the_base():
    t = np.linspace(0.0, 5.0, 11)
    assert np.array_equal(Settled(LINE, 0.0).sample(t), LINE.sample(t))


@pytest.mark.parametrize("bad", [-0.5, float("nan"), float("inf")])
def test_settled_refuses_an_impossible_hover_time(bad):
    with pytest.raises(ParameterError, match=r"reference\.settle"):
        Settled(LINE, bad)


def test_a_track_after_the_hover_starts_its_clock_when_the_run_starts():
    """Track.of(start=...) keeps the measured run only, on the run's own clock, with the goal
    sampled on that clock: the vehicle is at the goal's start when the track starts."""
    res = simulate(Scenario(reference=Settled(LINE, 3.0), duration=7.0))
    track = Track.of(res, desired=LINE, start=3.0)
    assert track.t[0] == 0.0 and track.duration == pytest.approx(res.t[-1] - 3.0)
    assert np.allclose(track.reference[0], [0.0, 0.0, 1.0])
    assert np.allclose(track.reference[-1], [2.0, -1.0, 1.5])
    pose0, _ = track.at(0.0)
    assert np.allclose(pose0[:3], [0.0, 0.0, 1.0], atol=0.02)  # hovered steadily at the start
    k = np.searchsorted(res.t, 3.0)
    assert np.allclose(track.pose[0, :3], res.x[k, :3], atol=1e-3)
