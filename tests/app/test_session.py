"""The browser lab's per-browser state without a browser: sessions, presets, lessons.

Fast checks of what the GUI calls (lab.app.session and its helpers); the browser tests
check the same paths end to end.
"""

from __future__ import annotations

import numpy as np
import pytest

from lab.app.history import History
from lab.app.lesson_flights import with_vehicle
from lab.app.overlays import equivalent_ellipsoid, lane_offset
from lab.app.references import make_reference
from lab.app.session import COLUMNS, PLOT_SPAN, FlightSession
from lab.app.vehicle import (
    inertia_entries,
    principal_angles,
    swap_base,
    with_cg,
    with_entries,
    with_mass,
    with_principal,
)
from lab.cli import build_parser
from lab.lessons.experiments.common import lesson_scenario
from lab.lessons.lesson_file import load_lesson
from lab.model.errors import InfeasibleHoverError, MassPropertiesError, ParameterError
from lab.model.mass_properties import RigidPayload
from tests.tolerance import assert_mass_close, roundoff


def fly(s: FlightSession, seconds: float, tick: float = 0.05) -> None:
    """Advance ``s`` by ``seconds`` of wall-clock time in display ticks."""
    for i in range(round(seconds / tick)):
        s.advance(tick, i * tick)


@pytest.fixture(scope="module")
def session() -> FlightSession:
    s = FlightSession()
    fly(s, 1.0)
    return s


def test_refused_changes_leave_the_session_as_it_was(session: FlightSession) -> None:
    s = session
    base, phases = s.base, s.flight.phases.copy()
    J_bad = [2.24e-3, 2.99e-3, 10e-3, 0.0, 0.0, 0.0]
    with pytest.raises(MassPropertiesError, match="triangle inequality"):
        s.set_base(with_entries(s.base, J_bad))
    with pytest.raises(MassPropertiesError, match="not positive definite"):
        s.set_base(with_entries(s.base, [-1e-3, 3e-3, 4e-3, 0.0, 0.0, 0.0]))
    with pytest.raises(InfeasibleHoverError, match="cannot hover"):
        s.set_base(with_mass(s.base, 1.1))
    with pytest.raises(InfeasibleHoverError):
        s.set_base(with_cg(s.base, (0.1, 0.0, 0.0)))
    with pytest.raises(ParameterError, match="cutoff"):
        s.tune("velocity", (0, 1), omega_c=0.0)
    with pytest.raises(ParameterError, match="Gamma"):
        s.tune("velocity", (0,), Gamma=1e6)  # too fast for the 70 Hz loop
    with pytest.raises(ParameterError, match="mass"):
        s.attach("clamp", -0.1, (0.0, 0.0, 0.0))
    assert s.base is base and np.array_equal(s.flight.phases, phases)
    t0 = s.flight.t
    fly(s, 0.5)
    assert s.flight.running and s.flight.t > t0


def test_live_changes_reach_the_flight(session: FlightSession) -> None:
    s = session
    s.set_base(with_mass(s.base, 0.5))
    name = s.attach("clamp", 0.063, s.airframe.leg("aft_right"))
    assert s.flight.truth_now().m == pytest.approx(0.563, rel=roundoff(1.0, 2), abs=0)
    s.set_base(with_mass(s.base, 0.429))  # the payload stays attached
    assert s.flight.truth_now().m == pytest.approx(0.492, rel=roundoff(1.0, 2), abs=0)
    fly(s, 3.0)
    # sigma_hat estimates the clamp: the x-y mean of the plotted sigma_hat over the last 2 s
    # moves by about 0.3; without the clamp it stays within 0.015 of zero (noise of 0.3 per
    # sample, averaged over 400 samples)
    _, values = s.history.window(2.0, 400)
    assert np.linalg.norm(values[:, 6:8].mean(axis=0)) > 0.1
    s.detach(name)
    clamp = RigidPayload(0.063, s.airframe.leg("aft_right"))
    assert_mass_close(s.flight.truth_now(), s.airframe.mass, s.airframe.mass, clamp)
    s.tune("velocity", (0, 1), omega_c=1.5, K=0.6)
    assert [a.omega_c for a in s.flight.scenario.l1.axes] == [1.5, 1.5, 1.45]
    assert s.flight.scenario.l1.K[:2] == (0.6, 0.6)
    s.default_tuning("velocity")
    s.set_controller("baseline")
    s.set_reference("step", (0.0, 0.0, 1.0), (1.0, 0.0, 0.0))
    fly(s, 4.0)
    assert s.flight.x[0] > 0.5
    s.reset()
    assert s.flight.t == 0.0 and s.controller == "baseline"
    s.set_controller("l1_velocity")


