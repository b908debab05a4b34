"""The compiled flight loop: truth dynamics, sensors, onboard and position-level controllers.

One call of :func:`advance` flies ``n_steps`` fixed steps of the dynamics (1 kHz by
default). Inside, on their own clocks:

- every ``sensor_every`` steps the motion-capture sensor samples the **truth** and adds the
  pre-drawn noise; the offboard controllers read that sample ``latency_samples`` later;
- at the command rate (70 Hz by default) the position-level controller turns the delayed
  measurement and the reference into the four commands: a built-in controller's compiled
  step (:func:`lab.control.stacks.builtin_step`) is called here; for a controller written
  in Python the loop returns at the command tick with the measurement in
  ``state.delayed``, and the next call, given the command in ``state.cmd``, resumes the
  same step (:class:`lab.sim.flight.Flight` does this);
- the commands travel the command link: the vehicle receives each one ``len(cmd_link) - 1``
  steps after it was sent (the Wi-Fi transport delay), or, with a jitter, after a delay of
  its own, never overtaking the one before (:mod:`lab.sim.command_link`);
- every ``onboard_every`` steps the onboard controller turns the received commands and the
  fresh sample into rotor forces;
- the rotor forces pass a first-order motor lag (exact for a held command), scaled by the
  battery's thrust factor (:func:`thrust_factor`: the thrust a battery that sags over the
  flight still gives; 1 by default) and the truth is advanced by one RK4 step in the step's
  wind (pre-drawn like the noise, :class:`lab.sim.wind.WindStream`); truth vehicles switch
  at event steps (payload attached or dropped), while the controllers keep their own model.

The flight stops early with a code (:data:`STOP_REASONS`) when the vehicle hits the ground,
approaches the Euler singularity, diverges or produces a non-finite number, or leaves the
flight volume. All state lives in the named arrays and records passed in (:class:`Plan`,
:class:`FlightState`, :class:`FlightLog`), so a flight can be resumed chunk by chunk (the
browser app does this) and gives bit-identical results however it is chunked.

Everything is compiled with numba and cached on disk. ``NUMBA_DISABLE_JIT=1`` runs the same
code as plain Python (slow, but debuggable). What the loop calls at every step or every
sample (the RK4 step, the sensor, the onboard controller) is compiled into it
(``inline="always"``): a compiled call takes and releases a reference to each array it is
given, and those atomic counts cost as much as much of the arithmetic.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import njit

from lab.control.onboard import onboard_step
from lab.control.stacks import KIND_EXTERNAL, BuiltinKernel, builtin_step
from lab.model.dynamics import measured_state, rk4_inline, to_body
from lab.model.layout import (
    BOB_POS0,
    BOB_VEL0,
    EUL,
    MEAS_SIZE,
    OMEGA,
    PHI,
    POS0,
    PSI,
    REF_SIZE,
    THETA,
    VX,
    VY,
    VZ,
    WX,
    WY,
    WZ,
    X_SIZE,
    X,
    Y,
    Z,
)
from lab.model.rotation import dcm_BI, wrap_angle
from lab.sim.command_link import link_receive, link_send

#: the flight's clocks and flags (one record)
CLOCK = np.dtype(
    [
        ("step", "i8"),  # global step index k (time t = k dt)
        ("n_commands", "i8"),  # commands issued so far
        ("n_samples", "i8"),  # sensor samples taken so far
        ("stop", "i8"),  # stop code, STOP_RUNNING while flying
        ("phase", "i8"),  # index of the current truth vehicle
        ("waiting", "?"),  # stopped at a command tick for a Python controller
    ],
    align=True,
)

#: an external force/torque pulse: active for steps k_start <= k < k_end
PULSE = np.dtype(
    [
        ("k_start", "i8"),
        ("k_end", "i8"),
        ("force_I", "f8", 3),  # force at O_B, inertial components [N]
        ("torque_B", "f8", 3),  # torque, body components [N m]
    ],
    align=True,
)

STOP_RUNNING = -1
STOP_DONE = 0
STOP_GROUND = 1
STOP_SINGULAR = 2
STOP_NONFINITE = 3
STOP_DIVERGED = 4
STOP_VOLUME = 5
#: the controller failed (a Python controller raised or returned an impossible command)
STOP_CONTROLLER = 6
#: two vehicles of a fleet touched (their rotor discs overlapped; lab.sim.fleet)
STOP_COLLISION = 7
#: another vehicle of the fleet stopped the flight (lab.sim.fleet)
STOP_FLEET = 8

STOP_REASONS = {
    STOP_DONE: "completed: the flight ran for its whole duration",
    STOP_GROUND: "ground impact: the vehicle hit the ground (z fell below the floor)",
    STOP_SINGULAR: (
        "attitude near the Euler singularity: the pitch angle approached +-90 degrees, "
        "where roll and yaw cannot be told apart; the vehicle is out of control"
    ),
    STOP_NONFINITE: "numerical failure: the state became NaN or infinite",
    STOP_DIVERGED: (
        "divergence: speed or rotation rate grew beyond any physical value; "
        "the controller has lost the vehicle"
    ),
    STOP_VOLUME: "left the flight volume: the vehicle flew out of the safety net",
    STOP_CONTROLLER: "controller failure: the controller's step raised or returned no command",
    STOP_COLLISION: "collision: the rotor discs of two vehicles of the fleet overlapped",
    STOP_FLEET: "stopped with its fleet: another vehicle of the fleet stopped the flight",
}


class Plan(NamedTuple):
    """What the loop reads and does not change (rebuilt by the flight on live changes).

    Attributes:
        dt: dynamics step [s].
        command_period: dynamics steps per command (not whole: 1000/70).
        command_dt: the command period [s] the controllers are given.
        sensor_every: dynamics steps per sensor sample.
        onboard_every: dynamics steps per onboard update.
        latency_samples: samples between a measurement and the off-board controller.
        log_every: dynamics steps per logged row.
        motors: fixed rotor forces, no controllers (physics demos).
        fixed_forces: those forces [N] (4).
        phases: the truth vehicles (:data:`lab.model.dynamics.VEHICLE` records).
        phase_steps: the step each phase starts at.
        pulses: external pushes (:data:`PULSE` records).
        model: the controllers' model of the vehicle (one VEHICLE record in an array).
        onboard: the onboard controller's gains (kernel view of ``OnboardParams``).
        volume: the flight volume (kernel view of ``FlightVolume``).
        link_jitter: the command link's jitter J [steps] (0: every command delayed alike).
        link_delays: with a jitter, command n's delay at row n % len [steps]
            (:func:`lab.sim.command_link.jitter_of`).
        thrust_loss_rate: the fraction of every rotor's thrust the battery loses per second
            of flight [1/s] (``Scenario.battery_sag`` / 60).
        thrust_full, thrust_t0: the battery's thrust factor at time ``thrust_t0`` [s] (1
            and 0: a full battery at the start; a live change of the rate starts from the
            factor reached, :meth:`lab.sim.live_vehicle.LiveVehicle.set_battery_sag`).
            During step k the rotors give ``max(0, thrust_full - thrust_loss_rate (k dt -
            thrust_t0))`` times the force after the motor lag (:func:`thrust_factor`; a
            rate of 0 on a full battery: the forces as they are).
    """

    dt: float
    command_period: float
    command_dt: float
    sensor_every: int
    onboard_every: int
    latency_samples: int
    log_every: int
    motors: bool
    fixed_forces: np.ndarray
    phases: np.ndarray
    phase_steps: np.ndarray
    pulses: np.ndarray
    model: np.ndarray
    onboard: Any
    volume: Any
    link_jitter: int
    link_delays: np.ndarray
    thrust_loss_rate: float
    thrust_full: float
    thrust_t0: float


class FlightState(NamedTuple):
    """Everything that changes while flying.

    Attributes:
        x: the truth (18: rigid body, then a hanging bob's position and velocity, F_I).
        F_cmd: rotor forces commanded by the onboard controller [N].
        F_act: rotor forces acting (after the motor lag) [N].
        clock: the :data:`CLOCK` record (in an array of one).
        meas_buf: ring buffer of the last sensor samples (n, 12); sample j in row j % n.
        force_buf: beside it, the rotor forces the onboard controller commanded over the
            sample period that ends at each sample, their mean [N] (n, 4): the inputs an
            estimator pairs with the samples (:class:`lab.control.interface.SensorSamples`).
        F_acc: the commanded forces summed over the current sample period [N] (4), and the
            number of steps summed (1).
        delayed: the sample the off-board controller reads now (12).
        onboard: the onboard controller's state (one ``ONBOARD_STATE`` record).
        cmd: the last command sent: roll, pitch, yaw rate, climb rate (4).
        cmd_link: the commands on their way to the vehicle (n, 4).
        sig: the controller's named signals, last values.
        link_q, link_due, link_cmds: with a jitter, the commands on their way instead: the
            queue's fields, each pending command's arrival step and the command
            (:mod:`lab.sim.command_link`).
        received: with a jitter, the newest command arrived, the one the vehicle flies (4).
    """

    x: np.ndarray
    F_cmd: np.ndarray
    F_act: np.ndarray
    clock: np.recarray
    meas_buf: np.ndarray
    force_buf: np.ndarray
    F_acc: np.ndarray
    delayed: np.ndarray
    onboard: np.recarray
    cmd: np.ndarray
    cmd_link: np.ndarray
    sig: np.ndarray
    link_q: np.ndarray
    link_due: np.ndarray
    link_cmds: np.ndarray
    received: np.ndarray


class FlightLog(NamedTuple):
    """Rows written by one call (the logged time series, one row per log time).

    Attributes:
        t: time [s]; x: truth (18); meas: newest sensor sample (12); ref: reference (7);
        cmd: command (4); forces: acting rotor forces [N] (4, after the motor lag and the
        battery's sag); sig: controller signals.
    """

    t: np.ndarray
    x: np.ndarray
    meas: np.ndarray
    ref: np.ndarray
    cmd: np.ndarray
    forces: np.ndarray
    sig: np.ndarray


class Stretch(NamedTuple):
    """A stretch of flight to fly from step ``k0``: ``n`` steps, the first sensor sample
    ``j0``, the loop's rows (:func:`lab.sim.kernel.advance`) and the log it fills."""

    k0: int
    n: int
    j0: int
    ref: np.ndarray
    noise: np.ndarray
    wind: np.ndarray
    logs: FlightLog


@njit(cache=True, inline="always")
def sense(x: np.ndarray, noise: np.ndarray, out: np.ndarray) -> None:
    """Motion-capture output of the truth: position_I, Euler, velocity_I, omega_B, plus noise
    (:func:`lab.model.dynamics.measured_state`; the heading wrapped to [-pi, pi))."""
    measured_state(x, out)
    for i in range(MEAS_SIZE):
        out[i] += noise[i]
    out[PSI] = wrap_angle(out[PSI])


@njit(cache=True, inline="always")
def mean_forces(F_acc: np.ndarray, F_cmd: np.ndarray, out: np.ndarray) -> None:
    """The mean of the commanded rotor forces summed in ``F_acc`` into ``out`` (``F_cmd``
    itself before any step was summed), and ``F_acc`` cleared for the next sample period."""
    for r in range(4):
        out[r] = F_acc[r] / F_acc[4] if F_acc[4] > 0.0 else F_cmd[r]
    for r in range(5):
        F_acc[r] = 0.0


@njit(cache=True)
def external_wrench(x: np.ndarray, k: int, pulses: np.ndarray, ext_B: np.ndarray) -> None:
    """Sum of the active force/torque pulses as a body-frame wrench about O_B."""
    for i in range(6):
        ext_B[i] = 0.0
    for j in range(pulses.shape[0]):
        pulse = pulses[j]
        if pulse.k_start <= k < pulse.k_end:
            f = pulse.force_I
            f0, f1, f2 = to_body(dcm_BI(x[PHI], x[THETA], x[PSI]), f[0], f[1], f[2])
            ext_B[0] += f0
            ext_B[1] += f1
            ext_B[2] += f2
            ext_B[3] += pulse.torque_B[0]
            ext_B[4] += pulse.torque_B[1]
            ext_B[5] += pulse.torque_B[2]


@njit(cache=True)
def place_bob(x: np.ndarray, P: np.record) -> None:
    """Hang the bob of ``P``'s suspended payload below its attachment point.

    The bob starts at the string's length from the attachment point, swung by
    ``pend_swing`` towards ``pend_azimuth``, moving with the attachment point.
    """
    if P.pend_m <= 0.0 or x.shape[0] < X_SIZE:
        return
    c = dcm_BI(x[PHI], x[THETA], x[PSI])  # C_BI, row by row
    a = P.pend_attach
    p, q, r = x[WX], x[WY], x[WZ]
    vb = np.array(
        [x[VX] + q * a[2] - r * a[1], x[VY] + r * a[0] - p * a[2], x[VZ] + p * a[1] - q * a[0]]
    )
    L = P.pend_length
    sw, az = P.pend_swing, P.pend_azimuth
    hang = np.array([L * np.sin(sw) * np.cos(az), L * np.sin(sw) * np.sin(az), -L * np.cos(sw)])
    for i in range(3):
        x[BOB_POS0 + i] = x[POS0 + i] + c[i] * a[0] + c[3 + i] * a[1] + c[6 + i] * a[2] + hang[i]
        x[BOB_VEL0 + i] = c[i] * vb[0] + c[3 + i] * vb[1] + c[6 + i] * vb[2]


@njit(cache=True, inline="always")
def thrust_factor(full: float, thrust_loss_rate: float, t0: float, t: float) -> float:
    """The fraction of its thrust a rotor still gives at time ``t`` [s] on a battery that
    gave ``full`` of it at time ``t0`` [s] and loses ``thrust_loss_rate`` of it per second
    [1/s] since: ``max(0, full - rate (t - t0))`` (an empty battery gives none)."""
    f = full - thrust_loss_rate * (t - t0)
    return f if f > 0.0 else 0.0


@njit(cache=True, inline="always")
def check_flight(x: np.ndarray, volume: Any) -> int:
    """The stop code for state ``x`` (STOP_RUNNING if the flight may go on)."""
    for i in range(MEAS_SIZE):
        if not np.isfinite(x[i]):
            return STOP_NONFINITE
    if abs(x[THETA]) > volume.pitch_max:
        return STOP_SINGULAR
    speed2 = x[VX] * x[VX] + x[VY] * x[VY] + x[VZ] * x[VZ]
    rate2 = x[WX] * x[WX] + x[WY] * x[WY] + x[WZ] * x[WZ]
    if speed2 > volume.speed_max**2 or rate2 > volume.rate_max**2:
        return STOP_DIVERGED
    if x[Z] < volume.ground_z:
        return STOP_GROUND
    if abs(x[X]) > volume.xy_max or abs(x[Y]) > volume.xy_max:
        return STOP_VOLUME
    if x[Z] > volume.z_max:
        return STOP_VOLUME
    return STOP_RUNNING


@njit(cache=True)
def advance(
    n_steps: int,
    plan: Plan,
    state: FlightState,
    controller: BuiltinKernel,
    ref: np.ndarray,
    noise: np.ndarray,
    wind: np.ndarray,
    log: FlightLog,
) -> int:
    """Fly up to ``n_steps`` steps from ``state``; return the log rows written.

    ``ref`` holds one reference row per step of this call, ``noise`` one noise row per
    sensor sample of this call (the first belongs to sample ``clock.n_samples``), ``wind``
    the air's velocity at the vehicle [m/s, F_I] per step of this call, or no rows in calm
    air. The
    flight stops early when ``clock.stop`` becomes a stop code. With a controller of kind
    ``KIND_EXTERNAL`` the call also returns at a command tick, with ``clock.waiting`` set
    and the controller's measurement in ``state.delayed``; the next call resumes that
    step with the command the caller wrote into ``state.cmd`` (and signals into
    ``state.sig``).
    """
    # every array the loop touches, taken out of the records once: inside the loop each
    # field read of a named tuple and each row view costs a reference count (an atomic
    # add and subtract on the array's memory), more than the arithmetic around it
    x = state.x
    clock = state.clock[0]
    meas_buf, force_buf = state.meas_buf, state.force_buf
    F_cmd, F_act, F_acc = state.F_cmd, state.F_act, state.F_acc
    cmd, cmd_link, sig, delayed_out = state.cmd, state.cmd_link, state.sig, state.delayed
    ob_state = state.onboard[0]
    phases, phase_steps, pulses = plan.phases, plan.phase_steps, plan.pulses
    fixed_forces, model = plan.fixed_forces, plan.model[0]
    ob_gains, volume = plan.onboard, plan.volume
    dt, motors = plan.dt, plan.motors
    sensor_every, onboard_every, log_every = plan.sensor_every, plan.onboard_every, plan.log_every
    log_t, log_x, log_meas, log_ref = log.t, log.x, log.meas, log.ref
    log_cmd, log_forces, log_sig = log.cmd, log.forces, log.sig
    external = controller.kind == KIND_EXTERNAL
    work = np.zeros((6, x.shape[0]))
    ext_B = np.zeros(6)
    wind_k = np.zeros(3)  # the step's wind (stays zero in calm air)
    sag_rate, sag_full, sag_t0 = plan.thrust_loss_rate, plan.thrust_full, plan.thrust_t0
    sagging = sag_rate > 0.0 or sag_full != 1.0  # else the forces as they are
    jitter = plan.link_jitter > 0
    link_delays = plan.link_delays
    n_delays = link_delays.shape[0]
    link_q, link_due, link_cmds = state.link_q, state.link_due, state.link_cmds
    received = state.received
    F_thrust = np.zeros(4)  # the rotors' forces with the battery's sag (sag_rate > 0)
    windy = wind.shape[0] > 0
    n_buf = meas_buf.shape[0]
    n_link = cmd_link.shape[0]
    n_sig = log_sig.shape[1]
    n_x = x.shape[0]
    j0 = clock.n_samples
    n_log = 0
    onboard_dt = onboard_every * dt
    # the clocks' phases, k % every, counted along instead of divided at every step (an
    # integer division costs tens of cycles, five a step)
    k_first = clock.step
    sensor_phase = k_first % sensor_every
    onboard_phase = k_first % onboard_every
    log_phase = k_first % log_every
    link_in = k_first % n_link  # the slot the step's command enters the link at
    newest = (clock.n_samples - 1) % n_buf  # the row of the newest sample
    lag_phase, lag = -1, 0.0  # the truth phase the motor lag's factor was computed for
    for i in range(n_steps):
        if clock.stop != STOP_RUNNING:
            break
        k = clock.step
        if clock.waiting:  # resumed at a command tick: the caller has written the command
            clock.waiting = False
            if jitter:
                d = link_delays[clock.n_commands % n_delays]
                link_send(link_q, link_due, link_cmds, cmd, k, d)
            clock.n_commands += 1
        else:
            # events: switch the truth vehicle (payload attached / dropped)
            while clock.phase + 1 < phase_steps.shape[0] and k >= phase_steps[clock.phase + 1]:
                had_bob = phases[clock.phase].pend_m > 0.0
                clock.phase += 1
                if not had_bob:
                    place_bob(x, phases[clock.phase])
            # sensor: sample the truth
            if sensor_phase == 0:
                j = clock.n_samples
                newest = j % n_buf
                sense(x, noise[j - j0], meas_buf[newest])
                mean_forces(F_acc, F_cmd, force_buf[newest])
                clock.n_samples = j + 1
            # position-level controller at the command rate, on the delayed sample
            if not motors and k >= np.floor(clock.n_commands * plan.command_period + 0.5):
                delayed_index = clock.n_samples - 1 - plan.latency_samples
                if delayed_index < 0:
                    delayed_index = 0
                delayed_row = delayed_index % n_buf
                if external:
                    for c in range(MEAS_SIZE):
                        delayed_out[c] = meas_buf[delayed_row, c]
                    clock.waiting = True
                    return n_log
                builtin_step(controller, meas_buf[delayed_row], ref[i], plan.command_dt, cmd, sig)
                if jitter:
                    d = link_delays[clock.n_commands % n_delays]
                    link_send(link_q, link_due, link_cmds, cmd, k, d)
                clock.n_commands += 1
        P = phases[clock.phase]
        # command link: the vehicle receives the command sent len(cmd_link) - 1 steps ago
        # (hover commands, zeros, until the first one arrives); with a jitter, the newest
        # command arrived by now
        if jitter:
            link_receive(link_q, link_due, link_cmds, received, k)
        else:
            for c in range(4):
                cmd_link[link_in, c] = cmd[c]
        # onboard controller
        if onboard_phase == 0:
            if motors:
                for r in range(4):
                    F_cmd[r] = fixed_forces[r]
            else:
                fresh = meas_buf[newest]
                link_out = link_in + 1 if link_in + 1 < n_link else 0  # (k + 1) % n_link
                incoming = received if jitter else cmd_link[link_out]
                onboard_step(
                    ob_gains, model, ob_state, incoming, fresh[EUL],
                    fresh[OMEGA], fresh[VZ], onboard_dt, F_cmd,
                )  # fmt: skip
        for r in range(4):  # what the onboard controller commands during this step
            F_acc[r] += F_cmd[r]
        F_acc[4] += 1.0
        # log the state at time t_k
        if log_phase == 0 and n_log < log_t.shape[0]:
            log_t[n_log] = k * dt
            for c in range(n_x):
                log_x[n_log, c] = x[c]
            for c in range(MEAS_SIZE):
                log_meas[n_log, c] = meas_buf[newest, c]
            for c in range(REF_SIZE):
                log_ref[n_log, c] = ref[i, c]
            sag = thrust_factor(sag_full, sag_rate, sag_t0, k * dt) if sagging else 1.0
            for c in range(4):
                log_cmd[n_log, c] = cmd[c]
                log_forces[n_log, c] = F_act[c] * sag if sagging else F_act[c]
            for c in range(n_sig):
                log_sig[n_log, c] = sig[c]
            n_log += 1
        # rotors: truth limits, then the motor lag (exact for a held command)
        tau_m = P.motor_tau
        if clock.phase != lag_phase:  # the lag's factor over one step, once per phase
            lag_phase = clock.phase
            lag = 1.0 - np.exp(-dt / tau_m) if tau_m > 0.0 else 0.0
        f_lo = 0.0 if motors else P.F_min  # stopped motors allowed in demos
        for r in range(4):
            target = F_cmd[r]
            if target < f_lo:
                target = f_lo
            elif target > P.F_max:
                target = P.F_max
            if tau_m > 0.0:
                F_act[r] += lag * (target - F_act[r])
            else:
                F_act[r] = target
        if pulses.shape[0] > 0:  # else ext_B stays zero
            external_wrench(x, k, pulses, ext_B)
        if windy:
            for c in range(3):
                wind_k[c] = wind[i, c]
        if sagging:  # the battery's sag, held over the step
            sag = thrust_factor(sag_full, sag_rate, sag_t0, k * dt)
            for r in range(4):
                F_thrust[r] = F_act[r] * sag
            rk4_inline(x, F_thrust, P, ext_B, wind_k, dt, work)
        else:
            rk4_inline(x, F_act, P, ext_B, wind_k, dt, work)
        clock.step = k + 1
        code = check_flight(x, volume)
        if code != STOP_RUNNING:
            clock.stop = code
        sensor_phase = sensor_phase + 1 if sensor_phase + 1 < sensor_every else 0
        onboard_phase = onboard_phase + 1 if onboard_phase + 1 < onboard_every else 0
        log_phase = log_phase + 1 if log_phase + 1 < log_every else 0
        link_in = link_in + 1 if link_in + 1 < n_link else 0
    return n_log


def compiled_entry(*args: Any) -> Any:
    """The compiled :func:`advance` for the types of ``args``, to be called without the
    dispatcher (None when the loop runs uncompiled or is not compiled for those types).

    The dispatcher types every argument on every call (the named tuples with their record
    arrays: about 12 us, as long as the 14 dynamics steps between two command ticks). A
    flight stepped from Python calls the loop at every tick with arguments of the same
    types, so it resolves the compiled entry once and calls it directly
    (:meth:`lab.sim.flight.Flight.advance`); the entry does no type checks, so it must only
    ever be given arguments of the types it was resolved for.
    """
    overloads = getattr(advance, "overloads", None)
    if not overloads:
        return None
    found = overloads.get(tuple(advance.typeof_pyval(a) for a in args))
    return None if found is None else found.entry_point
