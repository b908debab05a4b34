"""Experiment ``compare``: one scenario flown by several controllers, scored by eq. 7.7.

Serves the step (7.2.1), hover-disturbance (7.2.2) and delivery (7.3) lessons.

Front matter::

    experiment = "compare"
    variants = ["baseline", "l1_position", "l1_velocity", "l1_attitude"]
    window = [t0, t1]            # the metric window [s]
    quick_duration = 6.0         # flight length under --quick
    [scenario]                   # a scenario (scenario-file schema); controller per variant
    [thesis.mean_error_m]        # the thesis's numbers, printed beside the lab's
    [notes]                      # order_differs = "...": shown when the ranking differs
"""

from __future__ import annotations

from lab.lessons.experiments.common import (
    lesson_scenario,
    ordering_note,
    plot_positions,
    plot_signals,
    window,
    with_controller,
)
from lab.lessons.lesson_file import Lesson
from lab.lessons.result import LessonResult, Table
from lab.lessons.style import label
from lab.sim.batch import run_many


def scenarios(lesson: Lesson, quick: bool = False) -> dict[str, object]:
    """The flights of the lesson, by controller (the browser flies these side by side)."""
    base = lesson_scenario(lesson, quick)
    return {v: with_controller(base, v) for v in lesson.settings.get("variants", ["baseline"])}


def run(lesson: Lesson, quick: bool = False) -> LessonResult:
    flights = scenarios(lesson, quick)
    keys = list(flights)
    results = dict(zip(keys, run_many(list(flights.values()), progress=lesson.name), strict=True))
    any_sc = next(iter(flights.values()))
    t0, t1 = window(lesson, any_sc)  # type: ignore[arg-type]
    errors = {k: r.mean_position_error(t0, t1) for k, r in results.items()}
    costs = {k: r.cost(t0, t1) for k, r in results.items()}
    thesis = lesson.settings.get("thesis", {}).get("mean_error_m", {})
    out = LessonResult(lesson.name, lesson.title, quick=quick)
    out.metrics = {
        "mean_error_m": errors,
        "cost_7_9": costs,
        "window_s": [t0, t1],
        "completed": {k: r.completed for k, r in results.items()},
    }
    rows = []
    for k in keys:
        th = thesis.get(k)
        rows.append(
            [
                label(k),
                round(errors[k], 4),
                th if th is not None else "-",
                results[k].stop_reason.split(":")[0],
            ]
        )
    out.tables.append(
        Table(
            f"{lesson.title}: mean position error over {t0:g}-{t1:g} s (eq. 7.7)",
            ["controller", "lab [m]", "thesis [m]", "flight"],
            rows,
        )
    )
    if thesis:
        note = ordering_note("mean position error", errors, thesis)
        out.notes.append(note)
        extra = lesson.settings.get("notes", {}).get("order_differs")
        if extra and "the thesis ranks" in note:
            out.notes.append(extra.strip())
    out.figures["positions"] = plot_positions(results, lesson.title)
    l1 = {k: r for k, r in results.items() if k.startswith("l1_")}
    if l1:
        out.figures["sigma_hat"] = plot_signals(l1, "sigma_hat", "sigma_hat per axis")
        out.figures["u"] = plot_signals(l1, "u", "L1 control input u per axis")
    out.flights = {f"flight_{k}": r for k, r in results.items()}
    return out
