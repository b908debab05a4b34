"""A flight: a scenario turned into arrays and flown by the compiled loop.

``Flight`` owns the state of one flight (truth, rotor forces, clocks, sensor buffer, the
controller). :meth:`Flight.advance` flies the next stretch and can be called again and
again (the browser app flies in chunks of a few milliseconds); :func:`simulate` flies a
scenario to its end and returns a :class:`~lab.sim.result.Result`.

The controller is a :class:`~lab.control.interface.Controller`: the scenario's (a built-in
name or a ``FILE.py:ClassName``) or one given directly. A built-in controller is stepped by
the kernel itself (compiled); any other controller, or a built-in one with
``compiled=False``, is called from Python at each command tick, between two calls of the
compiled kernel, with a read-only copy of the measurement and the reference; a controller
in a process of its own (:class:`~lab.control.isolation.IsolatedController`) is stepped
the same way, through messages.

Truth and model stay apart: the truth phases are packed from the scenario's true mass
properties and payload events, the controllers' model from ``Scenario.model`` alone.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import Callable
from typing import Any, cast

import numpy as np

from lab.control.architectures import L1Config
from lab.control.interface import (
    Controller,
    Measurement,
    ReferenceSample,
    SensorSamples,
    period_of,
    require_rate,
)
from lab.control.isolation import IsolatedController
from lab.control.onboard import ONBOARD_STATE
from lab.control.plugins import (
    ControllerError,
    call_observe,
    call_reset,
    call_step,
    check_declarations,
    truth_changed,
)
from lab.control.stacks import CompiledController, L1Augmented, external_kernel
from lab.model.dynamics import VEHICLE, X_SIZE, pack_vehicle
from lab.model.errors import ParameterError
from lab.model.mass_properties import RigidPayload
from lab.model.records import records
from lab.sim import kernel as K
from lab.sim.command_link import empty_link, link_plan
from lab.sim.events import Attach, Push
from lab.sim.live_truth import LiveTruth, pulse_row
from lab.sim.live_vehicle import OBSERVED_SAMPLES, LiveVehicle, sample_ring
from lab.sim.reference import Reference
from lab.sim.result import Result
from lab.sim.scenario import Scenario, vehicle_model
from lab.sim.sensors import NoiseStream
from lab.sim.wind import WindStream

#: width of the signal record: the built-in controllers' 15 (and one spare) at least
MIN_SIGNALS = 16


def _count_multiples(k0: int, k1: int, every: int) -> int:
    """Number of multiples of ``every`` in [k0, k1)."""
    return -(-k1 // every) - (-(-k0 // every))


class Flight(LiveTruth, LiveVehicle):
    """One flight in progress.

    Args:
        scenario: what to fly.
        check_hover: refuse a truth or model that the rotors cannot hold in hover
            (:class:`~lab.model.errors.InfeasibleHoverError`); off for crash demos.
        keep_logs: keep every logged sample for :meth:`result`; the live app turns this
            off (it keeps its own short window) so that hours of flight use no memory.
        controller: fly this controller instead of the scenario's (any
            :class:`~lab.control.interface.Controller`; it is reset for the flight).
        compiled: let the kernel step a built-in controller itself (False: call it from
            Python like any other controller; the flight is the same, only slower).
        observer: something that watches the flight as the off-board computer does, beside
            the controller (an estimator, :class:`lab.estimation.estimator.MassEstimator`):
            ``observer.reset(model)`` at every reset with the controllers'
            :class:`~lab.control.interface.VehicleModel`, then ``observer.observe(samples)``
            with every sensor sample (:class:`~lab.control.interface.SensorSamples`, after
            the sensor's latency) as the flight goes on. It never sees the truth.
        firmware: ``controller`` is the vehicle's firmware, not an off-board controller
            (:class:`lab.link.vehicle.LinkPilot`): it may set the onboard loop's mode and
            reset its integrals, which an off-board controller's step may not touch.
    """

    #: what stopped the controller, if it failed
    error: ControllerError | None

    def __init__(
        self,
        scenario: Scenario,
        check_hover: bool = True,
        keep_logs: bool = True,
        controller: Controller | None = None,
        compiled: bool = True,
        observer: object | None = None,
        firmware: bool = False,
    ) -> None:
        self.scenario = sc = scenario
        self.firmware = firmware
        self.observer = observer
        self.keep_logs = keep_logs
        self.compiled = compiled
        rot = sc.airframe.rotor
        self.dt = sc.rates.dt
        self.n_total = round(sc.duration / self.dt)
        self.sensor_every = sc.rates.every(sc.sensor.rate, "sensor")
        self.onboard_every = sc.rates.every(sc.rates.onboard, "onboard")
        self.log_every = sc.rates.every(sc.rates.log, "log")
        self.latency_samples = round(sc.sensor.latency * sc.sensor.rate)
        #: the command link holds the commands of the last command_delay seconds
        self.link_steps = round(sc.onboard.command_delay / self.dt) + 1
        self.motors = sc.controller == "motors" and controller is None
        phases = sc.truth_phases()
        self.phase_info = list(phases)
        self._trim = None
        if check_hover and not self.motors:
            self._require_hover()
        self._attached: dict[str, RigidPayload] = {
            e.payload.name: e.payload for e in sc.events if isinstance(e, Attach)
        }
        self.phases = records(VEHICLE, fill=[self._pack(ph.mass, ph.pendulum) for ph in phases])
        model = pack_vehicle(
            sc.model, rot.arm_length, rot.gamma, None, rot.F_min, rot.F_max, 0.0, sc.gravity
        )
        self.model = records(VEHICLE, fill=[model])
        pulses = [
            pulse_row(
                round(e.t / self.dt), round((e.t + e.duration) / self.dt), e.force_I, e.torque_B
            )
            for e in sc.events
            if isinstance(e, Push)
        ]
        self.vehicle_model = vehicle_model(sc)
        self._use_controller(controller if controller is not None else sc.make_controller())
        #: the commands the flight sends at its controller's rate (each has its own delay)
        self.n_commands = math.ceil(self.n_total / self.outer_period) + 2
        self.plan = K.Plan(
            dt=self.dt,
            command_period=self.outer_period,
            command_dt=self.command_dt,
            sensor_every=self.sensor_every,
            onboard_every=self.onboard_every,
            latency_samples=self.latency_samples,
            log_every=self.log_every,
            motors=self.motors,
            fixed_forces=np.asarray(sc.fixed_forces, dtype=float),
            phases=self.phases,
            phase_steps=np.array([round(ph.t / self.dt) for ph in phases], dtype=np.int64),
            pulses=records(K.PULSE, fill=np.concatenate(pulses)) if pulses else records(K.PULSE, 0),
            model=self.model,
            onboard=sc.onboard.kernel(),
            volume=sc.volume.kernel(),
            thrust_loss_rate=sc.battery_sag / 60.0,
            thrust_full=1.0,
            thrust_t0=0.0,
            **link_plan(sc.onboard, self.dt, sc.seed, self.n_commands),
        )
        self.reset_state()

    # ------------------------------------------------------------------ the controller
    def _use_controller(self, controller: Controller | None) -> None:
        """Fly ``controller`` from now on (checked; reset by :meth:`_reset_controller`)."""
        sc = self.scenario
        if controller is not None:
            check_declarations(controller)
            rate = require_rate(controller.rate, f"{controller.name}.rate")
            if rate > sc.rates.dynamics:
                raise ParameterError(
                    f"{controller.name}.rate", rate, f"cannot exceed rates.dynamics = "
                    f"{sc.rates.dynamics:g} Hz",
                )  # fmt: skip
        else:
            rate = sc.rates.outer
        self.controller = controller
        #: dynamics steps per command (not a whole number: 1000 / 70)
        self.outer_period = sc.rates.dynamics / rate
        self.command_dt = period_of(rate, sc.rates.dynamics)
        self.signals = controller.signals if controller is not None else ()
        self.signal_names = tuple(s.name for s in self.signals)
        self.n_sig = max(MIN_SIGNALS, len(self.signals))
        #: the kernel steps the controller itself (a built-in one), or calls back
        self.kernel_steps = isinstance(controller, CompiledController) and self.compiled
        if hasattr(self, "plan"):
            self.plan = self.plan._replace(
                command_period=self.outer_period, command_dt=self.command_dt
            )

    def _reset_controller(self) -> None:
        if self.controller is not None:
            call_reset(self.controller, self.vehicle_model, self.command_dt)
        self._sync_kernel()

    def _sync_kernel(self) -> None:
        """The compiled form the kernel is given (the built-in's, or the Python marker)."""
        if self.kernel_steps:
            self.ctrl_kernel = self.controller.kernel  # type: ignore[union-attr]  # kernel_steps: a built-in is set
        elif not hasattr(self, "ctrl_kernel") or self.ctrl_kernel.kind != K.KIND_EXTERNAL:
            self.ctrl_kernel = external_kernel()

    def watch(self, observer: object | None) -> None:
        """Let ``observer`` watch the flight from now on (None: nobody); it is reset with
        the controllers' model and sees the samples from now on."""
        if observer is not None:
            observer.reset(self.vehicle_model)  # type: ignore[attr-defined]  # an observer has reset(model)
        self.observer = observer
        self._delivered["observer"] = self._available()

    def _available(self) -> int:
        """The samples the off-board computer has now: up to the one the controller reads."""
        return max(int(self.state.clock.n_samples[0]) - self.latency_samples, self._sample_floor)

    def _samples(self, who: str) -> SensorSamples:
        """The sensor samples ``who`` has not been given yet, with the commanded forces."""
        st = self.state
        j0, j1 = self._delivered[who], self._available()
        n_buf = st.meas_buf.shape[0]
        if j1 - j0 > n_buf - self.latency_samples - 1:  # cannot happen: pieces are short
            raise RuntimeError(f"{who}: {j1 - j0} sensor samples overran the ring of {n_buf}")
        rows = np.arange(j0, j1) % n_buf
        self._delivered[who] = j1
        t = np.arange(j0, j1) * (self.sensor_every * self.dt)
        return SensorSamples(t, st.meas_buf[rows], st.force_buf[rows], self.scenario.sensor.rate)

    def _call_controller(self, ref_row: np.ndarray, k: int) -> None:
        """The command tick the kernel stopped at (step ``k``): run the controller's step
        from Python (in this process, or in its own:
        :class:`~lab.control.isolation.IsolatedController`)."""
        st = self.state
        controller = cast(Controller, self.controller)  # a tick: a controller is set
        y = st.delayed.copy()
        y.flags.writeable = False
        r = ref_row.copy()
        r.flags.writeable = False
        t = float(k) * self.dt
        try:
            if isinstance(controller, IsolatedController):
                if controller.observes:
                    controller.observe(self._samples("controller"))
                cmd, sig = controller.checked_step(
                    t, Measurement(y), ReferenceSample(r), self.signal_names
                )
            else:
                before, plan = self._truth_bytes(), self.plan
                if controller.observes:
                    call_observe(controller, self._samples("controller"))
                cmd, sig = call_step(
                    controller, t, Measurement(y), ReferenceSample(r), self.signal_names
                )
                if not self.firmware and (
                    self._truth_bytes() != before or self.state is not st or self.plan is not plan
                ):
                    raise truth_changed(controller, t)
        except ControllerError as exc:
            st.clock.waiting[0] = False
            st.clock.stop[0] = K.STOP_CONTROLLER
            self.error = exc
            raise
        st.cmd[:] = cmd
        st.sig[: len(sig)] = sig

    def _truth_bytes(self) -> bytes:
        """The truth and what moves it next (state, rotor forces, onboard loop, command
        link, true mass properties, pushes), as bytes: a controller stepped in this process must
        leave them as they were (it reads its measurement; it cannot move the vehicle)."""
        st = self.state
        parts = (st.x, st.F_act, st.F_cmd, st.onboard, st.cmd_link, st.clock, self.phases,
                 st.link_q, st.link_due, st.link_cmds, st.received)  # fmt: skip
        return b"".join(a.tobytes() for a in (*parts, self.plan.pulses))

    # ------------------------------------------------------------------ state
    def reset_state(self) -> None:
        """Put the flight back at t = 0 (same seed, same noise, the controller reset)."""
        sc = self.scenario
        init, ob = sc.initial, sc.onboard
        pos = (
            sc.reference.initial_position()
            if init.position_I is None
            else np.asarray(init.position_I)
        )
        x = np.zeros(X_SIZE)
        x[:12] = np.concatenate([pos, init.euler, init.velocity_B, init.omega_B])
        if self.phases[0].pend_m > 0.0:  # a bob hangs from the start (a call costs 10 us)
            K.place_bob(x, self.phases[0])
        start = self.plan.fixed_forces if self.motors else self._start_forces()
        clock = records(K.CLOCK)
        clock["stop"] = K.STOP_RUNNING
        meas_buf = np.zeros((sample_ring(self.latency_samples), 12))
        K.sense(x, np.zeros(12), meas_buf[0])
        meas_buf[:] = meas_buf[0]
        self.state = K.FlightState(
            x=x,
            F_cmd=np.array(start, dtype=float),
            F_act=np.array(start, dtype=float),
            clock=clock,
            meas_buf=meas_buf,
            force_buf=np.tile(np.array(start, dtype=float), (meas_buf.shape[0], 1)),
            F_acc=np.zeros(5),
            delayed=np.zeros(12),
            onboard=records(ONBOARD_STATE),
            cmd=np.zeros(4),
            cmd_link=np.zeros((self.link_steps, 4)),
            sig=np.zeros(self.n_sig),
            **empty_link(ob.command_delay, ob.command_jitter, self.dt, np.zeros(4)),
        )
        self._reset_controller()
        #: the next sample to hand the controller and the observer (see _samples)
        self._delivered = {"controller": 0, "observer": 0}
        self._sample_floor = 0
        # on a full battery (a live change of the sag starts from the charge reached)
        self.plan = self.plan._replace(thrust_full=1.0, thrust_t0=0.0)
        if self.observer is not None:
            self.observer.reset(self.vehicle_model)  # type: ignore[attr-defined]  # an observer has reset(model)
        self._noise = NoiseStream(sc.sensor, sc.seed)
        self._wind = WindStream(sc.wind, self.dt)
        self._logs: list[tuple[np.ndarray, ...]] = []
        #: what stopped the controller, if it failed (a ControllerError)
        self.error = None
        #: the compiled loop's entry for a controller stepped from Python (see _kernel_for)
        self._entry: tuple[tuple, Callable[..., int]] | None = None

    @property
    def x(self) -> np.ndarray:
        """The truth state (18: rigid body, bob) — for display; controllers never see it."""
        return self.state.x

    @property
    def wind_I(self) -> np.ndarray:
        """The wind at the vehicle at the last step flown, F_I [m/s] (for display)."""
        return self._wind.last.copy()

    @property
    def F_act(self) -> np.ndarray:
        """The rotor forces acting now [N]."""
        return self.state.F_act

    @property
    def stop_reason(self) -> str:
        """Why the flight stopped, in words ("running" while it flies)."""
        if self.error is not None:
            return f"controller failure: {self.error}"
        return K.STOP_REASONS.get(self.stop_code, "running")

    @property
    def stop_code(self) -> int:
        return int(self.state.clock.stop[0])

    @property
    def running(self) -> bool:
        return self.stop_code == K.STOP_RUNNING and self.state.clock.step[0] < self.n_total

    @property
    def bob_position(self) -> np.ndarray:
        """Position of the hanging bob, inertial frame [m] (meaningless without one)."""
        return self.state.x[12:15].copy()

    def signal_now(self, name: str) -> float:
        """The latest value of the controller's signal ``name``."""
        if name not in self.signal_names:
            raise ParameterError("signal", name, f"the controller's signals: {self.signal_names}")
        return float(self.state.sig[self.signal_names.index(name)])

    # ------------------------------------------------------------------ flying
    def advance(self, seconds: float | None = None) -> int:
        """Fly the next ``seconds`` (default: to the end); return the number of steps flown.

        A controller stepped in Python that raises or returns an impossible command stops
        the flight there: ``stop_code`` becomes ``STOP_CONTROLLER`` and :attr:`error` (and
        :attr:`stop_reason`) says which file, line and why.
        """
        stretch = self.stretch(seconds)
        if stretch is None:
            return 0
        k0, n, j0, logs = stretch.k0, stretch.n, stretch.j0, stretch.logs
        clock = self.state.clock  # field views: step[0], waiting[0], ...
        written = 0
        step, waiting, n_samples, stop = clock.step, clock.waiting, clock.n_samples, clock.stop
        # with an observer, pieces short enough for the kernel's ring of samples
        piece = n if self.observer is None else OBSERVED_SAMPLES * self.sensor_every
        with contextlib.suppress(ControllerError):  # the flight stops; self.error says why
            while stop[0] == K.STOP_RUNNING:
                done = int(step[0]) - k0
                if waiting[0]:  # a command tick for a controller stepped in Python
                    self._call_controller(stretch.ref[done], k0 + done)
                elif done >= n:
                    break
                part = K.FlightLog(*(a[written:] for a in logs))
                args = (
                    min(n - done, piece), self.plan, self.state, self.ctrl_kernel,
                    stretch.ref[done:], stretch.noise[int(n_samples[0]) - j0 :],
                    stretch.wind[done:], part,
                )  # fmt: skip
                written += self._kernel_for(args)(*args)
                if self.observer is not None:
                    self.observer.observe(self._samples("observer"))  # type: ignore[attr-defined]  # an observer has observe(samples)
        return self.flown(stretch, written)

    def stretch(self, seconds: float | None = None) -> K.Stretch | None:
        """What the loop needs to fly the next ``seconds`` (default: to the end): the
        reference, noise and wind rows and the log to fill (None: nothing left to fly).
        The noise and the wind are drawn: fly the stretch, then call :meth:`flown`."""
        clock = self.state.clock
        k0 = int(clock.step[0])
        remaining = self.n_total - k0
        n = remaining if seconds is None else min(remaining, round(seconds / self.dt))
        if n <= 0 or self.stop_code != K.STOP_RUNNING:
            return None
        k1 = k0 + n
        n_log = _count_multiples(k0, k1, self.log_every)
        # the loop writes every column of each row it logs, and only the rows written are
        # kept: no need to clear them first
        return K.Stretch(
            k0=k0,
            n=n,
            j0=int(clock.n_samples[0]),
            ref=self._reference_rows(k0, n, int(clock.n_commands[0])),
            noise=self._noise.draw(_count_multiples(k0, k1, self.sensor_every)),
            wind=self._wind.draw(n),
            logs=K.FlightLog(
                np.empty(n_log),
                np.empty((n_log, X_SIZE)),
                np.empty((n_log, 12)),
                np.empty((n_log, 7)),
                np.empty((n_log, 4)),
                np.empty((n_log, 4)),
                np.empty((n_log, self.n_sig)),
            ),
        )

    def flown(self, stretch: K.Stretch, written: int) -> int:
        """Keep the ``written`` log rows of ``stretch``, just flown; return the steps flown."""
        self.last_logs = tuple(a[:written] for a in stretch.logs)
        if self.keep_logs:
            self._logs.append(self.last_logs)
        clock = self.state.clock
        if clock.step[0] >= self.n_total and self.stop_code == K.STOP_RUNNING:
            clock.stop[0] = K.STOP_DONE
        return int(clock.step[0]) - stretch.k0

    def _kernel_for(self, args: tuple) -> Callable[..., int]:
        """The compiled loop to call with ``args``: the dispatcher (:func:`K.advance`), or,
        for a controller stepped from Python (one call per command tick), the loop's entry
        for these arguments' types, resolved once (:func:`K.compiled_entry`) and reused while
        the flight's plan, state and controller form are the same objects (the per-call
        arrays are made here alike every time: C-ordered float64)."""
        if self.kernel_steps or self.controller is None:
            return K.advance
        entry = self._entry
        if entry is not None and all(a is b for a, b in zip(entry[0], args[1:4], strict=True)):
            return entry[1]
        return self._resolving

    def _resolving(self, *args: Any) -> int:
        """Call the dispatcher (it compiles or loads the loop), then keep its entry (the
        dispatcher itself when there is none: uncompiled, NUMBA_DISABLE_JIT=1)."""
        rows = K.advance(*args)
        found = K.compiled_entry(*args)
        self._entry = (args[1:4], K.advance if found is None else found)
        return rows

    def _reference_rows(self, k0: int, n: int, n_commands: int) -> np.ndarray:
        """The reference rows of steps k0 .. k0 + n - 1 that the loop reads: at the log
        steps and the command ticks (other rows stay zero, unread)."""
        need = np.zeros(n, dtype=bool)
        need[(-k0) % self.log_every :: self.log_every] = True
        if not self.motors:
            count = int(n / self.outer_period) + 2
            ticks = np.floor(np.arange(n_commands, n_commands + count) * self.outer_period + 0.5)
            if ticks[0] < k0:  # behind its schedule (cannot happen; be safe): every row
                need[:] = True
            ticks = ticks.astype(np.int64) - k0
            need[ticks[ticks < n]] = True
        rows = np.flatnonzero(need)
        ref = np.zeros((n, 7))
        ref[rows] = self.scenario.reference.sample((k0 + rows) * self.dt)
        return ref

    def set_l1(self, config: L1Config) -> None:
        """Change the L1 tuning between steps (the state carries over; for live tuning)."""
        if not isinstance(self.controller, L1Augmented):
            raise ParameterError("l1", config.architecture, "the flight's controller is not L1")
        self.controller.retune(config)  # validates before anything changes
        self._sync_kernel()
        self.scenario = dataclasses.replace(self.scenario, l1=config)

    def set_reference(self, reference: Reference) -> None:
        """Fly a new reference from now on (its clock is the flight's clock)."""
        reference.sample(np.array([self.t]))  # validate before switching
        self.scenario = dataclasses.replace(self.scenario, reference=reference)

    def set_controller(self, controller: str, l1: L1Config | None = None) -> None:
        """Switch the controller now (a built-in name or ``FILE.py:ClassName``); the new
        controller starts from its initial state."""
        sc = dataclasses.replace(self.scenario, controller=controller, l1=l1)
        if controller == "motors":
            raise ParameterError("controller", controller, "cannot switch to motors mid-flight")
        new = sc.make_controller()  # validates the name, the file and the tuning
        self.scenario = sc
        self._use_controller(new)
        # the next command at or after now on the new controller's schedule
        k = int(self.state.clock.step[0])
        n_next = int(np.ceil((k - 0.5) / self.outer_period))
        while np.floor(n_next * self.outer_period + 0.5) < k:
            n_next += 1
        while n_next > 0 and np.floor((n_next - 1) * self.outer_period + 0.5) >= k:
            n_next -= 1
        self.state.clock.n_commands[0] = max(n_next, 0)
        self.state = self.state._replace(sig=np.zeros(self.n_sig))
        self._reset_controller()
        self._delivered["controller"] = self._available()  # it observes from now on

    def result(self) -> Result:
        """The recorded flight so far."""
        parts = list(zip(*self._logs, strict=True)) if self._logs else [[np.zeros(0)]] * 7
        return self._result([np.concatenate(p) if len(p) else np.zeros(0) for p in parts])

    def take_result(self) -> Result:
        """:meth:`result`, the flight's recorded logs handed over to it rather than copied
        (a flight flown in one go: one piece of each, about 2 MB for a 20 s flight); the
        flight keeps no log of its own afterwards. For a flight that ends here."""
        if len(self._logs) != 1:
            return self.result()
        cat = list(self._logs[0])
        self._logs = []
        return self._result(cat)

    def _result(self, cat: list[np.ndarray]) -> Result:
        """The result of the joined logs ``cat`` (t, x, meas, ref, cmd, forces, signals)."""
        code = self.stop_code
        n_sig = len(self.signals)
        return Result(
            scenario=self.scenario,
            t=cat[0],
            x=cat[1].reshape(-1, X_SIZE)[:, :12],
            bob=cat[1].reshape(-1, X_SIZE)[:, 12:15],
            meas=cat[2].reshape(-1, 12),
            ref=cat[3].reshape(-1, 7),
            cmd=cat[4].reshape(-1, 4),
            forces=cat[5].reshape(-1, 4),
            signals=cat[6].reshape(-1, self.n_sig)[:, :n_sig],
            signal_names=self.signal_names,
            stop_code=code,
            stop_reason=self.stop_reason,
            t_final=self.t,
            final_state=self.state.x[:12].copy(),
            signal_units=tuple(s.unit for s in self.signals),
            controller_name=self.controller.name if self.controller is not None else "motors",
        )


def simulate(
    scenario: Scenario,
    check_hover: bool = True,
    controller: Controller | None = None,
    compiled: bool = True,
) -> Result:
    """Fly ``scenario`` to its end (or until it stops) and return the result.

    ``controller`` flies instead of the scenario's; ``compiled=False`` steps a built-in
    controller from Python (see :class:`Flight`).

    Raises:
        ControllerError: the controller's step raised or returned an impossible command
            (the message names its file, the line and the reason).
    """
    flight = Flight(scenario, check_hover=check_hover, controller=controller, compiled=compiled)
    flight.advance()
    if flight.error is not None:
        raise flight.error
    return flight.take_result()
