"""A fleet: several vehicles in one sky, each with its own flight, blowing on one another.

A :class:`Fleet` is N complete scenarios (each vehicle's truth, model, controller,
reference and seed) flown together. :class:`FleetFlight` flies their
:class:`~lab.sim.flight.Flight` objects in lockstep, :data:`CHUNK_SECONDS` at a time;
between two chunks it computes, from the true states, the downwash of every vehicle on
every other (:func:`lab.model.downwash.downwash_into`, docs/downwash.md: the source's
thrust now, its rotor discs, the target's discs) and applies the sum to each vehicle as an
external wrench held over the next chunk (the flight's external pulses: the force in F_I
at O_B, the moment about O_B turned into body components). The downwash is quasi-static:
the jet reaches the vehicle below at once and is held for the chunk.

Each vehicle's controller is its own flight's: it reads its own vehicle's sensor samples
and nothing else. Truth and model stay apart as in one flight.

Two vehicles *collide* when two of their rotor discs overlap: the discs' centres closer
than the sum of their radii (each disc taken as the ball it sweeps when it tilts). The
check runs at every chunk; a collision stops every flight (``STOP_COLLISION``) and the
fleet's :attr:`~FleetFlight.stop_reason` names the pair. A vehicle that stops for its own
reason (ground, divergence, its controller) stops the others (``STOP_FLEET``) at the end of
the chunk it stopped in.

A fleet with the downwash off is the same flights flown one by one, bit for bit (tests).

When every vehicle's controller is stepped by the kernel (a built-in one, nobody observing:
:func:`lab.sim.batch_kernel.batchable`), :meth:`FleetFlight.advance` flies the whole
stretch in one compiled call (:func:`lab.sim.fleet_kernel.fly_fleet`: the same chunks, the
same downwash, the same checks, the same numbers bit for bit); a controller stepped from
Python, an observer or ``compiled=False`` flies the chunks from Python.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from typing import IO, Any

import numpy as np

from lab.control.interface import Controller
from lab.model.downwash import DownwashParams, RotorDiscs, downwash_into
from lab.model.errors import ParameterError
from lab.model.layout import EUL, POS
from lab.model.records import records
from lab.model.rotation import C_IB
from lab.output import json_text
from lab.sim import kernel as K
from lab.sim.batch_kernel import batch_of, batchable
from lab.sim.fleet_kernel import (
    FleetPlan,
    FleetRecord,
    body_components,
    clearance,
    disc_centres_into,
    fly_fleet,
    total_thrust,
)
from lab.sim.flight import Flight
from lab.sim.live_truth import pulse_row
from lab.sim.result import Result
from lab.sim.scenario import Scenario

#: the most vehicles one fleet flies
FLEET_MAX = 16
#: how long the downwash computed from the states is held [s] (the flights' lockstep)
CHUNK_SECONDS = 0.01


def _discs(sc: Scenario, where: str) -> RotorDiscs:
    if sc.airframe.rotor.radius is None:
        raise ParameterError(
            f"{where}.airframe", sc.airframe.name, "a fleet needs the propeller radius in [rotor]"
        )
    return RotorDiscs.of(sc.airframe)


def disc_centres(x: np.ndarray, discs: RotorDiscs) -> np.ndarray:
    """The rotor disc centres [m, F_I] of a vehicle in state ``x`` (n, 3)."""
    out = np.empty_like(discs.positions_B)
    disc_centres_into(x, discs.positions_B, out)
    return out


def clearances(centres: list[np.ndarray], discs: list[RotorDiscs]) -> np.ndarray:
    """The clearance [m] of every pair of vehicles (N, N; inf on the diagonal): the least
    distance between a disc of one and a disc of the other, less their radii (< 0: the
    discs overlap)."""
    n = len(centres)
    out = np.full((n, n), np.inf)
    for i in range(n):
        for j in range(i + 1, n):
            out[i, j] = out[j, i] = clearance(
                centres[i], centres[j], discs[i].radius, discs[j].radius
            )
    return out


def start_position(sc: Scenario) -> np.ndarray:
    """Where a scenario's vehicle starts, its O_B [m, F_I]."""
    if sc.initial.position_I is not None:
        return np.asarray(sc.initial.position_I, dtype=float)
    return sc.reference.initial_position()


