"""Scenario files: a flight written as TOML, read into a :class:`~lab.sim.scenario.Scenario`.

The format is documented in the README ("Writing a scenario"); the files in
``lab/sim/scenarios/`` are examples. Reading is strict: an unknown key, a missing key or a
value of the wrong type is reported with its name, its line and the reason, so a typo never
silently falls back to a default.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from lab.control.architectures import THESIS_K, L1Config, default_axes
from lab.control.baseline import BaselineParams
from lab.control.onboard import OnboardParams
from lab.control.plugins import absolute_spec, is_spec, load_controller
from lab.estimation.estimator import EstimatorSettings
from lab.model.airframe import Airframe, linear_drag, load_airframe
from lab.model.errors import ParameterError
from lab.model.mass_properties import MassProperties, RigidPayload
from lab.model.pendulum import SuspendedPayload
from lab.resources import scenarios_dir
from lab.sim.events import Attach, Detach, Hang, Push
from lab.sim.reference import Hold, Reference, Steps, Waypoints
from lab.sim.reference import Path as PathRef
from lab.sim.scenario import CONTROLLERS, FlightVolume, InitialState, Rates, Scenario
from lab.sim.sensors import SensorParams

SCENARIO_DIR = scenarios_dir()
MAX_FILE_BYTES = 1_000_000


class ScenarioFileError(ParameterError):
    """A scenario file that cannot be read: names the file, the key, its line and why."""

    def __init__(self, path: str, key: str, value: object, reason: str, line: int | None) -> None:
        where = f"{path}, line {line}" if line else path
        self.path, self.line = path, line
        super().__init__(key, value, reason)
        self.args = (
            f"{where}: {key} = {value!r}: {reason}"
            if value is not _MISSING
            else f"{where}: {key}: {reason}",
        )

    def __str__(self) -> str:
        return str(self.args[0])


_MISSING = object()

_TOP = {
    "name", "description", "controller", "duration", "seed", "gravity", "fixed_forces",
    "vehicle", "model", "reference", "events", "rates", "sensor", "initial", "volume",
    "onboard", "baseline", "l1", "estimator",
}  # fmt: skip
_L1 = {
    "omega_c", "m", "Gamma", "sigma_max", "epsilon", "law", "filter_order", "K",
    "velocity_feedforward",
}  # fmt: skip
_VEHICLE = {"airframe", "mass", "r_off", "J_cg", "J", "drag_B"}
#: [vehicle] keys that are not mass properties
_NOT_MASS = {"airframe", "drag_B"}
_REFERENCE = {"type", "position", "start", "steps", "points", "psi"}
_EVENT = {
    "attach": {"type", "t", "name", "mass", "position", "size"},
    "detach": {"type", "t", "name"},
    "push": {"type", "t", "duration", "force", "torque"},
    "hang": {"type", "t", "name", "mass", "length", "position", "swing", "azimuth"},
}


class _Reader:
    """Strict access to the parsed TOML with line numbers for messages."""

    def __init__(self, path: str, text: str, table: str = "", line_offset: int = 0) -> None:
        self.path = path
        self.lines = text.splitlines()
        self.table = table  # the scenario's own table in a larger file ("scenario" in a lesson)
        self.line_offset = line_offset  # lines of the file before ``text``

    def line_of(self, dotted: str) -> int | None:
        """Best-effort line of a key: its last path component after its table header (the
        [[events]] header of the i-th event for ``events[i].key``); None if not found."""
        parts = dotted.split(".")
        key = re.sub(r"\[\d+\]", "", parts[-1])
        tables = ([self.table] if self.table else []) + parts[:-1]
        start = 0
        for depth in range(1, len(tables) + 1):
            name = ".".join(re.sub(r"\[\d+\]", "", t) for t in tables[:depth])
            index = re.search(r"\[(\d+)\]$", tables[depth - 1])
            header = re.compile(r"^\s*\[\[?\s*" + re.escape(name) + r"\s*\]\]?\s*(#.*)?$")
            hits = [i for i in range(start, len(self.lines)) if header.match(self.lines[i])]
            k = int(index.group(1)) if index else 0
            if len(hits) <= k:
                return None  # the table was not written in the file (a default, or generated)
            start = hits[k] + 1
        pat = re.compile(r"(^|[\s{,])" + re.escape(key) + r"\s*=")
        for i in range(start, len(self.lines)):
            if re.match(r"^\s*\[", self.lines[i]):
                break  # the next table: the key is not in this one
            if pat.search(self.lines[i]):
                return i + 1 + self.line_offset
        return None

    def error(self, key: str, value: object, reason: str) -> ScenarioFileError:
        return ScenarioFileError(self.path, key, value, reason, self.line_of(key))

    def check_keys(self, table: dict[str, Any], allowed: set[str], prefix: str) -> None:
        for key in table:
            if key not in allowed:
                name = f"{prefix}.{key}" if prefix else key
                raise self.error(
                    name, table[key], f"unknown key; allowed here: {', '.join(sorted(allowed))}"
                )

    def number(
        self, table: dict[str, Any], key: str, prefix: str, default: object = _MISSING
    ) -> float:
        name = f"{prefix}.{key}" if prefix else key
        if key not in table:
            if default is _MISSING:
                raise ScenarioFileError(
                    self.path, name, _MISSING, "missing key (a number is required)", None
                )
            return default  # type: ignore[return-value]
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.error(name, v, "must be a number")
        if not math.isfinite(v):
            raise self.error(name, v, "must be finite (no nan or inf)")
        return float(v)

    def vector(self, table: dict[str, Any], key: str, prefix: str, n: int = 3) -> tuple[float, ...]:
        name = f"{prefix}.{key}" if prefix else key
        v = table[key]
        if (
            not isinstance(v, list)
            or len(v) != n
            or any(isinstance(a, bool) or not isinstance(a, int | float) for a in v)
        ):
            raise self.error(name, v, f"must be a list of {n} numbers")
        if not all(math.isfinite(a) for a in v):
            raise self.error(name, v, "must be finite (no nan or inf)")
        return tuple(float(a) for a in v)

    def section(self, data: dict[str, Any], key: str) -> dict[str, Any]:
        v = data.get(key, {})
        if not isinstance(v, dict):
            raise self.error(key, v, "must be a table ([" + key + "])")
        return v

    def dataclass_section(self, data: dict[str, Any], key: str, cls: Callable[..., Any]) -> Any:
        table = self.section(data, key)
        allowed = set(cls.__dataclass_fields__)  # type: ignore[attr-defined]
        self.check_keys(table, allowed, key)
        kwargs = {k: self.number(table, k, key) for k in table}
        try:
            return cls(**kwargs)
        except ParameterError as exc:
            raise self.error(exc.name, exc.value, exc.reason) from None


def _mass_from(
    r: _Reader, table: dict[str, Any], prefix: str, nominal: MassProperties
) -> MassProperties | None:
    if not table:
        return None
    r.check_keys(table, _VEHICLE, prefix)
    if prefix == "model" and "drag_B" in table:
        why = "the controllers' model has no drag; set it in [vehicle]"
        raise r.error("model.drag_B", table["drag_B"], why)
    keys = set(table) - _NOT_MASS
    if not keys:
        return None
    m = r.number(table, "mass", prefix, nominal.m)
    r_off = r.vector(table, "r_off", prefix) if "r_off" in table else tuple(nominal.r_off)
    try:
        if "J" in table:
            return MassProperties(m, r_off, np.array(table["J"], dtype=float))
        J_cg = table.get("J_cg", nominal.J_cg)
        return MassProperties.from_cg_inertia(m, r_off, np.array(J_cg, dtype=float))
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ParameterError):
            raise r.error(f"{prefix}.{exc.name}", exc.value, exc.reason) from None
        raise r.error(
            f"{prefix}.J", table.get("J", table.get("J_cg")), "must be 3 numbers or a 3x3 matrix"
        ) from None


def _drag(r: _Reader, vehicle: dict[str, Any]) -> tuple[float, float, float] | None:
    """``[vehicle] drag_B``: the true vehicle's linear drag (x, y, z) [N/(m/s)], or None."""
    if "drag_B" not in vehicle:
        return None
    d = r.vector(vehicle, "drag_B", "vehicle")
    try:
        linear_drag(d, "vehicle.drag_B")
    except ParameterError as exc:
        raise r.error(exc.name, vehicle["drag_B"], exc.reason) from None
    return d  # type: ignore[return-value]


