"""The L1 tab: live tuning of the three L1 architectures, one axis (or x and y) at a time.

Fields are those of :class:`~lab.control.l1.L1AxisParams` (omega_c [rad/s], predictor pole
m [1/s], Gamma, sigma_max, epsilon, adaptation law, filter order) and the outer gain K
[1/s] of the velocity architecture. Each change is applied at once to the flight if it flies
that architecture (:meth:`~lab.app.session.FlightSession.tune`), after the core has
validated it; the analysis tab is recomputed from the new tuning.
"""

from __future__ import annotations

from collections.abc import Callable

import viser

from lab.app.controls import Actions, _from_browser
from lab.app.session import FlightSession, architecture_of
from lab.control.architectures import ARCHITECTURES, L1Config

#: axis choices and the axis indices they tune
AXIS_CHOICES = {"x and y": (0, 1), "x": (0,), "y": (1,), "z": (2,)}
AXIS_HINT = "attitude architecture: x = roll, y = pitch, z = climb rate"
FIELDS = (
    ("omega_c", "omega_c [rad/s]"),
    ("m", "predictor pole m [1/s]"),
    ("Gamma", "adaptation rate Gamma"),
    ("sigma_max", "projection bound sigma_max"),
    ("epsilon", "projection tolerance epsilon"),
)


class L1Tab:
    """Inputs for one architecture's L1 tuning; changes go to the session at once.

    Args:
        gui: the browser's GUI API (inside the tab).
        actions: the browser's view.
        on_tuned: called after an accepted change, with the architecture's new config.
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        actions: Actions,
        on_tuned: Callable[[str, L1Config], None],
    ) -> None:
        self.actions = actions
        self.on_tuned = on_tuned
        self.info = gui.add_markdown("")
        self.arch = gui.add_dropdown("tune architecture", tuple(ARCHITECTURES))
        self.axis = gui.add_dropdown("L1 axis", tuple(AXIS_CHOICES), hint=AXIS_HINT)
        self.numbers = {
            key: gui.add_number(label, 1.0, step=0.01 if key != "Gamma" else 10.0)
            for key, label in FIELDS
        }
        self.law = gui.add_dropdown("adaptation law", ("projection", "piecewise"))
        self.order = gui.add_dropdown("filter order", ("1", "3"))
        self.K = gui.add_number("outer gain K [1/s]", 0.5, step=0.01)
        self.defaults = gui.add_button("Thesis defaults", icon=viser.Icon.REFRESH)

        self.arch.on_update(lambda _: self.populate(actions.session))
        self.axis.on_update(lambda _: self.populate(actions.session))
        for key, handle in self.numbers.items():
            handle.on_update(self._changer(key, handle))
        self.law.on_update(self._changer("law", self.law, str))
        self.order.on_update(self._changer("filter_order", self.order, int))
        self.K.on_update(self._changer("K", self.K))

        @self.defaults.on_click
        def _(event: viser.GuiEvent) -> None:
            if _from_browser(event):
                arch = self.arch.value
                if actions.run(lambda s: s.default_tuning(arch, actions), "thesis defaults"):
                    self.populate(actions.session)
                    self.on_tuned(arch, actions.session.l1_configs[arch])

    def _changer(
        self, key: str, handle: viser.GuiInputHandle, cast: Callable[[object], object] = float
    ) -> Callable[[viser.GuiEvent], None]:
        def changed(event: viser.GuiEvent) -> None:
            if not _from_browser(event):
                return
            arch, axes, value = self.arch.value, AXIS_CHOICES[self.axis.value], cast(handle.value)
            kw = {key: value}

            def tune(s: FlightSession) -> None:
                s.tune(arch, axes, self.actions, **kw)  # type: ignore[arg-type]

            if self.actions.run(tune, f"L1 {key}"):
                self.on_tuned(arch, self.actions.session.l1_configs[arch])

        return changed

    def follow_controller(self, controller: str) -> None:
        """Tune the architecture the vehicle flies (velocity for the baseline)."""
        arch = architecture_of(controller) or "velocity"
        self.arch.value = arch  # repopulates through the dropdown's callback

    def populate(self, s: FlightSession) -> None:
        """Show the session's tuning of the chosen architecture and axis."""
        arch = self.arch.value
        cfg = s.l1_configs[arch]
        a = AXIS_CHOICES[self.axis.value][0]
        p = cfg.axes[a]  # type: ignore[index]
        for key, handle in self.numbers.items():
            handle.value = float(getattr(p, key))
        self.law.value = p.law
        self.order.value = str(p.filter_order)
        self.K.value = float(cfg.K[a])
        self.K.visible = arch == "velocity"
        flying = architecture_of(s.flight.scenario.controller) == arch
        state = "flying now: changes apply at once" if flying else "not flying now"
        self.info.content = f"**{arch} architecture** ({state})"
