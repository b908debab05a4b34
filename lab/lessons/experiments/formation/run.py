"""The steps of an ``experiment = "formation"`` lesson: a vehicle in another's downwash.

The upper vehicle flies the lesson's ``[scenario]`` (its reference steps it over the
station); the lower one holds at the station, each separation below the upper one's start,
flown by each variant; both fly as a fleet (:mod:`lab.sim.fleet`, the downwash of
docs/downwash.md). The same lower flight with no vehicle above is its error without the
downwash. A stack of three: two vehicles at the station, one and two ``stack_separation``
below the upper one, both flying the variant. With a ``crazyflie`` key, the same pairs of
Crazyflies: the upper one flies that scenario, the lower one holds at ``crazyflie_station``,
and the peak downwash on it is set beside Neural-Swarm2's published force
(``lab.model.downwash.ANCHORS_G``). Scored by eq. 7.7 (the mean position error of the
lower vehicle over the whole flight); the L1 variants' vertical ``sigma_hat`` is set beside
the downwash force it should estimate.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from lab.lessons.experiment import Computed
from lab.lessons.experiments.common import lesson_scenario, plot_positions, with_controller
from lab.lessons.experiments.formation.schema import Formation, crazyflie_scenario, separations
from lab.lessons.lesson_file import Lesson
from lab.lessons.result import Table
from lab.lessons.style import color, label, subplots
from lab.model.downwash import ANCHORS_G
from lab.model.dynamics import G_EARTH
from lab.sim.fleet import Fleet, FleetResult, simulate_fleet
from lab.sim.flight import simulate
from lab.sim.reference import Hold
from lab.sim.result import Result
from lab.sim.scenario import Scenario


@dataclass(frozen=True)
class Pairs:
    """One pair of vehicles per (variant, separation), and the lower flights alone (at the
    first separation, no vehicle above)."""

    separations: list[float]
    pairs: dict[tuple[str, float], FleetResult]
    alone: dict[str, Result]


@dataclass(kw_only=True)
class Flown(Computed):
    """The fleets flown: the AR.Drone pairs, their stacks of three by variant, and the
    Crazyflie pairs (None without a ``crazyflie`` key)."""

    ardrone: Pairs
    stacks: dict[str, FleetResult]
    crazyflie: Pairs | None


def lower_vehicle(
    upper: Scenario, variant: str, station: list[float], dz: float, k: int
) -> Scenario:
    """A vehicle flying ``variant``, holding at the station ``dz`` [m] below the upper
    vehicle's start; the upper one's keys but its reference and events; seed + ``k``."""
    sc = with_controller(upper, variant)
    z = float(upper.reference.initial_position()[2]) - dz
    where = Hold(
        (float(station[0]), float(station[1]), z), upper.reference.sample(np.zeros(1))[0, 6]
    )
    return dataclasses.replace(
        sc,
        reference=where,
        events=(),
        seed=upper.seed + k,
        initial=dataclasses.replace(upper.initial, position_I=None),
    )


def fly_pairs(
    upper: Scenario, variants: list[str], station: list[float], seps: list[float]
) -> Pairs:
    """Each variant holding at ``station`` each separation below ``upper``, as a pair, and
    alone at the first separation."""
    pairs = {
        (v, dz): simulate_fleet(
            Fleet((upper, lower_vehicle(upper, v, station, dz, 1)), ("upper", "lower"))
        )
        for dz in seps
        for v in variants
    }
    alone = {v: simulate(lower_vehicle(upper, v, station, seps[0], 1)) for v in variants}
    return Pairs(separations=seps, pairs=pairs, alone=alone)


def _shortened(sc: Scenario, duration: float | None) -> Scenario:
    """``sc`` cut to ``duration`` [s] (the lesson's quick one), with the events inside it."""
    if duration is None or duration >= sc.duration:
        return sc
    events = tuple(e for e in sc.events if e.t <= duration)
    return dataclasses.replace(sc, duration=duration, events=events)


def compute(lesson: Lesson, quick: bool) -> Flown:
    config: Formation = lesson.config
    upper = lesson_scenario(lesson, quick)
    ardrone = fly_pairs(upper, config.variants, config.station, separations(config, quick))
    s = config.stack_separation
    stacks = {
        v: simulate_fleet(Fleet(
            (upper, lower_vehicle(upper, v, config.station, s, 1),
             lower_vehicle(upper, v, config.station, 2 * s, 2)),
            ("upper", "middle", "bottom"),
        ))
        for v in config.variants
    }  # fmt: skip
    base = lesson.path.parent if lesson.path is not None else None
    cf_upper = crazyflie_scenario(config, base)
    crazyflie = None
    if cf_upper is not None:
        cf_upper = _shortened(cf_upper, config.quick_duration if quick else None)
        seps = separations(config, quick, "crazyflie")
        crazyflie = fly_pairs(cf_upper, config.variants, config.crazyflie_station, seps)
    first = ardrone.separations[0]
    flights = {f"lower_{v}": ardrone.pairs[(v, first)].results[1] for v in config.variants}
    if crazyflie is not None:
        first = crazyflie.separations[0]
        flights |= {
            f"crazyflie_lower_{v}": crazyflie.pairs[(v, first)].results[1] for v in config.variants
        }
    return Flown(ardrone=ardrone, stacks=stacks, crazyflie=crazyflie, flights=flights)


# ------------------------------------------------------------------ metrics
def vertical_sigma(res: Result) -> np.ndarray | None:
    """The L1 estimate of the vertical channel (z, or vz for the attitude architecture)."""
    names = [n for n in res.signal_names if n.startswith("sigma_hat_")]
    return res.signal(names[2]) if len(names) == 3 else None


def _correlation(fleet: FleetResult, res: Result, sigma: np.ndarray) -> float:
    """The correlation of ``sigma`` with the downwash force on the lower vehicle."""
    fz = (
        np.interp(res.t, fleet.downwash_t, fleet.downwash[:, 1, 2])
        if len(fleet.downwash_t)
        else res.t * 0
    )
    if np.std(fz) == 0.0 or np.std(sigma) == 0.0:
        return 0.0
    return float(np.corrcoef(fz, sigma)[0, 1])


def push_window(fleet: FleetResult) -> tuple[float, float]:
    """When the downwash on the lower vehicle is above 5 % of its peak [s]: the push."""
    fz = np.abs(fleet.downwash[:, 1, 2]) if len(fleet.downwash_t) else np.zeros(1)
    on = np.flatnonzero(fz > 0.05 * fz.max()) if fz.max() > 0.0 else np.zeros(0, dtype=int)
    if not len(on):
        return 0.0, 0.0
    return float(fleet.downwash_t[on[0]]), float(fleet.downwash_t[on[-1]])


def _phases(data: Pairs, variants: list[str]) -> dict[str, Any]:
    """The lower vehicle's mean position error while pushed and after the push [m]."""
    during: dict[str, list[float]] = {v: [] for v in variants}
    after: dict[str, list[float]] = {v: [] for v in variants}
    for v in variants:
        for dz in data.separations:
            fleet = data.pairs[(v, dz)]
            t0, t1 = push_window(fleet)
            res = fleet.results[1]
            during[v].append(res.mean_position_error(t0, t1) if t1 > t0 else 0.0)
            after[v].append(res.mean_position_error(t1) if t1 < res.t_final else 0.0)
    return {"error_during_push_m": during, "error_after_push_m": after}


def _against_baseline(err: dict[str, list[float]], variants: list[str]) -> dict[str, Any]:
    """Each variant's error over the baseline's, whether every L1 variant held closer at
    every separation, and at how many each did (nothing without a baseline)."""
    if "baseline" not in variants:
        return {}
    base = err["baseline"]
    return {
        "ratio_to_baseline": {
            v: [a / b for a, b in zip(err[v], base, strict=True)] for v in variants
        },
        "expectation_holds": all(
            a < b for v in variants if v != "baseline" for a, b in zip(err[v], base, strict=True)
        ),
        "closer_than_baseline": {
            v: sum(a < b for a, b in zip(err[v], base, strict=True)) for v in variants
        },
    }


def _sigma_hat(data: Pairs, variants: list[str]) -> dict[str, Any]:
    """The L1 variants' peak vertical |sigma_hat| and its correlation with the downwash."""
    peak, corr = {}, {}
    for v in variants:
        runs = [data.pairs[(v, dz)] for dz in data.separations]
        found = [vertical_sigma(f.results[1]) for f in runs]
        sig = [s for s in found if s is not None]
        if len(sig) != len(runs):
            continue
        peak[v] = [float(np.abs(s).max()) for s in sig]
        corr[v] = [_correlation(f, f.results[1], s) for f, s in zip(runs, sig, strict=True)]
    return {"sigma_hat_peak": peak, "sigma_hat_correlation": corr}


def pair_metrics(data: Pairs, variants: list[str]) -> dict[str, Any]:
    """The metrics of one vehicle type's pairs (see the lesson's Results)."""
    seps = data.separations
    lower = {key: f.results[1] for key, f in data.pairs.items()}
    err = {v: [lower[(v, dz)].mean_position_error() for dz in seps] for v in variants}
    alone = {v: data.alone[v].mean_position_error() for v in variants}
    weight = data.alone[variants[0]].scenario.truth.m * data.alone[variants[0]].scenario.gravity
    push = [float(-data.pairs[(variants[0], dz)].downwash[:, 1, 2].min(initial=0.0)) for dz in seps]
    out: dict[str, Any] = {
        "separations_m": seps,
        "mean_error_m": err,
        "mean_error_alone_m": alone,
        "added_error_m": {v: [e - alone[v] for e in err[v]] for v in variants},
        "downwash_peak_N": push,
        "downwash_peak_of_weight": [p / weight for p in push],
        "completed": {v: [int(data.pairs[(v, dz)].completed) for dz in seps] for v in variants},
        "min_clearance_m": {
            v: [data.pairs[(v, dz)].min_clearance for dz in seps] for v in variants
        },
    }
    return (
        out
        | _against_baseline(err, variants)
        | _phases(data, variants)
        | _sigma_hat(data, variants)
    )


def published_g(dz: float) -> float | None:
    """Neural-Swarm2's force below a hovering Crazyflie at ``dz`` [m], in grams-force, where
    it gives one (docs/downwash.md §4), else None."""
    return next((g for d, g in ANCHORS_G if abs(d - dz) < 1e-9), None)


def metrics(config: Formation, data: Flown) -> dict[str, Any]:
    out = pair_metrics(data.ardrone, config.variants)
    out["stack"] = {
        "mean_error_m": {
            v: [r.mean_position_error() for r in f.results[1:]] for v, f in data.stacks.items()
        },
        "completed": {v: int(f.completed) for v, f in data.stacks.items()},
    }
    if data.crazyflie is not None:
        cf = pair_metrics(data.crazyflie, config.variants)
        cf["downwash_peak_g"] = [1000.0 * p / G_EARTH for p in cf["downwash_peak_N"]]
        cf["published_g"] = [published_g(dz) for dz in data.crazyflie.separations]
        out["crazyflie"] = cf
    return out


# ------------------------------------------------------------------ tables, figures, notes
def _errors(data: Pairs, m: dict[str, Any], variants: list[str]) -> list[list[str]]:
    """Per separation, then alone: each variant's eq. 7.7 error, and why a flight stopped."""
    rows = []
    for i, dz in enumerate(data.separations):
        row = []
        for v in variants:
            fleet = data.pairs[(v, dz)]
            stop = "" if fleet.completed else " (" + fleet.stop_reason.split(":")[0] + ")"
            row.append(f"{m['mean_error_m'][v][i]:.4f}{stop}")
        rows.append(row)
    rows.append([f"{m['mean_error_alone_m'][v]:.4f}" for v in variants])
    return rows


def _sigma_table(title: str, data: Pairs, m: dict[str, Any]) -> Table:
    """Each L1 variant's peak vertical |sigma_hat| and its correlation, per separation."""
    peak, corr = m["sigma_hat_peak"], m["sigma_hat_correlation"]
    return Table(
        title,
        ["separation [m]", *(label(v) for v in peak)],
        [
            [dz, *(f"{peak[v][i]:.3f} (r = {corr[v][i]:+.2f})" for v in peak)]
            for i, dz in enumerate(data.separations)
        ],
    )


def _crazyflie_table(config: Formation, data: Pairs, m: dict[str, Any]) -> Table:
    """The Crazyflie pairs: the peak downwash beside Neural-Swarm2's, and the errors."""
    errors = _errors(data, m, config.variants)
    rows: list[list[Any]] = [
        [dz, round(m["downwash_peak_g"][i], 2), "-" if pub is None else pub, *errors[i]]
        for i, (dz, pub) in enumerate(zip(data.separations, m["published_g"], strict=True))
    ]
    rows.append(["no vehicle above", 0.0, "-", *errors[-1]])
    return Table(
        "Two Crazyflies: the lower one's mean position error (eq. 7.7) [m], and the peak "
        "downwash on it beside Neural-Swarm2's below a hovering Crazyflie",
        ["separation [m]", "peak downwash [g]", "Neural-Swarm2 [g]",
         *(label(v) for v in config.variants)],
        rows,
    )  # fmt: skip


def tables(config: Formation, data: Flown, metrics: dict[str, Any]) -> list[Table]:
    variants, pairs = config.variants, data.ardrone
    errors = _errors(pairs, metrics, variants)
    rows: list[list[Any]] = [
        [dz, round(metrics["downwash_peak_N"][i], 3), *errors[i]]
        for i, dz in enumerate(pairs.separations)
    ]
    rows.append(["no vehicle above", 0.0, *errors[-1]])
    first = Table(
        f"{config.title}: the lower vehicle's mean position error (eq. 7.7) [m]",
        ["separation [m]", "peak downwash [N]", *(label(v) for v in variants)],
        rows,
    )
    sigma = _sigma_table(
        "The L1 estimate of the vertical channel: peak |sigma_hat| (its correlation r with "
        "the downwash force)",
        pairs,
        metrics,
    )
    stack = Table(
        f"A stack of three, each {config.stack_separation:g} m below the one above: mean "
        "position error [m]",
        ["controller", "middle", "bottom", "flight"],
        [
            [label(v), round(e[0], 4), round(e[1], 4), data.stacks[v].stop_reason.split(":")[0]]
            for v, e in metrics["stack"]["mean_error_m"].items()
        ],
    )
    out = [first, sigma, stack]
    if data.crazyflie is not None:
        out.append(_crazyflie_table(config, data.crazyflie, metrics["crazyflie"]))
    return out


def _error_axes(
    ax: Any, config: Formation, m: dict[str, Any], title: str, log: bool = False
) -> None:
    """Each variant's eq. 7.7 error against separation; dotted, with no vehicle above (on a
    log scale with ``log``: errors an order of magnitude apart)."""
    if log:
        ax.set_yscale("log")
    for v in config.variants:
        ax.plot(m["separations_m"], m["mean_error_m"][v], "o-", color=color(v), label=label(v))
        ax.axhline(m["mean_error_alone_m"][v], color=color(v), ls=":", lw=1)
    ax.set_xlabel("separation below the upper vehicle [m]")
    ax.set_ylabel("mean position error (eq. 7.7) [m]")
    ax.set_title(title)
    ax.legend()


def _crazyflie_figure(config: Formation, m: dict[str, Any]) -> Figure:
    """The Crazyflie pairs: the peak downwash beside Neural-Swarm2's, and the errors."""
    fig, (left, right) = subplots(1, 2, figsize=(11, 4))
    left.plot(m["separations_m"], m["downwash_peak_g"], "o-", color="k", label="this run's peak")
    left.plot(*zip(*ANCHORS_G, strict=True), "s", mfc="none", color="tab:red",
              label="Neural-Swarm2, below a hovering Crazyflie")  # fmt: skip
    left.set_xlabel("separation below the upper Crazyflie [m]")
    left.set_ylabel("downwash on the lower Crazyflie [g]")
    left.set_ylim(bottom=0.0)
    left.legend()
    _error_axes(right, config, m, "Two Crazyflies: dotted, no vehicle above", log=True)
    return fig


def figures(config: Formation, data: Flown, metrics: dict[str, Any]) -> dict[str, Figure]:
    fig, ax = subplots(figsize=(7, 4))
    _error_axes(ax, config, metrics, f"{config.title}: dotted, no vehicle above")
    out = {"error_vs_separation": fig}
    pairs = data.ardrone
    dz = pairs.separations[0]
    fig2, (top, bottom) = subplots(2, 1, figsize=(8, 6), sharex=True)
    for v in config.variants:
        fleet = pairs.pairs[(v, dz)]
        top.plot(fleet.downwash_t, fleet.downwash[:, 1, 2], color=color(v), label=label(v))
        sigma = vertical_sigma(fleet.results[1])
        if sigma is not None:
            bottom.plot(fleet.results[1].t, sigma, color=color(v), label=label(v))
    top.set_ylabel("downwash F_z on the lower vehicle [N]")
    bottom.set_ylabel("vertical sigma_hat")
    bottom.set_xlabel("t [s]")
    top.set_title(f"{dz:g} m below: the downwash and what each L1 estimates")
    top.legend()
    out["sigma_hat"] = fig2
    out["positions"] = plot_positions(
        {v: pairs.pairs[(v, dz)].results[1] for v in config.variants},
        f"The lower vehicle, {dz:g} m below",
    )
    if data.crazyflie is not None:
        out["crazyflie"] = _crazyflie_figure(config, metrics["crazyflie"])
    return out


def _counts(m: dict[str, Any], which: str) -> list[str]:
    """For each L1 variant, at how many separations it held closer than the baseline."""
    n = len(m["separations_m"])
    closer = m.get("closer_than_baseline", {})
    out = []
    for v in m["sigma_hat_peak"]:
        if v not in closer:
            continue
        k = closer[v]
        verdict = (
            "as 8.2 expects" if k == n else ("against 8.2's expectation" if k == 0 else "in part")
        )
        out.append(
            f"{which}{label(v)} held its place closer than the baseline at {k} of {n} "
            f"separations ({verdict}); its error was {min(m['ratio_to_baseline'][v]):.2f} to "
            f"{max(m['ratio_to_baseline'][v]):.2f} times the baseline's."
        )
    return out


def notes(config: Formation, data: Flown, metrics: dict[str, Any]) -> list[str]:
    """What the run says of 8.2's expectation, for each L1 variant, whichever way it goes."""
    out = _counts(metrics, "")
    if "expectation_holds" in metrics:
        key = "expectation_holds" if metrics["expectation_holds"] else "expectation_fails"
        text = config.notes.get(key)
        if text:
            out.append(str(text).strip())
    if "crazyflie" in metrics:
        out += _counts(metrics["crazyflie"], "Two Crazyflies: ")
    return out