def _timed_points(
    r: _Reader, items: object, key: str, may_be_empty: bool
) -> tuple[list[float], list[tuple[float, ...]]]:
    """A list of ``{t = ..., position = [...]}`` tables: their times and positions."""
    if not isinstance(items, list) or (not items and not may_be_empty):
        raise r.error(key, items, "must be a list of {t = ..., position = [...]}")
    times, points = [], []
    for i, item in enumerate(items):
        name = f"{key}[{i}]"
        if not isinstance(item, dict):
            raise r.error(name, item, "must be {t = ..., position = [...]}")
        r.check_keys(item, {"t", "position"}, name)
        times.append(r.number(item, "t", name))
        if "position" not in item:
            raise r.error(name, item, "missing key 'position'")
        points.append(r.vector(item, "position", name))
    return times, points


def _reference(r: _Reader, table: dict[str, Any]) -> Reference:
    if not table:
        return Hold()
    r.check_keys(table, _REFERENCE, "reference")
    kind = table.get("type")
    psi = r.number(table, "psi", "reference", 0.0)
    if kind is None:
        raise ScenarioFileError(
            r.path,
            "reference.type",
            _MISSING,
            "missing key: one of hold, steps, waypoints, path",
            r.line_of("reference.psi"),
        )
    try:
        if kind == "hold":
            pos = (
                r.vector(table, "position", "reference") if "position" in table else (0.0, 0.0, 1.0)
            )
            return Hold(pos, psi)
        if kind == "steps":
            start = r.vector(table, "start", "reference") if "start" in table else (0.0, 0.0, 1.0)
            times, points = _timed_points(r, table.get("steps", []), "reference.steps", True)
            return Steps(start, tuple(times), tuple(points), psi)
        if kind in ("waypoints", "path"):
            times, points = _timed_points(r, table.get("points"), "reference.points", False)
            cls = Waypoints if kind == "waypoints" else PathRef
            return cls(tuple(times), tuple(points), psi)
    except ParameterError as exc:
        if isinstance(exc, ScenarioFileError):
            raise
        raise r.error(exc.name, exc.value, exc.reason) from None
    raise r.error(
        "reference.type", kind, "unknown reference type; choose hold, steps, waypoints or path"
    )


