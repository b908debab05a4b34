"""What a browser has chosen for its flight, as one immutable value.

:class:`Settings` holds every live choice of a flight: the bare vehicle and its payloads,
its response to commands, its realism knobs (battery, rotors, motion capture), the
controller and the L1 tuning of each architecture, the reference preset, the wind, the
estimator switch and the speed. The flight is built from
it (:meth:`Settings.scenario`, :meth:`Settings.build`) and the browser's controls are drawn
from it (``lab.app.view.ClientView.render``). A change is a new value
(:func:`dataclasses.replace`): the session applies it to its flights and only then keeps
it, so what the controls show and what flies are the same value.

Who may change the value (the presenter/follower role of each browser) is the other half
of what a browser shows; it lives in :class:`lab.app.presenter.Mode`, and the two together
are the one value a browser's controls are drawn from (``lab.app.view.Shown``). No viser
here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

from pydantic import ValidationError

from lab.app.controllers import BUILT_IN
from lab.control.architectures import ARCHITECTURES, L1Config
from lab.control.onboard import OnboardParams
from lab.control.registry import architecture_of
from lab.model.errors import ParameterError
from lab.model.mass_properties import MassProperties, RigidPayload
from lab.model.pendulum import SuspendedPayload
from lab.model.wind import WindParams
from lab.schema.problems import problems_from
from lab.schema.scenario import Wind_
from lab.sim.flight import Flight
from lab.sim.realism import knob_value, with_realism
from lab.sim.reference import Hold
from lab.sim.scenario import FlightVolume, Scenario

#: the built-in controllers the GUI offers; those of ``l1lab serve --controllers DIR`` come
#: from the lab's :class:`~lab.app.controllers.ControllerShelf`, which each session asks
LIVE_CONTROLLERS = BUILT_IN
#: simulation speeds offered (simulated seconds per wall-clock second)
SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0)
#: length of a live flight before it restarts [s]
LIVE_DURATION = 3600.0
#: the room of a live flight: the drawn floor (8 m x 8 m) and a 4 m ceiling
LIVE_ROOM = FlightVolume(ground_z=0.0, xy_max=4.0, z_max=4.0)
#: the fields of the wind a browser may change (``FlightSession.set_wind``)
WIND_FIELDS = tuple(f.name for f in dataclasses.fields(WindParams))
#: the architectures in the order :attr:`Settings.l1` keeps their tunings
ARCH_ORDER = tuple(ARCHITECTURES)

Vec3 = tuple[float, float, float]


def live_scenario(controller: str = "l1_velocity") -> Scenario:
    """The free flight every browser starts with: hover at (0, 0, 1) m for an hour."""
    return Scenario(
        name="live",
        controller=controller,
        reference=Hold((0.0, 0.0, 1.0)),
        duration=LIVE_DURATION,
        volume=LIVE_ROOM,
        description="Free flight: hover at 1 m; change the vehicle, the controller, the tuning.",
    )


def check_wind(wind: WindParams) -> None:
    """Refuse a wind that a scenario file's ``[wind]`` table would refuse (same bounds, same
    words: ``wind.speed = 60: must be <= 50 m/s (...)``).

    Raises:
        ParameterError: the first problem, named by its key.
    """
    try:
        Wind_.model_validate(dataclasses.asdict(wind))
    except ValidationError as exc:
        first = problems_from(exc, Wind_)[0]
        raise ParameterError(f"wind.{first.key}", first.value, first.reason) from None


#: the realism knobs a browser sets beside the response (the Vehicle tab): the scenario key of
#: each field of :class:`VehicleKnobs` (docs/realism.md §1)
VEHICLE_KNOBS = {
    "battery_sag": "vehicle.battery_sag",
    "motor_tau": "vehicle.motor_tau",
    "latency": "sensor.latency",
}


@dataclass(frozen=True)
class VehicleKnobs:
    """The realism knobs of the flown vehicle a browser sets (:data:`VEHICLE_KNOBS`).

    Attributes:
        battery_sag: the thrust the true battery loses per minute [1/min] (docs/realism.md §3).
        motor_tau: the true rotors' first-order thrust lag [s] (§6).
        latency: the age of the motion-capture samples the controllers read [s] (§5).
    """

    battery_sag: float
    motor_tau: float
    latency: float

    @classmethod
    def of(cls, scenario: Scenario) -> VehicleKnobs:
        """The knobs ``scenario`` flies."""
        v = {name: knob_value(scenario, key) for name, key in VEHICLE_KNOBS.items()}
        return cls(v["battery_sag"], v["motor_tau"], v["latency"])

    def by_key(self) -> dict[str, float]:
        """The knobs by scenario key (``vehicle.battery_sag``, ...)."""
        return {key: float(getattr(self, name)) for name, key in VEHICLE_KNOBS.items()}


def _vec3(v: Sequence[float]) -> Vec3:
    a, b, c = (float(x) for x in v)
    return (a, b, c)


@dataclass(frozen=True)
class Settings:
    """The live choices of one flight (immutable: a change is a new value).

    Attributes:
        base: the bare true vehicle (no payload) [kg, m, kg m^2].
        onboard: how the vehicle answers its commands (delay, lags).
        wind: the air the free flight flies in.
        knobs: the true vehicle's battery sag, rotor lag and motion-capture latency.
        rigid: rigid payloads attached from the GUI, in the order attached.
        pendulum: the payload hanging on its string, if any.
        controller: the vehicle's controller (one of :data:`LIVE_CONTROLLERS`, or a
            lesson's).
        l1: the L1 tuning of each architecture, in :data:`ARCH_ORDER`.
        reference_kind: the reference preset (``lab.app.references.REFERENCE_KINDS``).
        hover: the hover point [m] (inertial, z up).
        step: the step [m] (inertial).
        speed: simulated seconds per wall-clock second (one of :data:`SPEEDS`).
        estimating: the estimator of the mass properties runs beside the flight.
        formation: the Formation preset (``lab.app.formation.FORMATIONS``): one vehicle,
            or a stack flying together in one another's downwash.
        crew: each vehicle's controller in a stack, top first (empty: one vehicle, which
            flies ``controller``; a stack leaves ``controller`` as it was).
        plotted: the vehicle of a stack the charts (and the overlays, the estimator) show,
            by index.
    """

    base: MassProperties
    onboard: OnboardParams
    wind: WindParams
    knobs: VehicleKnobs
    rigid: tuple[RigidPayload, ...] = ()
    pendulum: SuspendedPayload | None = None
    controller: str = "l1_velocity"
    l1: tuple[L1Config, ...] = tuple(L1Config(a) for a in ARCH_ORDER)
    reference_kind: str = "hover"
    hover: Vec3 = (0.0, 0.0, 1.0)
    step: Vec3 = (1.0, 0.0, 0.0)
    speed: float = 1.0
    estimating: bool = False
    formation: str = "single vehicle"
    crew: tuple[str, ...] = ()
    plotted: int = 0

    @classmethod
    def of(cls, scenario: Scenario, **changes: object) -> Settings:
        """The settings a flight of ``scenario`` starts with: its vehicle, response, knobs,
        wind and controller, the thesis's tunings, a hover at 1 m (``changes`` on top)."""
        value = cls(
            base=scenario.truth,
            onboard=scenario.onboard,
            wind=scenario.wind,
            knobs=VehicleKnobs.of(scenario),
            controller=scenario.controller,
        )
        return dataclasses.replace(value, **changes) if changes else value  # type: ignore[arg-type]  # value is a Scenario here

    # ------------------------------------------------------------------ reading
    def l1_config(self, architecture: str) -> L1Config:
        """The tuning of ``architecture``."""
        return self.l1[ARCH_ORDER.index(architecture)]

    @property
    def l1_configs(self) -> dict[str, L1Config]:
        """The tunings by architecture (a copy)."""
        return dict(zip(ARCH_ORDER, self.l1, strict=True))

    @property
    def flown_l1(self) -> L1Config | None:
        """The tuning the controller flies (None: the baseline or an added controller)."""
        return self.flown_l1_of(self.controller)

    def flown_l1_of(self, controller: str) -> L1Config | None:
        """The tuning ``controller`` flies (None: the baseline or an added controller)."""
        arch = architecture_of(controller)
        return self.l1_config(arch) if arch in ARCH_ORDER else None

    @property
    def payload_names(self) -> tuple[str, ...]:
        """The names of the payloads attached from the GUI (the hanging one last)."""
        names = tuple(p.name for p in self.rigid)
        return names + ((self.pendulum.name,) if self.pendulum is not None else ())

    # ------------------------------------------------------------------ changing
    def with_l1(self, architecture: str, config: L1Config) -> Settings:
        """These settings with ``architecture`` tuned as ``config``."""
        l1 = list(self.l1)
        l1[ARCH_ORDER.index(architecture)] = config
        return dataclasses.replace(self, l1=tuple(l1))

    def with_reference(self, kind: str, hover: Sequence[float], step: Sequence[float]) -> Settings:
        """These settings with another reference preset."""
        return dataclasses.replace(self, reference_kind=kind, hover=_vec3(hover), step=_vec3(step))

    def with_payload(self, payload: RigidPayload | SuspendedPayload) -> Settings:
        """These settings with ``payload`` attached (a hanging one replaces the last)."""
        if isinstance(payload, SuspendedPayload):
            return dataclasses.replace(self, pendulum=payload)
        return dataclasses.replace(self, rigid=(*self.rigid, payload))

    def without_payload(self, name: str) -> Settings:
        """These settings without the payload ``name``."""
        pendulum = self.pendulum
        if pendulum is not None and pendulum.name == name:
            pendulum = None
        rigid = tuple(p for p in self.rigid if p.name != name)
        return dataclasses.replace(self, rigid=rigid, pendulum=pendulum)

    def nominal_vehicle(self, free: Scenario) -> Settings:
        """These settings with the airframe's own vehicle again: its mass properties,
        response to commands and realism knobs, no payload (controller, tuning, reference,
        wind kept)."""
        return dataclasses.replace(
            self, base=free.truth, onboard=free.onboard, knobs=VehicleKnobs.of(free), rigid=(),
            pendulum=None,
        )  # fmt: skip

    # ------------------------------------------------------------------ building
    def scenario(
        self, free: Scenario, t_now: float = 0.0, controller_spec: str | None = None
    ) -> Scenario:
        """The free flight ``free`` with these settings (payloads apart: they are put on
        by :meth:`build`); ``controller_spec``: what flies the controller (an added
        controller's file and version, lab.app.controllers), default its name."""
        from lab.app.references import make_reference  # the ILC preset reads a file

        sc = dataclasses.replace(
            free,
            truth_mass=self.base,
            onboard=self.onboard,
            wind=self.wind,
            controller=controller_spec or self.controller,
            l1=self.flown_l1,
            reference=make_reference(self.reference_kind, self.hover, self.step, t_now),
            events=(),
        )
        knobs = {k: v for k, v in self.knobs.by_key().items() if v != knob_value(sc, k)}
        return with_realism(sc, knobs)  # the free flight's own where they are the same

    def build(self, free: Scenario, controller_spec: str | None = None) -> Flight:
        """A new free flight of these settings at t = 0, checked before it is flown.

        The bare vehicle alone may be unable to hover (payloads balance its CG), so it is
        built unchecked, its payloads put on, and then the whole vehicle is checked.

        Args:
            free: the free flight's scenario (room, duration, airframe).
            controller_spec: as in :meth:`scenario`.

        Raises:
            ParameterError: these settings cannot fly (nothing is built).
        """
        flight = Flight(
            self.scenario(free, controller_spec=controller_spec), check_hover=False,
            keep_logs=False,
        )  # fmt: skip
        return self.load(flight)

    def load(self, flight: Flight) -> Flight:
        """Put these settings' payloads on ``flight`` (built unchecked), then check that
        the whole vehicle hovers.

        Raises:
            ParameterError: the rotors cannot hold the vehicle with its payloads.
        """
        for p in self.rigid:
            flight.attach(p, check_hover=False)
        if self.pendulum is not None:
            flight.hang(self.pendulum, check_hover=False)
        flight.set_truth_mass(flight.truth_now())  # the core's hover check, payloads on
        return flight

    def describe_kept(self, free: Scenario, names: Sequence[str] = ()) -> str:
        """What a reset keeps, in words (for the browser's message); ``names``: those of a
        formation's vehicles, top first."""
        kept = []
        if self.base != free.truth:
            kept.append(f"your vehicle (m = {self.base.m:.3f} kg bare)")
        if self.onboard != free.onboard:
            kept.append("its response to commands")
        if self.knobs != VehicleKnobs.of(free):
            kept.append("its battery, rotor lag and motion-capture latency")
        if self.payload_names:
            kept.append("payloads " + ", ".join(self.payload_names))
        if self.crew:
            flown = ", ".join(f"{n} {c}" for n, c in zip(names, self.crew, strict=True))
            kept.append(f"the {self.formation} ({flown}), plots for {names[self.plotted]}")
        else:
            kept.append(f"controller {self.controller}")
        if self.l1 != Settings.of(free).l1:
            kept.append("your L1 tuning")
        kept.append(f"the {self.reference_kind} reference")
        if self.wind.speed > 0 or self.wind.turbulence != "none":
            kept.append(f"wind {self.wind.speed:g} m/s")
        return ", ".join(kept)
