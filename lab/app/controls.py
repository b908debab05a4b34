"""The live controls of one browser: the Fly tab and the Vehicle tab.

Every control acts on the browser's :class:`~lab.app.session.FlightSession` through
:meth:`Actions.run`, which hands an impossible value's
:class:`~lab.model.errors.ParameterError` to a notification (the core's reason, and that the
flight goes on unchanged). Callbacks triggered by Python-side assignments (``event.client``
is None; docs/viser-notes.md §12) are ignored: they come from :meth:`FlyTab.sync` and
:meth:`VehicleTab.sync`, which show the session's values after someone else changed them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np
import viser

from lab.app.estimates import EstimatesPanel
from lab.app.references import REFERENCE_KINDS
from lab.app.session import LIVE_CONTROLLERS, SPEEDS, FlightSession, Snapshot
from lab.app.vehicle import (
    ENTRY_NAMES,
    PAYLOAD_PRESETS,
    inertia_entries,
    principal_angles,
    with_cg,
    with_entries,
    with_mass,
    with_principal,
)
from lab.control.onboard import OnboardParams
from lab.model.airframe import Airframe

#: GUI inertia unit: 1e-3 kg m^2
INERTIA_UNIT = 1e-3
SPEED_LABELS = tuple(f"x{s:g}" for s in SPEEDS)
INERTIA_MODES = ("six entries", "principal moments and axes")
CUSTOM_POSITION = "custom position"


class Actions(Protocol):
    """What a tab needs from its browser's view."""

    @property
    def session(self) -> FlightSession: ...

    def run(self, action: Callable[[FlightSession], object], what: str) -> bool: ...

    def notify(self, title: str, body: str, color: str = "blue") -> None: ...


#: the Vehicle tab's response sliders: label, range, step, hint (docs/vehicle-response.md §8)
RESPONSE_SLIDERS = {
    "command_delay": (
        "command delay [s]", 0.0, 0.2, 0.005,
        "Wi-Fi transport delay of every command (tum_ardrone: 50-100 ms)",
    ),
    "att_cmd_tau": (
        "tilt lag [s]", 0.0, 0.15, 0.005,
        "first-order lag on the roll and pitch commands (tilt 63 % in 0.10-0.14 s measured)",
    ),
    "climb_cmd_tau": (
        "climb lag [s]", 0.0, 0.8, 0.01,
        "first-order lag on the climb-rate command (sources: climb 63 % in 0.2-1.2 s)",
    ),
    "descent_gain": (
        "descent gain [-]", 1.0, 2.0, 0.05,
        "descent commands count this many times (tum_ardrone's model: 2)",
    ),
}  # fmt: skip


def _from_browser(event: viser.GuiEvent) -> bool:
    return event.client is not None


def on_click_run(
    button: viser.GuiButtonHandle,
    actions: Actions,
    action: Callable[[FlightSession], object],
    what: str,
) -> None:
    """Apply ``action`` to the browser's session when the user clicks ``button``."""
    button.on_click(lambda e: _from_browser(e) and actions.run(action, what))


def _vec(v: object) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=float).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


