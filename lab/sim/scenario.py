"""A scenario: everything needed to fly one flight, and nothing that depends on the run.

truth vehicle + controllers' model + controller stack + reference + events + duration +
rates + sensor + seed. Build one in Python, or read one from a TOML file
(:mod:`lab.sim.scenario_file`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias, cast

import numpy as np

from lab.control import isolation
from lab.control.architectures import L1Config
from lab.control.baseline import BaselineParams
from lab.control.interface import Controller, VehicleModel
from lab.control.onboard import OnboardParams
from lab.control.params import kernel_view, to_kernel
from lab.control.plugins import absolute_spec, is_spec, load_controller
from lab.control.registry import NAMES, Parts, architecture_of, lookup
from lab.estimation.estimator import EstimatorSettings
from lab.model.airframe import Airframe, linear_drag
from lab.model.bounds import bounded, bounds_of, check_bounds
from lab.model.dynamics import G_EARTH
from lab.model.errors import ParameterError
from lab.model.mass_properties import MassProperties
from lab.model.pendulum import SuspendedPayload
from lab.model.wind import WindParams
from lab.schema import limits
from lab.schema.airframe import load_airframe
from lab.schema.limits import DURATION_MAX
from lab.sim.events import Attach, Detach, Event, Hang, Push
from lab.sim.reference import Hold, Reference
from lab.sim.sensors import SensorParams

#: the longest flight [s]: the whole record (200 Hz, truth, sensors, commands, signals) is
#: kept in memory, about 0.4 GB for an hour (what it costs: lab.schema.limits)
MAX_DURATION = DURATION_MAX

#: the controllers a scenario can name (besides a file: "FILE.py:ClassName"): the registry's
CONTROLLERS = NAMES


def resolve_controller(name: object, base_dir: str | Path | None = None) -> str:
    """The controller ``name`` as a scenario flies it: a built-in name (:data:`CONTROLLERS`)
    as it is, a controller class in a file, ``"path/to/file.py:ClassName"``, with its file
    made absolute (relative to ``base_dir``, default the working folder) once the file loads
    and the class follows the controller interface (:func:`lab.control.plugins.load_controller`;
    while :func:`lab.control.isolation.isolated` is in force, in a process of its own).

    Raises:
        ParameterError: naming ``controller`` and what it may be; for a file, a
            :class:`~lab.control.plugins.ControllerError` naming the file, the line and why.
    """
    if isinstance(name, str) and name in CONTROLLERS:
        return name
    if isinstance(name, str) and is_spec(name):
        spec = absolute_spec(name, base_dir)
        if isolation.active() is not None:
            isolation.check(spec)  # loaded in a process of its own, never in this one
        else:
            load_controller(spec)
        return spec
    raise ParameterError(
        "controller",
        name,
        f"unknown controller; choose from {list(CONTROLLERS)} or give a controller class "
        "as 'path/to/file.py:ClassName'",
    )


#: the most a file's [vehicle] battery_sag may ask for [1/min]: the whole thrust in a minute
BATTERY_SAG_MAX = 1.0

#: the slowest integration [Hz]: the onboard attitude loop needs at least 200 Hz
DYNAMICS_MIN = 200.0


def _rate(default: float) -> Any:
    """A loop's rate [Hz]: > 0, and a file's at least limits.RATE_MIN."""
    why = f"the slowest loop the lab flies is {limits.RATE_MIN:g} Hz"
    return bounded("Hz", default=default, gt=0.0, input_ge=limits.RATE_MIN, why_input=why)


@dataclass(frozen=True)
class Rates:
    """Loop rates [Hz] (thesis hardware: Vicon 200 Hz, commands 70 Hz).

    Attributes:
        dynamics: integration rate of the truth (RK4) [Hz].
        onboard: onboard attitude/climb-rate controller [Hz].
        outer: position-level controllers (baseline, L1) [Hz].
        log: rate of the recorded time series [Hz].
    """

    dynamics: float = bounded(
        "Hz",
        default=1000.0,
        ge=DYNAMICS_MIN,
        input_le=limits.DYNAMICS_MAX,
        why_low="below it the time step 1/rate is too large for the integrator of the "
        "onboard attitude loop, about 25 rad/s; 1 kHz recommended",
        why_input="an hour at 1 kHz is the longest flight: 6 minutes at 10 kHz take as long",
    )
    onboard: float = _rate(200.0)
    outer: float = _rate(70.0)
    log: float = _rate(200.0)

    def __post_init__(self) -> None:
        check_bounds("rates", self)
        for name in ("onboard", "outer", "log"):
            if getattr(self, name) > self.dynamics:
                raise ParameterError(
                    f"rates.{name}", getattr(self, name), "cannot exceed rates.dynamics"
                )

    @property
    def dt(self) -> float:
        """Integration step [s]."""
        return 1.0 / self.dynamics

    def every(self, rate: float, name: str) -> int:
        """Whole number of dynamics steps per period of ``rate``."""
        n = self.dynamics / rate
        if abs(n - round(n)) > 1e-9:
            raise ParameterError(
                f"rates.{name}", rate, f"must divide rates.dynamics = {self.dynamics} Hz exactly"
            )
        return round(n)


#: how far ahead a reference is checked against the flight volume [s]
REFERENCE_HORIZON = 60.0
#: how far inside the flight volume a reference must stay [m]: the hull and an overshoot
REFERENCE_CLEARANCE = 0.2


#: the floor's and the ceiling's bounds in a file (a test flies far wider volumes)
_FAR: dict[str, Any] = {"input_ge": -limits.POSITION_MAX, "input_le": limits.POSITION_MAX}


@dataclass(frozen=True)
class FlightVolume:
    """Where a flight may go before it is stopped, and what counts as lost control.

    Attributes:
        ground_z: the floor [m] (inertial z).
        xy_max: half-width of the safety net in x and y [m].
        z_max: ceiling [m].
        speed_max: speed that counts as divergence [m/s].
        rate_max: rotation rate that counts as divergence [rad/s].
        pitch_max: pitch magnitude that counts as the Euler singularity [rad].
    """

    ground_z: float = bounded("m", default=0.0, **_FAR)
    xy_max: float = bounded("m", default=20.0, gt=0.0, input_le=limits.POSITION_MAX)
    z_max: float = bounded("m", default=20.0, **_FAR)
    speed_max: float = bounded("m/s", default=30.0, gt=0.0, input_le=limits.SPEED_MAX)
    rate_max: float = bounded("rad/s", default=60.0, gt=0.0, input_le=limits.SPIN_MAX)
    pitch_max: float = bounded(
        "rad",
        default=math.radians(80.0),
        gt=0.0,
        lt=math.pi / 2,
        why="the Euler angles' singularity is at pi/2",
    )

    def __post_init__(self) -> None:
        check_bounds("volume", self)

    def kernel(self) -> VolumeKernel:
        """The numbers as the compiled loop reads them."""
        return to_kernel(self, VolumeKernel)

    def require_reachable(
        self,
        reference: Reference,
        t0: float = 0.0,
        horizon: float = REFERENCE_HORIZON,
        clearance: float = REFERENCE_CLEARANCE,
    ) -> None:
        """Refuse a reference that leads the vehicle out of this volume.

        The reference is sampled every 50 ms over ``[t0, t0 + horizon]`` [s]; every desired
        position must lie ``clearance`` [m] inside the volume (above the floor, below the
        ceiling, within the safety net), or the vehicle following it would stop there.

        Raises:
            ParameterError: naming the first point that cannot be reached, when and why.
        """
        t = t0 + np.arange(0.0, horizon + 1e-9, 0.05)
        p = reference.sample(t)[:, :3]
        checks = (
            (
                p[:, 2] < self.ground_z + clearance,
                f"below the floor: z must stay {clearance:g} m above the floor at "
                f"z = {self.ground_z:g} m",
            ),
            (
                p[:, 2] > self.z_max - clearance,
                f"above the ceiling: z must stay {clearance:g} m below the ceiling at "
                f"z = {self.z_max:g} m",
            ),
            (
                np.max(np.abs(p[:, :2]), axis=1) > self.xy_max - clearance,
                f"outside the room: x and y must stay {clearance:g} m inside the safety net "
                f"at +-{self.xy_max:g} m",
            ),
        )
        for bad, why in checks:
            if np.any(bad):
                k = int(np.argmax(bad))
                raise ParameterError(
                    "reference",
                    [round(float(v), 3) for v in p[k]],
                    f"the vehicle cannot get there, {t[k] - t0:.3g} s from now it would be {why}",
                )


if TYPE_CHECKING:  # the kernel view has the dataclass's field names (as floats)
    VolumeKernel: TypeAlias = FlightVolume
else:
    VolumeKernel = kernel_view(FlightVolume, "VolumeKernel")


@dataclass(frozen=True)
class InitialState:
    """Initial truth state (defaults: at rest at the reference start)."""

    position_I: tuple[float, float, float] | None = None
    euler: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity_B: tuple[float, float, float] = (0.0, 0.0, 0.0)
    omega_B: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Scenario:
    """One flight, fully specified.

    Attributes:
        name: short name.
        airframe: the vehicle (rotors, drag, nominal mass properties).
        truth_mass: the **true** mass properties at t = 0 (default: the airframe's nominal).
        model_mass: what the **controllers believe** (default: the airframe's nominal,
            no payload). Truth and model are always separate objects.
        drag_B: linear drag on the **true** vehicle's body velocity, (x, y, z) [N/(m/s)]
            (default None: the airframe's; ``(0, 0, 0)`` turns drag off). The controllers'
            model keeps the airframe's documented drag either way (``VehicleModel.drag_B``).
        battery_sag: the fraction of every rotor's thrust the **true** vehicle's battery
            loses per minute of flight [1/min] (default 0: none). At time t the rotors give
            ``max(0, 1 - battery_sag t / 60 s)`` times the force they are commanded (after the
            rotor limits and the motor lag); the flight's clock starts on a full battery. The
            controllers' model knows nothing of it: the onboard climb loop's integral takes
            the loss up (docs/realism.md §3).
        controller: a built-in controller (:data:`CONTROLLERS`; "motors": fixed rotor
            forces, no controller) or a controller class in a file, "FILE.py:ClassName"
            (a relative FILE from the working folder; the scenario-file reader makes it
            relative to the file).
        reference: the desired position and heading over time.
        duration: flight time [s].
        events: payloads attached or dropped, pushes.
        rates: loop rates.
        sensor: motion-capture noise and latency.
        seed: seed of the sensor noise.
        wind: the steady wind and turbulence the true vehicle flies in (default: calm;
            :class:`lab.model.wind.WindParams`); the controllers' model knows nothing of it.
        onboard: onboard-controller gains and command limits.
        baseline: baseline-controller gains.
        l1: L1 architecture tuning; default: the thesis's tuned values of the architecture
            the controller names.
        estimator: the settings of the ``"parametric"`` controller's filter.
        fixed_forces: rotor forces for the ``"motors"`` stack [N].
        initial: initial truth state.
        volume: flight volume and divergence limits.
        gravity: g [m/s^2] for truth and model.
        description: a sentence for the user.
    """

    name: str = "flight"
    airframe: Airframe = field(default_factory=load_airframe)
    truth_mass: MassProperties | None = None
    model_mass: MassProperties | None = None
    drag_B: tuple[float, float, float] | None = None
    battery_sag: float = bounded(
        "1/min",
        default=0.0,
        ge=0.0,
        input_le=BATTERY_SAG_MAX,
        why="0: no sag",
        why_input="the whole thrust lost in a minute",
    )
    controller: str = "baseline"
    reference: Reference = field(default_factory=Hold)
    duration: float = 10.0
    events: tuple[Event, ...] = ()
    rates: Rates = field(default_factory=Rates)
    sensor: SensorParams = field(default_factory=SensorParams)
    seed: int = 0
    wind: WindParams = field(default_factory=WindParams)
    onboard: OnboardParams = field(default_factory=OnboardParams)
    baseline: BaselineParams = field(default_factory=BaselineParams)
    l1: L1Config | None = None
    estimator: EstimatorSettings = field(default_factory=EstimatorSettings)
    fixed_forces: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    initial: InitialState = field(default_factory=InitialState)
    volume: FlightVolume = field(default_factory=FlightVolume)
    gravity: float = G_EARTH
    description: str = ""

    def __post_init__(self) -> None:
        resolve_controller(self.controller)  # a file: it loads, the class is a controller
        if not isinstance(self.duration, int | float) or not math.isfinite(self.duration):
            raise ParameterError("duration", self.duration, "must be a finite number of seconds")
        if self.duration <= 0:
            raise ParameterError("duration", self.duration, "must be > 0 s")
        if self.duration > MAX_DURATION:
            raise ParameterError(
                "duration",
                self.duration,
                f"must be <= {MAX_DURATION:g} s (one hour: a flight's full record is kept)",
            )
        if not math.isfinite(self.gravity) or self.gravity < 0:
            raise ParameterError("gravity", self.gravity, "must be a finite number >= 0")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError("seed", self.seed, "must be a whole number >= 0")
        if not isinstance(self.wind, WindParams):
            raise ParameterError("wind", self.wind, "must be a WindParams")
        if self.drag_B is not None:
            linear_drag(self.drag_B, "drag_B")
        sag = bounds_of(self)["battery_sag"].refusal(self.battery_sag)
        if sag is not None:
            raise ParameterError("vehicle.battery_sag", self.battery_sag, sag)
        forces = np.asarray(self.fixed_forces, dtype=float)
        if forces.shape != (4,) or not np.all(np.isfinite(forces)) or np.any(forces < 0):
            raise ParameterError(
                "fixed_forces", self.fixed_forces, "must be 4 finite forces >= 0 N"
            )
        names: set[str] = set()
        hanging = False
        # in time order; a mistake is named by the event's place in ``events``
        for i, ev in sorted(enumerate(self.events), key=lambda p: p[1].t):
            where = f"events[{i}].t"
            if not isinstance(ev.t, int | float) or not math.isfinite(ev.t) or ev.t < 0:
                raise ParameterError(where, ev.t, "an event time must be a number >= 0 s")
            if ev.t > self.duration:
                raise ParameterError(
                    where, ev.t, f"the event comes after the end of the flight ({self.duration} s)"
                )
            if isinstance(ev, Attach | Hang):
                if ev.payload.name in names:
                    raise ParameterError(
                        f"events[{i}].name", ev.payload.name, "a payload of this name is attached"
                    )
                if isinstance(ev, Hang):
                    if hanging:
                        raise ParameterError(
                            f"events[{i}]", ev.payload.name, "only one suspended payload at a time"
                        )
                    hanging = True
                names.add(ev.payload.name)
            elif isinstance(ev, Detach):
                if ev.name not in names:
                    raise ParameterError(
                        f"events[{i}].name", ev.name, "no payload of this name is attached then"
                    )
                names.discard(ev.name)
            elif not isinstance(ev, Push):
                raise ParameterError(f"events[{i}]", ev, "unknown event type")

    def l1_config(self) -> L1Config:
        """The L1 tuning in use (defaults of the named architecture)."""
        arch = architecture_of(self.controller)
        if self.l1 is not None:
            if arch is not None and self.l1.architecture != arch:
                raise ParameterError(
                    "l1.architecture",
                    self.l1.architecture,
                    f"does not match controller {self.controller}",
                )
            return self.l1
        return L1Config(arch or "velocity")

    def make_controller(self) -> Controller | None:
        """A fresh instance of the scenario's controller (None for "motors"), built by its
        entry in the controller registry (:mod:`lab.control.registry`)."""
        entry = lookup(self.controller)
        l1 = self.l1_config() if entry.architecture is not None else None
        return entry.factory(Parts(self.baseline, l1, self.estimator, self.rates.outer))

    @property
    def truth(self) -> MassProperties:
        """True mass properties at t = 0."""
        return self.truth_mass if self.truth_mass is not None else self.airframe.mass

    @property
    def truth_drag_B(self) -> np.ndarray:
        """Linear drag on the true vehicle's v_B [N/(m/s)]: ``drag_B``, else the airframe's."""
        return self.airframe.drag_B if self.drag_B is None else linear_drag(self.drag_B)

    @property
    def model(self) -> MassProperties:
        """The controllers' model of the mass properties."""
        return self.model_mass if self.model_mass is not None else self.airframe.mass

    def truth_at(self, t: float) -> MassProperties:
        """The true rigid mass properties at time ``t`` [s] (of the last phase started by
        then)."""
        return [ph for ph in self.truth_phases() if ph.t <= t][-1].mass

    def truth_phases(self) -> list[TruthPhase]:
        """The truth over time: a new phase at every payload event."""
        current = self.truth
        rigid: dict[str, object] = {}
        pendulum: SuspendedPayload | None = None
        phases = [TruthPhase(0.0, current, (), None)]
        for ev in sorted(self.events, key=lambda e: e.t):
            if isinstance(ev, Attach):
                current = current.with_payload(ev.payload)
                rigid[ev.payload.name] = ev.payload
            elif isinstance(ev, Hang):
                pendulum = ev.payload
            elif isinstance(ev, Detach):
                if pendulum is not None and ev.name == pendulum.name:
                    pendulum = None
                else:
                    current = current.without_payload(rigid.pop(ev.name))  # type: ignore[arg-type]  # a rigid payload by that name
            else:
                continue
            names = tuple(rigid) + ((pendulum.name,) if pendulum is not None else ())
            phases.append(TruthPhase(ev.t, current, names, pendulum))
        return phases


@dataclass(frozen=True)
class TruthPhase:
    """The truth from time ``t`` on: rigid mass properties, payload names, hanging payload."""

    t: float
    mass: MassProperties
    payloads: tuple[str, ...]
    pendulum: SuspendedPayload | None

    def hover_equivalent(self) -> MassProperties:
        """Mass properties that load the rotors like this truth at rest (for checks)."""
        if self.pendulum is None:
            return self.mass
        return self.mass.with_payload(self.pendulum.hanging_equivalent())


def vehicle_model(sc: Scenario) -> VehicleModel:
    """What the scenario's controllers may know of the vehicle: its model, never the truth."""
    rot = sc.airframe.rotor
    ob = sc.onboard
    return VehicleModel(
        mass=sc.model,
        gravity=sc.gravity,
        arm_length=rot.arm_length,
        gamma=rot.gamma,
        F_min=rot.F_min,
        F_max=rot.F_max,
        tilt_max=ob.tilt_max,
        climb_rate_max=ob.climb_rate_max,
        yaw_rate_max=ob.yaw_rate_max,
        onboard=ob,
        sensor_rate=sc.sensor.rate,
        sensor_noise=tuple(float(v) for v in sc.sensor.noise_std()),
        drag_B=cast(  # the data sheet's three, not the truth's
            "tuple[float, float, float]", tuple(float(v) for v in sc.airframe.drag_B)
        ),
    )
