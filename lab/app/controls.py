"""The live controls of one browser: the Vehicle tab here, the Fly tab in
:mod:`lab.app.fly_tab`, and what every tab's controls share.

Every control acts on the browser's :class:`~lab.app.session.FlightSession` through
:meth:`Actions.run`, which hands an impossible value's
:class:`~lab.model.errors.ParameterError` to a notification (the core's reason, and that
nothing changed). Numbers are :class:`~lab.app.inputs.LiveNumber` (a slider and a text box,
flown live) or :class:`~lab.app.inputs.NumberBox` (typed, read when a button is pressed).
Callbacks triggered by Python-side assignments (``event.client`` is None; docs/viser-notes.md
§12) are ignored: they come from :meth:`~lab.app.fly_tab.FlyTab.sync` and
:meth:`VehicleTab.sync`, which show the session's values after someone else changed them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol

import numpy as np
import viser

from lab.app.estimates import EstimatesPanel
from lab.app.inputs import LiveNumber, NumberBox, Ticker, set_markdown
from lab.app.session import SPEEDS, FlightSession, Snapshot
from lab.app.settings import VEHICLE_KNOBS, Settings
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
from lab.model.mass_properties import MassProperties
from lab.sim.realism import REALISM_RANGES, live_span
from lab.sim.sensors import SensorParams

#: GUI inertia unit: 1e-3 kg m^2
INERTIA_UNIT = 1e-3
SPEED_LABELS = tuple(f"x{s:g}" for s in SPEEDS)
INERTIA_MODES = ("principal moments and axes", "six entries")
CUSTOM_POSITION = "custom position"
#: slider step of the CG components [m] and of the mass [kg]
CG_STEP = 0.001
MASS_STEP = 0.001
#: the CG's vertical range [m] (it does not change whether the rotors can hover)
CG_Z_RANGE = (-0.1, 0.1)
#: the bare vehicle's mass range [kg]: the airframe's parts weigh about 0.2 kg without
#: battery, hull and electronics; the top is where the rotors stop hovering it (below this)
MASS_RANGE = (0.2, 1.0)
#: slider ranges of the inertia [1e-3 kg m^2] and of the principal axes' angles [deg]
MOMENT_RANGE = (0.3, 10.0)
PRODUCT_RANGE = (-3.0, 3.0)
ANGLE_RANGE = (-90.0, 90.0)


class Actions(Protocol):
    """What a tab needs from its browser's view."""

    @property
    def session(self) -> FlightSession: ...

    @property
    def ticker(self) -> Ticker: ...

    @property
    def in_control(self) -> bool: ...

    def run(
        self, action: Callable[[FlightSession], object], what: str, quiet: bool = False
    ) -> bool: ...

    def notify(self, title: str, body: str, color: str = "blue") -> None: ...


