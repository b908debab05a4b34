"""The realism knobs the compiled loop flies: the battery's sag (thrust falling over a flight)
and the command link's jitter (each command its own delay, never reordered) (docs/realism.md
§2, §3)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lab.control.onboard import OnboardParams
from lab.model.errors import ParameterError
from lab.schema.airframe import load_airframe
from lab.sim.command_link import LINK_STREAM
from lab.sim.flight import Flight, simulate
from lab.sim.kernel import thrust_factor
from lab.sim.reference import Hold
from lab.sim.scenario import Scenario
from lab.sim.scenario_file import ScenarioFileError, scenario_from_text
from lab.sim.sensors import SensorParams


def climbing_on_a_sagging_battery(sag: float, duration: float = 4.0) -> Scenario:
    """Fixed rotor forces 10 % above the hover's on a level vehicle without drag, its battery
    losing ``sag`` of the thrust per minute, logged at 1 kHz."""
    af = load_airframe()
    F = 1.1 * af.mass.m * 9.81 / 4.0
    sc = Scenario(
        controller="motors",
        fixed_forces=(F, F, F, F),
        drag_B=(0.0, 0.0, 0.0),
        gravity=9.81,
        duration=duration,
        reference=Hold((0.0, 0.0, 1.0)),
        battery_sag=sag,
        sensor=SensorParams.noiseless(),
    )
    return dataclasses.replace(sc, rates=dataclasses.replace(sc.rates, log=1000.0))


def test_a_sagging_battery_gives_the_closed_form_thrust_and_climb():
    """Over step k the rotors give F (1 - sag t_k / 60 s); RK4 is exact for the held
    acceleration, so the climb rate is dt * sum_i (4 F s_i / m - g)."""
    sag = 0.9  # 1/min: 6 % of the thrust gone after 4 s
    sc = climbing_on_a_sagging_battery(sag)
    res = simulate(sc)
    assert res.completed
    F, m, g, dt = sc.fixed_forces[0], sc.truth.m, sc.gravity, sc.rates.dt
    k = np.round(res.t / dt).astype(int)
    s = 1.0 - sag / 60.0 * k * dt
    np.testing.assert_allclose(res.forces, F * s[:, None] * np.ones((1, 4)), rtol=1e-14)
    a = 4.0 * F / m
    vz = dt * (a * (k - sag / 60.0 * dt * k * (k - 1) / 2.0) - g * k)
    np.testing.assert_allclose(res.x[:, 8], vz, rtol=0.0, atol=1e-9)
    # and the vehicle climbs less than on a full battery
    full = simulate(climbing_on_a_sagging_battery(0.0))
    assert full.x[-1, 2] - res.x[-1, 2] > 0.1


def test_an_empty_battery_gives_no_thrust():
    # a full battery at t = 0 losing a sixtieth of its thrust a second
    assert thrust_factor(1.0, 1.0 / 60.0, 0.0, 30.0) == 0.5
    assert thrust_factor(1.0, 1.0 / 60.0, 0.0, 90.0) == 0.0
    # a live change at t = 30 s on half the thrust, losing a thirtieth a second
    assert thrust_factor(0.5, 1.0 / 30.0, 30.0, 39.0) == pytest.approx(0.2)
    assert thrust_factor(0.5, 1.0 / 30.0, 30.0, 50.0) == 0.0


def test_battery_sag_is_refused_out_of_its_bounds():
    with pytest.raises(ParameterError, match=r"vehicle\.battery_sag = -0\.1: must be >= 0"):
        Scenario(battery_sag=-0.1)
    text = "duration = 1.0\n[vehicle]\nbattery_sag = 2.0\n"
    with pytest.raises(ScenarioFileError, match=r"vehicle\.battery_sag = 2\.0: must be <= 1 1/min"):
        scenario_from_text(text)


def test_a_scenario_file_sets_the_battery_sag_and_the_rotor_lag():
    sc = scenario_from_text("duration = 1.0\n[vehicle]\nbattery_sag = 0.05\nmotor_tau = 0.03\n")
    assert sc.battery_sag == 0.05
    assert sc.airframe.rotor.motor_tau == 0.03
    assert scenario_from_text("duration = 1.0\n").airframe.rotor.motor_tau == 0.0


# ------------------------------------------------------------------ the command link's jitter
def hover(jitter: float, delay: float = 0.1, seed: int = 7) -> Scenario:
    return Scenario(
        controller="baseline",
        duration=1.5,
        seed=seed,
        onboard=OnboardParams(command_delay=delay, command_jitter=jitter),
    )


def measured_delays(sc: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Each command's sending step and the step the vehicle received it, flown one step at
    a time (the command sent at a step is ``state.cmd`` after it, the one received
    ``state.received``)."""
    flight = Flight(sc)
    sent, received = [], []
    while flight.running:
        flight.advance(sc.rates.dt)
        sent.append(flight.state.cmd.copy())
        received.append(flight.state.received.copy())
    sent_a, recv_a = np.array(sent), np.array(received)
    k_sent = np.flatnonzero(np.any(np.diff(sent_a, axis=0) != 0.0, axis=1)) + 1
    k_recv = [int(np.argmax(np.all(recv_a == sent_a[k], axis=1))) for k in k_sent]
    arrived = [k for k, c in zip(k_recv, k_sent, strict=True) if np.all(recv_a[k] == sent_a[c])]
    return k_sent[: len(arrived)], np.array(arrived)


def test_each_command_arrives_within_the_jitter_in_order():
    D, J = 100, 30  # steps of 1 ms
    sc = hover(jitter=0.03)
    k_sent, k_recv = measured_delays(sc)
    delays = k_recv - k_sent
    assert len(delays) > 60  # every command sent for 1.4 s arrived
    assert np.all((D - J <= delays) & (delays <= D + J))
    assert np.all(np.diff(k_recv) > 0)  # never reordered
    assert len(set(delays.tolist())) > 20  # each its own delay
    # the rule, recomputed: d_n from the seed's own stream, then no overtaking
    rng = np.random.default_rng(np.random.SeedSequence(sc.seed, spawn_key=(LINK_STREAM,)))
    n0 = round(k_sent[0] * 70 / 1000)  # the index of the first command that changed
    d = D + rng.integers(-J, J + 1, size=n0 + len(k_sent), dtype=np.int64)[n0:]
    arrive = k_sent + d
    for n in range(1, len(arrive)):
        arrive[n] = max(arrive[n], arrive[n - 1] + 1)
    np.testing.assert_array_equal(k_recv, arrive)
    assert np.any(arrive > k_sent + d)  # the order rule held some back


def test_a_jittered_flight_is_the_same_however_it_is_cut():
    whole = simulate(hover(jitter=0.04))
    flight = Flight(hover(jitter=0.04))
    while flight.running:
        flight.advance(0.037)
    np.testing.assert_array_equal(flight.result().x, whole.x)
    other = simulate(hover(jitter=0.04, seed=8))
    assert not np.array_equal(other.x, whole.x)


def test_a_jitter_longer_than_the_delay_is_refused():
    with pytest.raises(ParameterError, match=r"onboard\.command_jitter = 0\.1: must be <= "):
        OnboardParams(command_delay=0.05, command_jitter=0.1)