def _events(r: _Reader, raw: object, airframe: Airframe) -> tuple:
    if not isinstance(raw, list):
        raise r.error("events", raw, "must be a list of [[events]] tables")
    events = []
    for i, ev in enumerate(raw):
        name = f"events[{i}]"
        if not isinstance(ev, dict):
            raise r.error(name, ev, "must be a table")
        kind = ev.get("type")
        if kind not in _EVENT:
            raise r.error(f"{name}.type", kind, "must be attach, hang, detach or push")
        r.check_keys(ev, _EVENT[kind], name)
        t = r.number(ev, "t", name)
        try:
            if kind == "attach":
                pos = ev.get("position")
                if pos is None:
                    raise r.error(f"{name}.position", pos, "missing key: a leg name or [x, y, z] m")
                position = (
                    airframe.leg(pos) if isinstance(pos, str) else r.vector(ev, "position", name)
                )
                size = r.vector(ev, "size", name) if "size" in ev else (0.0, 0.0, 0.0)
                payload = RigidPayload(
                    r.number(ev, "mass", name), position, size, str(ev.get("name", f"payload{i}"))
                )
                events.append(Attach(t, payload))
            elif kind == "hang":
                pos = ev.get("position")
                if pos is None:
                    raise r.error(f"{name}.position", pos, "missing key: a leg name or [x, y, z] m")
                attach = (
                    airframe.leg(pos) if isinstance(pos, str) else r.vector(ev, "position", name)
                )
                pend = SuspendedPayload(
                    r.number(ev, "mass", name),
                    r.number(ev, "length", name),
                    np.asarray(attach),
                    r.number(ev, "swing", name, 0.0),
                    r.number(ev, "azimuth", name, 0.0),
                    name=str(ev.get("name", f"pendulum{i}")),
                )
                events.append(Hang(t, pend))
            elif kind == "detach":
                if "name" not in ev:
                    raise r.error(f"{name}.name", None, "missing key: the payload to drop")
                events.append(Detach(t, str(ev["name"])))
            else:
                force = r.vector(ev, "force", name) if "force" in ev else (1.0, 0.0, 0.0)
                torque = r.vector(ev, "torque", name) if "torque" in ev else (0.0, 0.0, 0.0)
                events.append(
                    Push(t, r.number(ev, "duration", name, 0.1), np.array(force), np.array(torque))
                )
        except ParameterError as exc:
            if isinstance(exc, ScenarioFileError):
                raise
            key = exc.name.split(".")[-1]
            key = "position" if key == "leg" else key  # a leg is named by the position key
            raise r.error(f"{name}.{key}", exc.value, exc.reason) from None
    return tuple(events)


