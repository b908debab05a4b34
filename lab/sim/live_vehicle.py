"""How the vehicle answers, changed while it flies: its response to commands and the realism
knobs of its battery, its rotors and its motion capture (docs/realism.md).

Each change is validated first and applied only if it is possible, so a refused change (a
:class:`~lab.model.errors.ParameterError` naming the scenario key, its bound and unit)
leaves the flight as it was. A change updates the compiled loop's plan and the flight's
scenario (so what a flight reports, and a flight built again from its scenario, agree), and
carries the state over. Like :class:`~lab.sim.live_truth.LiveTruth`, they change what is
flown (the truth, the command link, the motion capture), never the controllers' model.
:class:`LiveVehicle` is the part of :class:`~lab.sim.flight.Flight` that does this; the
flight sets the attributes it declares.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lab.control.onboard import OnboardParams
from lab.model.errors import ParameterError
from lab.sim import kernel as K
from lab.sim.command_link import empty_link, link_plan
from lab.sim.realism import check_knob
from lab.sim.scenario import Scenario

#: sensor samples the flight hands an observer at most at once (the kernel's sample ring
#: holds this many, plus the sensor's latency): a flight with an observer flies in pieces
OBSERVED_SAMPLES = 128


def sample_ring(latency_samples: int) -> int:
    """Rows of the kernel's ring of sensor samples for a latency of ``latency_samples``."""
    return latency_samples + OBSERVED_SAMPLES + 2


class LiveVehicle:
    """The vehicle's response, battery, rotor lag and motion-capture latency, changed live."""

    scenario: Scenario
    state: K.FlightState
    plan: K.Plan
    #: the truth phases packed for the kernel (one record each)
    phases: np.recarray
    #: the dynamics step [s]
    dt: float
    #: the command link's slots, the commands the flight sends in all
    link_steps: int
    n_commands: int
    #: samples between a measurement and the off-board controllers
    latency_samples: int
    #: the next sample to hand the controller and the observer, by who
    _delivered: dict[str, int]
    #: the fewest samples the off-board computer has (see set_mocap_latency)
    _sample_floor: int

    def set_onboard(self, onboard: OnboardParams) -> None:
        """Change how the vehicle answers its commands (onboard gains, command delay, lags)
        between steps. The onboard state carries over; a changed delay refills the command
        link with the last command sent, as does a changed jitter."""
        kernel, sc = onboard.kernel(), self.scenario  # validated itself; pack before changing
        steps = round(onboard.command_delay / self.dt) + 1
        if steps != self.link_steps or onboard.command_jitter != sc.onboard.command_jitter:
            self.link_steps = steps
            st = self.state
            link = empty_link(onboard.command_delay, onboard.command_jitter, self.dt, st.cmd)
            self.state = st._replace(cmd_link=np.tile(st.cmd, (steps, 1)), **link)
        jitter = link_plan(onboard, self.dt, sc.seed, self.n_commands)
        self.plan = self.plan._replace(onboard=kernel, **jitter)
        self.scenario = dataclasses.replace(sc, onboard=onboard)

    def set_knob(self, key: str, value: float) -> None:
        """Set the realism knob ``key`` (``vehicle.battery_sag``, ``vehicle.motor_tau``,
        ``sensor.latency``) to ``value`` (in the key's unit, docs/realism.md §1) now."""
        setters = {
            "vehicle.battery_sag": self.set_battery_sag,
            "vehicle.motor_tau": self.set_motor_tau,
            "sensor.latency": self.set_mocap_latency,
        }
        if key not in setters:
            raise ParameterError("knob", key, f"not set live; choose from {list(setters)}")
        setters[key](value)

    def set_battery_sag(self, battery_sag: float) -> None:
        """Let the battery lose ``battery_sag`` of the thrust per minute from now on
        [1/min] (``[vehicle] battery_sag``). The charge carries over: the thrust factor
        goes on from the one reached now, ``f(t) = max(0, f(t0) - battery_sag (t - t0) /
        60 s)`` after a change at t0 (0 holds it where it is: a battery is not recharged
        in flight), docs/realism.md §3."""
        check_knob("vehicle.battery_sag", battery_sag)
        p = self.plan
        t0 = float(self.state.clock.step[0]) * self.dt
        full = K.thrust_factor(p.thrust_full, p.thrust_loss_rate, p.thrust_t0, t0)
        rate = float(battery_sag) / 60.0
        if rate != p.thrust_loss_rate:
            self.plan = p._replace(thrust_loss_rate=rate, thrust_full=full, thrust_t0=t0)
        self.scenario = dataclasses.replace(self.scenario, battery_sag=float(battery_sag))

    def set_motor_tau(self, motor_tau: float) -> None:
        """Let the true rotors' thrust follow its command with the first-order lag
        ``motor_tau`` [s] from now on (``[vehicle] motor_tau``; 0: at once), in every truth
        phase. The acting forces carry over. The controllers' model never had the lag."""
        check_knob("vehicle.motor_tau", motor_tau)
        sc = self.scenario
        rotor = dataclasses.replace(sc.airframe.rotor, motor_tau=float(motor_tau))
        airframe = dataclasses.replace(sc.airframe, rotor=rotor)
        self.phases["motor_tau"] = float(motor_tau)  # the plan's phases, in place
        self.scenario = dataclasses.replace(sc, airframe=airframe)

    def set_mocap_latency(self, latency: float) -> None:
        """Let the off-board controllers read the motion capture ``latency`` [s] late from
        now on (``[sensor] latency``, rounded to whole samples).

        The samples in flight are dropped, as the command link drops its commands on a
        change of delay: the ring of samples is refilled with the newest one, so the
        controllers read the newest sample at once and, until ``latency`` has passed
        since, hold it; then each sample ``latency`` late. An observer (and a controller
        that observes) is handed the newest sample and those after it, never the dropped
        ones (docs/realism.md §5).
        """
        check_knob("sensor.latency", latency)
        sc = self.scenario
        sensor = dataclasses.replace(sc.sensor, latency=float(latency))
        samples = round(sensor.latency * sensor.rate)
        if samples != self.latency_samples:
            st = self.state
            n = int(st.clock.n_samples[0])
            newest = (n - 1) % st.meas_buf.shape[0]
            rows = sample_ring(samples)
            self.state = st._replace(
                meas_buf=np.tile(st.meas_buf[newest], (rows, 1)),
                force_buf=np.tile(st.force_buf[newest], (rows, 1)),
            )
            self.latency_samples = samples
            self.plan = self.plan._replace(latency_samples=samples)
            self._sample_floor = n
            for who, j in self._delivered.items():
                self._delivered[who] = max(j, n - 1)
        self.scenario = dataclasses.replace(sc, sensor=sensor)