def test_history_keeps_a_constant_window() -> None:
    h = History(2, 100)
    h.fill(5.0, np.array([1.0, 2.0]), 12.0)
    h.extend(np.array([5.1, 5.2]), np.array([[3.0, 4.0], [5.0, 6.0]]))
    grid, values = h.window(PLOT_SPAN, 50)
    assert grid[0] == -PLOT_SPAN and grid[-1] == 0.0 and values.shape == (50, 2)
    assert values[-1].tolist() == [5.0, 6.0] and values[0].tolist() == [1.0, 2.0]
    assert len(COLUMNS) == 19


def test_history_window_interpolates_like_numpy_across_the_wrap() -> None:
    """The resampled window equals np.interp on the time-ordered samples, whatever the ring
    buffer's write position (an independent computation of the same window)."""
    rng = np.random.default_rng(3)
    h = History(3, 64)
    h.fill(0.0, np.zeros(3), 12.0)
    t_now = 0.0
    for n in (5, 17, 40, 3, 64, 70):  # wraps several times, once with more than capacity
        t = t_now + np.cumsum(rng.uniform(0.01, 0.4, n))
        h.extend(t, rng.normal(size=(n, 3)))
        t_now = float(t[-1])
        head = h._head
        data = np.concatenate((h._data[head:], h._data[:head]))
        grid, values = h.window(PLOT_SPAN, 101)
        at = data[-1, 0] + grid
        want = np.stack([np.interp(at, data[:, 0], data[:, 1 + c]) for c in range(3)], axis=1)
        tol = roundoff(np.max(np.abs(data[:, 1:])), 8)  # a two-point interpolation, two ways
        assert np.allclose(values, want, rtol=0, atol=tol)
        assert np.array_equal(h.sample(2), data[[0, -1]])


