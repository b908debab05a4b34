"""Each transition of a browser's session has one result on every part (docs/browser-states.md):
the settings, the flight, the ghosts, the lesson's table, the plots and the replay. Headless:
no viser, no browser."""

from __future__ import annotations

import numpy as np
import pytest

from lab.app.session import COLUMNS, FlightSession
from lab.app.settings import Settings
from lab.app.vehicle import with_mass
from lab.lessons.lesson_file import load_lesson_by_name
from lab.lessons.result import LessonResult
from lab.sim.flight import simulate
from lab.sim.scenario import Scenario


def fly(s: FlightSession, seconds: float, tick: float = 0.05) -> None:
    for i in range(round(seconds / tick)):
        s.advance(tick, i * tick)


def a_replay(steps: int = 3, duration: float = 1.0):
    flights = {f"iteration_{i}": simulate(Scenario(duration=duration)) for i in range(steps)}
    replay = LessonResult("x", "X", flights=flights).playback()
    assert replay is not None
    return replay


def my_settings(s: FlightSession) -> Settings:
    """Edits a student makes before a lesson: mass, a clamp, realism knobs, a controller, a
    speed."""
    s.set_base(with_mass(s.base, 0.5))
    s.set_knobs(battery_sag=0.02, motor_tau=0.02, latency=0.01)
    s.attach("clamp", 0.063, s.airframe.leg("aft_right"))
    s.set_controller("l1_position")
    s.set_speed(4.0)
    return s.settings


def test_the_flight_is_built_from_the_settings_and_a_change_is_a_new_value() -> None:
    s = FlightSession()
    first = s.settings
    s.set_base(with_mass(s.base, 0.5))
    assert s.settings is not first and first.base.m == pytest.approx(0.429)  # immutable
    assert s.settings.base.m == s.flight.truth_now().m == 0.5
    with pytest.raises(Exception, match="cannot hover"):
        s.set_base(with_mass(s.base, 5.0))
    assert s.settings.base.m == 0.5  # a refused change keeps the value
    rebuilt = s.settings.build(s.free_scenario)
    assert rebuilt.truth_now().m == s.flight.truth_now().m
    np.testing.assert_array_equal(rebuilt.truth_now().J, s.flight.truth_now().J)
    assert rebuilt.scenario.controller == s.flight.scenario.controller


def test_entering_a_lesson_then_leaving_it_gives_the_free_flight_back() -> None:
    s = FlightSession()
    mine = my_settings(s)
    s.start_replay(a_replay())
    s.start_lesson(load_lesson_by_name("step"), quick=True)
    # entering: the lesson's vehicle and controllers, its ghosts, no replay, plots from t=0
    assert s.lesson is not None and s.replay is None and s.ghosts
    assert s.settings.rigid == () and s.settings.speed == 4.0  # the speed stays
    assert s.flight.scenario.battery_sag == 0.0  # the lesson's own knobs
    assert s.flight.t == 0.0 and s.playing
    fly(s, 1.0)
    s.end_lesson()
    # leaving: the settings of before (every edit), no ghosts, a new flight from t = 0
    assert s.lesson is None and not s.ghosts and s.replay is None
    assert s.settings == mine and s.flight.t == 0.0
    assert s.flight.truth_now().m == pytest.approx(0.5 + 0.063)
    assert s.flight.scenario.battery_sag == 0.02 and s.flight.plan.latency_samples == 2
    assert s.flight.scenario.controller == "l1_position"


def test_a_finished_lesson_shows_its_whole_flight_then_a_replay_plays_to_its_end() -> None:
    """The ILC replay froze after an earlier lesson: the finished lesson had paused the
    session, and a replay only advanced while it played."""
    s = FlightSession()
    s.set_speed(4.0)
    s.start_lesson(load_lesson_by_name("step"), quick=True)
    fly(s, 0.5)
    assert s.snapshot().whole_span is None  # flying: the last seconds
    fly(s, s.lesson.duration / 4.0 + 1.0)
    assert s.lesson.done and not s.playing and s.lesson.results
    span = s.snapshot().whole_span
    assert span is not None and span[0] == 0.0
    assert span[1] == pytest.approx(s.lesson.duration, abs=0.01)
    grid, values = s.plot_window(1, 200)
    assert grid[0] == 0.0 and grid[-1] == pytest.approx(s.lesson.duration, abs=0.01)
    z = values[:, COLUMNS.index("z_des")]
    assert z.min() < z.max()  # the step is in the window, not only its end
    replay = a_replay(steps=3)
    s.start_replay(replay)  # the lesson's ghosts make way, time runs
    assert s.lesson is None and s.playing and s.snapshot().whole_span is None
    seen = set()
    for _ in range(40):
        fly(s, 0.25)
        if s.replay is not None:
            seen.add(s.replay_index)
    assert seen == {0, 1, 2} and s.replay is None  # every step, then it ends


