"""Experiment ``auto-tune``: safe automatic tuning of the velocity L1 (thesis 8.2, docs/safeopt.md).

Thesis 8.2: since the cost of eq. 7.9 is continuous in the tuning parameters (Fig. 7.10), the
L1 controller can be tuned online with the safe optimisation algorithm of its reference
[45], SafeOpt. The experiment flies it:

1. the Fig. 7.10 grid (as the ``tuning-contour`` lesson flies it) for the same vehicle, for
   its best cost, the yardstick;
2. a coarse landscape over SafeOpt's whole domain, flown only to draw the true cost under
   SafeOpt's choices and to check what the threshold means: how many flights above it
   oscillate or saturate (SafeOpt never sees these flights);
3. SafeOpt (:class:`lab.analysis.safeopt.SafeOpt`) over the x/y cutoff ``omega_c`` and
   predictor pole ``m`` of the velocity L1, one flight after another, from one safe seed
   (the thesis's tuned values), never flying a tuning whose cost it does not believe to be
   at most ``safety.max_cost``.

Front matter::

    experiment = "auto-tune"
    window = [t0, t1]                # the metric window [s]
    [scenario]                       # the flight (controller set to l1_velocity)
    [grid]                           # the Fig. 7.10 grid: [start, stop, step] as numpy.arange
    [domain]                         # SafeOpt's candidates: omega_c, pole (m) [start, stop, step]
    [landscape]                      # the coarse landscape, the same keys (domain values)
    [safety]                         # max_cost_over_seed: J_max / J(seed); oscillation_m and
                                     #   saturated_fraction: "oscillates" and "saturates"
    [safeopt]                        # flights, quick_flights, beta, lengthscale, signal_std,
                                     #   noise_std, seed = [omega_c, m] (default: the thesis's)
    target_ratio = 1.1               # "close to the grid's best": best / grid best at most this
    [notes]                          # unsafe = "...": shown if a flight was above the threshold;
                                     # short = "...": shown if the best is short of the target

Metrics: ``flights``, ``unsafe_flights``, ``best`` (``omega_c``, ``pole``, ``m``, ``cost``),
``grid_best_cost``, ``grid_best`` (``omega_c``, ``pole``, ``m``), ``ratio_to_grid``,
``seed`` (``omega_c``, ``pole``, ``m``, ``cost``), ``seed_ratio_to_grid``, ``seed_unsteady``,
``target_ratio``, ``flights_to_target`` (the first flight within it; None if none),
``flights_to_grid_best`` (the first at or below the grid's best; None if none),
``flight_of_best``, ``max_cost_over_seed``, ``max_cost`` (J_max), ``oscillation_m``,
``saturated_fraction``, ``sampled`` (per flight:
``omega_c``, ``pole``, ``cost``, ``oscillation_m``, ``saturated_fraction``), ``safe_set``
(``points``, ``domain_points``, ``fraction``, ``wrongly_safe``: landscape points SafeOpt
believed safe whose cost is above the threshold), ``landscape`` (``flights``, ``above``,
``above_unsteady``, ``below``, ``below_unsteady``, ``min_cost``, ``argmin``), ``grid`` and
``domain`` (``omega_c``, ``pole``: the ranges, lowest first).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import FormatStrFormatter, MaxNLocator

from lab.analysis.safeopt import SafeOpt, SafeOptParams, grid_domain
from lab.control.architectures import default_axes
from lab.lessons import live
from lab.lessons.experiments.common import lesson_scenario, window
from lab.lessons.experiments.tuning_contour import grid, sweep_scenarios
from lab.lessons.lesson_file import Lesson
from lab.lessons.result import LessonResult, Table
from lab.lessons.style import color, subplots
from lab.model.errors import ParameterError
from lab.schema.lesson import arange
from lab.sim.batch import progress_bar, run_many
from lab.sim.flight import simulate
from lab.sim.result import Result
from lab.sim.scenario import Scenario

#: a tilt counts as "at its limit" from this fraction of ``tilt_max`` on
AT_LIMIT = 0.95
#: the name of the figure a watching browser sees grow during SafeOpt's flights
LIVE_FIGURE = "SafeOpt so far, over the Fig. 7.10 grid"


@dataclass(frozen=True)
class Score:
    """What one flight of the step says about its tuning.

    Attributes:
        cost: eq. 7.9 over the window (nan if the flight stopped early).
        oscillation_m: the largest standard deviation of a component of the position error
            r_des - y over the second half of the window [m] (a settled flight: millimetres).
        saturated_fraction: the fraction of the window with the roll or pitch at its limit.
        completed: whether the flight ran its whole duration.
    """

    cost: float
    oscillation_m: float
    saturated_fraction: float
    completed: bool

    def unsteady(self, safety: Any) -> bool:
        """Whether the flight oscillates or saturates (by the measures of the lesson's
        ``[safety]`` table)."""
        return not self.completed or (
            self.oscillation_m > safety.oscillation_m
            or self.saturated_fraction > safety.saturated_fraction
        )

    def unsafe(self, max_cost: float) -> bool:
        """Whether the flight is above the threshold ``max_cost`` (or stopped early)."""
        return not self.completed or self.cost > max_cost


@dataclass(frozen=True)
class Scorer:
    """Scores a flight over the window [t0, t1) [s]; ``tilt_max`` [rad] is the roll and pitch
    limit. A module-level callable, so a batch's workers can run it."""

    t0: float
    t1: float
    tilt_max: float

    def __call__(self, res: Result) -> Score:
        if not res.completed:
            return Score(float("nan"), float("nan"), float("nan"), False)
        sel = (res.t >= self.t0) & (res.t < self.t1)
        late = (res.t >= 0.5 * (self.t0 + self.t1)) & (res.t < self.t1)
        error = res.ref[late, :3] - res.x[late, :3]
        tilt = np.max(np.abs(res.x[sel, 3:5]), axis=1)
        return Score(
            res.cost(self.t0, self.t1),
            float(np.max(np.std(error, axis=0))),
            float(np.mean(tilt >= AT_LIMIT * self.tilt_max)),
            True,
        )