def test_references_start_now() -> None:
    step = make_reference("step", (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), t_now=100.0)
    rows = step.sample(np.array([100.5, 101.5]))
    assert rows[:, 0].tolist() == [0.0, 1.0]
    path = make_reference("delivery path", (1.0, 1.0, 1.5), (0.0, 0.0, 0.0), t_now=50.0)
    at_start = path.sample(np.array([50.0]))[0, :3]
    assert np.allclose(at_start, (1.0, 1.0, 1.5), rtol=0, atol=roundoff(1.5, 16))
    eight = make_reference("ILC trajectory", (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), t_now=0.0)
    r = eight.sample(np.linspace(0.0, 30.0, 3001))
    assert np.array_equal(r[0, :6], [0, 0, 1, 0, 0, 0]) and np.ptp(r[:, 0]) > 1.5
    # velocity matches: a central difference misses by h^2/6 |x^(3)| (max |x^(3)| from third
    # differences, good to O(h), hence the factor 1.5), plus round-off of |x| / h
    h = 0.01
    v_numeric = np.gradient(r[:, :3], h, axis=0)
    jerk = np.max(np.abs(np.diff(r[:, :3], 3, axis=0))) / h**3
    tol = 1.5 * h**2 / 6 * jerk + roundoff(np.max(np.abs(r[:, :3])), 4) / h
    assert np.max(np.abs(v_numeric[5:-5] - r[5:-5, 3:6])) < tol
    with pytest.raises(ParameterError, match="choose one of"):
        make_reference("loop", (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 0.0)


def test_vehicle_edits_round_trip(session: FlightSession) -> None:
    base = session.airframe.mass
    J_size = float(np.max(np.abs(base.J)))
    entries = inertia_entries(with_entries(base, inertia_entries(base)))
    assert np.allclose(entries, inertia_entries(base), rtol=0, atol=roundoff(J_size, 16))
    tilted = with_principal(base, (2.24e-3, 2.99e-3, 4.8e-3), (0.0, 0.0, 30.0))
    moments, angles = principal_angles(tilted)
    # eigh is backward stable: moments within round-off of |J|; the axes within that over the
    # smallest gap between moments (0.75e-3 kg m^2)
    assert np.allclose(moments, (2.24e-3, 2.99e-3, 4.8e-3), rtol=0, atol=roundoff(J_size, 32))
    axis_tol = np.degrees(roundoff(1.0, 32, condition=4.8e-3 / 0.75e-3))
    assert np.allclose(angles, (0, 0, 30), rtol=0, atol=axis_tol)
    clamp = RigidPayload(0.063, np.array([-0.12, -0.12, -0.04]), name="clamp")
    truth = base.with_payload(clamp)
    heavier = with_mass(base, 0.5)
    swapped = swap_base(truth, base, heavier)
    assert_mass_close(swapped, heavier.with_payload(clamp), truth, base, heavier, clamp)
    semi, axes = equivalent_ellipsoid(base)
    assert np.all(semi > 0)
    assert np.allclose(axes @ axes.T, np.eye(3), rtol=0, atol=roundoff(1.0, 8))
    assert lane_offset(0)[0] > 0 > lane_offset(1)[0]


def test_a_compare_lesson_flies_to_its_table() -> None:
    s = FlightSession()
    s.set_speed(4.0)
    s.start_lesson(load_lesson("hover-disturbance"), quick=True)
    assert set(s.ghosts) == {"baseline", "l1_position", "l1_attitude"}
    fly(s, 3.0)
    assert s.lesson is not None and s.lesson.done and not s.playing
    assert "| baseline nonlinear |" in s.lesson.results and "0.233" in s.lesson.results
    assert len(s.snapshot().ghosts) == 3
    s.end_lesson()
    assert s.lesson is None and not s.ghosts


def test_the_browser_shows_a_compare_lessons_notes_as_the_headless_run_does() -> None:
    """Lesson 7 has no thesis numbers; its note on where the lab differs still appears."""
    s = FlightSession()
    s.set_speed(4.0)
    s.start_lesson(load_lesson("delivery"), quick=True)
    fly(s, 2.0)
    assert s.lesson is not None and s.lesson.done
    assert "Where the lab differs from the thesis: Fig. 7.5" in s.lesson.results
    # the sheet and the notes cite these flights' numbers, as the headless run fills them
    res = {k: f.result() for k, f in s.lesson.flights.items()}
    t1 = res["baseline"].t[-1] + 1.0
    err = res["l1_velocity"].mean_position_error(0.0, t1)
    assert f"{err:.3f} m for the velocity L1" in s.lesson.results
    sag = float(max(0.0, (res["baseline"].ref[:, 2] - res["baseline"].x[:, 2]).max()))
    assert f"(at most {sag:.2f} m below" in " ".join(s.lesson.sheet.split())


def test_a_lesson_can_fly_my_vehicle() -> None:
    s = FlightSession()
    s.attach("clamp", 0.063, s.airframe.leg("aft_right"))
    lesson = with_vehicle(load_lesson("step"), s.flight.truth_now())
    sc = lesson_scenario(lesson, quick=True)
    assert_mass_close(sc.truth, s.flight.truth_now())
    assert "vehicle" not in load_lesson("step").settings["scenario"]  # the file is untouched


def test_my_vehicle_carries_its_hanging_pendulum_into_a_lesson() -> None:
    """Recomputing a lesson (Fig. 7.10) "with my vehicle" flies the pendulum too, as a real
    pendulum hung from the start, besides the rigid payloads' mass properties."""
    from lab.sim.events import Hang

    s = FlightSession()
    s.attach("clamp", 0.063, s.airframe.leg("aft_right"))
    s.attach("pendulum", 0.05, s.airframe.leg("back_left"), length=0.55)
    f = s.flight
    lesson = with_vehicle(load_lesson("tuning-contour"), f.truth_now(), f.pendulum_now())
    sc = lesson_scenario(lesson, quick=True)
    assert_mass_close(sc.truth, f.truth_now())
    hangs = [e for e in sc.events if isinstance(e, Hang)]
    assert len(hangs) == 1 and hangs[0].t == 0.0
    bob = hangs[0].payload
    assert (bob.mass, bob.length) == (0.05, 0.55)
    assert np.array_equal(bob.attach_B, s.airframe.leg("back_left"))


def test_the_vehicle_response_changes_live_in_every_flight_and_carries_into_lessons() -> None:
    from lab.control.onboard import OnboardParams

    s = FlightSession()
    fly(s, 0.5)
    s.set_response(command_delay=0.05, climb_cmd_tau=0.2)
    assert s.flight.scenario.onboard.command_delay == 0.05
    assert s.flight.link_steps == 51  # 50 ms at 1 kHz, plus the slot being written
    fly(s, 0.5)
    assert s.flight.running
    before = s.onboard
    for bad in ({"command_delay": -0.1}, {"descent_gain": 0.0}, {"k_climb": 3.0}):
        with pytest.raises(ParameterError):
            s.set_response(**bad)
        assert s.onboard == before and s.flight.scenario.onboard == before  # unchanged
    s.reset()
    assert s.flight.scenario.onboard.climb_cmd_tau == 0.2  # a reset keeps the vehicle
    lesson = with_vehicle(load_lesson("step"), s.flight.truth_now(), None, s.onboard)
    sc = lesson_scenario(lesson, quick=True)
    assert (sc.onboard.command_delay, sc.onboard.climb_cmd_tau) == (0.05, 0.2)
    assert sc.onboard.tilt_max == OnboardParams().tilt_max  # the rest as the lesson has it


def test_the_command_jitter_changes_live_and_never_exceeds_the_delay() -> None:
    s = FlightSession()
    fly(s, 0.3)
    s.set_response(command_jitter=0.02)
    assert s.flight.scenario.onboard.command_jitter == 0.02
    assert s.flight.plan.link_jitter == 20  # 20 ms at 1 kHz
    fly(s, 0.5)
    assert s.flight.running
    with pytest.raises(ParameterError, match="command_jitter"):
        s.set_response(command_jitter=0.2)  # above the 0.1 s delay
    assert s.flight.scenario.onboard.command_jitter == 0.02  # unchanged


def test_the_realism_knobs_change_live_in_every_flight_and_refuse_a_file_s_impossible() -> None:
    from lab.app.settings import VehicleKnobs

    s = FlightSession()
    fly(s, 0.3)
    s.set_knobs(battery_sag=0.05, motor_tau=0.03, latency=0.01)
    f = s.flight
    assert s.settings.knobs == VehicleKnobs(battery_sag=0.05, motor_tau=0.03, latency=0.01)
    assert f.plan.thrust_loss_rate == 0.05 / 60.0 and f.plan.thrust_t0 == f.t
    assert np.all(f.plan.phases["motor_tau"] == 0.03)
    assert f.plan.latency_samples == 2  # 10 ms at 200 Hz
    sc = f.scenario
    assert (sc.battery_sag, sc.airframe.rotor.motor_tau, sc.sensor.latency) == (0.05, 0.03, 0.01)
    fly(s, 0.5)
    assert f.running
    before, plan = s.settings, f.plan
    for bad, words in (
        ({"battery_sag": 2.0}, r"vehicle\.battery_sag = 2\.0: must be <= 1 1/min"),
        ({"latency": -0.01}, r"sensor\.latency = -0\.01: must be >= 0 s"),
        ({"motor_tau": float("inf")}, r"vehicle\.motor_tau = inf: must be finite"),
        ({"voltage": 3.7}, r"knob = 'voltage': choose one of"),
    ):
        with pytest.raises(ParameterError, match=words):
            s.set_knobs(**bad)
        assert s.settings is before and f.plan is plan  # unchanged
    s.reset()
    sc = s.flight.scenario  # a reset keeps them: the flight is built from the settings
    assert (sc.battery_sag, sc.airframe.rotor.motor_tau, sc.sensor.latency) == (0.05, 0.03, 0.01)
    assert "motion-capture latency" in s.settings.describe_kept(s.free_scenario)
    s.nominal_vehicle()
    assert s.settings.knobs == VehicleKnobs.of(s.free_scenario)
    assert s.flight.plan.latency_samples == 0 and s.flight.plan.thrust_loss_rate == 0.0


def test_replays_play_one_after_another() -> None:
    from lab.lessons.result import LessonResult
    from lab.sim.flight import simulate
    from lab.sim.scenario import Scenario

    s = FlightSession()
    flights = {f"iteration_{i}": simulate(Scenario(duration=1.0)) for i in (1, 2)}
    replay = LessonResult("x", "X", flights=flights).playback()
    assert replay is not None
    s.start_replay(replay)
    fly(s, 0.5)
    assert [g.controller for g in s.snapshot().ghosts] == ["iteration_1"]
    fly(s, 2.0)
    assert [g.controller for g in s.snapshot().ghosts] == ["iteration_2"]
    fly(s, 2.5)
    assert s.snapshot().ghosts == () and s.replay is None


def test_a_replay_step_flies_its_tracks_side_by_side_with_their_own_references() -> None:
    from lab.lessons.result import Replay, ReplayStep, Track

    t = np.linspace(0.0, 2.0, 21)

    def track(x0: float) -> Track:
        pose = np.zeros((21, 6))
        pose[:, 0] = x0 + t  # flies along x at 1 m/s
        return Track(t, pose, np.tile([x0, 0.0, 1.0], (21, 1)))

    steps = tuple(
        ReplayStep(f"iteration {k}", {"pd_ilc": track(0.0), "l1_ilc": track(5.0)}, {"l1_ilc": k})
        for k in (1, 2)
    )
    s = FlightSession()
    s.start_replay(Replay("ILC iterations", steps, "error [m]"))
    fly(s, 1.0)
    ghosts = {g.controller: g for g in s.snapshot().ghosts}
    assert set(ghosts) == {"pd_ilc", "l1_ilc"}
    assert abs(ghosts["l1_ilc"].position[0] - 6.0) < 0.06  # 5 m + about 1 s of flight
    assert ghosts["l1_ilc"].reference.tolist() == [5.0, 0.0, 1.0]
    assert "iteration 1" in s.status_text() and "step 1 of 2" in s.status_text()
    fly(s, 2.5)
    assert s.replay_step() is steps[1] and s.replay_index == 1


def test_serve_takes_a_lesson() -> None:
    args = build_parser().parse_args(["serve", "--lesson", "hover-disturbance"])
    assert args.lesson == "hover-disturbance" and args.host == "127.0.0.1"


def test_a_crash_of_a_vehicle_balanced_by_its_payloads_restarts_it_with_them() -> None:
    """Two 0.1 kg masses aft balance a CG 10 cm forward: the bare vehicle alone cannot
    hover. After a crash the restart flies it with its payloads again (checked before it
    replaces the crashed flight), and dropping the last mass is refused."""
    s = FlightSession()
    fly(s, 0.5)
    first = s.attach("point mass", 0.1, (-0.1, 0.0, 0.0))
    s.attach("point mass", 0.1, (-0.1, 0.0, 0.0))
    s.set_base(with_cg(s.base, (0.10, 0.0, 0.0)))
    settings = s.settings
    s.push((0.0, 0.0, -30.0), 0.5)
    fly(s, 1.5)
    assert not s.flight.running and "ground impact" in s.status_text()
    resets = s.resets
    fly(s, 2.5)  # the restart delay
    assert s.resets == resets + 1 and s.flight.running
    assert len(s.flight.payloads) == 2 and s.base.r_off[0] == pytest.approx(0.10)
    assert s.settings is settings  # a restart changes no setting the controls show
    s.detach(first)
    with pytest.raises(InfeasibleHoverError, match="cannot hover"):
        s.detach(s.flight.payloads[0])
    assert len(s.flight.payloads) == 1
    fly(s, 1.0)
    assert s.flight.running


def test_a_reference_below_the_floor_or_outside_the_room_is_refused() -> None:
    s = FlightSession()
    fly(s, 0.5)
    ref = s.flight.scenario.reference
    with pytest.raises(ParameterError, match="below the floor"):
        s.set_reference("hover", (0.0, 0.0, -3.0), (1.0, 0.0, 0.0))
    with pytest.raises(ParameterError, match="1 s from now it would be outside the room"):
        s.set_reference("step", (0.0, 0.0, 1.0), (6.0, 0.0, 0.0))
    with pytest.raises(ParameterError, match="above the ceiling"):
        s.set_reference("ILC trajectory", (0.0, 0.0, 3.9), (0.0, 0.0, 0.0))
    assert s.flight.scenario.reference is ref and s.hover == (0.0, 0.0, 1.0)
    s.set_reference("hover", (0.5, 0.0, 1.5), (1.0, 0.0, 0.0))
    s.reset()
    fly(s, 1.0)
    assert s.flight.running and s.flight.x[2] > 1.0


def test_a_failed_flight_is_given_the_thesis_vehicle_and_a_message() -> None:
    s = FlightSession()
    s.attach("clamp", 0.063, s.airframe.leg("aft_right"))
    s.set_base(with_mass(s.base, 0.5))
    epoch = s.notice_epoch
    s.recover("The flight failed", "The lab hit an error (RuntimeError: boom).")
    assert s.notice_epoch == epoch + 1 and "boom" in s.notice[1]
    assert s.flight.payloads == () and s.base.almost_equal(s.airframe.mass, 1e-12)
    fly(s, 0.5)
    assert s.flight.running


def can_hover(s: FlightSession, base) -> bool:
    """The core's hover check (trim forces, eq. 4.48) of the session's vehicle on ``base``."""
    from lab.model.equilibrium import hover_trim

    truth = swap_base(s.flight.truth_now(), s.base, base)
    return hover_trim(truth, s.airframe.rotor).feasible


def test_the_hover_ranges_end_where_the_core_says_the_rotors_cannot_hover() -> None:
    from lab.analysis.load_limits import mass_limits_closed_form

    s = FlightSession()
    rot = s.airframe.rotor
    ranges = s.hover_ranges()
    m_min, m_max = (float(v) for v in mass_limits_closed_form(rot, 0.0, 0.0))  # CG centred
    assert ranges["mass"] == pytest.approx((m_min, m_max), abs=1e-4)
    # eq. 4.48 with the "+" layout: the worst rotor carries m g (1/4 +- |r_x| / (2 l))
    mg, l = s.base.m * 9.81, rot.arm_length
    edge = 2.0 * l * min(rot.F_max / mg - 0.25, 0.25 - rot.F_min / mg)
    assert ranges["cg_x"] == pytest.approx((-edge, edge), abs=1e-4)
    assert ranges["cg_y"] == pytest.approx((-edge, edge), abs=1e-4)
    # the trim forces of eq. 4.48 (the core's hover check) agree at the edges
    assert can_hover(s, with_cg(s.base, (edge - 1e-3, 0.0, 0.0)))
    assert not can_hover(s, with_cg(s.base, (edge + 1e-3, 0.0, 0.0)))
    assert not can_hover(s, with_mass(s.base, m_max + 1e-3))
    s.attach("clamp", 0.063, s.airframe.leg("aft_right"))  # the payload moves the limits
    top = s.hover_ranges()["mass"][1]
    assert top < m_max - 0.05
    assert can_hover(s, with_mass(s.base, top - 1e-3))
    assert not can_hover(s, with_mass(s.base, top + 1e-3))
