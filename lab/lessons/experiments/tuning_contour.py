"""Experiment ``tuning-contour``: the cost landscape over L1 tuning (thesis 7.5, Fig. 7.10).

The velocity architecture's x/y cutoff omega_c and predictor pole m are swept over a grid
(thesis: omega_c 1.0 ... 2.0 rad/s by 0.1, pole -4.2 ... -1.5 by 0.3); every grid point flies
the same scenario and is scored by eq. 7.9, J = mean(3 |r_des - y| + |u|) with u the L1
control input. The flights run on all local cores (:func:`lab.sim.batch.run_many`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from matplotlib.figure import Figure

from lab.control.architectures import L1Config, default_axes
from lab.lessons.experiments.common import lesson_scenario, window
from lab.lessons.lesson_file import Lesson
from lab.lessons.result import LessonResult, Table
from lab.lessons.style import subplots
from lab.sim.batch import run_many
from lab.sim.result import Result
from lab.sim.scenario import Scenario

_WINDOW = (0.0, 1e9)


def _cost(res: Result) -> float:
    """eq. 7.9 over the module's window (set before forking the workers)."""
    if not res.completed:
        return float("nan")
    return res.cost(*_WINDOW)


def grid(settings: dict, quick: bool) -> tuple[np.ndarray, np.ndarray]:
    """The omega_c and pole grids [rad/s], [1/s]."""
    g = settings.get("grid", {})
    w = np.arange(*g.get("omega_c", [1.0, 2.0001, 0.1]))
    m = np.arange(*g.get("pole", [1.5, 4.2001, 0.3]))
    if quick:
        w, m = w[:: max(1, len(w) // 3)], m[:: max(1, len(m) // 3)]
    return np.round(w, 6), np.round(m, 6)


def sweep_scenarios(base: Scenario, omegas: np.ndarray, poles: np.ndarray) -> list[Scenario]:
    """One velocity-L1 scenario per (pole, omega_c), x and y axes tuned, z at its default."""
    axes = default_axes("velocity")
    out = []
    for m in poles:
        for w in omegas:
            xy = dataclasses.replace(axes[0], omega_c=float(w), m=float(m))
            cfg = L1Config("velocity", (xy, xy, axes[2]))
            out.append(dataclasses.replace(base, controller="l1_velocity", l1=cfg))
    return out


def run(lesson: Lesson, quick: bool = False) -> LessonResult:
    global _WINDOW
    base = lesson_scenario(lesson, quick)
    _WINDOW = window(lesson, base)
    omegas, poles = grid(lesson.settings, quick)
    costs = np.array(
        run_many(sweep_scenarios(base, omegas, poles), reduce=_cost, progress=lesson.name)
    ).reshape(len(poles), len(omegas))
    i, j = np.unravel_index(np.nanargmin(costs), costs.shape)
    out = LessonResult(lesson.name, lesson.title, quick=quick)
    out.metrics = {
        "omega_c": omegas.tolist(),
        "pole": (-poles).tolist(),
        "m": poles.tolist(),
        "cost": costs.tolist(),
        "argmin": {"omega_c": float(omegas[j]), "pole": float(-poles[i]), "m": float(poles[i])},
        "min_cost": float(costs[i, j]),
        "flights": int(costs.size),
        "continuity_max_step": _max_relative_step(costs),
    }
    th = lesson.settings.get("thesis", {}).get("argmin", {})
    out.tables.append(
        Table(
            "Minimum of the cost eq. 7.9 (Fig. 7.10)",
            ["", "omega_c [rad/s]", "predictor pole [1/s]", "cost"],
            [
                ["lab", float(omegas[j]), float(-poles[i]), round(float(costs[i, j]), 4)],
                ["thesis", th.get("omega_c", "-"), th.get("pole", "-"), "-"],
            ],
        )
    )
    inside = 0 < i < len(poles) - 1 and 0 < j < len(omegas) - 1
    out.notes.append(
        f"the minimum lies {'inside' if inside else 'on the edge of'} the grid; neighbouring "
        f"costs differ by at most {100 * out.metrics['continuity_max_step']:.1f} %"
    )
    extra = lesson.settings.get("notes", {}).get("edge_minimum")
    if extra and not inside:
        out.notes.append(extra.strip())
    out.figures["cost_contour"] = _plot(omegas, poles, costs, (omegas[j], poles[i]), th)
    return out


def _max_relative_step(c: np.ndarray) -> float:
    steps = [np.abs(np.diff(c, axis=a)) / np.nanmin(c) for a in (0, 1) if c.shape[a] > 1]
    return float(max(np.nanmax(s) for s in steps)) if steps else 0.0


def _plot(omegas, poles, costs, best, thesis) -> Figure:
    fig, ax = subplots(figsize=(7, 5))
    if costs.shape[0] > 1 and costs.shape[1] > 1:
        cs = ax.contourf(omegas, -poles, costs, levels=20, cmap="viridis")
        fig.colorbar(cs, ax=ax, label="cost J, eq. 7.9")
    ax.plot(best[0], -best[1], "r*", ms=14, label="lab minimum")
    if thesis:
        ax.plot(
            thesis.get("omega_c"), thesis.get("pole"), "wx", ms=10, mew=2, label="thesis minimum"
        )
    ax.set_xlabel("cutoff omega_c,xy [rad/s]")
    ax.set_ylabel("predictor pole -m_xy [1/s]")
    ax.set_title("Cost landscape of the velocity-based L1 (Fig. 7.10)")
    ax.legend(loc="lower right")
    fig.tight_layout()
    return fig
