"""The realism knobs changed while a flight flies (lab.sim.live_vehicle): the battery's sag,
the rotors' lag and the motion capture's latency each reach the plan and change the flight
as its closed form says; an impossible value is refused by its key, bound and unit and the
flight stays as it was (docs/realism.md §3, §5, §6)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lab.model.errors import ParameterError
from lab.sim.flight import Flight
from lab.sim.realism import knob_value
from lab.sim.scenario import Scenario
from tests.sim.test_realism_knobs import climbing_on_a_sagging_battery

#: the knobs' setters on a flight, by scenario key
SETTERS = {
    "vehicle.battery_sag": Flight.set_battery_sag,
    "vehicle.motor_tau": Flight.set_motor_tau,
    "sensor.latency": Flight.set_mocap_latency,
}


def hover(duration: float = 1.0, **kw: object) -> Scenario:
    """A baseline hover with the sensor's noise, logged at the sensor's rate (row j of the
    log's measurements is sample j: every sample differs from the others)."""
    sc = Scenario(controller="baseline", duration=duration, **kw)  # type: ignore[arg-type]  # Scenario's own fields
    return dataclasses.replace(sc, rates=dataclasses.replace(sc.rates, log=sc.sensor.rate))


def test_a_live_battery_sag_goes_on_from_the_thrust_reached() -> None:
    """Fixed rotor forces F: the logged forces are F f(t), f = 1 - r1 t / 60 until t0, then
    f(t0) - r2 (t - t0) / 60; set to 0 the factor holds where it got to."""
    r1, r2 = 0.6, 3.0  # 1/min
    sc = climbing_on_a_sagging_battery(r1, duration=1.5)
    f = Flight(sc)
    f.advance(0.5)
    f.set_battery_sag(r2)
    assert f.scenario.battery_sag == r2 and f.plan.thrust_loss_rate == r2 / 60.0
    f.advance(0.5)
    f.set_battery_sag(0.0)
    f.advance(0.5)
    res = f.result()
    t, F = res.t, sc.fixed_forces[0]
    f0 = 1.0 - r1 / 60.0 * 0.5
    f1 = f0 - r2 / 60.0 * 0.5
    later = np.where(t < 1.0, f0 - r2 / 60.0 * (t - 0.5), f1)
    factor = np.where(t < 0.5, 1.0 - r1 / 60.0 * t, later)
    np.testing.assert_allclose(res.forces, F * factor[:, None] * np.ones((1, 4)), rtol=1e-13)
    f.reset_state()  # back at t = 0: a full battery again
    assert (f.plan.thrust_full, f.plan.thrust_t0) == (1.0, 0.0)


def test_a_live_motor_lag_follows_its_closed_form_step_by_step() -> None:
    """After the change each step moves the acting force by 1 - exp(-dt / tau) of the way
    to the (limited) commanded one, from where it was."""
    tau = 0.03
    f = Flight(hover(0.5))
    f.advance(0.2)
    f.set_motor_tau(tau)
    assert f.scenario.airframe.rotor.motor_tau == tau
    assert np.all(f.plan.phases["motor_tau"] == tau)
    assert f.vehicle_model.F_max == f.scenario.airframe.rotor.F_max  # the model: no lag
    lag = 1.0 - np.exp(-f.dt / tau)
    rot = f.scenario.airframe.rotor
    moved = 0.0
    for _ in range(60):
        before = f.state.F_act.copy()
        f.advance(f.dt)
        target = np.clip(f.state.F_cmd, rot.F_min, rot.F_max)
        np.testing.assert_allclose(f.state.F_act, before + lag * (target - before), rtol=1e-14)
        moved = max(moved, float(np.max(np.abs(target - f.state.F_act))))
    assert moved > 1e-4  # the lag showed: the acting forces trailed their commands


def read_samples(f: Flight) -> list[tuple[int, np.ndarray]]:
    """Fly a controller stepped from Python and keep, at each command tick, its step and
    the measurement the controller read."""
    seen: list[tuple[int, np.ndarray]] = []
    call = f._call_controller

    def spy(ref_row: np.ndarray, k: int) -> None:
        seen.append((k, f.state.delayed.copy()))
        call(ref_row, k)

    f._call_controller = spy  # type: ignore[method-assign]  # a spy on the ticks
    return seen


class Watcher:
    """An observer that keeps every sample it is handed."""

    def reset(self, model: object) -> None:
        self.t: list[float] = []
        self.y: list[np.ndarray] = []

    def observe(self, samples: object) -> None:
        self.t += list(samples.t)  # type: ignore[attr-defined]  # SensorSamples
        self.y += list(samples.y)  # type: ignore[attr-defined]  # SensorSamples


def test_a_live_latency_drops_the_samples_in_flight_and_then_delays_each() -> None:
    """Sample j is taken at step 5 j. A tick at step k reads sample k // 5 - L; after a
    change at N samples taken, max(k // 5 - L_new, N - 1): the newest sample, held until
    the new latency has passed. The observer is handed each sample once, in order, as
    it was taken (none of the dropped ones)."""
    watcher = Watcher()
    f = Flight(hover(0.6), compiled=False, observer=watcher)
    seen = read_samples(f)
    f.advance(0.2)
    changes = [(0.02, 4), (0.005, 1), (0.0, 0)]  # [s], samples
    marks = []
    for latency, samples in changes:
        f.set_mocap_latency(latency)
        assert f.plan.latency_samples == samples and f.scenario.sensor.latency == latency
        marks.append((int(f.state.clock.step[0]), int(f.state.clock.n_samples[0]), samples))
        f.advance(0.1)
    f.advance(0.1)
    res = f.result()
    log = res.meas
    ranges = [(0, 0, 0), *marks]
    for k, y in seen:
        j = np.flatnonzero(np.all(log == y, axis=1))
        assert len(j) == 1, f"the tick at step {k} read no single sample"
        _, n0, L = max(m for m in ranges if m[0] <= k)
        assert int(j[0]) == max(k // 5 - L, n0 - 1), f"step {k}: sample {j[0]}"
    t = np.array(watcher.t)
    assert np.all(np.diff(t) > 0)
    rows = np.round(t / 0.005).astype(int)
    np.testing.assert_array_equal(np.array(watcher.y), log[rows])
    assert len(t) < len(log)  # the samples in flight at the change to 5 ms were dropped


@pytest.mark.parametrize(
    ("key", "bad", "words"),
    [
        ("vehicle.battery_sag", -0.1, r"vehicle\.battery_sag = -0\.1: must be >= 0 1/min"),
        ("vehicle.motor_tau", -0.01, r"vehicle\.motor_tau = -0\.01: must be >= 0 s"),
        ("sensor.latency", -0.005, r"sensor\.latency = -0\.005: must be >= 0 s"),
        ("sensor.latency", float("nan"), r"sensor\.latency = nan: must be finite"),
    ],
)
def test_an_impossible_knob_is_refused_and_the_flight_is_as_it_was(
    key: str, bad: float, words: str
) -> None:
    f = Flight(hover(0.3))
    f.advance(0.1)
    sc, plan, state = f.scenario, f.plan, f.state
    phases, ring = f.phases.copy(), f.state.meas_buf.copy()
    with pytest.raises(ParameterError, match=words):
        SETTERS[key](f, bad)
    assert f.scenario is sc and f.plan is plan and f.state is state
    np.testing.assert_array_equal(f.phases, phases)
    np.testing.assert_array_equal(f.state.meas_buf, ring)


def test_knobs_set_and_set_back_leave_the_flight_as_if_untouched() -> None:
    """All three changed and set back to the defaults at one instant: the same flight, bit
    for bit, and the same knobs in its scenario. (Not so after flying between: the charge
    lost stays lost, the samples in flight stay dropped.)"""
    sc = hover(0.6)
    plain, changed = Flight(sc), Flight(sc)
    for f in (plain, changed):
        f.advance(0.3)
    for key, value in (("vehicle.battery_sag", 0.05), ("vehicle.motor_tau", 0.05),
                       ("sensor.latency", 0.02)):  # fmt: skip
        SETTERS[key](changed, value)
        assert knob_value(changed.scenario, key) == value
        SETTERS[key](changed, knob_value(sc, key))
    now = changed.scenario
    assert (now.battery_sag, now.sensor, now.airframe.rotor) == (sc.battery_sag, sc.sensor,
                                                                  sc.airframe.rotor)  # fmt: skip
    assert changed.plan.thrust_loss_rate == 0.0
    for f in (plain, changed):
        f.advance()
    a, b = plain.result(), changed.result()
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.meas, b.meas)


def test_live_knobs_fly_the_same_however_the_flight_is_cut() -> None:
    """The same changes at the same instants, flown in one piece between them or in 7 ms
    pieces: the same flight, bit for bit."""
    sc = hover(0.45)

    def flown(piece: float) -> np.ndarray:
        f = Flight(sc)
        for t_change, key, value in ((0.15, "vehicle.battery_sag", 0.05),
                                     (0.15, "sensor.latency", 0.015),
                                     (0.3, "vehicle.motor_tau", 0.04)):  # fmt: skip
            while f.t < t_change - 1e-9:
                f.advance(min(piece, t_change - f.t))
            SETTERS[key](f, value)
        while f.running:
            f.advance(piece)
        return f.result().x

    np.testing.assert_array_equal(flown(1.0), flown(0.007))
