"""A flight: a scenario turned into arrays and flown by the compiled loop.

``Flight`` owns the state of one flight (truth, rotor forces, controller states, clocks,
sensor buffer). :meth:`Flight.advance` flies the next stretch and can be called again and
again (the browser app flies in chunks of a few milliseconds); :func:`simulate` flies a
scenario to its end and returns a :class:`~lab.sim.result.Result`.

Truth and model stay apart: the truth phases are packed from the scenario's true mass
properties and payload events, the controllers' model from ``Scenario.model`` alone.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from lab.control.architectures import ARCHITECTURES, L1Config
from lab.control.baseline import BASELINE_STATE_SIZE
from lab.control.l1 import L1P_SIZE, L1S_SIZE
from lab.control.onboard import ONBOARD_STATE_SIZE, OnboardParams
from lab.model.dynamics import X_SIZE, pack_vehicle
from lab.model.equilibrium import hover_trim, require_hover
from lab.model.errors import ParameterError
from lab.model.mass_properties import MassProperties, RigidPayload
from lab.model.pendulum import SuspendedPayload
from lab.sim import kernel as K
from lab.sim.events import Attach, Push
from lab.sim.reference import Reference
from lab.sim.result import Result, signal_names
from lab.sim.scenario import Scenario
from lab.sim.sensors import NoiseStream

_STACKS = {
    "motors": K.STACK_MOTORS,
    "baseline": K.STACK_BASELINE,
    "l1_velocity": K.STACK_L1,
    "l1_position": K.STACK_L1,
    "l1_attitude": K.STACK_L1,
    "velocity_tracking": K.STACK_VELOCITY,
}


def controller_stack(name: str) -> int:
    """The compiled stack (``lab.sim.kernel.STACK_*``) that flies the controller ``name``.

    This is the one place where a scenario's controller name is turned into a controller:
    the built-in names of :data:`lab.sim.scenario.CONTROLLERS` are resolved here, for a
    flight's start and for a switch in flight alike.

    Raises:
        ParameterError: for a name that is not a built-in controller (a plug-in spec
            "path/to/file.py:ClassName" cannot be loaded by this lab).
    """
    if name in _STACKS:
        return _STACKS[name]
    raise ParameterError(
        "controller",
        name,
        f"this lab flies only its built-in controllers {sorted(_STACKS)}; a plug-in "
        "controller cannot be loaded",
    )


def _count_multiples(k0: int, k1: int, every: int) -> int:
    """Number of multiples of ``every`` in [k0, k1)."""
    return -(-k1 // every) - (-(-k0 // every))


class Flight:
    """One flight in progress.

    Args:
        scenario: what to fly.
        check_hover: refuse a truth or model that the rotors cannot hold in hover
            (:class:`~lab.model.errors.InfeasibleHoverError`); off for crash demos.
        keep_logs: keep every logged sample for :meth:`result`; the live app turns this
            off (it keeps its own short window) so that hours of flight use no memory.
    """

    def __init__(
        self, scenario: Scenario, check_hover: bool = True, keep_logs: bool = True
    ) -> None:
        self.scenario = sc = scenario
        self.keep_logs = keep_logs
        rot = sc.airframe.rotor
        self.dt = sc.rates.dt
        self.n_total = round(sc.duration / self.dt)
        self.sensor_every = sc.rates.every(sc.sensor.rate, "sensor")
        self.onboard_every = sc.rates.every(sc.rates.onboard, "onboard")
        self.log_every = sc.rates.every(sc.rates.log, "log")
        self.outer_period = sc.rates.dynamics / sc.rates.outer
        self.latency_samples = round(sc.sensor.latency * sc.sensor.rate)
        #: the command link holds the commands of the last command_delay seconds
        self.link_steps = round(sc.onboard.command_delay / self.dt) + 1
        self.stack = controller_stack(sc.controller)
        if check_hover and sc.controller != "motors":
            for phase in sc.truth_phases():
                require_hover(phase.hover_equivalent(), rot, sc.gravity)
            require_hover(sc.model, rot, sc.gravity)
        phases = sc.truth_phases()
        self.phase_info = list(phases)
        self._attached: dict[str, RigidPayload] = {
            e.payload.name: e.payload for e in sc.events if isinstance(e, Attach)
        }
        self.phases = np.array([self._pack(ph.mass, ph.pendulum) for ph in phases])
        self.phase_steps = np.array([round(ph.t / self.dt) for ph in phases], dtype=np.int64)
        self.pulses = np.array(
            [
                [
                    round(e.t / self.dt),
                    round((e.t + e.duration) / self.dt),
                    *e.force_I,
                    *e.torque_B,
                ]
                for e in sc.events
                if isinstance(e, Push)
            ],
            dtype=float,
        ).reshape(-1, 8)
        self.model = pack_vehicle(
            sc.model, rot.arm_length, rot.gamma, None, rot.F_min, rot.F_max, 0.0, sc.gravity
        )
        self.onboard_k = sc.onboard.kernel()
        self.baseline_k = sc.baseline.kernel()
        l1 = sc.l1_config()
        self.l1_arch = ARCHITECTURES[l1.architecture]
        self.l1K = l1.gains()
        try:
            self.l1P = l1.pack(self.outer_period * self.dt)
        except ParameterError:
            if self.stack == K.STACK_L1:
                raise
            # not flown by this controller: checked again if the flight switches to L1
            self.l1P = np.zeros((3, L1P_SIZE))
        self.fixed_forces = np.asarray(sc.fixed_forces, dtype=float)
        self.bounds = sc.volume.as_array()
        self._noise = NoiseStream(sc.sensor, sc.seed)
        self.reset_state()

    # ------------------------------------------------------------------ state
    def _pack(self, mp: MassProperties, pendulum: SuspendedPayload | None) -> np.ndarray:
        sc = self.scenario
        rot = sc.airframe.rotor
        return pack_vehicle(
            mp, rot.arm_length, rot.gamma, sc.truth_drag_B, rot.F_min, rot.F_max,
            rot.motor_tau, sc.gravity, pendulum,
        )  # fmt: skip

    def reset_state(self) -> None:
        """Put the flight back at t = 0 (same seed, same noise)."""
        sc = self.scenario
        init = sc.initial
        pos = (
            sc.reference.initial_position()
            if init.position_I is None
            else np.asarray(init.position_I)
        )
        x12 = np.concatenate([pos, init.euler, init.velocity_B, init.omega_B]).astype(float)
        self.x = np.zeros(X_SIZE)
        self.x[:12] = x12
        K.place_bob(self.x, self.phases[0])
        trim = hover_trim(self.phase_info[0].hover_equivalent(), sc.airframe.rotor, sc.gravity)
        start = self.fixed_forces if sc.controller == "motors" else trim.forces
        self.F_cmd = np.array(start, dtype=float)
        self.F_act = np.array(start, dtype=float)
        self.clock = np.zeros(K.CLK_SIZE, dtype=np.int64)
        self.clock[K.CLK_STOP] = K.STOP_RUNNING
        n_buf = self.latency_samples + 2
        self.meas_buf = np.zeros((n_buf, 12))
        K.sense(self.x, np.zeros(12), self.meas_buf[0])
        self.meas_buf[:] = self.meas_buf[0]
        self.ob_state = np.zeros(ONBOARD_STATE_SIZE)
        self.bl_state = np.zeros(BASELINE_STATE_SIZE)
        self.l1S = np.zeros((3, L1S_SIZE))
        self.cmd = np.zeros(4)
        self.cmd_link = np.zeros((self.link_steps, 4))
        self._noise = NoiseStream(sc.sensor, sc.seed)
        self._logs: list[tuple[np.ndarray, ...]] = []

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return float(self.clock[K.CLK_STEP] * self.dt)

    @property
    def stop_code(self) -> int:
        return int(self.clock[K.CLK_STOP])

    @property
    def running(self) -> bool:
        return self.stop_code == K.STOP_RUNNING and self.clock[K.CLK_STEP] < self.n_total

    @property
    def payloads(self) -> tuple[str, ...]:
        """Names of the payloads attached to the truth now."""
        return self.phase_info[int(self.clock[K.CLK_PHASE])].payloads

    def truth_now(self) -> MassProperties:
        """True mass properties now (for display; controllers never see this)."""
        return self.phase_info[int(self.clock[K.CLK_PHASE])].mass

    def pendulum_now(self) -> SuspendedPayload | None:
        """The hanging payload now, if any (for display)."""
        return self.phase_info[int(self.clock[K.CLK_PHASE])].pendulum

    @property
    def bob_position(self) -> np.ndarray:
        """Position of the hanging bob, inertial frame [m] (meaningless without one)."""
        return self.x[12:15].copy()

    # ------------------------------------------------------------------ flying
    def advance(self, seconds: float | None = None) -> int:
        """Fly the next ``seconds`` (default: to the end); return the number of steps flown."""
        k0 = int(self.clock[K.CLK_STEP])
        remaining = self.n_total - k0
        n = remaining if seconds is None else min(remaining, round(seconds / self.dt))
        if n <= 0 or self.stop_code != K.STOP_RUNNING:
            return 0
        k1 = k0 + n
        t = np.arange(k0, k1) * self.dt
        ref = np.ascontiguousarray(self.scenario.reference.sample(t))
        noise = self._noise.draw(_count_multiples(k0, k1, self.sensor_every))
        n_log = _count_multiples(k0, k1, self.log_every)
        logs = (
            np.zeros(n_log),
            np.zeros((n_log, X_SIZE)),
            np.zeros((n_log, 12)),
            np.zeros((n_log, 7)),
            np.zeros((n_log, 4)),
            np.zeros((n_log, 4)),
            np.zeros((n_log, K.N_SIGNALS)),
        )
        written = K.advance(
            n, self.dt, self.x, self.F_cmd, self.F_act, self.clock, self.phases,
            self.phase_steps, self.pulses, self.model, self.stack, self.onboard_k,
            self.baseline_k, self.l1_arch, self.l1K, self.l1P, self.l1S, self.fixed_forces,
            self.sensor_every, self.onboard_every,
            self.outer_period, self.latency_samples, ref, noise, self.meas_buf,
            self.ob_state, self.bl_state, self.cmd, self.cmd_link, self.bounds,
            self.log_every, *logs,
        )  # fmt: skip
        self.last_logs = tuple(a[:written] for a in logs)
        if self.keep_logs:
            self._logs.append(self.last_logs)
        if self.clock[K.CLK_STEP] >= self.n_total and self.stop_code == K.STOP_RUNNING:
            self.clock[K.CLK_STOP] = K.STOP_DONE
        return int(self.clock[K.CLK_STEP]) - k0

    def set_l1(self, config: L1Config) -> None:
        """Change the L1 tuning between steps (the state carries over; for live tuning)."""
        if ARCHITECTURES[config.architecture] != self.l1_arch:
            raise ParameterError(
                "l1.architecture", config.architecture, "cannot change architecture mid-flight"
            )
        packed = config.pack(self.outer_period * self.dt)  # validates before anything changes
        self.l1K = config.gains()
        self.l1P = packed
        self.scenario = dataclasses.replace(self.scenario, l1=config)

    # ------------------------------------------------------------------ live changes
    # The browser app changes a flight while it flies. Each change is validated first and
    # applied only if it is possible, so a refused change leaves the flight as it was.
    # They change the truth (what is flown) or the commands, never the controllers' model.

    def _replace_phase(self, mass: MassProperties, pendulum: SuspendedPayload | None,
                       payloads: tuple[str, ...], check_hover: bool) -> None:  # fmt: skip
        from lab.sim.scenario import TruthPhase

        i = int(self.clock[K.CLK_PHASE])
        phase = TruthPhase(self.t, mass, payloads, pendulum)
        if check_hover:
            require_hover(
                phase.hover_equivalent(), self.scenario.airframe.rotor, self.scenario.gravity
            )
        had_bob = self.phases[i, K.VP_PEND_M] > 0.0
        self.phases[i] = self._pack(mass, pendulum)
        self.phase_info[i] = phase
        if pendulum is not None and not had_bob:
            K.place_bob(self.x, self.phases[i])

    def set_truth_mass(self, mass: MassProperties, check_hover: bool = True) -> None:
        """Replace the true rigid mass properties now (raises if the rotors cannot hover it)."""
        ph = self.phase_info[int(self.clock[K.CLK_PHASE])]
        self._replace_phase(mass, ph.pendulum, ph.payloads, check_hover)

    def attach(self, payload: RigidPayload, check_hover: bool = True) -> None:
        """Fix a rigid payload to the true airframe now."""
        ph = self.phase_info[int(self.clock[K.CLK_PHASE])]
        if payload.name in ph.payloads:
            raise ParameterError("payload.name", payload.name, "a payload of this name is attached")
        self._attached[payload.name] = payload
        try:
            self._replace_phase(
                ph.mass.with_payload(payload),
                ph.pendulum,
                (*ph.payloads, payload.name),
                check_hover,
            )
        except ParameterError:
            del self._attached[payload.name]
            raise

    def hang(self, payload: SuspendedPayload, check_hover: bool = True) -> None:
        """Hang a payload on its string from the airframe now (one at a time)."""
        ph = self.phase_info[int(self.clock[K.CLK_PHASE])]
        if ph.pendulum is not None:
            raise ParameterError("pendulum", payload.name, "a suspended payload already hangs here")
        self._replace_phase(ph.mass, payload, (*ph.payloads, payload.name), check_hover)

    @property
    def attached(self) -> dict[str, RigidPayload]:
        """The rigid payloads attached now, by name (a copy)."""
        return {n: p for n, p in self._attached.items() if n in self.payloads}

    def detach(self, name: str) -> None:
        """Drop the attached or hanging payload ``name`` now."""
        ph = self.phase_info[int(self.clock[K.CLK_PHASE])]
        if name not in ph.payloads:
            raise ParameterError(
                "payload", name, f"not attached; attached now: {list(ph.payloads)}"
            )
        names = tuple(n for n in ph.payloads if n != name)
        if ph.pendulum is not None and ph.pendulum.name == name:
            self._replace_phase(ph.mass, None, names, False)
            return
        payload = self._attached.pop(name, None)
        if payload is None:
            raise ParameterError("payload", name, "was attached by a scheduled event; wait for it")
        self._replace_phase(ph.mass.without_payload(payload), ph.pendulum, names, False)

    def push(self, force_I: np.ndarray, torque_B: np.ndarray | None = None,
             duration: float = 0.1) -> None:  # fmt: skip
        """Apply an external force (inertial, at O_B) and torque (body) from now on."""
        torque = np.zeros(3) if torque_B is None else np.asarray(torque_B, dtype=float)
        ev = Push(self.t, duration, np.asarray(force_I, dtype=float), torque)
        k = int(self.clock[K.CLK_STEP])
        row = [k, k + round(ev.duration / self.dt), *ev.force_I, *ev.torque_B]
        self.pulses = np.vstack([self.pulses[self.pulses[:, 1] > k], row])

    def set_onboard(self, onboard: OnboardParams) -> None:
        """Change how the vehicle answers its commands (onboard gains, command delay, lags)
        between steps. The onboard state carries over; a changed delay refills the command
        link with the last command sent."""
        kernel = onboard.kernel()  # OnboardParams validated itself; pack before changing
        steps = round(onboard.command_delay / self.dt) + 1
        if steps != self.link_steps:
            self.link_steps = steps
            self.cmd_link = np.tile(self.cmd, (steps, 1))
        self.onboard_k = kernel
        self.scenario = dataclasses.replace(self.scenario, onboard=onboard)

    def set_reference(self, reference: Reference) -> None:
        """Fly a new reference from now on (its clock is the flight's clock)."""
        reference.sample(np.array([self.t]))  # validate before switching
        self.scenario = dataclasses.replace(self.scenario, reference=reference)

    def set_controller(self, controller: str, l1: L1Config | None = None) -> None:
        """Switch the controller stack now; the new controller starts from a clean state."""
        sc = dataclasses.replace(self.scenario, controller=controller, l1=l1)
        config = sc.l1_config()  # validates the name and the architecture
        if controller == "motors":
            raise ParameterError("controller", controller, "cannot switch to motors mid-flight")
        stack = controller_stack(controller)
        packed = config.pack(self.outer_period * self.dt)  # validates before anything changes
        self.scenario = sc
        self.stack = stack
        self.l1_arch = ARCHITECTURES[config.architecture]
        self.l1K = config.gains()
        self.l1P = packed
        self.l1S[:] = 0.0
        self.bl_state[:] = 0.0

    def result(self) -> Result:
        """The recorded flight so far."""
        parts = list(zip(*self._logs, strict=True)) if self._logs else [[np.zeros(0)]] * 7
        cat = [np.concatenate(p) if len(p) else np.zeros(0) for p in parts]
        code = self.stop_code
        return Result(
            scenario=self.scenario,
            t=cat[0],
            x=cat[1].reshape(-1, X_SIZE)[:, :12],
            bob=cat[1].reshape(-1, X_SIZE)[:, 12:15],
            meas=cat[2].reshape(-1, 12),
            ref=cat[3].reshape(-1, 7),
            cmd=cat[4].reshape(-1, 4),
            forces=cat[5].reshape(-1, 4),
            signals=cat[6].reshape(-1, K.N_SIGNALS),
            signal_names=signal_names(self.scenario.controller),
            stop_code=code,
            stop_reason=K.STOP_REASONS.get(code, "running"),
            t_final=self.t,
            final_state=self.x[:12].copy(),
        )


def simulate(scenario: Scenario, check_hover: bool = True) -> Result:
    """Fly ``scenario`` to its end (or until it stops) and return the result."""
    flight = Flight(scenario, check_hover=check_hover)
    flight.advance()
    return flight.result()


def realtime_factor(scenario: Scenario, repeats: int = 5) -> float:
    """Median simulated seconds per wall-clock second over ``repeats`` flights."""
    import time

    simulate(scenario)  # compile / warm up
    factors = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = simulate(scenario)
        factors.append(res.t_final / (time.perf_counter() - t0))
    return float(np.median(factors)) if factors else math.nan
