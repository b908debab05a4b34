"""The realism knobs of the simulated vehicle and the ranges published measurements give them.

Each knob is a scenario key (``[onboard] command_delay``, ``[vehicle] battery_sag``, ...)
that changes what the simulated vehicle does with its commands, its rotors or its motion
capture, and never the controllers' model. :data:`REALISM_RANGES` is the one table of the
published range of each, in the key's unit, with where it comes from; docs/realism.md gives
the sources and is checked against it (tests/test_realism_docs.py). A range derived through
the lab's own loops (the tilt and climb lags: a published response time, turned into the
lag that gives it) is pinned by a test that flies the lab's loop at its ends.

:func:`with_realism` sets knobs on a :class:`~lab.sim.scenario.Scenario` and
:func:`knob_value` reads one; :func:`check_knob` refuses a value its parameter cannot take,
by the bound declared on the parameter's field; :func:`outside_published` says which values
lie outside their published range (the ``sim-to-real`` exercise refuses them);
:func:`live_span` is the span the browser's Vehicle tab offers for a knob.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from lab.control.onboard import OnboardParams
from lab.model.airframe import Rotor
from lab.model.bounds import Bound, bounds_of
from lab.model.errors import ParameterError
from lab.schema.airframe import load_airframe
from lab.sim.scenario import Scenario
from lab.sim.sensors import SensorParams


@dataclass(frozen=True)
class Knob:
    """One realism knob and its published range.

    Attributes:
        key: the scenario key, ``table.key`` ("onboard.command_delay").
        unit: the key's unit.
        low, high: the published range in that unit (None: no published range is known).
        source: where the range comes from (a section of docs/realism.md names the source).
    """

    key: str
    unit: str
    low: float | None
    high: float | None
    source: str

    @property
    def published(self) -> bool:
        return self.low is not None and self.high is not None

    def range_text(self) -> str:
        """``0.05-0.2 s``, or ``none published``."""
        if self.low is None or self.high is None:
            return "none published"
        unit = f" {self.unit}" if self.unit != "-" else ""
        return f"{self.low:g}-{self.high:g}{unit}"


#: Bitcraze: a Crazyflie's thrust at 3.0 V about 40 % below that at 3.7 V, over its stated
#: flight time of 7 minutes (docs/realism.md §3): the most thrust a battery loses a minute
BITCRAZE_SAG_PER_MIN = 0.40 / 7.0

#: the knobs, by scenario key (docs/realism.md §1 lists them in this order)
REALISM_RANGES: dict[str, Knob] = {
    k.key: k
    for k in (
        Knob(
            "onboard.command_delay", "s", 0.05, 0.2, "tum_ardrone: 100 ms, re-estimated 50-200 ms"
        ),
        Knob("onboard.command_jitter", "s", 0.0, 0.075, "no measurement: half the 50-200 ms band"),
        Knob("onboard.att_cmd_tau", "s", 0.03, 0.065, "tum_ardrone: 63 % of a tilt in 0.10-0.14 s"),
        Knob("onboard.climb_cmd_tau", "s", 0.0, 0.85, "63 % of a climb in 0.2-1.2 s"),
        Knob("onboard.descent_gain", "-", 1.0, 2.0, "symmetric, to tum_ardrone's 2"),
        Knob("sensor.latency", "s", 0.006, 0.025, "Qualisys: 6-7 ms at 200 Hz to 25 ms"),
        Knob("sensor.noise_position", "m", None, None, "no published figure for the setup"),
        Knob("sensor.noise_attitude", "rad", None, None, "no published figure for the setup"),
        Knob("sensor.noise_velocity", "m/s", None, None, "no published figure for the setup"),
        Knob("sensor.noise_rate", "rad/s", None, None, "no published figure for the setup"),
        Knob("vehicle.battery_sag", "1/min", 0.0, BITCRAZE_SAG_PER_MIN, "Bitcraze: 40 % in 7 min"),
        Knob("vehicle.motor_tau", "s", None, None, "none for the AR.Drone"),
    )
}


def outside_published(values: dict[str, float]) -> list[str]:
    """Why each of ``values`` (by scenario key) cannot be a published setting: an unknown
    knob, one without a published range, a value outside its range, or a jitter that takes
    a command's delay out of the delay's published range. Empty: all are inside."""
    out = []
    for key, value in values.items():
        knob = REALISM_RANGES.get(key)
        if knob is None:
            out.append(f"{key}: not a realism knob; choose from {sorted(REALISM_RANGES)}")
        elif knob.low is None or knob.high is None:
            out.append(f"{key}: no published range is known, so no fit may set it")
        elif not knob.low <= value <= knob.high:
            out.append(f"{key} = {value:g}: outside the published range {knob.range_text()}")
    delay = REALISM_RANGES["onboard.command_delay"]
    d = values.get("onboard.command_delay")
    j = values.get("onboard.command_jitter", 0.0)
    if d is not None and j and delay.low is not None and delay.high is not None:
        if d - j < delay.low or d + j > delay.high:
            out.append(
                f"onboard.command_jitter = {j:g}: command_delay +- command_jitter = "
                f"{d - j:g}-{d + j:g} s leaves the published delay range {delay.range_text()}"
            )
    return out


def with_realism(scenario: Scenario, values: dict[str, float]) -> Scenario:
    """``scenario`` with the realism knobs ``values`` (by scenario key) set; the objects
    check their own bounds (:class:`~lab.model.errors.ParameterError`)."""
    groups: dict[str, dict[str, Any]] = {"onboard": {}, "sensor": {}, "vehicle": {}}
    for key, value in values.items():
        if key not in REALISM_RANGES:
            raise ParameterError(
                key, value, f"not a realism knob; choose from {list(REALISM_RANGES)}"
            )
        table, _, name = key.partition(".")
        groups[table][name] = float(value)
    sc = scenario
    if groups["onboard"]:
        sc = dataclasses.replace(sc, onboard=dataclasses.replace(sc.onboard, **groups["onboard"]))
    if groups["sensor"]:
        sc = dataclasses.replace(sc, sensor=dataclasses.replace(sc.sensor, **groups["sensor"]))
    vehicle = groups["vehicle"]
    if "motor_tau" in vehicle:
        rotor = dataclasses.replace(sc.airframe.rotor, motor_tau=vehicle.pop("motor_tau"))
        sc = dataclasses.replace(sc, airframe=dataclasses.replace(sc.airframe, rotor=rotor))
    return dataclasses.replace(sc, **vehicle) if vehicle else sc


#: the parameter dataclass whose field each table's knobs are (the bounds live there)
_OWNERS: dict[str, Any] = {"onboard": OnboardParams, "sensor": SensorParams, "vehicle": Scenario}


def knob_bound(key: str) -> Bound:
    """The bound and unit declared on the field of knob ``key`` (``vehicle.motor_tau`` is
    the rotor's, :class:`~lab.model.airframe.Rotor`)."""
    if key not in REALISM_RANGES:
        raise ParameterError("knob", key, f"not a realism knob; choose from {list(REALISM_RANGES)}")
    table, _, name = key.partition(".")
    return bounds_of(Rotor if key == "vehicle.motor_tau" else _OWNERS[table])[name]


def check_knob(key: str, value: float, file: bool = False) -> None:
    """Refuse a ``value`` knob ``key`` cannot take, with its key, bound and unit
    (``vehicle.battery_sag = -0.1: must be >= 0 1/min (0: no sag)``); ``file``: also past
    what a scenario file may ask for (the bound's input limits, the browser's too).

    Raises:
        ParameterError: the value is impossible (or past a file's limit).
    """
    bound = knob_bound(key)
    why = (bound.for_input() if file else bound).refusal(value)
    if why is not None:
        raise ParameterError(key, value, why)


def knob_value(scenario: Scenario, key: str) -> float:
    """The value of knob ``key`` in ``scenario`` (the inverse of :func:`with_realism`)."""
    knob_bound(key)  # a known knob
    table, _, name = key.partition(".")
    if key == "vehicle.motor_tau":
        return float(scenario.airframe.rotor.motor_tau)
    owner = scenario if table == "vehicle" else getattr(scenario, table)
    return float(getattr(owner, name))


def live_span(key: str) -> tuple[float, float]:
    """The span the Vehicle tab's slider of knob ``key`` offers: from the least its field
    takes to the top of its published range; a knob with no published range, the rotors'
    lag, up to the one figure in the lab's sources, the Crazyflie 2.1's (docs/realism.md §6)."""
    bound, knob = knob_bound(key), REALISM_RANGES[key]
    low = bound.ge if bound.ge is not None else knob.low
    if key == "vehicle.motor_tau":
        return float(low or 0.0), float(load_airframe("crazyflie21").rotor.motor_tau)
    if low is None or knob.high is None:
        raise ParameterError("knob", key, "has no span to offer: no published range")
    return float(low), float(knob.high)