def axis_values(axes: Any, quick: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The omega_c [rad/s] and m [1/s] values of a checked ``[domain]`` or ``[landscape]``
    table (every other value under --quick)."""
    step = 2 if quick else 1
    return arange(axes.omega_c)[::step], arange(axes.pole)[::step]


def safeopt_params(config: Any) -> SafeOptParams:
    """The prior of the lesson's ``[safeopt]`` table for the cost relative to the seed's,
    ``J / J(seed)``, with the lesson's threshold on it."""
    s = config.safeopt
    return SafeOptParams(
        threshold=config.safety.max_cost_over_seed,
        lengthscale=tuple(s.lengthscale),
        signal_std=s.signal_std,
        noise_std=s.noise_std,
        beta=s.beta,
    )


def seed_tuning(config: Any) -> np.ndarray:
    """The seed (omega_c [rad/s], m [1/s]): the lesson's, else the thesis's tuned x/y values."""
    if config.safeopt.seed is None:
        xy = default_axes("velocity")[0]
        return np.array([xy.omega_c, xy.m])
    return np.array(config.safeopt.seed, dtype=float)


def tuned(base: Scenario, x: np.ndarray) -> Scenario:
    """``base`` flown by the velocity L1 with x/y tuned to ``x`` = (omega_c, m)."""
    return sweep_scenarios(base, np.array([x[0]]), np.array([x[1]]))[0]


def optimise(
    opt: SafeOpt,
    base: Scenario,
    score: Scorer,
    scale: float,
    flights: int,
    after: Callable[[list[tuple[np.ndarray, Score]]], None],
) -> tuple[list[tuple[np.ndarray, Score]], str | None]:
    """Fly ``flights`` of SafeOpt's proposals one after another, each cost told to it
    divided by ``scale`` and ``after(flights so far)`` called; returns the flights and, if
    it had to stop early, why."""
    flown: list[tuple[np.ndarray, Score]] = []
    for _ in range(flights):
        x = opt.next()
        s = score(simulate(tuned(base, x)))
        flown.append((x, s))
        if not s.completed:
            after(flown)
            return flown, f"the flight at ({x[0]:g}, {-x[1]:g}) stopped early: SafeOpt stopped"
        opt.add(x, s.cost / scale)
        after(flown)
    return flown, None


def run(lesson: Lesson, quick: bool = False) -> LessonResult:
    cfg = lesson.config
    base = lesson_scenario(lesson, quick)
    t0, t1 = window(lesson, base)
    safety = cfg.safety
    score = Scorer(t0, t1, base.onboard.tilt_max)
    target = cfg.target_ratio
    # 1. the Fig. 7.10 grid, the yardstick
    gw, gm = grid(cfg, quick)
    flown_grid = run_many(
        sweep_scenarios(base, gw, gm), reduce=score, progress=f"{lesson.name}: Fig. 7.10 grid"
    )
    grid_cost = np.array([s.cost for s in flown_grid]).reshape(len(gm), len(gw))
    gi, gj = np.unravel_index(np.nanargmin(grid_cost), grid_cost.shape)
    grid_best = float(grid_cost[gi, gj])
    # 2. SafeOpt, from the seed: its flight sets the threshold
    dw, dm = axis_values(cfg.domain)
    domain = grid_domain(dw, dm)
    seed = seed_tuning(cfg)
    budget = cfg.safeopt.quick_flights if quick else cfg.safeopt.flights
    with progress_bar(budget, f"{lesson.name}: SafeOpt flights") as step:
        first = score(simulate(tuned(base, seed)))
        if not first.completed:
            raise ParameterError(
                "safeopt.seed", seed.tolist(), "the seed's flight stopped early: no safe seed"
            )
        max_cost = safety.max_cost_over_seed * first.cost
        opt = SafeOpt(domain, safeopt_params(cfg), seed[None, :])
        opt.add(seed, 1.0)

        def after(rest: list[tuple[np.ndarray, Score]]) -> None:
            """The progress bar, and (for a browser watching) the search so far over the
            grid's contour."""
            step()
            so_far = [(seed, first), *rest]
            live.show(
                LIVE_FIGURE,
                lambda: _plot_safe_set(
                    (gw, gm, grid_cost),
                    (dw, dm, opt.safe[: len(domain)]),
                    so_far,
                    (gw, gm),
                    _live_metrics(so_far, max_cost, np.array([gw[gj], gm[gi]])),
                    "the Fig. 7.10 grid",
                    "so far",
                ),
            )

        after([])
        rest, stopped = optimise(opt, base, score, first.cost, budget - 1, after)
    flown = [(seed, first), *rest]
    # 3. the landscape under SafeOpt's domain (for the figure and the threshold's meaning)
    lw, lm = axis_values(cfg.landscape, quick)
    land = run_many(
        sweep_scenarios(base, lw, lm), reduce=score, progress=f"{lesson.name}: landscape"
    )
    land_cost = np.array([sc.cost for sc in land]).reshape(len(lm), len(lw))

    costs = np.array([f.cost for _, f in flown])
    k_best = int(np.nanargmin(costs))
    best_so_far = np.fmin.accumulate(costs)
    within = [k + 1 for k, c in enumerate(best_so_far) if c <= target * grid_best]
    beaten = [k + 1 for k, c in enumerate(best_so_far) if c <= grid_best]
    li, lj = np.unravel_index(np.nanargmin(land_cost), land_cost.shape)
    unsteady = np.array([sc.unsteady(safety) for sc in land]).reshape(land_cost.shape)
    above = ~(land_cost <= max_cost)  # nan (stopped early) counts as above
    safe_mask = opt.safe[: len(domain)]
    out = LessonResult(lesson.name, lesson.title, quick=quick)
    out.metrics = {
        "flights": len(flown),
        "unsafe_flights": int(sum(f.unsafe(max_cost) for _, f in flown)),
        "best": _tuning(flown[k_best][0], float(costs[k_best])),
        "grid_best_cost": grid_best,
        "grid_best": _tuning(np.array([gw[gj], gm[gi]])),
        "ratio_to_grid": float(costs[k_best] / grid_best),
        "seed": _tuning(seed, first.cost),
        "seed_ratio_to_grid": float(first.cost / grid_best),
        "seed_unsteady": first.unsteady(safety),
        "target_ratio": target,
        "flights_to_target": within[0] if within else None,
        "flights_to_grid_best": beaten[0] if beaten else None,
        "flight_of_best": k_best + 1,
        "max_cost_over_seed": safety.max_cost_over_seed,
        "max_cost": max_cost,
        "oscillation_m": safety.oscillation_m,
        "saturated_fraction": safety.saturated_fraction,
        "sampled": [_sample(x, f) for x, f in flown],
        "safe_set": {
            "points": int(safe_mask.sum()),
            "domain_points": len(domain),
            "fraction": float(safe_mask.mean()),
            "wrongly_safe": _wrongly_safe(domain, safe_mask, lw, lm, above),
        },
        "landscape": {
            "flights": int(land_cost.size),
            "above": int(above.sum()),
            "above_unsteady": int((above & unsteady).sum()),
            "below": int((~above).sum()),
            "below_unsteady": int((~above & unsteady).sum()),
            "min_cost": float(land_cost[li, lj]),
            "argmin": _tuning(np.array([lw[lj], lm[li]])),
        },
        "grid": _ranges(gw, gm),
        "domain": _ranges(dw, dm),
    }
    out.tables += _tables(out.metrics, budget)
    if stopped:
        out.notes.append(stopped)
    if first.unsteady(safety):
        out.notes.append(
            "the seed itself oscillates or saturates on this vehicle, so a threshold relative "
            "to its cost lets SafeOpt fly tunings as unsteady as it"
        )
    notes = cfg.notes
    if out.metrics["unsafe_flights"] and "unsafe" in notes:
        out.notes.append(notes["unsafe"].strip())
    if out.metrics["ratio_to_grid"] > target and "short" in notes:
        out.notes.append(notes["short"].strip())
    out.figures["safe_set"] = _plot_safe_set(
        (lw, lm, land_cost), (dw, dm, safe_mask), flown, (gw, gm), out.metrics
    )
    out.figures["flights"] = _plot_flights(costs, grid_best, target, max_cost)
    return out


def _tuning(x: np.ndarray, cost: float | None = None) -> dict[str, float]:
    out = {"omega_c": float(x[0]), "pole": float(-x[1]), "m": float(x[1])}
    if cost is not None:
        out["cost"] = float(cost)
    return out


def _sample(x: np.ndarray, f: Score) -> dict[str, float]:
    return {
        **_tuning(x, f.cost),
        "oscillation_m": f.oscillation_m,
        "saturated_fraction": f.saturated_fraction,
    }


def _ranges(w: np.ndarray, m: np.ndarray) -> dict[str, list[float]]:
    """The omega_c [rad/s] and pole (-m) [1/s] ranges, lowest first."""
    return {"omega_c": [float(w[0]), float(w[-1])], "pole": [float(-m[-1]), float(-m[0])]}


def _wrongly_safe(
    domain: np.ndarray, safe: np.ndarray, lw: np.ndarray, lm: np.ndarray, above: np.ndarray
) -> int:
    """Landscape points inside SafeOpt's safe set whose flown cost is above the threshold."""
    count = 0
    for i, m in enumerate(lm):
        for j, w in enumerate(lw):
            hit = np.flatnonzero(np.all(np.isclose(domain, (w, m), rtol=0, atol=1e-9), axis=1))
            count += int(hit.size > 0 and safe[hit[0]] and above[i, j])
    return count


def _tables(m: dict[str, Any], budget: int) -> list[Table]:
    b, g, sd, top = m["best"], m["grid_best"], m["seed"], m["max_cost"]
    summary = Table(
        "Safe automatic tuning of the velocity L1 (thesis 8.2) against the Fig. 7.10 grid",
        ["", "lab", "8.2 expects"],
        [
            ["flights flown", m["flights"], f"few: at most {budget}"],
            [f"flights above the threshold J_max = {m['max_cost_over_seed']:g} J(seed) = {top:.3f}",
             m["unsafe_flights"], "none"],
            ["best cost (omega_c, pole)",
             f"{b['cost']:.4f} at ({b['omega_c']:g}, {b['pole']:g})", "-"],
            ["best cost of the Fig. 7.10 grid",
             f"{m['grid_best_cost']:.4f} at ({g['omega_c']:g}, {g['pole']:g})", "-"],
            ["best / grid's best", round(m["ratio_to_grid"], 4), f"at most {m['target_ratio']:g}"],
            ["seed (the thesis's tuning) / grid's best",
             f"{m['seed_ratio_to_grid']:.4f} at ({sd['omega_c']:g}, {sd['pole']:g})", "-"],
            ["first flight within the target", m["flights_to_target"] or "none", "-"],
            ["first flight at or below the grid's best", m["flights_to_grid_best"] or "none",
             "-"],
        ],
    )  # fmt: skip
    rows, best = [], np.inf
    for k, f in enumerate(m["sampled"], 1):
        best = min(best, f["cost"])
        rows.append([
            k, f["omega_c"], f["pole"], round(f["cost"], 4), round(best, 4),
            round(f["oscillation_m"], 4), round(100 * f["saturated_fraction"], 1),
            "yes" if f["cost"] <= top else "no",
        ])  # fmt: skip
    flights = Table(
        "SafeOpt's flights, in order",
        ["flight", "omega_c [rad/s]", "pole [1/s]", "cost", "best so far",
         "oscillation [m]", "tilt at limit [%]", "safe"],
        rows,
    )  # fmt: skip
    return [summary, flights]


def _live_metrics(
    flown: list[tuple[np.ndarray, Score]], max_cost: float, grid_best: np.ndarray
) -> dict[str, Any]:
    """What :func:`_plot_safe_set` marks, for the flights so far."""
    costs = [f.cost if f.completed else np.inf for _, f in flown]
    x, f = flown[int(np.argmin(costs))]
    return {"max_cost": max_cost, "grid_best": _tuning(grid_best), "best": _tuning(x, f.cost)}


def _plot_safe_set(land, dom, flown, grid_axes, m, source="landscape", when="at the end") -> Figure:  # type: ignore[no-untyped-def]
    """The cost over ``land`` (omega_c, m, cost), ``source`` saying which flights those
    are; SafeOpt's safe set over ``dom`` (omega_c, m, mask) ``when``, its flights, the
    grid's outline, its best and SafeOpt's best."""
    lw, lm, cost = land
    top_cost = m["max_cost"]
    dw, dm, safe = dom
    fig, ax = subplots(figsize=(8, 6))
    top = 2.0 * top_cost
    if cost.shape[0] > 1 and cost.shape[1] > 1:
        shown = np.where(np.isfinite(cost), np.minimum(cost, top), top)
        levels = np.linspace(float(np.nanmin(shown)), top, 21)
        cs = ax.contourf(lw, -lm, shown, levels=levels, cmap="viridis", extend="max")
        label = f"cost J, eq. 7.9 ({source}; shown up to {top:.2f})"
        bar = fig.colorbar(cs, ax=ax, label=label)
        bar.locator = MaxNLocator(8)
        bar.formatter = FormatStrFormatter("%.2f")
        bar.update_ticks()
        if np.min(shown) < top_cost < np.max(shown):
            ax.contour(lw, -lm, shown, levels=[top_cost], colors="red", linewidths=2)
            ax.plot([], [], color="red", lw=2, label=f"J = J_max = {top_cost:.3f} ({source})")
    mask = safe.reshape(len(dw), len(dm)).T.astype(float)
    if mask.shape[0] > 1 and mask.shape[1] > 1:
        ax.contourf(dw, -dm, mask, levels=[0.5, 1.5], colors="white", alpha=0.25)
        ax.contour(dw, -dm, mask, levels=[0.5], colors="white", linewidths=1.5, linestyles="--")
        ax.plot([], [], color="white", ls="--", label=f"SafeOpt's safe set {when}")
    gw, gm = grid_axes
    ax.add_patch(
        Rectangle((gw[0], -gm[-1]), gw[-1] - gw[0], gm[-1] - gm[0], fill=False, ec="k", ls=":")
    )
    ax.plot([], [], "k:", label="the Fig. 7.10 grid")
    xs = np.array([x for x, _ in flown])
    ax.plot(xs[:, 0], -xs[:, 1], "-", color="w", lw=0.6, alpha=0.7)
    ax.scatter(xs[:, 0], -xs[:, 1], c=np.arange(len(xs)), cmap="autumn", s=28, ec="k", zorder=3,
               label="SafeOpt's flights (yellow: last)")  # fmt: skip
    for k, x in enumerate(xs, 1):
        ax.annotate(str(k), (x[0], -x[1]), textcoords="offset points", xytext=(3, 3), fontsize=6)
    g, b = m["grid_best"], m["best"]
    ax.plot(g["omega_c"], g["pole"], "wP", ms=10, mec="k", label="the grid's best")
    ax.plot(b["omega_c"], b["pole"], "*", color=color("reference"), ms=15, mec="k",
            label="SafeOpt's best")  # fmt: skip
    ax.plot(xs[0, 0], -xs[0, 1], "s", mfc="none", mec="w", ms=10, mew=2, label="seed")
    ax.set_xlabel("cutoff omega_c,xy [rad/s]")
    ax.set_ylabel("predictor pole -m_xy [1/s]")
    ax.set_title("SafeOpt over the velocity L1's tuning: flights and safe set")
    # grey behind the legend: its white entries (safe set, seed) stay visible
    ax.legend(loc="lower right", fontsize=7, facecolor="0.55", framealpha=0.9)
    fig.tight_layout()
    return fig


def _plot_flights(costs: np.ndarray, grid_best: float, target: float, max_cost: float) -> Figure:
    fig, ax = subplots(figsize=(8, 4))
    k = np.arange(1, len(costs) + 1)
    ax.plot(k, costs, "o", color=color("l1_velocity"), label="cost of each flight")
    ax.plot(k, np.fmin.accumulate(costs), "-", color=color("l1_velocity"), label="best so far")
    ax.axhline(max_cost, color="red", lw=1.5, label=f"threshold J_max = {max_cost:.3f}")
    ax.axhline(grid_best, color="k", ls=":", label="the Fig. 7.10 grid's best")
    ax.axhspan(grid_best, target * grid_best, color="k", alpha=0.08,
               label=f"within x{target:g} of it")  # fmt: skip
    ax.set_xlabel("flight")
    ax.set_ylabel("cost J, eq. 7.9")
    ax.set_title("SafeOpt's flights")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