def starting_overlap(
    scenarios: tuple[Scenario, ...] | list[Scenario],
) -> tuple[int, int, float] | None:
    """The first pair ``(a, b, depth)`` (a < b) of vehicles whose rotor discs overlap at
    the start, by ``depth`` [m], or None."""
    discs = [_discs(sc, f"vehicles[{i}]") for i, sc in enumerate(scenarios)]
    centres = []
    for sc, d in zip(scenarios, discs, strict=True):
        x = np.zeros(12)
        x[POS], x[EUL] = start_position(sc), sc.initial.euler
        centres.append(disc_centres(x, d))
    gap = clearances(centres, discs)
    i, j = np.unravel_index(int(np.argmin(gap)), gap.shape)
    if gap[i, j] >= 0.0:
        return None
    a, b = sorted((int(i), int(j)))
    return a, b, float(-gap[i, j])


@dataclass(frozen=True)
class Fleet:
    """Vehicles flown together in one sky (1 to :data:`FLEET_MAX`).

    Attributes:
        scenarios: one complete scenario per vehicle (its reference already carries its
            place in the formation, :class:`lab.sim.reference.Offset`); all of one
            duration, one dynamics rate and one log rate (they log in lockstep).
        names: the vehicles' names (unique; default ``v1``, ``v2``, ...).
        downwash: the downwash model and its switch (:class:`DownwashParams`).
        name, description: for the user.
    """

    scenarios: tuple[Scenario, ...]
    names: tuple[str, ...] = ()
    downwash: DownwashParams = field(default_factory=DownwashParams)
    name: str = "fleet"
    description: str = ""

    def __post_init__(self) -> None:
        n = len(self.scenarios)
        if not 1 <= n <= FLEET_MAX:
            raise ParameterError("vehicles", n, f"a fleet flies 1 to {FLEET_MAX} vehicles")
        names = self.names or tuple(f"v{i + 1}" for i in range(n))
        if len(names) != n or len(set(names)) != n:
            raise ParameterError("vehicles.name", list(names), "one unique name per vehicle")
        object.__setattr__(self, "names", tuple(names))
        first = self.scenarios[0]
        for i, sc in enumerate(self.scenarios):
            where = f"vehicles[{i}]"
            _discs(sc, where)
            for key, value, same in (
                ("duration", sc.duration, first.duration),
                ("rates.dynamics", sc.rates.dynamics, first.rates.dynamics),
                ("rates.log", sc.rates.log, first.rates.log),
            ):
                if value != same:
                    why = f"a fleet's vehicles fly one {key} ({same:g})"
                    raise ParameterError(f"{where}.{key}", value, why)
        self._check_starts()

    def _check_starts(self) -> None:
        overlap = starting_overlap(self.scenarios)
        if overlap is not None:
            a, b, depth = overlap
            raise ParameterError(
                f"vehicles[{b}].offset", self.names[b],
                f"starts with its rotor discs in those of {self.names[a]!r} (overlapping by "
                f"{depth:.3f} m): move it apart",
            )  # fmt: skip


