"""The speed benchmark (a command, not a test): ``l1lab bench``.

It sits above every layer it measures (the flight loop, the lessons, the analysis).

Figures, each a median over repeats (machines are shared: the ratios are what count):

- ``realtime_factor``: simulated seconds per wall second of one 20 s hover-then-step flight
  with the full stack (1 kHz RK4 truth, 200 Hz sensor and onboard controller, 70 Hz baseline
  + velocity-based L1);
- ``rotorpy_realtime_factor``: the same flight in rotorpy (its own vehicle and SE3
  controller, at its default rate), in the same run, and ``ratio_vs_rotorpy``;
- ``realtime_factor_wind``: the same flight in a 1.5 m/s wind with light Dryden turbulence
  (:mod:`lab.sim.wind`: gusts drawn at every dynamics step), and ``wind_slowdown``, the
  median of its time over the calm flight's, the two flown alternately so that both meet
  the same load on a shared machine;
- ``plugin_realtime_factor``: the same flight with a controller written in plain Python
  (:class:`PDPosition`, what a student writes: numpy on the measurement, no numba), called
  at 70 Hz between the compiled stretches of plant, onboard loop and sensors;
- ``isolated_realtime_factor``: the same flight with the same controller run in a process
  of its own (:mod:`lab.control.isolation`: each step a message out and one back);
- ``parametric_realtime_factor``: the same flight flown by the parametric controller (its
  unscented Kalman filter of the ten mass properties on every 200 Hz sample, docs/
  estimation.md), and ``estimator_step_us``, the filter's cost per sample;
- ``sweep_110_s``: the Fig. 7.10 sweep (110 flights of 20 s) on all local cores (one
  compiled call per batch of built-in controllers' flights, :mod:`lab.sim.batch_kernel`);
- ``batch_flight_seconds_per_s``: simulated flight seconds per wall second over a batch
  of 256 benchmark flights (other seeds) flown in one compiled call on all local cores;
  ``scaling`` holds it for batches of 1, 16 and 256 on 1 and 2 threads, and the sweep on
  1 and 2 (keys ``batch_N_tT``, ``sweep_110_s_tT``);
- ``formation_realtime_factor``: simulated seconds of a fleet per wall second: the 12 s
  of ``formation-stack``'s three AR.Drones and a fourth beside the middle one (four
  vehicles, the downwash on, :func:`formation_fleet`), flown to the end by
  :func:`lab.sim.fleet.simulate_fleet`, set-up and results included;
- ``ilc_lesson_s``: the whole ILC lesson;
- ``analysis_update_ms``: one recompute of the closed-loop L1 quantities with Bode data on
  200 frequencies and the L1 norm (what the app does on a tuning change);
- ``first_flight_s``: the first flight in this process (loading or compiling the loop).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lab.control.interface import Command, Controller, Signal
from lab.control.parametric import Parametric, ParametricParams
from lab.model.wind import WindParams
from lab.sim.fleet import Fleet, simulate_fleet
from lab.sim.flight import simulate
from lab.sim.reference import Offset, Steps
from lab.sim.scenario import Scenario
from lab.sim.scenario_file import load_fleet


def benchmark_scenario(
    controller: str = "l1_velocity", duration: float = 20.0, wind: WindParams | None = None
) -> Scenario:
    """Hover at 1 m, step 1 m in x, y and z at t = 5 s (in calm air by default)."""
    return Scenario(
        name="bench-hover-step",
        controller=controller,
        reference=Steps((0.0, 0.0, 1.0), (5.0,), ((1.0, 1.0, 2.0),)),
        duration=duration,
        seed=0,
        wind=WindParams() if wind is None else wind,
    )


#: the benchmark's wind: a light breeze with light turbulence
BENCH_WIND = WindParams(speed=1.5, direction=30.0, turbulence="light")


def wind_realtime_factors(repeats: int = 15) -> tuple[float, float]:
    """The benchmark flight (velocity L1) in :data:`BENCH_WIND`: its median real-time
    factor, and the median over pairs of its time over the calm flight's, the two flown
    one after the other in each pair (a shared machine's load then hits both alike)."""
    calm, windy = benchmark_scenario(), benchmark_scenario(wind=BENCH_WIND)
    simulate(windy)  # the wind's compiled filter, loaded once
    times, ratios = [], []
    for _ in range(repeats):
        t_calm = _median_time(lambda: simulate(calm), 1)
        t_wind = _median_time(lambda: simulate(windy), 1)
        times.append(t_wind)
        ratios.append(t_wind / t_calm)
    return windy.duration / float(np.median(times)), float(np.median(ratios))


@dataclass(frozen=True)
class PDParams:
    """Gains of :class:`PDPosition`.

    Attributes:
        kp: position gain [1/s^2].
        kd: velocity gain [1/s].
        kz: climb-rate gain [1/s].
        kpsi: heading gain [1/s].
    """

    kp: float = 2.0
    kd: float = 2.0
    kz: float = 2.0
    kpsi: float = 0.7


class PDPosition(Controller):
    """A PD position controller in plain Python (numpy), as a student would write it.

    Desired horizontal acceleration a = kp (r - y) + kd (r_dot - y_dot), turned into tilt
    angles by small-angle hover thrust (a = g tan(tilt)), rotated into the heading.
    """

    Params = PDParams
    signals = (Signal("a_x", "m/s^2", "desired acceleration, x"),
               Signal("a_y", "m/s^2", "desired acceleration, y"))  # fmt: skip

    def reset(self, model, period):
        self.g = model.gravity

    def step(self, t, y, r):
        p = self.params
        a = p.kp * (r.position - y.position) + p.kd * (r.velocity - y.velocity)
        psi = y.euler[2]
        c, s = np.cos(psi), np.sin(psi)
        ax_b = c * a[0] + s * a[1]
        ay_b = -s * a[0] + c * a[1]
        pitch = np.arctan2(ax_b, self.g)
        roll = -np.arctan2(ay_b, self.g)
        yaw_rate = p.kpsi * (r.psi - psi)
        climb = p.kz * (r.position[2] - y.position[2])
        return Command(roll, pitch, yaw_rate, climb), {"a_x": a[0], "a_y": a[1]}


def plugin_realtime_factor(repeats: int = 5) -> float:
    """Median simulated seconds per wall second of the benchmark flight flown by
    :class:`PDPosition` (plain Python, called from the loop at 70 Hz)."""
    sc = benchmark_scenario("baseline")
    simulate(sc, controller=PDPosition())
    return sc.duration / _median_time(lambda: simulate(sc, controller=PDPosition()), repeats)


def isolated_realtime_factor(repeats: int = 5) -> float:
    """Median simulated seconds per wall second of the benchmark flight flown by
    :class:`PDPosition` isolated (in a child process, one child for every flight)."""
    from lab.control.isolation import IsolatedController

    sc = benchmark_scenario("baseline")
    controller = IsolatedController(f"{Path(__file__).resolve()}:PDPosition")
    try:
        simulate(sc, controller=controller)
        return sc.duration / _median_time(lambda: simulate(sc, controller=controller), repeats)
    finally:
        controller.close()


def parametric_realtime_factor(repeats: int = 3) -> tuple[float, float]:
    """Median simulated seconds per wall second of the benchmark flight flown by the
    parametric controller, and its filter's median wall time per sample [us]."""
    sc = benchmark_scenario("parametric")
    simulate(dataclasses.replace(sc, duration=0.1))
    samples = sc.duration * sc.sensor.rate
    times, steps = [], []
    for _ in range(repeats):
        controller = Parametric(ParametricParams(sc.baseline, sc.estimator), sc.rates.outer)
        t0 = time.perf_counter()
        simulate(sc, controller=controller)
        times.append(time.perf_counter() - t0)
        steps.append(controller.estimator.wall / samples * 1e6)
    return sc.duration / float(np.median(times)), float(np.median(steps))


def _median_time(fn: Callable[[], Any], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


@dataclass
class BenchReport:
    """All figures of one benchmark run (None where a figure could not be measured)."""

    realtime_factor: float
    realtime_factor_baseline: float
    realtime_factor_wind: float
    wind_slowdown: float
    plugin_realtime_factor: float
    isolated_realtime_factor: float
    rotorpy_realtime_factor: float | None
    parametric_realtime_factor: float
    estimator_step_us: float
    ratio_vs_rotorpy: float | None
    sweep_110_s: float | None
    batch_flight_seconds_per_s: float
    formation_realtime_factor: float
    ilc_lesson_s: float | None
    analysis_update_ms: float
    first_flight_s: float
    repeats: int
    quick: bool
    scaling: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def realtime_factor(controller: str = "l1_velocity", repeats: int = 15) -> float:
    """Median simulated seconds per wall second of the benchmark flight."""
    sc = benchmark_scenario(controller)
    return sc.duration / _median_time(lambda: simulate(sc), repeats)


def rotorpy_realtime_factor(duration: float = 20.0, repeats: int = 3) -> float:
    """The same hover-then-step in rotorpy (Crazyflie parameters, SE3 control, 100 Hz)."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    class HoverStep:
        def update(self, t: float) -> dict[str, Any]:
            x = np.array([0.0, 0.0, 1.0]) if t < 5.0 else np.array([1.0, 1.0, 2.0])
            z = np.zeros(3)
            return {"x": x, "x_dot": z, "x_ddot": z, "x_dddot": z, "x_ddddot": z,
                    "yaw": 0.0, "yaw_dot": 0.0, "yaw_ddot": 0.0}  # fmt: skip

    x0 = {
        "x": np.array([0.0, 0.0, 1.0]),
        "v": np.zeros(3),
        "q": np.array([0.0, 0.0, 0.0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.ones(4) * 1788.53,
    }

    def one() -> None:
        env = Environment(
            vehicle=Multirotor(quad_params, initial_state=dict(x0)),
            controller=SE3Control(quad_params),
            trajectory=HoverStep(),
        )
        env.run(t_final=duration, use_mocap=False, terminate=False, plot=False,
                animate_bool=False, verbose=False)  # fmt: skip

    return duration / _median_time(one, repeats)


def analysis_update_ms(repeats: int = 200) -> float:
    """One closed-loop L1 recompute (Bode on 200 frequencies, L1 norm) [ms], median."""
    from lab.analysis.l1_closed_loop import VelocityL1Params, analyze_velocity_l1
    from lab.analysis.plant_id import default_plant_model

    A = default_plant_model(0)
    analyze_velocity_l1(VelocityL1Params(A=A))
    return 1e3 * _median_time(lambda: analyze_velocity_l1(VelocityL1Params(A=A)), repeats)


def sweep_110_s(repeats: int = 3, workers: int | None = None) -> float:
    """Wall time of the Fig. 7.10 sweep: 110 velocity-L1 flights of 20 s on all cores."""
    from lab.lessons.experiments.tuning_contour import run as tc
    from lab.sim.batch import run_many

    base = benchmark_scenario("l1_velocity")
    omegas = np.round(np.arange(1.0, 2.0001, 0.1), 6)
    poles = np.round(np.arange(1.5, 4.2001, 0.3), 6)
    scenarios = tc.sweep_scenarios(base, omegas, poles)
    assert len(scenarios) == 110
    cost = tc.WindowCost(0.0, base.duration)
    return _median_time(lambda: run_many(scenarios, reduce=cost, workers=workers), repeats)


#: the batch sizes and thread counts of the batched figures
BATCH_SIZES = (1, 16, 256)
BATCH_THREADS = (1, 2)


def batch_flight_seconds_per_s(
    n_flights: int = 256, threads: int | None = None, repeats: int = 3
) -> float:
    """Median simulated flight seconds per wall second of ``n_flights`` benchmark flights
    (velocity L1, seeds 0 to n - 1) flown in one :func:`~lab.sim.batch_kernel.fly_batch`
    on ``threads`` threads (default: all cores), set-up and results included."""
    from lab.sim.batch_kernel import fly_batch

    base = benchmark_scenario("l1_velocity")
    scenarios = [dataclasses.replace(base, seed=s) for s in range(n_flights)]
    fly_batch(scenarios[:2], threads=threads)  # the batch's compiled call, loaded once
    wall = _median_time(lambda: fly_batch(scenarios, threads=threads), repeats)
    return n_flights * base.duration / wall


def scaling(quick: bool = False) -> dict[str, float]:
    """The batched figures on :data:`BATCH_THREADS` threads: the batch's flight seconds per
    wall second for each of :data:`BATCH_SIZES` and the sweep's time."""
    out = {}
    for t in BATCH_THREADS:
        for n in BATCH_SIZES:
            out[f"batch_{n}_t{t}"] = batch_flight_seconds_per_s(n, t, 1 if quick else 3)
        out[f"sweep_110_s_t{t}"] = sweep_110_s(1 if quick else 3, workers=t)
    return out


def formation_fleet() -> Fleet:
    """The benchmark fleet: ``formation-stack``'s three AR.Drones (1 m apart in height,
    each 0.5 m beside the one above) and a fourth flying the middle one's stack 1 m below
    the top one and 0.5 m on its other side (offset (-0.5, 0, -1) m, F_I), downwash on."""
    stack = load_fleet("formation-stack")
    top, middle = stack.scenarios[0], stack.scenarios[1]
    fourth = dataclasses.replace(
        middle, seed=top.seed + 3, reference=Offset(top.reference, (-0.5, 0.0, -1.0))
    )
    return Fleet(
        (*stack.scenarios, fourth), (*stack.names, "fourth"), stack.downwash, "formation-four"
    )


def formation_realtime_factor(repeats: int = 3) -> float:
    """Median simulated seconds per wall second of :func:`formation_fleet` flown to its end."""
    fleet = formation_fleet()
    simulate_fleet(dataclasses.replace(fleet, scenarios=tuple(
        dataclasses.replace(sc, duration=0.05) for sc in fleet.scenarios
    )))  # fmt: skip  # the compiled code, loaded once
    return fleet.scenarios[0].duration / _median_time(lambda: simulate_fleet(fleet), repeats)


def ilc_lesson_s(repeats: int = 1, quick: bool = False) -> float:
    """Wall time of the whole ILC lesson (``quick`` for the shortened one)."""
    from lab.lessons.runner import run_lesson

    return _median_time(lambda: run_lesson("ilc", quick=quick), repeats)


def run_benchmark(quick: bool = False, repeats: int | None = None) -> BenchReport:
    """Measure every figure (``quick``: fewer repeats and the shortened ILC lesson)."""
    reps = repeats or (3 if quick else 15)
    notes: list[str] = []
    t0 = time.perf_counter()
    simulate(benchmark_scenario("l1_velocity"))
    first = time.perf_counter() - t0
    rt = realtime_factor("l1_velocity", reps)
    rt_base = realtime_factor("baseline", reps)
    rt_wind, wind_slowdown = wind_realtime_factors(reps)
    rt_plugin = plugin_realtime_factor(max(3, reps // 3))
    rt_isolated = isolated_realtime_factor(max(3, reps // 3))
    rt_param, step_us = parametric_realtime_factor(1 if quick else 3)
    try:
        rp = rotorpy_realtime_factor(duration=5.0 if quick else 20.0, repeats=1 if quick else 3)
    except ImportError:
        rp = None
        notes.append("rotorpy is not installed (pip install -e '.[bench]'): no peer figure")
    sweep = sweep_110_s(repeats=1 if quick else 3)
    batch = batch_flight_seconds_per_s(256, repeats=1 if quick else 3)
    scaled = scaling(quick)
    formation = formation_realtime_factor(1 if quick else 3)
    ilc = ilc_lesson_s(quick=quick)
    if quick:
        notes.append("quick run: ilc_lesson_s is the shortened (--quick) lesson")
    return BenchReport(
        realtime_factor=rt,
        realtime_factor_baseline=rt_base,
        realtime_factor_wind=rt_wind,
        wind_slowdown=wind_slowdown,
        plugin_realtime_factor=rt_plugin,
        isolated_realtime_factor=rt_isolated,
        parametric_realtime_factor=rt_param,
        estimator_step_us=step_us,
        rotorpy_realtime_factor=rp,
        ratio_vs_rotorpy=None if rp is None else rt / rp,
        sweep_110_s=sweep,
        batch_flight_seconds_per_s=batch,
        formation_realtime_factor=formation,
        ilc_lesson_s=ilc,
        analysis_update_ms=analysis_update_ms(50 if quick else 200),
        first_flight_s=first,
        repeats=reps,
        quick=quick,
        scaling=scaled,
        notes=notes,
    )


def report_targets(rep: BenchReport) -> dict[str, tuple[str, bool]]:
    """Each figure's target (what ``l1lab bench`` holds it to) and whether it is met: the
    single flight's, the plug-in path's and the ratio to rotorpy are the goals of the lab's
    speed work (on a quiet machine), the isolated plug-in's that of a controller in its own
    process, the sweep's and the batch's those of flying many flights in one compiled call
    on two cores, the formation's that of flying a fleet in one compiled call."""
    return {
        "realtime_factor": (">= 2000x", rep.realtime_factor >= 2000),
        "plugin_realtime_factor": (">= 190x", rep.plugin_realtime_factor >= 190),
        "isolated_realtime_factor": (">= 50x", rep.isolated_realtime_factor >= 50),
        "ratio_vs_rotorpy": (
            ">= 450x",
            rep.ratio_vs_rotorpy is not None and rep.ratio_vs_rotorpy >= 450,
        ),
        "sweep_110_s": ("<= 0.4 s", rep.sweep_110_s is not None and rep.sweep_110_s <= 0.4),
        "batch_flight_seconds_per_s": (">= 6000", rep.batch_flight_seconds_per_s >= 6000),
        "formation_realtime_factor": (">= 300x", rep.formation_realtime_factor >= 300),
        "ilc_lesson_s": ("<= 5 s", rep.ilc_lesson_s is not None and rep.ilc_lesson_s <= 5.0),
        "analysis_update_ms": ("<= 10 ms", rep.analysis_update_ms <= 10.0),
    }


def _shown(v: float | None, unit: str) -> str:
    """A figure as the table shows it (``unit`` "x": a ratio; "": a plain number)."""
    if v is None:
        return "n/a"
    if not unit:
        return f"{v:.3f}"
    return f"{v:,.0f}x" if unit == "x" else f"{v:.3g} {unit}"


def _scaling_what(key: str) -> str:
    """What a :func:`scaling` figure measures, from its key (``batch_N_tT``, ``sweep_110_s_tT``)."""
    *what, threads = key.split("_")
    if what[0] == "sweep":
        return f"the sweep on {threads[1:]} thread(s)"
    return f"flight s per s, {what[1]} flight(s) in one call on {threads[1:]} thread(s)"


def report_rows(rep: BenchReport) -> list[tuple[str, str, str, str]]:
    """The report's table: each figure with what it measures, its value, target, whether met."""
    targets: dict[str, tuple[str, bool | None]] = dict(report_targets(rep))
    rows: list[tuple[str, str, float | None, str]] = [
        (
            "realtime_factor",
            "one flight, onboard + baseline + velocity L1",
            rep.realtime_factor,
            "x",
        ),
        (
            "realtime_factor_baseline",
            "one flight, onboard + baseline",
            rep.realtime_factor_baseline,
            "x",
        ),
        (
            "realtime_factor_wind",
            "the same flight in wind (1.5 m/s, light turbulence)",
            rep.realtime_factor_wind,
            "x",
        ),
        ("wind_slowdown", "wind / calm time, flown in pairs", rep.wind_slowdown, ""),
        (
            "plugin_realtime_factor",
            "one flight, a controller in plain Python",
            rep.plugin_realtime_factor,
            "x",
        ),
        (
            "isolated_realtime_factor",
            "the same controller in a process of its own",
            rep.isolated_realtime_factor,
            "x",
        ),
        (
            "parametric_realtime_factor",
            "one flight, the parametric controller and its filter",
            rep.parametric_realtime_factor,
            "x",
        ),
        ("estimator_step_us", "the filter, per 200 Hz sample", rep.estimator_step_us, "us"),
        ("rotorpy_realtime_factor", "the same flight in rotorpy", rep.rotorpy_realtime_factor, "x"),
        ("ratio_vs_rotorpy", "lab / rotorpy", rep.ratio_vs_rotorpy, "x"),
        ("sweep_110_s", "Fig. 7.10 sweep, 110 flights of 20 s", rep.sweep_110_s, "s"),
        (
            "batch_flight_seconds_per_s",
            "flight seconds per wall second, a batch of 256 in one call",
            rep.batch_flight_seconds_per_s,
            "",
        ),
        *(
            (f"scaling.{k}", _scaling_what(k), v, "s" if k.startswith("sweep") else "")
            for k, v in rep.scaling.items()
        ),
        (
            "formation_realtime_factor",
            "a fleet of 4 AR.Drones in one another's downwash",
            rep.formation_realtime_factor,
            "x",
        ),
        ("ilc_lesson_s", "the whole ILC lesson", rep.ilc_lesson_s, "s"),
        ("analysis_update_ms", "closed-loop L1 recompute + Bode", rep.analysis_update_ms, "ms"),
        ("first_flight_s", "first flight (compile or cache load)", rep.first_flight_s, "s"),
    ]
    out = []
    for key, what, value, unit in rows:
        target, met = targets.get(key, ("", None))
        out.append(
            (
                f"{key}: {what}",
                _shown(value, unit),
                target,
                "" if met is None else ("yes" if met else "NO"),
            )
        )
    return out
