"""The compiled flight loop: truth dynamics, sensors, onboard and position-level controllers.

One call of :func:`advance` flies ``n_steps`` fixed steps of the dynamics (1 kHz by
default). Inside, on their own clocks:

- every ``sensor_every`` steps the motion-capture sensor samples the **truth** and adds the
  pre-drawn noise; the offboard controllers read that sample ``latency_samples`` later;
- at the command rate (70 Hz by default) the position-level controller (the baseline of
  thesis 7.1.1) turns the delayed measurement and the reference into attitude and
  climb-rate commands;
- the commands travel the command link: the vehicle receives each one ``len(cmd_link) - 1``
  steps after it was sent (the Wi-Fi transport delay);
- every ``onboard_every`` steps the onboard controller turns the received commands and the
  fresh sample into rotor forces;
- the rotor forces pass a first-order motor lag (exact for a held command) and the truth is
  advanced by one RK4 step; truth vehicles switch at event steps (payload attached or
  dropped), while the controllers keep their own model.

The flight stops early with a code (:data:`STOP_REASONS`) when the vehicle hits the ground,
approaches the Euler singularity, diverges or produces a non-finite number, or leaves the
flight volume. All state lives in arrays passed in, so a flight can be resumed chunk by
chunk (the browser app does this) and gives bit-identical results however it is chunked.

Everything is compiled with numba and cached on disk. ``NUMBA_DISABLE_JIT=1`` runs the same
code as plain Python (slow, but debuggable).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from lab.control.architectures import l1_outer_step, velocity_tracking
from lab.control.baseline import baseline_step
from lab.control.onboard import onboard_step
from lab.model.dynamics import (
    VP_FMAX,
    VP_FMIN,
    VP_GRAVITY,
    VP_PEND_ATT,
    VP_PEND_AZIMUTH,
    VP_PEND_L,
    VP_PEND_M,
    VP_PEND_SWING,
    VP_TAU_MOTOR,
    rk4_step,
)

# controller stacks
STACK_MOTORS = 0  # fixed rotor forces, no controller (physics demos)
STACK_BASELINE = 1  # onboard + baseline nonlinear controller
STACK_L1 = 2  # onboard + baseline + an L1 architecture (6.2)
STACK_VELOCITY = 3  # onboard + the baseline's velocity loop tracking the reference velocity

# clock array layout (int64)
CLK_STEP = 0  # global step index k (time t = k dt)
CLK_OUTER = 1  # number of position-level updates done
CLK_SAMPLE = 2  # number of sensor samples taken
CLK_STOP = 3  # stop code, STOP_RUNNING while flying
CLK_PHASE = 4  # index of the current truth vehicle
CLK_SIZE = 5

# bounds array layout (float64)
BND_GROUND_Z = 0
BND_XY_MAX = 1
BND_Z_MAX = 2
BND_SPEED_MAX = 3
BND_RATE_MAX = 4
BND_TILT_MAX = 5
BND_SIZE = 6

# number of named internal controller signals logged per sample
N_SIGNALS = 16

STOP_RUNNING = -1
STOP_DONE = 0
STOP_GROUND = 1
STOP_SINGULAR = 2
STOP_NONFINITE = 3
STOP_DIVERGED = 4
STOP_VOLUME = 5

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
}


@njit(cache=True)
def sense(x: np.ndarray, noise: np.ndarray, out: np.ndarray) -> None:
    """Motion-capture output of the truth: position_I, Euler, velocity_I, omega_B, plus noise."""
    phi, th, psi = x[3], x[4], x[5]
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(th), np.sin(th)
    cp, sp = np.cos(psi), np.sin(psi)
    u, v, w = x[6], x[7], x[8]
    # velocity_I = C_IB v_B (columns of C_IB are the rows of C_BI)
    vx = ct * cp * u + (sf * st * cp - cf * sp) * v + (cf * st * cp + sf * sp) * w
    vy = ct * sp * u + (sf * st * sp + cf * cp) * v + (cf * st * sp - sf * cp) * w
    vz = -st * u + sf * ct * v + cf * ct * w
    for i in range(6):
        out[i] = x[i] + noise[i]
    out[5] = (out[5] + np.pi) % (2.0 * np.pi) - np.pi
    out[6] = vx + noise[6]
    out[7] = vy + noise[7]
    out[8] = vz + noise[8]
    for i in range(9, 12):
        out[i] = x[i] + noise[i]


@njit(cache=True)
def external_wrench(x: np.ndarray, k: int, pulses: np.ndarray, ext_B: np.ndarray) -> None:
    """Sum of the active force/torque pulses as a body-frame wrench about O_B.

    A pulse row is [k_start, k_end, F_I (3) N, tau_B (3) N m]; its force acts at O_B.
    """
    for i in range(6):
        ext_B[i] = 0.0
    if pulses.shape[0] == 0:
        return
    phi, th, psi = x[3], x[4], x[5]
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(th), np.sin(th)
    cp, sp = np.cos(psi), np.sin(psi)
    for j in range(pulses.shape[0]):
        if pulses[j, 0] <= k < pulses[j, 1]:
            fx, fy, fz = pulses[j, 2], pulses[j, 3], pulses[j, 4]
            ext_B[0] += ct * cp * fx + ct * sp * fy - st * fz
            ext_B[1] += (sf * st * cp - cf * sp) * fx + (sf * st * sp + cf * cp) * fy + sf * ct * fz
            ext_B[2] += (cf * st * cp + sf * sp) * fx + (cf * st * sp - sf * cp) * fy + cf * ct * fz
            ext_B[3] += pulses[j, 5]
            ext_B[4] += pulses[j, 6]
            ext_B[5] += pulses[j, 7]


@njit(cache=True)
def place_bob(x: np.ndarray, P: np.ndarray) -> None:
    """Hang the bob of ``P``'s suspended payload below its attachment point.

    The bob starts at the string's length from the attachment point, swung by
    ``VP_PEND_SWING`` towards ``VP_PEND_AZIMUTH``, moving with the attachment point.
    """
    if P[VP_PEND_M] <= 0.0 or x.shape[0] < 18:
        return
    phi, th, psi = x[3], x[4], x[5]
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(th), np.sin(th)
    cp, sp = np.cos(psi), np.sin(psi)
    a0, a1, a2 = P[VP_PEND_ATT], P[VP_PEND_ATT + 1], P[VP_PEND_ATT + 2]
    C = np.array(
        [
            [ct * cp, ct * sp, -st],
            [sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct],
            [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct],
        ]
    )  # C_BI
    p, q, r = x[9], x[10], x[11]
    vb = np.array([x[6] + q * a2 - r * a1, x[7] + r * a0 - p * a2, x[8] + p * a1 - q * a0])
    att = np.array([a0, a1, a2])
    L = P[VP_PEND_L]
    sw, az = P[VP_PEND_SWING], P[VP_PEND_AZIMUTH]
    hang = np.array([L * np.sin(sw) * np.cos(az), L * np.sin(sw) * np.sin(az), -L * np.cos(sw)])
    for i in range(3):
        x[12 + i] = x[i] + C[0, i] * att[0] + C[1, i] * att[1] + C[2, i] * att[2] + hang[i]
        x[15 + i] = C[0, i] * vb[0] + C[1, i] * vb[1] + C[2, i] * vb[2]


@njit(cache=True)
def check_flight(x: np.ndarray, bounds: np.ndarray) -> int:
    """The stop code for state ``x`` (STOP_RUNNING if the flight may go on)."""
    for i in range(12):
        if not np.isfinite(x[i]):
            return STOP_NONFINITE
    if abs(x[4]) > bounds[BND_TILT_MAX]:
        return STOP_SINGULAR
    speed2 = x[6] * x[6] + x[7] * x[7] + x[8] * x[8]
    rate2 = x[9] * x[9] + x[10] * x[10] + x[11] * x[11]
    if speed2 > bounds[BND_SPEED_MAX] ** 2 or rate2 > bounds[BND_RATE_MAX] ** 2:
        return STOP_DIVERGED
    if x[2] < bounds[BND_GROUND_Z]:
        return STOP_GROUND
    if abs(x[0]) > bounds[BND_XY_MAX] or abs(x[1]) > bounds[BND_XY_MAX]:
        return STOP_VOLUME
    if x[2] > bounds[BND_Z_MAX]:
        return STOP_VOLUME
    return STOP_RUNNING


@njit(cache=True)
def advance(
    n_steps: int,
    dt: float,
    x: np.ndarray,
    F_cmd: np.ndarray,
    F_act: np.ndarray,
    clock: np.ndarray,
    phases: np.ndarray,
    phase_steps: np.ndarray,
    pulses: np.ndarray,
    model: np.ndarray,
    stack: int,
    onboard_g,  # OnboardKernel
    baseline_g,  # BaselineKernel
    l1_arch: int,
    l1K: np.ndarray,
    l1P: np.ndarray,
    l1S: np.ndarray,
    fixed_forces: np.ndarray,
    sensor_every: int,
    onboard_every: int,
    outer_period: float,
    latency_samples: int,
    ref: np.ndarray,
    noise: np.ndarray,
    meas_buf: np.ndarray,
    ob_state: np.ndarray,
    bl_state: np.ndarray,
    cmd: np.ndarray,
    cmd_link: np.ndarray,
    bounds: np.ndarray,
    log_every: int,
    log_t: np.ndarray,
    log_x: np.ndarray,
    log_meas: np.ndarray,
    log_ref: np.ndarray,
    log_cmd: np.ndarray,
    log_F: np.ndarray,
    log_sig: np.ndarray,
) -> int:
    """Fly ``n_steps`` steps from the state held in the arrays; return the log rows written.

    ``ref`` holds one reference sample per step of this chunk, ``noise`` one noise row per
    sensor sample of this chunk (the first row belongs to sample ``clock[CLK_SAMPLE]``).
    ``meas_buf`` is a ring buffer of the last ``len(meas_buf)`` samples. The flight stops
    early when ``clock[CLK_STOP]`` becomes a stop code.
    """
    work = np.zeros((6, x.shape[0]))
    ext_B = np.zeros(6)
    acc = np.zeros(3)
    sig = np.zeros(N_SIGNALS)
    ref_work = np.zeros(7)
    n_buf = meas_buf.shape[0]
    j0 = clock[CLK_SAMPLE]
    n_log = 0
    onboard_dt = onboard_every * dt
    P = phases[clock[CLK_PHASE]]
    gravity_model = model[VP_GRAVITY]
    for i in range(n_steps):
        if clock[CLK_STOP] != STOP_RUNNING:
            break
        k = clock[CLK_STEP]
        # events: switch the truth vehicle (payload attached / dropped)
        while (
            clock[CLK_PHASE] + 1 < phase_steps.shape[0] and k >= phase_steps[clock[CLK_PHASE] + 1]
        ):
            had_bob = phases[clock[CLK_PHASE], VP_PEND_M] > 0.0
            clock[CLK_PHASE] += 1
            if not had_bob:
                place_bob(x, phases[clock[CLK_PHASE]])
        P = phases[clock[CLK_PHASE]]
        # sensor: sample the truth
        if k % sensor_every == 0:
            j = clock[CLK_SAMPLE]
            sense(x, noise[j - j0], meas_buf[j % n_buf])
            clock[CLK_SAMPLE] = j + 1
        newest = (clock[CLK_SAMPLE] - 1) % n_buf
        delayed_index = clock[CLK_SAMPLE] - 1 - latency_samples
        if delayed_index < 0:
            delayed_index = 0
        delayed = meas_buf[delayed_index % n_buf]
        # position-level controller at the command rate
        if stack != STACK_MOTORS and k >= np.floor(clock[CLK_OUTER] * outer_period + 0.5):
            dt_outer = outer_period * dt
            if stack == STACK_L1:
                l1_outer_step(
                    l1_arch, l1K, l1P, l1S, baseline_g, gravity_model, bl_state, delayed,
                    ref[i], dt_outer, cmd, acc, ref_work, sig,
                )  # fmt: skip
            elif stack == STACK_VELOCITY:
                velocity_tracking(
                    baseline_g, gravity_model, bl_state, delayed, ref[i, 3:6], ref[i, 6],
                    dt_outer, cmd, acc,
                )  # fmt: skip
            else:
                baseline_step(
                    baseline_g, gravity_model, bl_state, delayed, ref[i], dt_outer, cmd, acc
                )
                sig[0], sig[1], sig[2] = acc[0], acc[1], acc[2]
            clock[CLK_OUTER] += 1
        # command link: the vehicle receives the command sent len(cmd_link) - 1 steps ago
        # (hover commands, zeros, until the first one arrives)
        n_link = cmd_link.shape[0]
        for c in range(4):
            cmd_link[k % n_link, c] = cmd[c]
        received = cmd_link[(k + 1) % n_link]
        # onboard controller
        if k % onboard_every == 0:
            if stack == STACK_MOTORS:
                for r in range(4):
                    F_cmd[r] = fixed_forces[r]
            else:
                fresh = meas_buf[newest]
                onboard_step(
                    onboard_g,
                    model,
                    ob_state,
                    received,
                    fresh[3:6],
                    fresh[9:12],
                    fresh[8],
                    onboard_dt,
                    F_cmd,
                )
        # log the state at time t_k
        if k % log_every == 0 and n_log < log_t.shape[0]:
            log_t[n_log] = k * dt
            for c in range(x.shape[0]):
                log_x[n_log, c] = x[c]
            for c in range(12):
                log_meas[n_log, c] = meas_buf[newest, c]
            for c in range(7):
                log_ref[n_log, c] = ref[i, c]
            for c in range(4):
                log_cmd[n_log, c] = cmd[c]
                log_F[n_log, c] = F_act[c]
            for c in range(N_SIGNALS):
                log_sig[n_log, c] = sig[c]
            n_log += 1
        # rotors: truth limits, then the motor lag (exact for a held command)
        tau_m = P[VP_TAU_MOTOR]
        f_lo = 0.0 if stack == STACK_MOTORS else P[VP_FMIN]  # stopped motors allowed in demos
        for r in range(4):
            target = F_cmd[r]
            if target < f_lo:
                target = f_lo
            elif target > P[VP_FMAX]:
                target = P[VP_FMAX]
            if tau_m > 0.0:
                F_act[r] += (1.0 - np.exp(-dt / tau_m)) * (target - F_act[r])
            else:
                F_act[r] = target
        external_wrench(x, k, pulses, ext_B)
        rk4_step(x, F_act, P, ext_B, dt, work)
        clock[CLK_STEP] = k + 1
        code = check_flight(x, bounds)
        if code != STOP_RUNNING:
            clock[CLK_STOP] = code
    return n_log
