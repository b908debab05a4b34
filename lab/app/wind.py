"""Wind in the browser: the Fly tab's wind controls and the wind drawn at the vehicle.

- :class:`WindControls`: a "Wind" folder in the Fly tab with sliders for the steady wind's
  speed [m/s] and direction [deg, where it blows towards] and the turbulence level, and a
  line with the wind at the vehicle now. Each acts through
  :meth:`~lab.app.session.FlightSession.set_wind` (validated by
  :class:`~lab.model.wind.WindParams` first: an impossible wind is a notification and the
  flight goes on in the wind it had);
- :class:`WindArrow`: ``/wind/arrow`` in the scene (F_I), an arrow above the vehicle along
  the air's velocity at it (steady wind plus gusts), 0.1 m per m/s; hidden in calm air.

The session keeps its wind in ``FlightSession.wind``; every flight it starts flies in it
(resets included), and a lesson brings its own.
"""

from __future__ import annotations

import math

import numpy as np
import viser

from lab.app.controls import Actions
from lab.app.session import FlightSession, Snapshot
from lab.model.wind import LEVELS

#: arrow length per m/s of wind [m/(m/s)]
ARROW_SCALE = 0.1
#: the arrow starts this far above the vehicle [m]
ARROW_HEIGHT = 0.3
ARROW_COLOR = (0, 150, 200)
#: the sliders' ranges: speed [m/s] (past the AR.Drone's hold limit of about 4.5 m/s, to see
#: it blown away) and direction [deg]
SPEED_RANGE = (0.0, 8.0, 0.1)
DIRECTION_RANGE = (-180.0, 180.0, 5.0)


def describe(wind: np.ndarray) -> str:
    """'2.3 m/s towards 35 deg (up 0.1 m/s)' for the wind vector ``wind`` [m/s], F_I."""
    horizontal = math.hypot(wind[0], wind[1])
    if horizontal < 1e-9 and abs(wind[2]) < 1e-9:
        return "calm"
    towards = math.degrees(math.atan2(wind[1], wind[0]))
    return f"{horizontal:.1f} m/s towards {towards:.0f} deg (up {wind[2]:+.1f} m/s)"


def arrow_points(position: np.ndarray, wind: np.ndarray) -> np.ndarray:
    """The arrow's start and end (1, 2, 3) [m], F_I: above ``position``, along ``wind``."""
    start = np.asarray(position, dtype=float) + np.array([0.0, 0.0, ARROW_HEIGHT])
    end = start + ARROW_SCALE * np.asarray(wind, dtype=float) + 1e-4
    return np.stack([start, end])[None].astype(np.float32)


class WindArrow:
    """The wind drawn at the vehicle (see the module docstring)."""

    def __init__(self, scene: viser.SceneApi) -> None:
        self.arrow = scene.add_arrows(
            "/wind/arrow",
            arrow_points(np.zeros(3), np.zeros(3)),
            np.array([ARROW_COLOR], dtype=np.uint8),
            shaft_radius=0.008,
            head_radius=0.02,
            head_length=0.05,
            visible=False,
        )

    def show(self, position: np.ndarray, wind: np.ndarray) -> None:
        calm = not np.any(wind)
        if self.arrow.visible == calm:
            self.arrow.visible = not calm
        if not calm:
            self.arrow.points = arrow_points(position, wind)


class WindControls:
    """The Fly tab's "Wind" folder (see the module docstring).

    Args:
        gui: the browser's GUI API (inside the Fly tab).
        actions: the browser's view.
    """

    def __init__(self, gui: viser.GuiApi, actions: Actions) -> None:
        self.actions = actions
        with gui.add_folder("Wind", expand_by_default=False):
            self.now = gui.add_markdown("calm")
            self.speed = gui.add_slider(
                "wind speed [m/s]", *SPEED_RANGE, 0.0, hint="steady wind at the flight height"
            )
            self.direction = gui.add_slider(
                "wind direction [deg]", *DIRECTION_RANGE, 0.0,
                hint="where the wind blows towards, from +x towards +y",
            )  # fmt: skip
            self.turbulence = gui.add_dropdown(
                "turbulence", tuple(LEVELS), hint="Dryden level (docs/wind.md); needs wind > 0"
            )
        self.speed.on_update(lambda e: self._apply(e, speed=float(self.speed.value)))
        self.direction.on_update(lambda e: self._apply(e, direction=float(self.direction.value)))
        # a level replaces a W20 given in numbers (a scenario's w20)
        self.turbulence.on_update(
            lambda e: self._apply(e, turbulence=str(self.turbulence.value), w20=None)
        )

    def _apply(self, event: viser.GuiEvent, **changes: object) -> None:
        if event.client is None:  # set from Python (sync): nothing to apply
            return
        actions = self.actions
        if not actions.run(lambda s: s.set_wind(actions, **changes), "wind"):
            self.sync(actions.session)  # show the wind the flight still flies in

    def show(self, snap: Snapshot) -> None:
        """The wind at the vehicle now."""
        self.now.content = f"at the vehicle: {describe(snap.wind)}"

    def sync(self, session: FlightSession) -> None:
        """Show the session's wind (it was changed elsewhere, or refused)."""
        w = session.wind
        self.speed.value = float(w.speed)
        self.direction.value = (float(w.direction) + 180.0) % 360.0 - 180.0
        self.turbulence.value = w.turbulence