def _l1_section(r: _Reader, data: dict[str, Any], controller: str) -> L1Config | None:
    """The [l1] table: per-axis lists of three (x, y, z) or one value for all axes."""
    table = r.section(data, "l1")
    if not table:
        return None
    if not controller.startswith("l1_"):
        raise r.error("l1", table, f"an [l1] table needs an L1 controller, not {controller!r}")
    r.check_keys(table, _L1, "l1")
    arch = controller[3:]
    axes = list(default_axes(arch))

    def per_axis(key: str) -> list[object] | None:
        if key not in table:
            return None
        v = table[key]
        vals = v if isinstance(v, list) else [v, v, v]
        if len(vals) != 3:
            raise r.error(f"l1.{key}", v, "one value, or a list of three (x, y, z)")
        return vals

    try:
        for key in ("omega_c", "m", "Gamma", "sigma_max", "epsilon", "law", "filter_order"):
            vals = per_axis(key)
            if vals is None:
                continue
            for i, v in enumerate(vals):
                if key in ("law",) and not isinstance(v, str):
                    raise r.error(f"l1.{key}", v, "must be a string")
                if key not in ("law",) and (isinstance(v, bool) or not isinstance(v, int | float)):
                    raise r.error(f"l1.{key}", v, "must be a number")
                axes[i] = dataclasses.replace(axes[i], **{key: v})
        K = tuple(float(k) for k in per_axis("K") or THESIS_K)  # type: ignore[arg-type]
        ff = table.get("velocity_feedforward", True)
        if not isinstance(ff, bool):
            raise r.error("l1.velocity_feedforward", ff, "must be true or false")
        return L1Config(arch, tuple(axes), K, ff)  # type: ignore[arg-type]
    except ParameterError as exc:
        if isinstance(exc, ScenarioFileError):
            raise
        raise r.error(exc.name, exc.value, exc.reason) from None


def _estimator_section(r: _Reader, data: dict[str, Any]) -> EstimatorSettings:
    """The ``[estimator]`` table: the settings of the parametric controller's filter."""
    table = r.section(data, "estimator")
    r.check_keys(table, set(EstimatorSettings.__dataclass_fields__), "estimator")
    kwargs: dict[str, Any] = {}
    for key, value in table.items():
        if key == "outputs":
            if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
                raise r.error("estimator.outputs", value, "a list of channel groups")
            kwargs[key] = tuple(value)
        elif key in ("noise", "drag_B"):
            kwargs[key] = r.vector(table, key, "estimator", 4 if key == "noise" else 3)
        elif key == "substeps":
            kwargs[key] = value
        else:
            kwargs[key] = r.number(table, key, "estimator")
    try:
        return EstimatorSettings(**kwargs)
    except ParameterError as exc:
        raise r.error(exc.name, exc.value, exc.reason) from None


