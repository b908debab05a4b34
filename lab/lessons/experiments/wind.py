"""Experiment ``wind``: hover and a path flown in a steady wind with Dryden turbulence by
several controllers, at several turbulence levels and gust seeds, scored by eq. 7.7
(thesis 8.2: L1 is expected to outperform PD/PID controllers in wind; docs/wind.md).

Every controller flies the same gusts (the same seeds), so the comparison is paired; the
seeds average out the luck of one realisation (a slow wind makes slow gusts: a flight sees
only a few of them).

Front matter::

    experiment = "wind"
    variants = ["baseline", "l1_position", "l1_velocity", "l1_attitude"]
    levels = ["none", "light", "moderate"]   # turbulence levels (none: the steady wind alone)
    seeds = [0, 1, 2, 3, 4, 5]               # gust seeds (a level "none" flies once)
    quick_seeds = [0]                        # under --quick
    quick_duration = 6.0                     # flight length under --quick
    [scenario]                               # what every flight shares: vehicle, sensor,
    [scenario.wind]                          #   and the steady wind (speed, direction, altitude)
    [[paths]]                                # the flights: a name, a duration [s], the metric
    name = "hover"                           #   window [s] (default: the whole flight) and a
    duration = 20.0                          #   [paths.reference] table (scenario-file keys)
    [paths.reference]
    [notes]                                  # expectation_fails = "...": shown when an L1
                                             # variant is not below the baseline at some level

Metrics (``result.json``; lessons cite them as ``{{ name.level.variant }}``). Per level and
variant, over the paths' windows, every logged sample of every flight counted once:

- ``mean_error_m`` (eq. 7.7); ``seed_spread_m`` (standard deviation over the seeds of each
  seed's error); ``ratio_to_baseline``;
- ``difference_to_baseline_m``, ``difference_se_m`` (L1 only): the mean over the seeds of
  the paired difference to the baseline and its standard error (None for one seed);
- ``tilt_saturated``: fraction of the time the commanded roll or pitch is at the onboard
  tilt limit; ``sigma_at_bound`` (L1 only): fraction of the time some sigma_hat is at its
  projection bound sigma_max; ``sigma_hat_mean`` (L1 only, per axis);
  ``sigma_hat_at_limit``, ``sigma_hat_free`` (L1 only): the mean size of the first two
  axes' estimates (x-y, or roll-pitch) while the tilt is at its limit, and while it is not
  (None if never);
  ``sigma_hat_direction_deg`` (position and velocity L1: the mean x-y estimate's direction);
- ``flights``, ``left_volume`` (flights that did not complete);

and ``mean_error_m_by_path`` (path, level, variant); ``calm_error_m`` (variant) and
``calm_error_m_by_path`` (path, variant), the same flights without wind; ``below_baseline``
(level: the L1 variants below the baseline); ``expectation_holds`` (level: all are);
``wind``: ``speed_m_s``, ``direction_deg``, ``steady_force_N`` (the steady wind's push on
the vehicle at rest, d_x speed), ``drag_x_N_s_per_m``, ``mass_kg``, ``tilt_max_rad`` (the
true vehicle's), ``hold_limit_m_s`` (the steady wind the vehicle holds at
its tilt limit, m g tan(tilt_max) / d_x) and per level ``W20_m_s``, ``sigma_m_s`` (u, v,
w), ``over_limit`` (fraction of the time the horizontal wind exceeds the hold limit),
``time_constant_s`` (u, w: L / V); ``seeds``, ``n_seeds``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from lab.lessons.experiments.common import plot_positions, with_controller
from lab.lessons.lesson_file import Lesson
from lab.lessons.result import LessonResult, Table
from lab.lessons.style import color, label, subplots
from lab.model.wind import LEVELS, WindParams
from lab.schema.lesson import wind_flight, wind_window
from lab.sim.batch import run_many
from lab.sim.result import Result
from lab.sim.scenario import Scenario
from lab.sim.scenario_file import scenario_from_data
from lab.sim.wind import WindStream

#: what 8.2 expects of each L1 variant in wind
EXPECTATION = "below the baseline"


def levels(lesson: Lesson) -> list[str]:
    """The turbulence levels flown (the lesson's checked ``levels``)."""
    return list(lesson.config.levels)


def controllers(lesson: Lesson) -> list[str]:
    """The controllers flown."""
    return list(lesson.config.variants)


def seeds(lesson: Lesson, quick: bool) -> list[int]:
    """The gust seeds (``quick_seeds`` under --quick, if given)."""
    c = lesson.config
    return list(c.quick_seeds if quick and c.quick_seeds is not None else c.seeds)


def paths(lesson: Lesson, quick: bool) -> list[dict[str, Any]]:
    """The ``[[paths]]``: name, duration (``quick_duration`` at most under --quick) and
    metric window [s]."""
    c = lesson.config
    out = []
    for i, p in enumerate(c.paths):
        window = wind_window(c, i, quick)
        duration = min(p.duration, c.quick_duration) if quick and c.quick_duration else p.duration
        out.append({"name": p.name, "duration": duration, "window": window})
    return out


#: the key of the flights in calm air (no wind at all), flown beside the levels
CALM = "calm"


def scenarios(lesson: Lesson, quick: bool = False) -> dict[tuple[str, str, int, str], Scenario]:
    """Every flight, by (level, path, seed, variant): the levels' and, as level
    :data:`CALM`, the same paths without any wind. A level "none" (the steady wind alone)
    and the calm flights fly the first seed only (they have no gusts)."""
    seed_list = seeds(lesson, quick)
    folder = lesson.path.parent if lesson.path is not None else None
    out = {}
    for level in [CALM, *levels(lesson)]:
        for i, path in enumerate(paths(lesson, quick)):
            for seed in seed_list if LEVELS.get(level, 0.0) > 0 else seed_list[:1]:
                data = wind_flight(
                    lesson.config, lesson.settings, i, None if level == CALM else level, seed, quick
                )
                where = (
                    f"{lesson.path or lesson.name} [scenario], path {path['name']}, level {level}"
                )
                base = scenario_from_data(
                    data, where, lesson.front_matter, "scenario", 1, base=folder
                )
                for v in controllers(lesson):
                    out[(level, path["name"], seed, v)] = with_controller(base, v)
    return out


def series(res: Result) -> dict[str, Any]:
    """What the metrics need of one flight, per logged sample (computed in the worker)."""
    sc = res.scenario
    tilt = np.max(np.abs(res.cmd[:, :2]), axis=1) if len(res.t) else np.zeros(0)
    names = [n for n in res.signal_names if n.startswith("sigma_hat_")]
    ratio = np.full(len(res.t), np.nan)
    if names:
        bounds = [ax.sigma_max for ax in sc.l1_config().axes]
        ratio = np.max([np.abs(res.signal(n)) / b for n, b in zip(names, bounds, strict=True)], 0)
    return {
        "t": res.t,
        "error": res.position_error(),
        "at_tilt_limit": tilt >= sc.onboard.tilt_max * (1.0 - 1e-9),
        "sigma_ratio": ratio,
        "sigma_hat": np.column_stack([res.signal(n) for n in names]) if names else ratio[:, None],
        "sigma_axes": tuple(n.removeprefix("sigma_hat_") for n in names),
        "completed": res.completed,
    }


def wind_metrics(lesson: Lesson, flights: dict, quick: bool) -> dict[str, Any]:
    """The wind the flights met, and what the vehicle can hold against (docs/wind.md §5)."""
    first = next(sc for key, sc in flights.items() if key[0] != CALM)
    w = first.wind
    d_x = float(first.truth_drag_B[0])
    limit = first.truth.m * first.gravity * math.tan(first.onboard.tilt_max) / d_x
    out: dict[str, Any] = {
        "speed_m_s": w.speed,
        "direction_deg": w.direction,
        "hold_limit_m_s": limit,
        "steady_force_N": d_x * w.speed,
        "drag_x_N_s_per_m": d_x,
        "mass_kg": first.truth.m,
        "tilt_max_rad": first.onboard.tilt_max,
        "W20_m_s": {},
        "sigma_m_s": {},
        "time_constant_s": {},
        "over_limit": {},
    }
    for level in levels(lesson):
        params = WindParams(w.speed, w.direction, level, None, w.altitude, 0)
        out["W20_m_s"][level] = params.W20
        d = params.dryden()
        if d is not None:
            out["sigma_m_s"][level] = dict(zip("uvw", d.sigmas.tolist(), strict=True))
            T = d.lengths / d.V
            out["time_constant_s"][level] = {"u": float(T[0]), "w": float(T[2])}
        over, total = 0, 0
        for (lv, _, _, v), sc in flights.items():
            if lv != level or v != controllers(lesson)[0]:
                continue
            wind = WindStream(sc.wind, sc.rates.dt).draw(round(sc.duration / sc.rates.dt))
            speed = np.hypot(wind[:, 0], wind[:, 1]) if len(wind) else np.zeros(1)
            over += int(np.sum(speed > limit))
            total += len(speed)
        out["over_limit"][level] = over / total
    return out


def windowed(lesson: Lesson, data: dict, quick: bool) -> dict[tuple, dict[str, np.ndarray]]:
    """Each flight's per-sample series inside its path's metric window."""
    windows = {p["name"]: p["window"] for p in paths(lesson, quick)}
    out = {}
    for key, d in data.items():
        t0, t1 = windows[key[1]]
        sel = (d["t"] >= t0) & (d["t"] < t1)
        out[key] = {k: v[sel] if isinstance(v, np.ndarray) else v for k, v in d.items()}
    return out


def pooled(cells: list[dict[str, np.ndarray]], key: str) -> float:
    """The mean of ``key`` over every sample of ``cells`` (each sample counts once)."""
    return float(np.mean(np.concatenate([c[key] for c in cells])))


def metrics(
    lesson: Lesson, flights: dict, data: dict[tuple[str, str, int, str], dict], quick: bool
) -> dict[str, Any]:
    """The metrics of the module docstring from the flights' series (:func:`series`)."""
    variants = controllers(lesson)
    w = windowed(lesson, data, quick)
    path_names = [p["name"] for p in paths(lesson, quick)]
    names = (
        "mean_error_m",
        "seed_spread_m",
        "ratio_to_baseline",
        "difference_to_baseline_m",
        "difference_se_m",
        "tilt_saturated",
        "sigma_at_bound",
        "sigma_hat_mean",
        "sigma_hat_direction_deg",
        "sigma_hat_at_limit",
        "sigma_hat_free",
        "flights",
        "left_volume",
        "below_baseline",
        "expectation_holds",
    )
    m: dict[str, Any] = {k: {} for k in names}
    m["mean_error_m_by_path"] = {p: {} for p in path_names}
    calm = {v: [d for k, d in w.items() if k[0] == CALM and k[3] == v] for v in variants}
    m["calm_error_m"] = {v: pooled(calm[v], "error") for v in variants}
    m["calm_error_m_by_path"] = {
        p: {
            v: pooled(
                [w[(CALM, p, s, v)] for (lv, q, s, x) in w if (lv, q, x) == (CALM, p, v)], "error"
            )
            for v in variants
        }
        for p in path_names
    }
    for level in levels(lesson):
        for k in names[:-2]:
            m[k][level] = {}
        for p in path_names:
            m["mean_error_m_by_path"][p][level] = {}
        seed_list = sorted({k[2] for k in w if k[0] == level})
        per_seed: dict[str, np.ndarray] = {}
        for v in variants:
            cells = {k: d for k, d in w.items() if k[0] == level and k[3] == v}
            m["mean_error_m"][level][v] = pooled(list(cells.values()), "error")
            per_seed[v] = np.array(
                [pooled([d for k, d in cells.items() if k[2] == s], "error") for s in seed_list]
            )
            m["seed_spread_m"][level][v] = _std(per_seed[v])
            for p in path_names:
                m["mean_error_m_by_path"][p][level][v] = float(
                    np.mean([np.mean(d["error"]) for k, d in cells.items() if k[1] == p])
                )
            m["tilt_saturated"][level][v] = pooled(list(cells.values()), "at_tilt_limit")
            if v.startswith("l1_"):
                at_bound = [{"b": d["sigma_ratio"] >= 1.0 - 1e-6} for d in cells.values()]
                m["sigma_at_bound"][level][v] = pooled(at_bound, "b")
                at, free = [], []
                for d in cells.values():
                    size = np.hypot(d["sigma_hat"][:, 0], d["sigma_hat"][:, 1])
                    at.append(size[d["at_tilt_limit"]])
                    free.append(size[~d["at_tilt_limit"]])
                for key, parts in (("sigma_hat_at_limit", at), ("sigma_hat_free", free)):
                    both = np.concatenate(parts)
                    m[key][level][v] = float(np.mean(both)) if len(both) else None
                axes = next(iter(cells.values()))["sigma_axes"]
                mean = np.mean(np.concatenate([d["sigma_hat"] for d in cells.values()]), axis=0)
                m["sigma_hat_mean"][level][v] = dict(zip(axes, mean.tolist(), strict=True))
                if axes[:2] == ("x", "y"):
                    angle = math.degrees(math.atan2(mean[1], mean[0]))
                    m["sigma_hat_direction_deg"][level][v] = angle
            m["flights"][level][v] = len(cells)
            m["left_volume"][level][v] = sum(not d["completed"] for d in cells.values())
        base = m["mean_error_m"][level].get("baseline")
        l1 = [v for v in variants if v.startswith("l1_")]
        for v in variants:
            m["ratio_to_baseline"][level][v] = m["mean_error_m"][level][v] / base if base else None
        if base is not None:
            for v in l1:  # paired: the same gusts, seed by seed
                diff = per_seed[v] - per_seed["baseline"]
                m["difference_to_baseline_m"][level][v] = float(np.mean(diff))
                se = _std(diff) / np.sqrt(len(diff)) if len(diff) > 1 else None
                m["difference_se_m"][level][v] = se
        below = [v for v in l1 if base is not None and m["mean_error_m"][level][v] < base]
        m["below_baseline"][level] = below
        m["expectation_holds"][level] = len(below) == len(l1)
    m["wind"] = wind_metrics(lesson, flights, quick)
    m["seeds"] = seeds(lesson, quick)
    m["n_seeds"] = len(m["seeds"])
    return m


def _std(x: np.ndarray) -> float:
    """Sample standard deviation (0 for a single value)."""
    return float(np.std(x, ddof=1)) if len(x) > 1 else 0.0


#: a paired difference this many standard errors from zero counts as told apart
TOLD_APART = 2.0


def verdict(m: dict[str, Any], level: str, variant: str) -> str:
    """How an L1 variant's error compares with the baseline's at ``level``, as measured."""
    diff = m["difference_to_baseline_m"][level][variant]
    se = m["difference_se_m"][level][variant]
    side = "below" if diff < 0 else "above"
    if se is None:
        return f"{side} the baseline by {abs(diff):.2f} m (one flight per path)"
    if abs(diff) <= TOLD_APART * se:
        return (
            f"{side} the baseline by {abs(diff):.2f} m, within {TOLD_APART:g} standard errors "
            f"({se:.2f} m): not told apart by these seeds"
        )
    return f"{side} the baseline by {abs(diff):.2f} m ({abs(diff) / se:.1f} standard errors)"


def expectation_notes(lesson: Lesson, m: dict[str, Any]) -> list[str]:
    """Per level, how each L1 variant compares with the baseline (8.2's expectation: below
    it), and the lesson's ``expectation_fails`` note when one is not below it."""
    notes = []
    for level in levels(lesson):
        l1 = [v for v in m["mean_error_m"][level] if v.startswith("l1_")]
        what = "steady wind alone" if level == "none" else f"{level} turbulence"
        agree = "as 8.2 expects" if m["expectation_holds"][level] else "8.2 expects all below"
        parts = "; ".join(f"{label(v)} {verdict(m, level, v)}" for v in l1)
        notes.append(f"{what} ({agree}): {parts}.")
    if not all(m["expectation_holds"].values()):
        text = lesson.settings.get("notes", {}).get("expectation_fails")
        if text:
            notes.append(str(text).strip())
    return notes


def _level_name(level: str) -> str:
    return "steady wind" if level == "none" else level


def tables(lesson: Lesson, m: dict[str, Any]) -> list[Table]:
    """The lab's errors beside 8.2's expectation; the same by flight; the vehicle's authority."""
    lv = levels(lesson)
    turbulent = [x for x in lv if LEVELS[x] > 0]
    variants = controllers(lesson)
    n = len(m["seeds"])

    def measured(v: str) -> str:
        if not v.startswith("l1_"):
            return "-"
        parts = []
        for x in lv:
            se = m["difference_se_m"][x][v]
            spread = "" if se is None else f" +- {se:.2f}"
            parts.append(f"{_level_name(x)} {m['difference_to_baseline_m'][x][v]:+.2f}{spread}")
        return ", ".join(parts)

    main = Table(
        f"Mean position error in wind (eq. 7.7), hover and path pooled, {n} gust seed(s) [m]",
        ["controller", "calm [m]", *(f"{_level_name(x)} [m]" for x in lv), "8.2 expects",
         "lab: L1 - baseline [m] (+- standard error over the seeds)"],
        [
            [label(v), round(m["calm_error_m"][v], 3),
             *(round(m["mean_error_m"][x][v], 3) for x in lv),
             EXPECTATION if v.startswith("l1_") else "-", measured(v)]
            for v in variants
        ],
    )  # fmt: skip
    paths_ = list(m["mean_error_m_by_path"])
    by_path = Table(
        "The same by flight, mean over the seeds [m]",
        ["controller", *(f"{p} {x}" for p in paths_ for x in ["calm", *map(_level_name, lv)])],
        [
            [label(v), *(value for p in paths_ for value in [
                round(m["calm_error_m_by_path"][p][v], 3),
                *(round(m["mean_error_m_by_path"][p][x][v], 3) for x in lv)])]
            for v in variants
        ],
    )  # fmt: skip
    over = ", ".join(f"{m['wind']['over_limit'][x]:.0%} ({x})" for x in turbulent)
    authority = Table(
        f"What the vehicle had left: the wind was above the {m['wind']['hold_limit_m_s']:.1f} "
        f"m/s it can hold at its tilt limit {over} of the time",
        ["controller", *(f"{x}: tilt at limit" for x in turbulent),
         *(f"{x}: sigma_hat at bound" for x in turbulent),
         f"left the volume ({', '.join(turbulent)})"],
        [
            [label(v), *(f"{m['tilt_saturated'][x][v]:.0%}" for x in turbulent),
             *(f"{m['sigma_at_bound'][x][v]:.0%}" if v in m["sigma_at_bound"][x] else "-"
               for x in turbulent),
             ", ".join(f"{m['left_volume'][x][v]} of {m['flights'][x][v]}" for x in turbulent)]
            for v in variants
        ],
    )  # fmt: skip
    return [main, by_path, authority]


def plot_errors(lesson: Lesson, m: dict[str, Any]) -> Figure:
    """Bars: the mean error per level and controller, with the spread over the seeds."""
    lv = levels(lesson)
    variants = controllers(lesson)
    fig, ax = subplots(figsize=(8, 4.5))
    width = 0.8 / len(variants)
    for i, v in enumerate(variants):
        x = np.arange(len(lv)) + (i - (len(variants) - 1) / 2) * width
        y = [m["mean_error_m"][level][v] for level in lv]
        e = [m["seed_spread_m"][level][v] for level in lv]
        ax.bar(x, y, width, yerr=e, color=color(v), label=label(v), capsize=3)
    ax.set_xticks(np.arange(len(lv)), ["steady wind" if x == "none" else x for x in lv])
    ax.set_ylabel("mean position error, eq. 7.7 [m]")
    ax.set_title("Wind: mean error per turbulence level (bars: spread over the gust seeds)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return fig


def plot_wind(lesson: Lesson, flights: dict, m: dict[str, Any]) -> Figure:
    """The horizontal wind speed at the vehicle over the first path, first seed, per level,
    with the hold limit."""
    fig, ax = subplots(figsize=(8, 4))
    first_path = paths(lesson, False)[0]["name"]
    shown = set()
    for (level, p, _, _), sc in flights.items():
        if p != first_path or level in shown:
            continue
        shown.add(level)
        n = round(sc.duration / sc.rates.dt)
        wind = WindStream(sc.wind, sc.rates.dt).draw(n)
        if not len(wind):
            continue
        t = np.arange(n) * sc.rates.dt
        speed = np.hypot(wind[::10, 0], wind[::10, 1])
        ax.plot(t[::10], speed, lw=1.0, label=_level_name(level))
    ax.axhline(m["wind"]["hold_limit_m_s"], color="k", ls="--", lw=1, label="hold limit")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("horizontal wind speed [m/s]")
    ax.set_title(f"Wind at the vehicle ({first_path}, first seed)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def run(lesson: Lesson, quick: bool = False) -> LessonResult:
    flights = scenarios(lesson, quick)
    first_seed = seeds(lesson, quick)[0]
    first_path = paths(lesson, quick)[0]["name"]
    kept = {  # the recorded flights (CSV, replay): the first path and seed in turbulence
        k: sc
        for k, sc in flights.items()
        if k[1] == first_path and k[2] == first_seed and LEVELS.get(k[0], 0.0) > 0
    }
    rest = {k: sc for k, sc in flights.items() if k not in kept}
    full = dict(zip(kept, run_many(list(kept.values()), progress=lesson.name), strict=True))
    data = {k: series(r) for k, r in full.items()}
    data |= dict(
        zip(rest, run_many(list(rest.values()), series, progress=lesson.name), strict=True)
    )
    out = LessonResult(lesson.name, lesson.title, quick=quick)
    out.metrics = metrics(lesson, flights, data, quick)
    out.tables.extend(tables(lesson, out.metrics))
    out.notes.extend(expectation_notes(lesson, out.metrics))
    out.figures["errors"] = plot_errors(lesson, out.metrics)
    out.figures["wind"] = plot_wind(lesson, flights, out.metrics)
    for level in levels(lesson):
        shown = {k[3]: r for k, r in full.items() if k[0] == level}
        if shown:
            title = f"{lesson.title}: {first_path}, {level} turbulence, gust seed {first_seed}"
            out.figures[f"positions_{level}"] = plot_positions(shown, title)
    out.flights = {f"flight_{p}_{level}_{v}": r for (level, p, _, v), r in full.items()}
    return out