class FlyTab:
    """Play / pause / reset, speed, camera, controller, reference, push, presenter mode.

    Args:
        gui: the browser's GUI API (inside the tab).
        actions: the browser's view.
        present: called with True ("present my flight") or False ("stop presenting").
    """

    def __init__(
        self, gui: viser.GuiApi, actions: Actions, present: Callable[[bool], None]
    ) -> None:
        self.actions = actions
        self.status = gui.add_markdown("starting...")
        self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, disabled=True)
        self.pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
        self.reset = gui.add_button("Reset", icon=viser.Icon.REFRESH, hint="Back to t = 0")
        self.speed = gui.add_dropdown("speed", SPEED_LABELS, initial_value="x1")
        self.follow = gui.add_checkbox("camera follows", True, hint="Keep the vehicle in view")
        self.controller = gui.add_dropdown(
            "controller", LIVE_CONTROLLERS, initial_value="l1_velocity"
        )
        with gui.add_folder("Reference"):
            self.reference = gui.add_dropdown("reference", REFERENCE_KINDS)
            self.hover = gui.add_vector3("hover point [m]", (0.0, 0.0, 1.0), step=0.05)
            self.step = gui.add_vector3("step [m]", (1.0, 0.0, 0.0), step=0.05)
            self.fly_reference = gui.add_button("Fly this reference", icon=viser.Icon.ROUTE)
        with gui.add_folder("Push", expand_by_default=False):
            self.push_force = gui.add_vector3("push force [N]", (1.5, 0.0, 0.0), step=0.1)
            self.push_duration = gui.add_number("push duration [s]", 0.2, step=0.05)
            self.push_button = gui.add_button("Push", icon=viser.Icon.HAND_FINGER)
        with gui.add_folder("Classroom", expand_by_default=False):
            self.mode = gui.add_markdown("Your own flight.")
            self.present = gui.add_button("Present my flight to everyone")
            self.unpresent = gui.add_button("Stop presenting", visible=False)

        on_click_run(self.play, actions, lambda s: s.play(), "play")
        on_click_run(self.pause, actions, lambda s: s.pause(), "pause")
        on_click_run(self.reset, actions, lambda s: s.reset(), "reset")

        @self.speed.on_update
        def _(event: viser.GuiEvent) -> None:
            if _from_browser(event):
                speed = SPEEDS[SPEED_LABELS.index(self.speed.value)]
                actions.run(lambda s: s.set_speed(speed, source=actions), "speed")

        @self.controller.on_update
        def _(event: viser.GuiEvent) -> None:
            if _from_browser(event):
                name = self.controller.value
                actions.run(lambda s: s.set_controller(name, source=actions), "controller")

        @self.fly_reference.on_click
        def _(event: viser.GuiEvent) -> None:
            if _from_browser(event):
                kind, hover, step = self.reference.value, self.hover.value, self.step.value
                actions.run(lambda s: s.set_reference(kind, hover, step, actions), "reference")

        @self.push_button.on_click
        def _(event: viser.GuiEvent) -> None:
            if _from_browser(event):
                force, duration = _vec(self.push_force.value), float(self.push_duration.value)
                actions.run(lambda s: s.push(force, duration), "push")

        self.present.on_click(lambda e: _from_browser(e) and present(True))
        self.unpresent.on_click(lambda e: _from_browser(e) and present(False))

    def show(self, snap: Snapshot) -> None:
        """Status line and the play / pause buttons' state."""
        self.status.content = snap.status
        self.play.disabled = snap.playing
        self.pause.disabled = not snap.playing

    def show_mode(self, text: str, presenting: bool) -> None:
        """The classroom mode line and which presenter button is offered."""
        self.mode.content = text
        self.present.visible = not presenting
        self.unpresent.visible = presenting

    def sync(self, s: FlightSession) -> None:
        """Show the session's settings (they were changed elsewhere)."""
        self.speed.value = SPEED_LABELS[SPEEDS.index(s.speed)]
        self.controller.value = s.controller
        self.reference.value = s.reference_kind
        self.hover.value = s.hover
        self.step.value = s.step


