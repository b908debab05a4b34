"""One browser's view of the lab: its scene, its panels, and the session it shows.

Layout of a browser (all of it per client, so each browser has its own flight):

- the 3D scene in the middle: the vehicle (:mod:`lab.app.scene`), its overlays and the
  ghosts (:mod:`lab.app.overlays`), with a camera that follows (optional);
- the control panel docked on the right, tabs **Fly** (:class:`~lab.app.controls.FlyTab`),
  **Vehicle** (:class:`~lab.app.controls.VehicleTab`), **L1**
  (:class:`~lab.app.tuning.L1Tab`) and **Lesson** (:class:`~lab.app.lessons.LessonTab`);
- a panel docked on the left, tabs **Plots** (:class:`~lab.app.panels.LivePlots`) and
  **Analysis** (:class:`~lab.app.analysis_panel.AnalysisPanel`).

:meth:`ClientView.refresh` is called by the lab's display thread; it draws the pose every
tick and the plots, trails and text every ``plot_every`` ticks. GUI callbacks run in
viser's pool and act on the session through :meth:`ClientView.run`.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections.abc import Callable
from concurrent.futures import Executor
from typing import Protocol

import numpy as np
import viser

from lab.analysis.load_limits import LoadLimitMap, hover_feasibility
from lab.app.analysis_panel import AnalysisPanel
from lab.app.controls import FlyTab, VehicleTab
from lab.app.estimates import EstimatedCG
from lab.app.lessons import LessonTab
from lab.app.overlays import VehicleOverlays
from lab.app.panels import PLOT_POINTS, LivePlots
from lab.app.scene import QuadGeometry, QuadScene
from lab.app.session import FlightSession, Snapshot
from lab.app.tuning import L1Tab
from lab.control.architectures import L1Config
from lab.model.errors import ParameterError
from lab.model.rotation import euler_to_quaternion_wxyz


class Presenter(Protocol):
    """What a view needs of the lab (``lab.app.server.LabApp``): presenter mode."""

    def present(self, view: ClientView, on: bool) -> None: ...


#: trail points drawn per trail
TRAIL_POINTS = 120
#: camera: offset from the vehicle when a browser connects [m] (inertial)
CAMERA_OFFSET = np.array([1.25, -1.75, 0.75])
#: the camera moves when the vehicle moved more than this since the last move [m]
FOLLOW_DEADBAND = 0.01
#: the camera backs off by this factor while ghosts fly beside the vehicle
GHOST_ZOOM = 1.35
#: widths of the docked panels [px]
CONTROL_WIDTH = 340
PLOTS_WIDTH = 380
#: the load-limit map is redrawn at most this often [s]
LOAD_MAP_PERIOD = 0.5
#: identical notifications within this time are shown once [s]
NOTIFY_DEDUP = 2.0


class ClientView:
    """The scene and GUI of one browser, bound to a session (its own, or the presenter's).

    Args:
        app: the lab (presenter mode, shared resources).
        client: the browser.
        session: the session to show first.
        geometry: the drawn vehicle.
        plants: A(s) by axis for the analysis tab.
        load_map: the load-limit map of the airframe.
        jobs: worker threads for slow work.
        lesson: the lesson to preselect.
    """

    def __init__(
        self,
        app: Presenter,
        client: viser.ClientHandle,
        session: FlightSession,
        geometry: QuadGeometry,
        plants: dict[int, object],
        load_map: LoadLimitMap,
        jobs: Executor,
        lesson: str | None = None,
    ) -> None:
        self.app = app
        self.client = client
        self._session = session
        self.closed = False
        self._lock = threading.RLock()  # a change may be drawn from inside a redraw
        self._version = -1
        self._epoch = -1
        self._last_t: float | None = None
        self._follow_at: np.ndarray | None = None
        self._ghosts_followed = 0
        self._load_at = 0.0
        self._load_dirty = True
        self._notified: dict[str, float] = {}
        self._controller = session.controller
        self.frames = 0
        airframe = session.airframe
        rot = airframe.rotor
        pos = session.flight.x[:3]
        self.quad = QuadScene(client.scene, client.atomic, geometry, position=pos)
        self.overlays = VehicleOverlays(
            client.scene, geometry, rot.F_min, rot.F_max, trail_points=TRAIL_POINTS
        )
        self.estimated_cg = EstimatedCG(client.scene)
        gui = client.gui
        with client.atomic():
            main = gui.add_tab_group()
            with main.add_tab("Fly", viser.Icon.DRONE):
                self.fly = FlyTab(gui, self, lambda on: app.present(self, on))
            with main.add_tab("Vehicle", viser.Icon.BOX):
                self.vehicle = VehicleTab(gui, self, airframe)
            with main.add_tab("L1", viser.Icon.ADJUSTMENTS):
                self.tuning = L1Tab(gui, self, self._tuned)
            with main.add_tab("Lesson", viser.Icon.SCHOOL):
                self.lessons = LessonTab(gui, self, jobs, lesson)
            self.panel = gui.add_panel()
            with self.panel.add_tab("Plots", viser.Icon.CHART_LINE):
                self.plots = LivePlots(gui, rot.F_min, rot.F_max, session.controller)
            with self.panel.add_tab("Analysis", viser.Icon.WAVE_SINE):
                self.analysis = AnalysisPanel(
                    gui, airframe, plants, load_map, jobs, self._observability_point
                )
        gui.main_panel.dock_right()
        gui.main_panel.set_width(CONTROL_WIDTH)
        self.panel.dock_left()
        self.panel.set_width(PLOTS_WIDTH)
        self._place_camera(pos)
        self.sync_settings()

    # ------------------------------------------------------------------ binding
    @property
    def session(self) -> FlightSession:
        """The session this browser shows and controls now."""
        return self._session

    def bind(self, session: FlightSession) -> None:
        """Show (and control) another session: the presenter's, or this browser's own."""
        with self._lock:
            self._session = session
            self._version = -1
            self._epoch = -1
            self._last_t = None
            self._load_dirty = True

    # ------------------------------------------------------------------ actions
    def run(self, action: Callable[[FlightSession], object], what: str) -> bool:
        """Apply ``action`` to the session; an impossible value becomes a notification.

        Returns:
            Whether the change was applied.
        """
        try:
            action(self.session)
        except ParameterError as exc:
            self.notify(
                f"Not applied: {what}",
                f"{exc}. The flight goes on unchanged.",
                "red",
            )
            return False
        except Exception as exc:  # a bug must not take the browser's callbacks down silently
            traceback.print_exc()
            self.notify(f"Error: {what}", repr(exc), "red")
            return False
        self.show_change()
        return True

    def show_change(self) -> None:
        """Draw what an applied change altered (vehicle, payloads, status) at once, instead
        of at the display thread's next tick, which with many browsers can be 100 ms away."""
        with self._lock:
            if self.closed:
                return
            snap = self.session.snapshot()
            if snap.version != self._version:
                self._version = snap.version
                self._structure(snap)
            self.fly.show(snap)

    def notify(self, title: str, body: str, color: str = "blue") -> None:
        """A notification in this browser (identical ones within 2 s are shown once)."""
        now = time.monotonic()
        key = title + body
        if now - self._notified.get(key, -1e9) < NOTIFY_DEDUP:
            return
        self._notified = {k: t for k, t in self._notified.items() if now - t < NOTIFY_DEDUP}
        self._notified[key] = now
        if not self.closed:
            self.client.add_notification(
                title, body, auto_close_seconds=10.0, color=color, with_close_button=True
            )

    def _tuned(self, architecture: str, config: L1Config) -> None:
        if architecture == "velocity":
            self.analysis.set_tuning(config, self.session.flight.scenario.controller)

    def _observability_point(self) -> tuple[np.ndarray, object]:
        s = self.session
        with s.lock:
            return s.flight.x[:12].copy(), s.flight.truth_now()

    def sync_settings(self) -> None:
        """Show the session's settings in every control (after a change made elsewhere)."""
        s = self.session
        with s.lock:
            self._epoch = s.settings_epoch
            self.fly.sync(s)
            self.vehicle.sync(s)
            self.tuning.follow_controller(s.controller)
            self.tuning.populate(s)
            self.analysis.set_tuning(s.l1_configs["velocity"], s.flight.scenario.controller)

    # ------------------------------------------------------------------ camera
    def _place_camera(self, target: np.ndarray) -> None:
        cam = self.client.camera
        cam.position = tuple(float(v) for v in target + CAMERA_OFFSET)
        cam.look_at = tuple(float(v) for v in target)
        self._follow_at = np.array(target, dtype=float)

    def _follow(self, target: np.ndarray) -> None:
        """Keep the camera's offset from the vehicle (the user may orbit and zoom), moving it
        with the vehicle; back off when ghosts fly beside it and come closer when they go."""
        if not self.fly.follow.value:
            self._follow_at = None
            return
        n_ghosts = len(self.overlays.lanes)
        target = target + self.overlays.centre_offset
        zoom = 1.0
        if (n_ghosts > 0) != (self._ghosts_followed > 0):
            zoom = GHOST_ZOOM if n_ghosts > 0 else 1.0 / GHOST_ZOOM
            self._ghosts_followed = n_ghosts
        elif (
            self._follow_at is not None
            and float(np.linalg.norm(target - self._follow_at)) <= FOLLOW_DEADBAND
        ):
            return
        cam = self.client.camera
        offset = (np.asarray(cam.position) - np.asarray(cam.look_at)) * zoom
        with self.client.atomic():
            cam.position = tuple(float(v) for v in target + offset)
            cam.look_at = tuple(float(v) for v in target)
        self._follow_at = target.copy()

    # ------------------------------------------------------------------ drawing
    def refresh(self, frame: int, plot: bool) -> None:
        """Draw one display frame (and, if ``plot``, the slower parts)."""
        with self._lock:
            if self.closed:
                return
            s = self.session
            snap = s.snapshot()
            dt = 0.0 if self._last_t is None else max(0.0, snap.t - self._last_t)
            self._last_t = snap.t
            if snap.version != self._version:
                self._version = snap.version
                self._structure(snap)
            x = snap.x
            wxyz = euler_to_quaternion_wxyz(x[3], x[4], x[5])
            with self.client.atomic():
                self.quad.set_pose(x[:3], wxyz)
                self.quad.spin(snap.forces, dt)
                self.quad.set_reference(snap.reference)
                self.overlays.set_thrust(snap.forces)
                self.overlays.set_pendulum(snap.pendulum, x)
                self.overlays.set_ghosts(snap.ghosts, snap.reference)
            self.frames += 1
            if not plot:
                return
            grid, values = s.plot_window(frame, PLOT_POINTS)
            self.plots.update(grid, values, snap.controller)
            self.overlays.set_trails(s.trails(TRAIL_POINTS))
            self.fly.show(snap)
            self.lessons.show(snap, s)
            self.vehicle.estimates.show(snap)
            self.estimated_cg.set(snap.estimate)  # type: ignore[arg-type]
            self._follow(np.asarray(x[:3], dtype=float))
            if s.settings_epoch != self._epoch and s.settings_source is not self:
                self.sync_settings()
            self._epoch = s.settings_epoch
            now = time.monotonic()
            if self._load_dirty and now - self._load_at > LOAD_MAP_PERIOD:
                self._load_dirty = False
                self._load_at = now
                self.analysis.set_truth(snap.truth)

    def _structure(self, snap: Snapshot) -> None:
        """Redraw what changes rarely: CG, ellipsoid, payloads, readout, load-map marker."""
        self.overlays.set_truth(snap.truth, snap.controller)
        self.overlays.set_payloads(snap.payloads)
        if snap.controller != self._controller:
            self._controller = snap.controller
            self.tuning.follow_controller(snap.controller)
            self.analysis.set_tuning(self.session.l1_configs["velocity"], snap.controller)
        feas = hover_feasibility(snap.truth, self.session.airframe.rotor)
        self.vehicle.show(snap, feas.message)
        self._load_dirty = True

    def close(self) -> None:
        """Stop drawing (the browser has gone)."""
        with self._lock:
            self.closed = True