def scenario_from_text(text: str, path: str = "<scenario>") -> Scenario:
    """Parse a scenario from TOML text (``path`` is used in messages)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        raise ScenarioFileError(
            path, "file", _MISSING, f"not valid TOML ({exc})", int(m.group(1)) if m else None
        ) from None
    return scenario_from_data(data, path, text)


def scenario_from_data(
    data: dict[str, Any],
    path: str = "<scenario>",
    text: str = "",
    table: str = "",
    line_offset: int = 0,
) -> Scenario:
    """Build a scenario from parsed TOML data.

    ``text``, if given, locates lines for messages; ``table`` names the scenario's table
    when it sits inside a larger file (a lesson's ``[scenario]``), whose ``text`` starts
    ``line_offset`` lines into the file.
    """
    r = _Reader(path, text, table, line_offset)
    r.check_keys(data, _TOP, "")
    if "duration" not in data:
        raise ScenarioFileError(
            path,
            "duration",
            _MISSING,
            "missing key: the flight time in seconds, e.g. duration = 20.0",
            None,
        )
    duration = r.number(data, "duration", "")
    if duration <= 0:
        raise r.error("duration", duration, "must be > 0 s")
    controller = data.get("controller", "baseline")
    if is_spec(controller):  # a controller class in a file, relative to this file
        try:
            controller = absolute_spec(controller, Path(path).parent)
            load_controller(controller)
        except ParameterError as exc:
            raise r.error("controller", data["controller"], str(exc)) from None
    elif controller not in CONTROLLERS:
        raise r.error(
            "controller",
            controller,
            f"unknown controller; choose from {list(CONTROLLERS)} or give FILE.py:ClassName",
        )
    vehicle = r.section(data, "vehicle")
    r.check_keys(vehicle, _VEHICLE, "vehicle")
    af_name = vehicle.get("airframe", "ardrone2")
    if not isinstance(af_name, str):
        raise r.error("vehicle.airframe", af_name, "must be an airframe name or a path")
    try:
        is_path = "/" in af_name or af_name.endswith(".toml")  # else a shipped airframe's name
        airframe = load_airframe(Path(path).parent / af_name if is_path else af_name)
    except ParameterError as exc:
        why = exc.reason if exc.name == "airframe" else str(exc)  # a mistake inside the file
        raise r.error("vehicle.airframe", af_name, why) from None
    truth = _mass_from(r, vehicle, "vehicle", airframe.mass)
    model = _mass_from(r, r.section(data, "model"), "model", airframe.mass)
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise r.error("seed", seed, "must be a whole number >= 0")
    initial_t = r.section(data, "initial")
    r.check_keys(initial_t, {"position", "euler", "velocity_B", "omega_B"}, "initial")
    initial = InitialState(
        r.vector(initial_t, "position", "initial") if "position" in initial_t else None,
        r.vector(initial_t, "euler", "initial") if "euler" in initial_t else (0.0, 0.0, 0.0),
        r.vector(initial_t, "velocity_B", "initial")
        if "velocity_B" in initial_t
        else (0.0, 0.0, 0.0),
        r.vector(initial_t, "omega_B", "initial") if "omega_B" in initial_t else (0.0, 0.0, 0.0),
    )
    kwargs: dict[str, Any] = {
        "name": str(data.get("name", Path(path).stem)),
        "description": str(data.get("description", "")),
        "airframe": airframe,
        "truth_mass": truth,
        "model_mass": model,
        "drag_B": _drag(r, vehicle),
        "controller": controller,
        "duration": duration,
        "seed": seed,
        "gravity": r.number(data, "gravity", "", 9.81),
        "reference": _reference(r, r.section(data, "reference")),
        "events": _events(r, data.get("events", []), airframe),
        "rates": r.dataclass_section(data, "rates", Rates),
        "sensor": r.dataclass_section(data, "sensor", SensorParams),
        "volume": r.dataclass_section(data, "volume", FlightVolume),
        "onboard": r.dataclass_section(data, "onboard", OnboardParams),
        "baseline": r.dataclass_section(data, "baseline", BaselineParams),
        "initial": initial,
        "l1": _l1_section(r, data, controller),
        "estimator": _estimator_section(r, data),
    }
    if "fixed_forces" in data:
        kwargs["fixed_forces"] = r.vector(data, "fixed_forces", "", 4)
    try:
        return Scenario(**kwargs)
    except ParameterError as exc:
        raise r.error(exc.name, exc.value, exc.reason) from None


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read a scenario by built-in name (``l1lab list``) or from a TOML file path."""
    path = Path(name_or_path)
    if not path.suffix and not path.exists():
        path = SCENARIO_DIR / f"{name_or_path}.toml"
        if not path.is_file():
            raise ParameterError(
                "scenario",
                str(name_or_path),
                f"no such scenario; built-in ones: {available_scenarios()}",
            )
    try:
        if path.stat().st_size > MAX_FILE_BYTES:
            raise ScenarioFileError(
                str(path), "file", _MISSING, f"larger than {MAX_FILE_BYTES} bytes", None
            )
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioFileError(str(path), "file", _MISSING, "no such file", None) from None
    except IsADirectoryError:
        raise ScenarioFileError(
            str(path), "file", _MISSING, "is a folder, not a scenario file", None
        ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioFileError(
            str(path), "file", _MISSING, f"cannot be read ({exc.__class__.__name__}: {exc})", None
        ) from None
    return scenario_from_text(text, str(path))


def available_scenarios() -> list[str]:
    """Names of the built-in scenarios."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))