class VehicleTab:
    """The true vehicle: mass, CG, inertia (six entries or principal), payloads.

    Args:
        gui: the browser's GUI API (inside the tab).
        actions: the browser's view.
        airframe: the flown airframe (its legs are the payload attachment points).
    """

    def __init__(self, gui: viser.GuiApi, actions: Actions, airframe: Airframe) -> None:
        self.actions = actions
        self.airframe = airframe
        base = airframe.mass
        self.readout = gui.add_markdown("")
        self.mass = gui.add_slider(
            "mass [kg]", 0.1, 1.2, 0.001, float(base.m), hint="bare vehicle, without payloads"
        )
        self.cg = gui.add_vector3(
            "CG offset r_off [m]", _vec(base.r_off), step=0.001, hint="body frame, from O_B"
        )
        with gui.add_folder("Inertia about the CG"):
            self.inertia_mode = gui.add_dropdown("inertia given as", INERTIA_MODES)
            self.entries = [
                gui.add_number(f"{n} [1e-3 kg m^2]", 0.0, step=0.01) for n in ENTRY_NAMES
            ]
            self.moments = gui.add_vector3(
                "principal moments [1e-3 kg m^2]", (0.0, 0.0, 0.0), step=0.01, visible=False
            )
            self.angles = gui.add_vector3(
                "principal axes roll, pitch, yaw [deg]", (0.0, 0.0, 0.0), step=1.0, visible=False
            )
            self.apply_inertia = gui.add_button("Apply inertia", icon=viser.Icon.CHECK)
        with gui.add_folder("Payload"):
            self.kind = gui.add_dropdown("payload", tuple(PAYLOAD_PRESETS))
            self.p_mass = gui.add_number("payload mass [kg]", 0.063, step=0.001)
            self.leg = gui.add_dropdown("attach at", (*sorted(airframe.legs), CUSTOM_POSITION))
            self.p_position = gui.add_vector3(
                "payload position [m]", (0.0, 0.0, 0.0), step=0.005, hint="body frame"
            )
            self.p_size = gui.add_vector3("payload size [m]", (0.0, 0.0, 0.0), step=0.005)
            self.p_length = gui.add_number("string length [m]", 0.55, step=0.01, visible=False)
            self.attach = gui.add_button("Attach payload", icon=viser.Icon.PLUS)
            self.attached = gui.add_dropdown("attached payloads", ("(none)",))
            self.detach = gui.add_button("Detach", icon=viser.Icon.MINUS)
        self.estimates = EstimatesPanel(gui, actions.run)
        with gui.add_folder("Response to commands (estimates)", expand_by_default=False):
            self.response = {
                key: gui.add_slider(label, lo, hi, step, getattr(OnboardParams(), key), hint=hint)
                for key, (label, lo, hi, step, hint) in RESPONSE_SLIDERS.items()
            }
        self._fill_inertia(base)
        self._preset("clamp")
        for key, slider in self.response.items():
            slider.on_update(self._response_changer(key, slider))

        @self.mass.on_update
        def _(event: viser.GuiEvent) -> None:
            if _from_browser(event):
                m = float(self.mass.value)
                actions.run(lambda s: s.set_base(with_mass(s.base, m), actions), "mass")

        @self.cg.on_update
        def _(event: viser.GuiEvent) -> None:
            if _from_browser(event):
                r = _vec(self.cg.value)
                actions.run(lambda s: s.set_base(with_cg(s.base, r), actions), "CG offset")

        @self.inertia_mode.on_update
        def _(_: viser.GuiEvent) -> None:
            six = self.inertia_mode.value == INERTIA_MODES[0]
            for h in self.entries:
                h.visible = six
            self.moments.visible = not six
            self.angles.visible = not six

        @self.apply_inertia.on_click
        def _(event: viser.GuiEvent) -> None:
            if not _from_browser(event):
                return
            if self.inertia_mode.value == INERTIA_MODES[0]:
                vals = [float(h.value) * INERTIA_UNIT for h in self.entries]
                actions.run(lambda s: s.set_base(with_entries(s.base, vals), actions), "inertia")
            else:
                moments = [v * INERTIA_UNIT for v in _vec(self.moments.value)]
                angles = _vec(self.angles.value)
                actions.run(
                    lambda s: s.set_base(with_principal(s.base, moments, angles), actions),
                    "inertia",
                )

        @self.kind.on_update
        def _(_: viser.GuiEvent) -> None:
            self._preset(self.kind.value)

        @self.leg.on_update
        def _(_: viser.GuiEvent) -> None:
            if self.leg.value in self.airframe.legs:
                self.p_position.value = _vec(self.airframe.leg(self.leg.value))

        @self.attach.on_click
        def _(event: viser.GuiEvent) -> None:
            if not _from_browser(event):
                return
            kind = self.kind.value
            args = (
                float(self.p_mass.value),
                _vec(self.p_position.value),
                _vec(self.p_size.value),
                float(self.p_length.value),
            )
            actions.run(lambda s: s.attach(kind, *args, source=actions), f"attach {kind}")

        @self.detach.on_click
        def _(event: viser.GuiEvent) -> None:
            if _from_browser(event) and self.attached.value != "(none)":
                name = self.attached.value
                actions.run(lambda s: s.detach(name, source=actions), f"detach {name}")

    def _preset(self, kind: str) -> None:
        p = PAYLOAD_PRESETS[kind]
        self.p_mass.value = p.mass
        self.leg.value = p.leg if p.leg else CUSTOM_POSITION
        self.p_position.value = _vec(self.airframe.leg(p.leg) if p.leg else p.position)
        self.p_size.value = p.size
        self.p_length.value = p.length if p.length > 0 else 0.55
        self.p_length.visible = p.length > 0
        self.p_size.visible = p.length <= 0

    def _fill_inertia(self, base: object) -> None:
        for h, v in zip(self.entries, inertia_entries(base), strict=True):  # type: ignore[arg-type]
            h.value = round(v / INERTIA_UNIT, 6)
        moments, angles = principal_angles(base)  # type: ignore[arg-type]
        self.moments.value = tuple(round(float(v) / INERTIA_UNIT, 6) for v in moments)
        self.angles.value = tuple(round(float(a), 3) for a in angles)

    def show(self, snap: Snapshot, hover_message: str) -> None:
        """The readout of the truth now and the list of attached payloads."""
        t = snap.truth
        moments = ", ".join(f"{v / INERTIA_UNIT:.3g}" for v in t.principal_moments)
        r = ", ".join(f"{v:+.3f}" for v in t.r_off)
        self.readout.content = (
            f"**truth now** (payloads included): m = {t.m:.3f} kg, r_off = [{r}] m, "
            f"principal moments [{moments}] x 1e-3 kg m^2\n\n{hover_message}"
        )
        names = tuple(p.name for p in snap.payloads)
        if snap.pendulum is not None:
            names += (snap.pendulum.name,)
        options = names or ("(none)",)
        if tuple(self.attached.options) != options:
            self.attached.options = options

    def _response_changer(
        self, key: str, slider: viser.GuiInputHandle
    ) -> Callable[[viser.GuiEvent], None]:
        def changed(event: viser.GuiEvent) -> None:
            if _from_browser(event):
                value = float(slider.value)
                self.actions.run(
                    lambda s: s.set_response(self.actions, **{key: value}), f"response {key}"
                )

        return changed

    def sync(self, s: FlightSession) -> None:
        """Show the session's bare vehicle (it was changed elsewhere)."""
        for key, slider in self.response.items():
            slider.value = float(getattr(s.onboard, key))
        self.mass.value = round(float(s.base.m), 3)
        self.cg.value = _vec(s.base.r_off)
        self._fill_inertia(s.base)
