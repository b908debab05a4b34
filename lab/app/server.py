"""The browser lab: a viser server that flies one flight in real time and shows it.

:class:`LabApp` builds the 3D scene (:mod:`lab.app.scene`) and the GUI (Play / Pause /
Reset, a status line and a live uPlot of position vs reference), and runs a simulation
thread. Each display tick (~50 Hz) the thread advances the :class:`~lab.sim.flight.Flight`
by the wall-clock time elapsed while playing, then pushes the pose, the rotor spin and the
reference to the browsers. A lock keeps the GUI callbacks (run in viser's thread pool, or
in the caller's thread when Python sets a value; viser-notes P16) and the thread apart.

Run it with :func:`serve` (``l1lab serve``), or in Python::

    app = LabApp(port=0)
    print(app.url)
    ...
    app.stop()
"""

from __future__ import annotations

import math
import signal
import threading
import time
import traceback
from collections import deque

import numpy as np
import viser
import viser.uplot

from lab.app.scene import QuadScene
from lab.model.rotation import euler_to_quaternion_wxyz
from lab.sim.flight import Flight
from lab.sim.kernel import STOP_REASONS
from lab.sim.reference import Steps
from lab.sim.scenario import Scenario

#: display updates per wall-clock second [Hz]
DISPLAY_HZ = 50.0
#: live plot updates per wall-clock second [Hz] (the browser coalesces faster pushes anyway)
PLOT_HZ = 10.0
#: time span of the live plot [s], and its number of points
PLOT_SPAN = 10.0
PLOT_POINTS = 500
#: largest simulated stretch flown in one tick [s]: after a stall the flight slows down
#: instead of jumping ahead
MAX_CATCH_UP = 0.1
#: how long the stop reason of a stopped flight is shown before the automatic reset [s]
RESTART_DELAY = 2.0


def hover_step_scenario() -> Scenario:
    """Hover at (0, 0, 1) m, then a 1 m step in x at t = 3 s, baseline controller, 1 h."""
    return Scenario(
        name="hover-step",
        reference=Steps(start=(0.0, 0.0, 1.0), times=(3.0,), positions=((1.0, 0.0, 1.0),)),
        duration=3600.0,
        description="Hover at 1 m, then a 1 m step forward in x at t = 3 s.",
    )


