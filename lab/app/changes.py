"""The live changes a browser makes to its flight, each a new settings value.

:class:`SettingsChanges` is the part of :class:`~lab.app.session.FlightSession` that turns
a request (a mass, a payload, a tuning, a reference, a wind...) into a new
:class:`~lab.app.settings.Settings` value: it applies the change to every flight of the
session (the vehicle's and a lesson's ghosts), which the core validates first, and keeps
the new value only then, so a refused change (a
:class:`~lab.model.errors.ParameterError`) leaves the flights and the value as they were.
No viser here.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable, Sequence

import numpy as np

from lab.analysis.load_limits import mass_limits_closed_form
from lab.app.estimates import LiveEstimates
from lab.app.formation import FormationRun, check_vehicle
from lab.app.formation import placed as formation_refs
from lab.app.references import REFERENCE_KINDS, make_reference
from lab.app.settings import (
    SPEEDS,
    VEHICLE_KNOBS,
    WIND_FIELDS,
    Settings,
    architecture_of,
    check_wind,
)
from lab.app.snapshot import DrawnPayload
from lab.app.vehicle import feasible_interval, make_payload, swap_base
from lab.control.architectures import L1Config
from lab.control.onboard import RESPONSE_FIELDS, OnboardParams
from lab.model.errors import ParameterError
from lab.model.mass_properties import MassProperties, RigidPayload
from lab.model.pendulum import SuspendedPayload
from lab.model.wind import WindParams
from lab.sim.events import Attach
from lab.sim.flight import Flight
from lab.sim.realism import check_knob
from lab.sim.scenario import Scenario, TruthPhase

#: the range the bare vehicle's mass [kg] and CG [m] are searched for hover limits over
MIN_MASS, MAX_MASS, MAX_CG = 0.02, 3.0, 0.2


class SettingsChanges:
    """Changes to a session's settings, applied to all its flights (a mixin of
    :class:`~lab.app.session.FlightSession`, whose attributes it uses)."""

    lock: threading.RLock
    settings: Settings
    flight: Flight
    ghosts: dict[str, Flight]
    free_scenario: Scenario
    estimates: LiveEstimates
    version: int
    formation: FormationRun | None

    def _flights(self) -> list[Flight]:
        """Every flight of the session, the one shown first (a formation's vehicles, or the
        vehicle and a lesson's ghosts)."""
        return [self.flight, *self._others()]

    def _others(self) -> list[Flight]:
        """The flights beside the one shown: a formation's other vehicles, the ghosts."""
        fleet = [] if self.formation is None else self.formation.fleet.flights
        return [f for f in fleet if f is not self.flight] + list(self.ghosts.values())

    def _keep(self, new: Settings) -> None:
        """Keep ``new`` as the settings flown (every flight has taken it)."""
        self.settings = new
        self.version += 1

    @property
    def rigid(self) -> dict[str, RigidPayload]:
        """The rigid payloads attached from the GUI, by name."""
        return {p.name: p for p in self.settings.rigid}

    # ------------------------------------------------------------------ vehicle
    def set_base(self, new_base: MassProperties, source: object = None) -> None:
        """Replace the bare true vehicle (payloads kept) in every flight of the session.

        Raises:
            ParameterError: the rotors cannot hold the new vehicle (nothing changes).
        """
        with self.lock:
            flights, old = self._flights(), self.settings.base
            truths = [swap_base(g.truth_now(), old, new_base) for g in flights]
            self.flight.set_truth_mass(truths[0])  # validates (hover) first
            for g, truth in zip(flights[1:], truths[1:], strict=True):
                g.set_truth_mass(truth, check_hover=False)
            self._keep(dataclasses.replace(self.settings, base=new_base))

    def set_response(self, source: object = None, **changes: float) -> None:
        """Change how the vehicle answers its commands (the :data:`RESPONSE_FIELDS` of
        :class:`~lab.control.onboard.OnboardParams`) in every flight of the session, now.

        Raises:
            ParameterError: an unknown field or an impossible value (nothing changes).
        """
        values = {k: float(v) for k, v in changes.items()}
        self._replace_everywhere("onboard", RESPONSE_FIELDS, values)

    def set_knobs(self, source: object = None, **changes: float) -> None:
        """Change the realism knobs ``changes`` (the fields of
        :class:`~lab.app.settings.VehicleKnobs`: ``battery_sag`` [1/min], ``motor_tau`` [s],
        ``latency`` [s]) in every flight of the session, now, within what a scenario file
        may ask for (its bounds and words, docs/realism.md).

        Raises:
            ParameterError: an unknown knob or an impossible value (nothing changes).
        """
        for name, value in changes.items():
            if name not in VEHICLE_KNOBS:
                raise ParameterError("knob", name, f"choose one of {list(VEHICLE_KNOBS)}")
            check_knob(VEHICLE_KNOBS[name], value, file=True)
        with self.lock:
            knobs = dataclasses.replace(self.settings.knobs, **changes)
            for g in self._flights():
                for name in changes:
                    g.set_knob(VEHICLE_KNOBS[name], getattr(knobs, name))
            self._keep(dataclasses.replace(self.settings, knobs=knobs))

    def set_wind(self, source: object = None, **changes: object) -> None:
        """Fly in another wind from now on: the fields ``changes`` of
        :class:`~lab.model.wind.WindParams` (``speed``, ``direction``, ``turbulence``, ...)
        in every flight of the session. The gusts start again from their stationary state.
        A wind is taken within the bounds of a scenario file's ``[wind]`` table too (speeds
        up to :data:`~lab.schema.limits.WIND_MAX`, a turn either way), with its words.

        Raises:
            ParameterError: an unknown field or an impossible wind (nothing changes).
        """
        self._replace_everywhere("wind", WIND_FIELDS, changes, check=check_wind)

    def _replace_everywhere(
        self,
        name: str,
        allowed: Sequence[str],
        changes: dict[str, object],
        check: Callable[[WindParams], None] | None = None,
    ) -> None:
        """Replace ``changes`` in the frozen parameters ``name`` ("onboard", "wind") of every
        flight (``Flight.set_<name>``) and of the settings; ``check`` (raising
        :class:`~lab.model.errors.ParameterError`) judges the settings' new copy first."""
        for key in changes:
            if key not in allowed:
                raise ParameterError(name, key, f"choose one of {list(allowed)}")
        with self.lock:
            flights = self._flights()
            # each flight keeps the rest of its own parameters (a lesson's may differ); all
            # are validated before any changes
            news = [dataclasses.replace(getattr(g.scenario, name), **changes) for g in flights]
            mine = dataclasses.replace(getattr(self.settings, name), **changes)
            if check is not None:
                check(mine)
            for g, new in zip(flights, news, strict=True):
                getattr(g, f"set_{name}")(new)
            self._keep(dataclasses.replace(self.settings, **{name: mine}))

    def nominal_vehicle(self, source: object = None) -> None:
        """The airframe's own vehicle again, now: its mass properties, response to commands
        and realism knobs, the payloads attached from the GUI dropped (controller, tuning,
        reference, wind and a lesson's own payloads kept)."""
        with self.lock:
            new = self.settings.nominal_vehicle(self.free_scenario)
            names = self.settings.payload_names
            for g in self._flights():
                for name in names:
                    if name in g.payloads:
                        g.detach(name)
                truth = swap_base(g.truth_now(), self.settings.base, new.base)
                g.set_truth_mass(truth, check_hover=False)
                g.set_onboard(dataclasses.replace(g.scenario.onboard, **_response(new.onboard)))
                for key, value in new.knobs.by_key().items():
                    g.set_knob(key, value)
            self._keep(new)

    def hover_ranges(self) -> dict[str, tuple[float, float]]:
        """Where the bare vehicle's mass [kg] and horizontal CG [m] can go before the rotors
        cannot hover it any more (the other values, and the payloads, as they are now).

        The payloads (the hanging one as its weight at its attachment) add their mass and
        first moment to the bare vehicle's; the core's closed form of the hover limits
        (:func:`~lab.analysis.load_limits.mass_limits_closed_form`) then judges each
        candidate, a few microseconds each.
        """
        with self.lock:
            f, b = self.flight, self.settings.base
            sc = f.scenario
            truth = TruthPhase(f.t, f.truth_now(), f.payloads, f.pendulum_now())
            whole = truth.hover_equivalent()
            m_p = whole.m - b.m
            c_p = whole.first_moment - b.first_moment

        def ok(m_b: float, r_b: np.ndarray) -> bool:
            m = m_b + m_p
            if m_b <= 0.0 or m <= 0.0:
                return False
            r = (m_b * r_b + c_p) / m
            lo, hi = mass_limits_closed_form(sc.airframe.rotor, r[0], r[1], sc.gravity)
            return bool(lo <= m <= hi)

        def cg(k: int) -> tuple[float, float]:
            def shifted(v: float) -> bool:
                r = np.array(b.r_off, dtype=float)
                r[k] = v
                return ok(b.m, r)

            return feasible_interval(shifted, -MAX_CG, MAX_CG, float(b.r_off[k]))

        mass = feasible_interval(lambda m: ok(m, b.r_off), MIN_MASS, MAX_MASS, b.m)
        return {"mass": mass, "cg_x": cg(0), "cg_y": cg(1)}

    def attach(
        self,
        kind: str,
        mass: float,
        position: Sequence[float],
        size: Sequence[float] = (0.0, 0.0, 0.0),
        length: float = 0.0,
        source: object = None,
    ) -> str:
        """Attach a payload of ``kind`` now (rigidly, or on its string); return its name.

        Raises:
            ParameterError: an impossible payload, or one the rotors cannot carry.
        """
        with self.lock:
            taken = set(self.flight.payloads)
            name, i = kind.replace(" ", "-"), 1
            while name in taken:
                i += 1
                name = f"{kind.replace(' ', '-')}-{i}"
            payload = make_payload(kind, name, mass, position, size, length)
            if isinstance(payload, SuspendedPayload):
                self.flight.hang(payload)
                for g in self._others():
                    g.hang(payload, check_hover=False)
            else:
                self.flight.attach(payload)
                for g in self._others():
                    g.attach(payload, check_hover=False)
            self._keep(self.settings.with_payload(payload))
            return name

    def detach(self, name: str, source: object = None) -> None:
        """Drop the payload ``name`` now (from every flight of the session).

        Raises:
            ParameterError: the vehicle left behind could not hover (nothing changes).
        """
        with self.lock:
            self.flight.detach(name, check_hover=True)  # refuses a vehicle left unhoverable
            for g in self._others():
                if name in g.payloads:
                    g.detach(name)
            self._keep(self.settings.without_payload(name))

    def push(self, force_I: Sequence[float], duration: float) -> None:
        """Push every flight with ``force_I`` [N] (inertial) for ``duration`` [s]."""
        with self.lock:
            f = np.asarray(force_I, dtype=float)
            self.flight.push(f, None, duration)  # validates
            for g in self._others():
                g.push(f, None, duration)

    def payload_list(self) -> tuple[DrawnPayload, ...]:
        """The rigid payloads attached to the vehicle now."""
        with self.lock:
            known = {
                e.payload.name: e.payload
                for e in self.flight.scenario.events
                if isinstance(e, Attach)
            }
            known.update(self.rigid)
            pend = self.flight.pendulum_now()
            return tuple(
                DrawnPayload(n, known[n])
                for n in self.flight.payloads
                if n in known and (pend is None or n != pend.name)
            )

    def set_estimating(self, on: bool, source: object = None) -> None:
        """Run the estimator of the mass properties beside the flight (from now), or not."""
        with self.lock:
            self.estimates.set_on(self.flight, on)
            self._keep(dataclasses.replace(self.settings, estimating=bool(on)))

    # ------------------------------------------------------------------ control
    def set_controller(self, controller: str, source: object = None) -> None:
        """Switch the vehicle's controller now (it starts from a clean state); in a
        formation, the plotted vehicle's."""
        spec = self.controllers.spec(controller)  # only a name on offer, never a path
        with self.lock:
            if self.formation is not None:
                self.set_vehicle_controller(self.settings.plotted, controller, source)
                return
            new = dataclasses.replace(self.settings, controller=controller)
            config = new.flown_l1
            if config is not None:
                config.pack(self.flight.outer_period * self.flight.dt)  # validate first
            self.flight.set_controller(spec, config)
            self.controller_version = self.controllers.version(controller)
            self._keep(new)

    def set_vehicle_controller(self, index: int, controller: str, source: object = None) -> None:
        """Switch the controller of a formation's vehicle ``index`` (0: the top) now.

        Raises:
            ParameterError: no such vehicle, or a controller not on offer (nothing changes).
        """
        spec = self.controllers.spec(controller)
        with self.lock:
            check_vehicle(self.settings, index)
            assert self.formation is not None
            crew = list(self.settings.crew)
            crew[index] = controller
            config = self.settings.flown_l1_of(controller)
            flight = self.formation.fleet.flights[index]
            if config is not None:
                config.pack(flight.outer_period * flight.dt)  # validate first
            flight.set_controller(spec, config)
            self._keep(dataclasses.replace(self.settings, crew=tuple(crew)))

    def tune(
        self,
        architecture: str,
        axes: Sequence[int],
        source: object = None,
        K: float | None = None,
        **changes: object,
    ) -> L1Config:
        """Change the L1 tuning of ``architecture`` on ``axes`` (0, 1, 2); live if flying it.

        Args:
            architecture: "velocity", "position" or "attitude".
            axes: the axes to change.
            source: who asked (for the GUI sync).
            K: outer proportional gain of the axes [1/s] (velocity architecture).
            **changes: fields of :class:`~lab.control.l1.L1AxisParams` (omega_c, m, Gamma,
                sigma_max, epsilon, law, filter_order).

        Raises:
            ParameterError: an impossible tuning (nothing changes).
        """
        with self.lock:
            cfg = self.settings.l1_config(architecture)
            new_axes = list(cfg.axes)
            gains = list(cfg.K)
            for a in axes:
                new_axes[a] = dataclasses.replace(new_axes[a], **changes)
                if K is not None:
                    gains[a] = K
            new = dataclasses.replace(cfg, axes=tuple(new_axes), K=tuple(gains))
            new.pack(self.flight.outer_period * self.flight.dt)  # validates Gamma vs rate
            self._set_l1(architecture, new)
            return new

    def default_tuning(self, architecture: str, source: object = None) -> None:
        """Back to the thesis's tuned values of ``architecture``."""
        with self.lock:
            self._set_l1(architecture, L1Config(architecture))

    def _set_l1(self, architecture: str, config: L1Config) -> None:
        flights = [self.flight] if self.formation is None else self.formation.fleet.flights
        for f in flights:
            if architecture_of(f.scenario.controller) == architecture:
                f.set_l1(config)
        self._keep(self.settings.with_l1(architecture, config))

    def set_reference(
        self,
        kind: str,
        hover: Sequence[float],
        step: Sequence[float],
        source: object = None,
    ) -> None:
        """Fly a reference preset (:data:`~lab.app.references.REFERENCE_KINDS`) from now on.

        Raises:
            ParameterError: an unknown preset, or one that leaves the room (nothing changes).
        """
        if kind not in REFERENCE_KINDS:
            raise ParameterError("reference", kind, f"choose one of {list(REFERENCE_KINDS)}")
        with self.lock:
            t = self.flight.t
            ref = make_reference(kind, hover, step, t)
            if self.formation is None:
                placed = [(g, ref) for g in self._flights()]
            else:  # each vehicle flies it moved by its offset
                refs = formation_refs(self.settings, self.free_scenario, ref)
                placed = list(zip(self.formation.fleet.flights, refs, strict=True))
            for g, r in placed if self.formation is not None else placed[:1]:
                g.scenario.volume.require_reachable(r, t)
            for g, r in placed:
                g.set_reference(r)
            self._keep(self.settings.with_reference(kind, hover, step))

    def set_speed(self, speed: float, source: object = None) -> None:
        """Simulated seconds per wall-clock second, one of :data:`SPEEDS`."""
        if speed not in SPEEDS:
            raise ParameterError("speed", speed, f"choose one of {list(SPEEDS)}")
        with self.lock:
            self._keep(dataclasses.replace(self.settings, speed=float(speed)))


def _response(onboard: OnboardParams) -> dict[str, float]:
    """The response-to-commands fields of ``onboard``."""
    return {k: float(getattr(onboard, k)) for k in RESPONSE_FIELDS}