def test_a_headless_lesson_makes_the_live_lessons_ghosts_and_a_replay_go() -> None:
    s = FlightSession()
    s.start_lesson(load_lesson_by_name("hover-disturbance"), quick=True)
    s.start_replay(a_replay())  # a live lesson ends for a replay...
    assert s.lesson is None and s.replay is not None
    s.start_lesson(load_lesson_by_name("step"), quick=True)
    assert s.ghosts and s.replay is None
    s.make_way()  # ...and a headless lesson ends both
    assert s.lesson is None and not s.ghosts and s.replay is None
    assert not [g for g in s.snapshot().ghosts]


def test_reset_keeps_every_setting_and_says_so() -> None:
    s = FlightSession()
    mine = my_settings(s)
    s.start_replay(a_replay())
    fly(s, 1.0)
    kept = s.reset()
    assert s.settings == mine and s.flight.t == 0.0 and s.replay is None
    assert "0.500 kg" in kept and "clamp" in kept and "l1_position" in kept
    assert "rotor lag" in kept and s.flight.plan.latency_samples == 2
    s.start_lesson(load_lesson_by_name("step"), quick=True)
    fly(s, 1.0)
    assert "step" in s.reset() and s.lesson is not None and s.flight.t == 0.0


def test_nominal_vehicle_returns_to_the_airframe_and_keeps_the_rest() -> None:
    s = FlightSession()
    my_settings(s)
    s.set_response(command_delay=0.1)
    fly(s, 0.5)
    t = s.flight.t
    s.nominal_vehicle()
    nominal = Settings.of(s.free_scenario)
    assert s.settings.base == nominal.base and s.settings.onboard == nominal.onboard
    assert s.settings.knobs == nominal.knobs and s.flight.scenario.sensor.latency == 0.0
    assert s.settings.rigid == () and s.flight.payloads == ()
    assert s.flight.truth_now().m == pytest.approx(nominal.base.m)
    assert s.flight.scenario.onboard.command_delay == nominal.onboard.command_delay
    assert s.settings.controller == "l1_position" and s.settings.speed == 4.0
    assert s.flight.t == t  # live, not a restart
    fly(s, 1.0)
    assert s.flight.running and abs(s.flight.x[2] - 1.0) < 0.2


def test_the_plots_follow_the_flight_after_each_lesson() -> None:
    """Every column of the plots' window changes after each lesson (the z chart kept the
    step lesson's 1.75 m while the vehicle hovered at 1 m)."""
    s = FlightSession()
    s.set_speed(4.0)
    for name in ("step", "hover-disturbance"):
        s.start_lesson(load_lesson_by_name(name), quick=True)
        fly(s, s.lesson.duration / 4.0 + 1.0)
        assert s.lesson.done
        s.end_lesson()
        fly(s, 3.0)
        _, values = s.plot_window(object(), 200)
        z = values[:, COLUMNS.index("z")]
        assert np.all(np.abs(z[-20:] - 1.0) < 0.1)  # the free hover at 1 m, not the lesson
        assert s.snapshot().whole_span is None


@pytest.mark.slow  # a lab server and two websocket browsers (about 10 s quiet)
@pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection")
def test_a_follower_shows_its_own_flight_once_presenting_stops() -> None:
    """A follower flew 0.600 kg after presenting stopped while its slider and box said
    0.429: the controls are drawn from the settings of the flight shown, at each bind."""
    import asyncio

    from lab.app.server import LabApp
    from tests.app.virtual_browser import VirtualBrowser, wait_for

    app = LabApp(port=0, verbose=False)

    async def run() -> None:
        one, two = (VirtualBrowser(f"ws://127.0.0.1:{app.port}") for _ in range(2))
        await one.connect()
        await wait_for(lambda: len(app.views) == 1, 60, "the first view")
        await two.connect()
        await wait_for(lambda: len(app.views) == 2, 60, "the second view")
        presenter, follower = (app.views[i] for i in sorted(app.views))
        own = follower.session
        assert follower.run(lambda s: s.set_base(with_mass(s.base, 0.6), follower), "mass")
        assert follower.vehicle.mass.slider.value == 0.6
        app.present(presenter, "present")
        assert follower.session is presenter.session
        assert follower.vehicle.mass.slider.value == pytest.approx(0.429)
        assert follower.vehicle.mass.box.value == "0.429"
        app.present(presenter, "stop")
        assert follower.session is own and own.base.m == 0.6
        assert follower.vehicle.mass.slider.value == 0.6  # slider, box and flight agree
        assert follower.vehicle.mass.box.value == "0.6"
        for vb in (one, two):
            await vb.close()

    try:
        asyncio.run(run())
    finally:
        app.stop()