#: the Vehicle tab's response sliders: label, range, step, hint (docs/vehicle-response.md §8)
RESPONSE_SLIDERS = {
    "command_delay": (
        "command delay [s]", 0.0, 0.2, 0.005,
        "Wi-Fi transport delay of every command (tum_ardrone: 50-100 ms)",
    ),
    "command_jitter": (
        "command jitter [s]", 0.0, REALISM_RANGES["onboard.command_jitter"].high or 0.0, 0.005,
        "each command's own delay within delay +- jitter, never reordered (docs/realism.md §2)",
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


def _knob_sliders() -> dict[str, tuple[str, float, float, float, str]]:
    """The Vehicle tab's realism sliders, by :class:`~lab.app.settings.VehicleKnobs` field:
    label, range (:func:`~lab.sim.realism.live_span`), step, hint (the source of the range,
    docs/realism.md)."""
    sag, tau, latency = (
        REALISM_RANGES[VEHICLE_KNOBS[k]] for k in ("battery_sag", "motor_tau", "latency")
    )
    tau_top = live_span(tau.key)[1]
    return {
        "battery_sag": (
            "battery sag [1/min]", *live_span(sag.key), 0.001,
            f"the thrust the true battery loses per minute ({sag.source}; docs/realism.md §3)",
        ),
        "motor_tau": (
            "rotor lag [s]", *live_span(tau.key), 0.002,
            f"first-order lag of the true rotors' thrust behind its command ({tau.source}; "
            f"up to a Crazyflie 2.1's {tau_top:g} s, docs/realism.md §6)",
        ),
        "latency": (
            "motion-capture latency [s]", *live_span(latency.key), 1.0 / SensorParams().rate,
            "age of the samples the controllers read, in whole samples "
            f"({latency.source}; docs/realism.md §5)",
        ),
    }  # fmt: skip


#: the Vehicle tab's realism sliders (docs/vehicle-response.md §8)
KNOB_SLIDERS = _knob_sliders()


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


def live_number(
    gui: viser.GuiApi,
    actions: Actions,
    label: str,
    span: tuple[float, float],
    step: float,
    value: float,
    change: Callable[[FlightSession, float], object],
    read: Callable[[FlightSession], float],
    hint: str | None = None,
    visible: bool = True,
) -> LiveNumber:
    """A :class:`~lab.app.inputs.LiveNumber` that flies ``change(session, value)``.

    Args:
        span: the slider's range.
        read: the value the session flies now (shown after a change).
    """
    return LiveNumber(
        gui,
        actions.ticker,
        label,
        span[0],
        span[1],
        step,
        value,
        apply=lambda v, quiet=False: actions.run(
            lambda s: change(s, v), f"{label} = {v:.6g}", quiet=quiet
        ),
        notify=actions.notify,
        read=lambda: read(actions.session),
        hint=hint,
        visible=visible,
    )


def _vec(v: object) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=float).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


class VehicleTab:
    """The true vehicle: mass, CG, inertia (principal or six entries), payloads, response.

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
        self._truth_text: tuple[object, str] = (None, "")
        self.nominal = gui.add_button(
            "Nominal vehicle",
            icon=viser.Icon.ARROW_BACK_UP,
            hint=f"the {airframe.name} as built: its mass, CG, inertia and response to "
            "commands, no payload (controller, tuning, reference and wind stay)",
        )
        on_click_run(self.nominal, actions, lambda s: s.nominal_vehicle(), "nominal vehicle")

        def number(label, span, step, value, change, read, **kw) -> LiveNumber:
            return live_number(gui, actions, label, span, step, value, change, read, **kw)

        self.mass = number(
            "mass [kg]",
            MASS_RANGE,
            MASS_STEP,
            base.m,
            lambda s, v: s.set_base(with_mass(s.base, v), actions),
            lambda s: s.base.m,
            hint="the bare vehicle, without payloads",
        )
        self.cg = [
            number(
                f"CG {axis} r_off [m]",
                CG_Z_RANGE,
                CG_STEP,
                float(base.r_off[k]),
                lambda s, v, k=k: s.set_base(_cg_with(s.base, k, v), actions),
                lambda s, k=k: float(s.base.r_off[k]),
                hint="body frame, from the geometric centre O_B (x forward, y left, z up)",
            )
            for k, axis in enumerate("xyz")
        ]
        self.ranges = gui.add_markdown("")
        self._inertia_folder(gui, number, base, actions)
        self._payload_folder(gui, airframe)
        self.estimates = EstimatesPanel(gui, actions.run)
        self._response_folder(gui, number, actions)
        self._preset("clamp")
        self._wire(actions)
        self.numbers = [self.mass, *self.cg, *self.moments, *self.angles, *self.entries]
        self.numbers += [*self.response.values(), *self.knobs.values()]
        self.owned: list[object] = [
            *self.numbers, self.nominal, self.inertia_mode, self.kind, self.p_mass, self.leg,
            self.p_position, self.p_size, self.p_length, self.attach, self.attached, self.detach,
        ]  # fmt: skip

    def _inertia_folder(
        self,
        gui: viser.GuiApi,
        number: Callable[..., LiveNumber],
        base: MassProperties,
        actions: Actions,
    ) -> None:
        """The inertia folder: principal moments and axes' angles, or the six entries."""
        with gui.add_folder("Inertia about the CG"):
            self.inertia_mode = gui.add_dropdown("inertia given as", INERTIA_MODES)
            moments, angles = principal_angles(base)
            self.moments = [
                number(
                    f"I{k + 1} [1e-3 kg m^2]",
                    MOMENT_RANGE,
                    0.01,
                    float(moments[k]) / INERTIA_UNIT,
                    lambda s, v, k=k: s.set_base(self._principal(s.base, k, v), actions),
                    lambda s, k=k: float(principal_angles(s.base)[0][k]) / INERTIA_UNIT,
                    hint="a principal moment of inertia about the CG",
                )
                for k in range(3)
            ]
            self.angles = [
                number(
                    f"axes {name} [deg]",
                    ANGLE_RANGE,
                    0.5,
                    float(angles[k]),
                    lambda s, v, k=k: s.set_base(self._principal(s.base, 3 + k, v), actions),
                    lambda s, k=k: float(principal_angles(s.base)[1][k]),
                    hint="Z-Y-X angles of the principal axes in the body frame",
                )
                for k, name in enumerate(("roll", "pitch", "yaw"))
            ]
            entries = inertia_entries(base)
            self.entries = [
                number(
                    f"{name} [1e-3 kg m^2]",
                    MOMENT_RANGE if k < 3 else PRODUCT_RANGE,
                    0.01,
                    entries[k] / INERTIA_UNIT,
                    lambda s, v, k=k: s.set_base(_entry_with(s.base, k, v), actions),
                    lambda s, k=k: inertia_entries(s.base)[k] / INERTIA_UNIT,
                    visible=False,
                )
                for k, name in enumerate(ENTRY_NAMES)
            ]

    def _payload_folder(self, gui: viser.GuiApi, airframe: Airframe) -> None:
        """The payload folder: a preset, its mass, where it is attached, its size or string."""
        with gui.add_folder("Payload"):
            self.kind = gui.add_dropdown("payload", tuple(PAYLOAD_PRESETS))
            self.p_mass = NumberBox(gui, "payload mass [kg]", 0.063)
            self.leg = gui.add_dropdown("attach at", (*sorted(airframe.legs), CUSTOM_POSITION))
            self.p_position = NumberBox(
                gui, "payload position [m]", (0.0, 0.0, 0.0), hint="x, y, z in the body frame"
            )
            self.p_size = NumberBox(gui, "payload size [m]", (0.0, 0.0, 0.0), hint="box edges")
            self.p_length = NumberBox(gui, "string length [m]", 0.55, visible=False)
            self.attach = gui.add_button("Attach payload", icon=viser.Icon.PLUS)
            self.attached = gui.add_dropdown("attached payloads", ("(none)",))
            self.detach = gui.add_button("Detach", icon=viser.Icon.MINUS)

    def _response_folder(
        self, gui: viser.GuiApi, number: Callable[..., LiveNumber], actions: Actions
    ) -> None:
        """The response to commands (the onboard loop's estimated gains, delay and lags),
        and the realism knobs of the true vehicle (its battery, rotors, motion capture)."""
        self.response = _slider_folder(
            gui, "Response to commands (estimates)", number, RESPONSE_SLIDERS,
            lambda key: getattr(OnboardParams(), key),
            lambda s, key, v: s.set_response(actions, **{key: v}),
            lambda s, key: float(getattr(s.onboard, key)),
        )  # fmt: skip
        self.knobs = _slider_folder(
            gui, "Battery, rotors, motion capture", number, KNOB_SLIDERS,
            lambda key: KNOB_SLIDERS[key][1],  # each knob's default; render shows the session's
            lambda s, key, v: s.set_knobs(actions, **{key: v}),
            lambda s, key: float(getattr(s.settings.knobs, key)),
        )  # fmt: skip

    def _wire(self, actions: Actions) -> None:
        """What each control does: the change it asks the session for (on the browser's clicks)."""

        @self.inertia_mode.on_update
        def _(_: viser.GuiEvent) -> None:
            principal = self.inertia_mode.value == INERTIA_MODES[0]
            for n in self.moments + self.angles:
                n.visible = principal
            for n in self.entries:
                n.visible = not principal

        @self.kind.on_update
        def _(_: viser.GuiEvent) -> None:
            self._preset(self.kind.value)

        @self.leg.on_update
        def _(_: viser.GuiEvent) -> None:
            if self.leg.value in self.airframe.legs:
                self.p_position.show(_vec(self.airframe.leg(self.leg.value)))

        @self.attach.on_click
        def _(event: viser.GuiEvent) -> None:
            if not _from_browser(event):
                return
            kind = self.kind.value
            read = [b.read(actions.notify) for b in (self.p_mass, self.p_position, self.p_size)]
            length = self.p_length.read(actions.notify) if kind == "pendulum" else (0.0,)
            if any(r is None for r in read) or length is None:
                return
            (mass,), position, size = read
            actions.run(
                lambda s: s.attach(kind, mass, position, size, length[0], source=actions),
                f"attach {kind} of {mass:g} kg",
            )

        @self.detach.on_click
        def _(event: viser.GuiEvent) -> None:
            if _from_browser(event) and self.attached.value != "(none)":
                name = self.attached.value
                actions.run(lambda s: s.detach(name, source=actions), f"detach {name}")

    def _principal(self, base: MassProperties, k: int, value: float) -> MassProperties:
        """``base`` with principal value ``k`` (moments 0-2 [1e-3 kg m^2], angles 3-5
        [deg]) set to ``value``, the others as the sliders show them."""
        shown = [n.current for n in self.moments + self.angles]
        shown[k] = value
        moments = [v * INERTIA_UNIT for v in shown[:3]]
        return with_principal(base, moments, shown[3:])

    def _preset(self, kind: str) -> None:
        p = PAYLOAD_PRESETS[kind]
        self.p_mass.show(p.mass)
        self.leg.value = p.leg if p.leg else CUSTOM_POSITION
        self.p_position.show(_vec(self.airframe.leg(p.leg) if p.leg else p.position))
        self.p_size.show(p.size)
        self.p_length.show(p.length if p.length > 0 else 0.55)
        self.p_length.visible = p.length > 0
        self.p_size.visible = p.length <= 0

    def show(self, snap: Snapshot, hover_message: str) -> None:
        """The readout of the truth now (and whether it can hover, and whether it is at a
        limit now) and the list of attached payloads."""
        t = snap.truth
        if self._truth_text[0] is not t:
            moments = ", ".join(f"{v / INERTIA_UNIT:.3g}" for v in t.principal_moments)
            r = ", ".join(f"{v:+.3f}" for v in t.r_off)
            self._truth_text = (
                t,
                f"**truth now** (payloads included): m = {t.m:.3f} kg, r_off = [{r}] m, "
                f"principal moments [{moments}] x 1e-3 kg m^2",
            )
        hover = hover_message.split(";")[0].split(": rotor forces")[0]
        lines = [self._truth_text[1], "", f"**can it hover?** {hover_message}"]
        if snap.limits:
            lines += ["", f"**saturating now**: {'; '.join(snap.limits)}."]
        elif hover.startswith("hover is feasible"):
            lines += ["", "**saturating now**: no command or rotor is at its limit."]
        set_markdown(self.readout, "\n".join(lines))
        names = tuple(p.name for p in snap.payloads)
        if snap.pendulum is not None:
            names += (snap.pendulum.name,)
        options = names or ("(none)",)
        if tuple(self.attached.options) != options:
            self.attached.options = options

    def show_ranges(self, ranges: dict[str, tuple[float, float]]) -> None:
        """Let the mass and CG sliders end where the rotors can no longer hover."""
        lo, hi = max(ranges["mass"][0], MASS_RANGE[0]), ranges["mass"][1]
        self.mass.set_range(_round_in(lo, MASS_STEP, up=True), _round_in(hi, MASS_STEP, up=False))
        for k, key in ((0, "cg_x"), (1, "cg_y")):
            a, b = ranges[key]
            self.cg[k].set_range(_round_in(a, CG_STEP, up=True), _round_in(b, CG_STEP, up=False))
        (cx0, cx1), (cy0, cy1) = ranges["cg_x"], ranges["cg_y"]
        set_markdown(
            self.ranges,
            f"Where the rotors can no longer hover this vehicle, the sliders end: mass up to "
            f"{hi:.3f} kg, CG x {cx0:+.3f} to {cx1:+.3f} m, CG y {cy0:+.3f} to {cy1:+.3f} m "
            "(each with the other values as they are now).",
        )

    def render(self, new: Settings, old: Settings | None) -> None:
        """Show the settings ``new``: the bare vehicle, the response and the realism knobs
        (what differs from ``old``, the ones shown before)."""
        if old is None or new.onboard != old.onboard:
            for key, n in self.response.items():
                n.show(float(getattr(new.onboard, key)))
        if old is None or new.knobs != old.knobs:
            for key, n in self.knobs.items():
                n.show(float(getattr(new.knobs, key)))
        if old is not None and new.base == old.base:
            return
        b = new.base
        self.mass.show(b.m)
        for k, n in enumerate(self.cg):
            n.show(float(b.r_off[k]))
        moments, angles = principal_angles(b)
        for k, n in enumerate(self.moments):
            n.show(float(moments[k]) / INERTIA_UNIT)
        for k, n in enumerate(self.angles):
            n.show(float(angles[k]))
        for k, n in enumerate(self.entries):
            n.show(inertia_entries(b)[k] / INERTIA_UNIT)


def _slider_folder(
    gui: viser.GuiApi,
    title: str,
    number: Callable[..., LiveNumber],
    sliders: dict[str, tuple[str, float, float, float, str]],
    start: Callable[[str], float],
    change: Callable[[FlightSession, str, float], object],
    read: Callable[[FlightSession, str], float],
) -> dict[str, LiveNumber]:
    """A folder (closed at first) of one live slider per key of ``sliders`` (label, range,
    step, hint), starting at ``start(key)``, flying ``change(session, key, value)``."""
    with gui.add_folder(title, expand_by_default=False):
        return {
            key: number(
                label,
                (lo, hi),
                step,
                start(key),
                lambda s, v, key=key: change(s, key, v),
                lambda s, key=key: read(s, key),
                hint=hint,
            )
            for key, (label, lo, hi, step, hint) in sliders.items()
        }


def _replaced(values: object, k: int, v: float) -> list[float]:
    out = [float(x) for x in values]  # type: ignore[attr-defined]  # a sequence of numbers
    out[k] = float(v)
    return out


def _cg_with(base: MassProperties, k: int, v: float) -> MassProperties:
    """``base`` with CG component ``k`` at ``v`` [m]."""
    return with_cg(base, _replaced(base.r_off, k, v))


def _entry_with(base: MassProperties, k: int, v: float) -> MassProperties:
    """``base`` with inertia entry ``k`` (:data:`ENTRY_NAMES`) at ``v`` [1e-3 kg m^2]."""
    return with_entries(base, _replaced(inertia_entries(base), k, v * INERTIA_UNIT))


def _round_in(v: float, step: float, up: bool) -> float:
    """``v`` rounded to the slider's step, inwards (so the end stays feasible)."""
    n = math.ceil(v / step - 1e-9) if up else math.floor(v / step + 1e-9)
    return round(n * step, 9)