class FleetFlight:
    """The vehicles of a :class:`Fleet` flying together (see the module docstring).

    Args:
        fleet: what to fly.
        check_hover: as :class:`~lab.sim.flight.Flight`'s.
        controllers: fly these instead of the scenarios' (one per vehicle, None: its own).
        compiled: as :class:`~lab.sim.flight.Flight`'s; True also flies each stretch of
            built-in controllers in one compiled call (:attr:`compiled`, False: the chunks
            from Python; the same flight, bit for bit).
        keep_logs: as :class:`~lab.sim.flight.Flight`'s; False also keeps no record of the
            downwash (a live fleet of the browser app flies for an hour: each flight's
            ``last_logs`` and :meth:`wrenches` are what it shows).
    """

    def __init__(
        self,
        fleet: Fleet,
        check_hover: bool = True,
        controllers: list[Controller | None] | None = None,
        compiled: bool = True,
        keep_logs: bool = True,
    ) -> None:
        self.fleet = fleet
        ctrl = controllers if controllers is not None else [None] * len(fleet.scenarios)
        if len(ctrl) != len(fleet.scenarios):
            raise ParameterError("controllers", len(ctrl), "one (or None) per vehicle")
        self.flights = [
            Flight(
                sc, check_hover=check_hover, controller=c, compiled=compiled, keep_logs=keep_logs
            )
            for sc, c in zip(fleet.scenarios, ctrl, strict=True)
        ]
        self.discs = [_discs(sc, "") for sc in fleet.scenarios]
        self.dt = self.flights[0].dt
        self.chunk = max(1, round(CHUNK_SECONDS / self.dt))
        self.params = fleet.downwash.packed()
        self.keep_logs = keep_logs
        #: the pair that collided, by index, and when [s]
        self.collision: tuple[int, int, float] | None = None
        #: the vehicle that stopped the fleet, by index
        self.stopped_by: int | None = None
        #: the chunks' start times [s], and the downwash over them in blocks (m, N, 6)
        self._times: list[float] = []
        self._wrenches: list[np.ndarray] = []
        #: fly built-in controllers' stretches in one compiled call (see _compiled)
        self.compiled = compiled
        self.min_clearance = math.inf

    @property
    def t(self) -> float:
        return self.flights[0].t

    @property
    def running(self) -> bool:
        return self.collision is None and self.stopped_by is None and self.flights[0].running

    def wrenches(self) -> np.ndarray:
        """The downwash on each vehicle now (N, 6): force [N, F_I] and moment about its
        O_B [N m, F_I], summed over every other vehicle (zeros with the downwash off)."""
        n = len(self.flights)
        out = np.zeros((n, 6))
        if not self.fleet.downwash.enabled or n < 2:
            return out
        xs = [f.x for f in self.flights]
        Cs = [C_IB(x[EUL][0], x[EUL][1], x[EUL][2]) for x in xs]
        thrust = [total_thrust(f.F_act) for f in self.flights]
        one = np.zeros(6)
        for j in range(n):  # target
            for i in range(n):  # source
                if i == j:
                    continue
                downwash_into(
                    self.params, xs[i][POS].copy(), Cs[i], self.discs[i].positions_B,
                    self.discs[i].radius, thrust[i], xs[j][POS].copy(), Cs[j],
                    self.discs[j].positions_B, self.discs[j].radius, one,
                )  # fmt: skip
                out[j] += one
        return out

    def _check_collision(self) -> None:
        centres = [disc_centres(f.x, d) for f, d in zip(self.flights, self.discs, strict=True)]
        gap = clearances(centres, self.discs)
        i, j = np.unravel_index(int(np.argmin(gap)), gap.shape)
        self.min_clearance = min(self.min_clearance, float(gap[i, j]))
        if gap[i, j] < 0.0:
            self.collision = (*sorted((int(i), int(j))), self.t)  # type: ignore[assignment]  # a pair and a time
            for f in self.flights:
                f.state.clock.stop[0] = K.STOP_COLLISION

    def _check_stops(self) -> None:
        for i, f in enumerate(self.flights):
            if f.stop_code not in (K.STOP_RUNNING, K.STOP_DONE):
                self.stopped_by = i
                for other in self.flights:
                    if other.stop_code == K.STOP_RUNNING:
                        other.state.clock.stop[0] = K.STOP_FLEET
                return

    def advance(self, seconds: float | None = None) -> int:
        """Fly the next ``seconds`` (default: to the end, or a stop); return the steps flown."""
        first = self.flights[0]
        k0 = int(first.state.clock.step[0])
        n = first.n_total - k0 if seconds is None else round(seconds / self.dt)
        end = min(first.n_total, k0 + n)
        if self.min_clearance == math.inf:
            self._check_collision()
        if self.running and end > k0 and self._compiled():
            self._fly_compiled(None if seconds is None else (end - k0) * self.dt)
            return int(first.state.clock.step[0]) - k0
        while self.running and int(first.state.clock.step[0]) < end:
            k = int(first.state.clock.step[0])
            steps = min(self.chunk, end - k)
            w = self.wrenches()
            if self.keep_logs:
                self._times.append(self.t)
                self._wrenches.append(w[None])
            for f, wj in zip(self.flights, w, strict=True):
                if np.any(wj):
                    C = C_IB(f.x[EUL][0], f.x[EUL][1], f.x[EUL][2])
                    torque = np.empty(3)
                    body_components(C, wj[3:], torque)
                    f.push(wj[:3], torque, steps * self.dt)
                f.advance(steps * self.dt)
            self._check_stops()
            if self.stopped_by is None:
                self._check_collision()
        return int(first.state.clock.step[0]) - k0

    def _compiled(self) -> bool:
        """Whether the next stretch flies in one compiled call: every controller stepped by
        the kernel, nobody observing, every vehicle with as many rotor discs (the loop's
        arguments of such flights are of one set of types, as a batch's are)."""
        return (
            self.compiled
            and all(batchable(f) and f.running for f in self.flights)
            and len({d.positions_B.shape for d in self.discs}) == 1
        )

    def _fly_compiled(self, seconds: float | None) -> None:
        """Fly the next ``seconds`` (None: to the end) in one call of
        :func:`~lab.sim.fleet_kernel.fly_fleet`: each flight's stretch set up, its plan
        given a pulse row for the downwash, then what was flown kept."""
        n = len(self.flights)
        stretches = [f.stretch(seconds) for f in self.flights]
        spare = pulse_row(0, 0, np.zeros(3), np.zeros(3))
        for f in self.flights:
            fill = np.concatenate([f.plan.pulses, spare])
            f.plan = f.plan._replace(pulses=records(K.PULSE, fill=fill))
        batch = batch_of(
            [(s.n, f.plan, f.state, f.ctrl_kernel, s.ref, s.noise, s.wind, s.logs)
             for f, s in zip(self.flights, stretches, strict=True) if s is not None]
        )  # fmt: skip
        m = -(-stretches[0].n // self.chunk) if self.keep_logs and stretches[0] else 0
        rec = FleetRecord(
            np.empty(m), np.empty((m, n, 6)), np.zeros(n, dtype=np.int64),
            np.array([0, -1, -1, -1]), np.array([self.min_clearance, 0.0]),
        )  # fmt: skip
        plan = FleetPlan(
            self.params, self.fleet.downwash.enabled and n >= 2,
            np.stack([d.positions_B for d in self.discs]),
            np.array([d.radius for d in self.discs]), self.chunk, self.dt,
        )  # fmt: skip
        fly_fleet(batch, plan, rec)
        self._keep(stretches, rec)

    def _keep(self, stretches: list[Any], rec: FleetRecord) -> None:
        """Keep what :func:`~lab.sim.fleet_kernel.fly_fleet` flew and recorded (the
        flights' logs and the downwash, the stop, the collision, the clearance); the
        downwash's pulse row, the last, goes from each plan."""
        for f, s, rows in zip(self.flights, stretches, rec.written, strict=True):
            f.plan = f.plan._replace(pulses=f.plan.pulses[:-1])
            if s is not None:
                f.flown(s, int(rows))
        chunks, stopped, a, b = (int(v) for v in rec.status)
        if self.keep_logs:
            self._times.extend(rec.t[:chunks].tolist())
            self._wrenches.append(rec.wrench[:chunks])
        self.min_clearance = float(rec.clearance[0])
        if stopped >= 0:
            self.stopped_by = stopped
        if a >= 0:
            self.collision = (a, b, float(rec.clearance[1]))

    @property
    def stop_code(self) -> int:
        if self.collision is not None:
            return K.STOP_COLLISION
        if self.stopped_by is not None:
            return self.flights[self.stopped_by].stop_code
        return self.flights[0].stop_code

    @property
    def stop_reason(self) -> str:
        """Why the fleet stopped, in words; a collision names the pair."""
        names = self.fleet.names
        if self.collision is not None:
            a, b, t = self.collision
            return (
                f"collision: vehicles {names[a]!r} and {names[b]!r} touched at t = {t:.3f} s "
                "(their rotor discs overlapped)"
            )
        if self.stopped_by is not None:
            who = self.flights[self.stopped_by]
            return f"vehicle {names[self.stopped_by]!r}: {who.stop_reason}"
        return self.flights[0].stop_reason

    def result(self) -> FleetResult:
        """The recorded flights so far, and the downwash each vehicle felt."""
        n = len(self.flights)
        return FleetResult(
            fleet=self.fleet,
            results=tuple(f.result() for f in self.flights),
            stop_code=self.stop_code,
            stop_reason=self.stop_reason,
            collision=None if self.collision is None else self.collision[:2],
            downwash_t=np.array(self._times),
            downwash=np.concatenate(self._wrenches) if self._wrenches else np.zeros((0, n, 6)),
            min_clearance=self.min_clearance,
        )


@dataclass(frozen=True)
class FleetResult:
    """The record of a fleet's flight.

    Attributes:
        results: each vehicle's :class:`~lab.sim.result.Result`, in the fleet's order.
        stop_code, stop_reason: why the fleet stopped (a collision names the pair).
        collision: the indices of the pair that collided, or None.
        downwash_t: the chunks' start times [s] (m).
        downwash: the downwash on each vehicle over each chunk (m, N, 6): force [N, F_I],
            moment about its O_B [N m, F_I].
        min_clearance: the least clearance between two vehicles' rotor discs seen [m].
    """

    fleet: Fleet
    results: tuple[Result, ...]
    stop_code: int
    stop_reason: str
    collision: tuple[int, int] | None
    downwash_t: np.ndarray
    downwash: np.ndarray
    min_clearance: float

    @property
    def completed(self) -> bool:
        return self.stop_code == K.STOP_DONE

    def by_name(self) -> dict[str, Result]:
        return dict(zip(self.fleet.names, self.results, strict=True))

    def downwash_force(self, name: str) -> np.ndarray:
        """The downwash force on vehicle ``name`` over the chunks [N, F_I] (m, 3)."""
        return self.downwash[:, self.fleet.names.index(name), :3]

    def summary(self) -> dict[str, Any]:
        """The JSON summary: the fleet's stop, its metrics, each vehicle's summary."""
        vehicles = {}
        for i, (name, res) in enumerate(self.by_name().items()):
            s = res.summary()
            fz = self.downwash[:, i, 2] if len(self.downwash) else np.zeros(1)
            s["downwash_fz_min_N"] = float(fz.min())
            vehicles[name] = s
        return {
            "fleet": self.fleet.name,
            "stop_reason": self.stop_reason,
            "stop_code": self.stop_code,
            "completed": self.completed,
            "collision": None if self.collision is None else
            [self.fleet.names[k] for k in self.collision],
            "downwash": self.fleet.downwash.enabled,
            "metrics": {
                "min_clearance_m": self.min_clearance,
                "mean_error_m": {n: v["metrics"]["mean_error_m"] for n, v in vehicles.items()},
            },
            "vehicles": vehicles,
        }  # fmt: skip

    def columns(self) -> dict[str, np.ndarray]:
        """Every vehicle's time series, named ``NAME.column``, after the shared ``t``
        (the vehicles log in lockstep: one time column)."""
        cols: dict[str, np.ndarray] = {"t": self.results[0].t}
        for name, res in self.by_name().items():
            cols |= {f"{name}.{k}": v for k, v in res.columns().items() if k != "t"}
        return cols

    def write_csv(self, fh: IO[str]) -> None:
        """Write every vehicle's time series as CSV (one row per log sample)."""
        cols = self.columns()
        w = csv.writer(fh)
        w.writerow(cols.keys())
        w.writerows(np.column_stack(list(cols.values())).tolist())

    def json_text(self, include_series: bool = False) -> str:
        """The summary (and optionally the time series) as JSON (non-finite numbers: null)."""
        data = self.summary()
        if include_series:
            data["series"] = {k: v.tolist() for k, v in self.columns().items()}
        return json_text(data, indent=2)


def simulate_fleet(
    fleet: Fleet, check_hover: bool = True, controllers: list[Controller | None] | None = None
) -> FleetResult:
    """Fly ``fleet`` to its end (or until it stops) and return the result.

    Raises:
        ControllerError: a vehicle's controller failed (the message names its file, line).
    """
    flight = FleetFlight(fleet, check_hover=check_hover, controllers=controllers)
    flight.advance()
    for f in flight.flights:
        if f.error is not None:
            raise f.error
    return flight.result()