class LabApp:
    """The lab's viser server, scene, GUI and real-time simulation thread.

    Args:
        host: interface to bind (default loopback only; use "0.0.0.0" for a classroom).
        port: TCP port; 0 lets the OS choose. viser moves on to the next port if it is busy,
            so read :attr:`port` (viser-notes P5).
        verbose: print viser's log lines and the app's messages.
        scenario: what to fly (default :func:`hover_step_scenario`).

    Attributes:
        server: the viser server.
        flight: the flight being flown (read it under :attr:`lock`).
        scene: the 3D quadrotor.
        frames: display frames pushed so far.
        resets: flights reset so far (button or automatic after a stop).
        last_stop_reason: why the last flight stopped, or None.
        error: the exception that ended the simulation thread, or None.
        lock: guards the flight and the play state.
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 8080,
        verbose: bool = True,
        *,
        scenario: Scenario | None = None,
    ) -> None:
        self.verbose = verbose
        self.scenario = scenario if scenario is not None else hover_step_scenario()
        self.lock = threading.RLock()
        self.flight = Flight(self.scenario, keep_logs=False)
        self.flight.advance(self.flight.dt)  # compile / load the loop before serving
        self.flight.reset_state()
        self._playing = True
        self.frames = 0
        self.resets = 0
        self.last_stop_reason: str | None = None
        self.error: Exception | None = None
        self._debt = 0.0  # wall-clock time not yet flown [s]
        self._stopped_since: float | None = None
        self._stop_event = threading.Event()
        self._history: deque[np.ndarray] = deque(maxlen=int(1.5 * PLOT_SPAN * DISPLAY_HZ))
        self._plot_grid = np.linspace(-PLOT_SPAN, 0.0, PLOT_POINTS)

        self._record()

        self.server = viser.ViserServer(host=host, port=port, verbose=verbose)
        try:
            self.server.scene.set_up_direction("+z")
            # from the right-hand side (-y), a little behind and above; the whole 1 m step
            # in x stays left of the control panel
            cam = self.server.initial_camera
            cam.fov = math.radians(50.0)
            cam.position = (0.02, -1.86, 1.63)
            cam.look_at = (0.68, -0.1, 0.95)
            self.scene = QuadScene(self.server, position=self.flight.x[:3])
            self._build_gui()
        except BaseException:
            self.server.stop()
            raise
        self._thread = threading.Thread(target=self._run, name="l1lab-sim", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ public
    @property
    def port(self) -> int:
        """The bound TCP port (the one asked for may have been busy)."""
        return self.server.get_port()

    @property
    def host(self) -> str:
        """The bound host."""
        return self.server.get_host()

    @property
    def url(self) -> str:
        """http://host:port of the lab."""
        host = self.host
        host = "127.0.0.1" if host in ("0.0.0.0", "") else host
        return f"http://{host}:{self.port}"

    @property
    def playing(self) -> bool:
        """Whether simulated time advances."""
        return self._playing

    def play(self) -> None:
        """Let simulated time advance (in step with the wall clock)."""
        with self.lock:
            self._playing = True
            self._debt = 0.0
        self._sync_buttons()

    def pause(self) -> None:
        """Freeze simulated time (the display keeps being refreshed)."""
        with self.lock:
            self._playing = False
            self._debt = 0.0
        self._sync_buttons()

    def reset(self) -> None:
        """Put the flight back at t = 0 (the play state is kept)."""
        with self.lock:
            self._reset_locked()

    def stop(self) -> None:
        """Stop the simulation thread, then the server. Safe to call twice."""
        self._stop_event.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=5.0)
        self.server.stop()

    # ------------------------------------------------------------------ GUI
    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.configure_theme(show_share_button=False)
        desc = self.scenario.description or self.scenario.name
        gui.add_markdown(f"**L1 lab** - {desc}")
        with gui.add_folder("Flight"):
            self.play_button = gui.add_button(
                "Play", icon=viser.Icon.PLAYER_PLAY, disabled=True, hint="Let time run"
            )
            self.pause_button = gui.add_button(
                "Pause", icon=viser.Icon.PLAYER_PAUSE, hint="Freeze simulated time"
            )
            self.reset_button = gui.add_button(
                "Reset", icon=viser.Icon.REFRESH, hint="Back to t = 0"
            )
            self.status = gui.add_markdown(self._status_text())
        self.play_button.on_click(lambda _: self.play())
        self.pause_button.on_click(lambda _: self.pause())
        self.reset_button.on_click(lambda _: self.reset())
        with gui.add_folder("Position vs reference"):
            self.plot = gui.add_uplot(
                self._plot_data(),
                (
                    viser.uplot.Series(label="t - now [s]"),
                    viser.uplot.Series(label="x [m]", stroke="#d62728", width=2),
                    viser.uplot.Series(label="x_des", stroke="#d62728", width=1, dash=[6, 4]),
                    viser.uplot.Series(label="z [m]", stroke="#1f77b4", width=2),
                    viser.uplot.Series(label="z_des", stroke="#1f77b4", width=1, dash=[6, 4]),
                ),
                title="position vs reference",
                scales={
                    "x": viser.uplot.Scale(time=False),
                    "y": viser.uplot.Scale(range=(-0.6, 2.1)),
                },
                axes=(viser.uplot.Axis(), viser.uplot.Axis(size=60)),
                aspect=1.4,
            )

    def _sync_buttons(self) -> None:
        playing = self._playing
        self.play_button.disabled = playing
        self.pause_button.disabled = not playing

    def _status_text(self) -> str:
        f = self.flight
        if f.running:
            state = "flying" if self._playing else "paused"
            text = f"t = {f.t:6.1f} s - **{state}**"
        else:
            reason = STOP_REASONS.get(f.stop_code, "stopped")
            text = f"t = {f.t:6.1f} s - **stopped**: {reason}. Restarting..."
        if self.last_stop_reason is not None and f.running:
            text += f"\n\nlast flight: {self.last_stop_reason}"
        return text

    # ------------------------------------------------------------------ sim
    def _reset_locked(self) -> None:
        self.flight.reset_state()
        self._debt = 0.0
        self._stopped_since = None
        self.resets += 1
        self._history.clear()
        self._record()

    def _record(self) -> None:
        """Append (t, position_I, r_des) of now to the plot history."""
        f = self.flight
        ref = self.scenario.reference.sample(np.array([f.t]))[0]
        self._history.append(np.concatenate([[f.t], f.x[:3], ref[:3]]))

    def _plot_data(self) -> tuple[np.ndarray, ...]:
        """The last PLOT_SPAN seconds resampled on a fixed grid relative to now (P7, P8)."""
        h = np.array(self._history)
        t = h[:, 0]
        grid = t[-1] + self._plot_grid
        # before the first sample the history is held (the buffer is "pre-filled")
        return (
            self._plot_grid.copy(),
            np.interp(grid, t, h[:, 1]),
            np.interp(grid, t, h[:, 4]),
            np.interp(grid, t, h[:, 3]),
            np.interp(grid, t, h[:, 6]),
        )

    def _tick(self, elapsed: float, now: float) -> float:
        """Fly the elapsed wall-clock time if playing; return the simulated time flown [s]."""
        f = self.flight
        flown = 0.0
        if f.running:
            if self._playing:
                self._debt = min(self._debt + elapsed, MAX_CATCH_UP)
                n = f.advance(self._debt)
                flown = n * f.dt
                self._debt -= flown
                if flown > 0.0:
                    self._record()
        if not f.running:
            if self._stopped_since is None:
                self._stopped_since = now
                self.last_stop_reason = STOP_REASONS.get(f.stop_code, "stopped")
                if self.verbose:
                    print(f"(l1lab) flight stopped at t = {f.t:.2f} s: {self.last_stop_reason}")
            elif now - self._stopped_since >= RESTART_DELAY:
                self._reset_locked()
        return flown

    def _run(self) -> None:
        try:
            self._loop()
        except Exception as exc:  # keep the server up and say why the display froze
            traceback.print_exc()
            self.error = exc
            self.status.content = f"**simulation thread failed**: {exc!r}"

    def _loop(self) -> None:
        period = 1.0 / DISPLAY_HZ
        plot_every = max(1, round(DISPLAY_HZ / PLOT_HZ))
        last = time.perf_counter()
        next_tick = last
        while not self._stop_event.is_set():
            now = time.perf_counter()
            elapsed, last = now - last, now
            with self.lock:
                flown = self._tick(elapsed, now)
                x = self.flight.x.copy()
                forces = self.flight.F_act.copy()
                ref = self.scenario.reference.sample(np.array([self.flight.t]))[0]
                push_plot = self.frames % plot_every == 0
                plot = self._plot_data() if push_plot else None
                status = self._status_text() if push_plot else None
            wxyz = euler_to_quaternion_wxyz(x[3], x[4], x[5])
            self.scene.update(x[:3], wxyz, forces, flown, reference=ref[:3])
            if plot is not None:
                self.plot.data = plot
                self.status.content = status
            self.frames += 1
            next_tick += period
            delay = next_tick - time.perf_counter()
            if delay < 0.0:
                next_tick = time.perf_counter()
                delay = 0.0
            self._stop_event.wait(delay)


def serve(host: str = "127.0.0.1", port: int = 8080) -> None:
    """Run the lab until Ctrl-C, then stop it cleanly.

    Args:
        host: interface to bind ("0.0.0.0" to let other machines connect).
        port: TCP port (the next free one is taken if it is busy).
    """
    app = LabApp(host=host, port=port)
    print(f"l1lab is serving at http://{host}:{app.port}")
    if threading.current_thread() is threading.main_thread():
        # a service manager's SIGTERM stops the lab as cleanly as Ctrl-C
        signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        print("\n(l1lab) stopping")
    finally:
        app.stop()
