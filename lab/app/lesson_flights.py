"""Lessons flown live in the browser, and their results as Markdown tables.

A compare-lesson (``experiment = "compare"``: step, hover disturbance, delivery) flies one
scenario with several controllers. The browser flies them side by side in real time (the
first L1 variant as the vehicle, the others as ghosts) and, when every flight has ended,
scores them exactly as the headless lesson does (eq. 7.7 over the lesson's window) beside
the thesis's numbers. Any other lesson runs headless (:func:`lab.lessons.runner.run_lesson`)
and :func:`tables_markdown` shows its tables.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping

from lab.control.onboard import RESPONSE_FIELDS, OnboardParams
from lab.lessons.lesson_file import Lesson
from lab.lessons.result import LessonResult, Table
from lab.lessons.style import label
from lab.model.mass_properties import MassProperties
from lab.model.pendulum import SuspendedPayload
from lab.sim.flight import Flight
from lab.sim.scenario import Scenario


def is_compare(lesson: Lesson) -> bool:
    """Whether the browser flies this lesson live (its controllers side by side)."""
    return lesson.experiment == "compare"


def compare_scenarios(lesson: Lesson, quick: bool) -> dict[str, Scenario]:
    """The lesson's flights by controller (as the headless lesson flies them)."""
    from lab.lessons.experiments.compare import scenarios  # matplotlib: on first use

    return scenarios(lesson, quick)  # type: ignore[return-value]


def uses_scenario(lesson: Lesson) -> bool:
    """Whether the lesson flies a ``[scenario]`` table (its vehicle can then be replaced)."""
    return isinstance(lesson.settings.get("scenario"), dict)


def with_vehicle(
    lesson: Lesson,
    truth: MassProperties,
    pendulum: SuspendedPayload | None = None,
    onboard: OnboardParams | None = None,
) -> Lesson:
    """A copy of ``lesson`` whose ``[scenario]`` flies the vehicle ``truth`` (its rigid
    payloads included, as mass properties) instead of the nominal airframe, with
    ``pendulum`` hung from the start if given (at rest: its swing now is not carried over)
    and, if given, the response to commands of ``onboard`` (delay, lags).

    The lesson file is data: the copy only changes the ``[scenario.vehicle]`` table (mass
    [kg], r_off [m], J about O_B [kg m^2]), the response keys of ``[scenario.onboard]``, and
    adds a ``hang`` event at t = 0; the lesson's own events still happen on top.
    """
    settings = copy.deepcopy(lesson.settings)
    scenario = settings.setdefault("scenario", {})
    vehicle = dict(scenario.get("vehicle", {}))
    vehicle.update(vehicle_table(truth))
    scenario["vehicle"] = vehicle
    if pendulum is not None:
        hang = {
            "type": "hang",
            "t": 0.0,
            "name": pendulum.name,
            "mass": float(pendulum.mass),
            "length": float(pendulum.length),
            "position": [float(v) for v in pendulum.attach_B],
        }
        scenario["events"] = [hang, *scenario.get("events", [])]
    if onboard is not None:
        response = {k: float(getattr(onboard, k)) for k in RESPONSE_FIELDS}
        scenario["onboard"] = {**scenario.get("onboard", {}), **response}
    return dataclasses.replace(lesson, settings=settings)


def vehicle_table(truth: MassProperties) -> dict[str, object]:
    """The ``[vehicle]`` keys of a scenario file for mass properties ``truth``."""
    return {"mass": float(truth.m), "r_off": truth.r_off.tolist(), "J": truth.J.tolist()}


def main_variant(variants: list[str]) -> str:
    """The controller drawn as the full vehicle: velocity L1 if compared, else the first."""
    return "l1_velocity" if "l1_velocity" in variants else variants[0]


def compare_table(lesson: Lesson, flights: Mapping[str, Flight], quick: bool) -> Table:
    """Mean position error (eq. 7.7) of each flight over the lesson's window, and the thesis's."""
    first = next(iter(flights.values()))
    from lab.lessons.experiments.common import window

    t0, t1 = window(lesson, first.scenario)
    thesis = lesson.settings.get("thesis", {}).get("mean_error_m", {})
    rows = []
    for key, flight in flights.items():
        res = flight.result()
        flown = res.scenario.controller
        name = label(key) if flown == key else f"{label(key)} (switched to {flown})"
        th = thesis.get(key)
        rows.append(
            [
                name,
                round(res.mean_position_error(t0, t1), 4),
                th if th is not None else "-",
                res.stop_reason.split(":")[0],
            ]
        )
    title = f"{lesson.title}: mean position error over {t0:g}-{t1:g} s (eq. 7.7)"
    if quick:
        title += " - quick run"
    return Table(title, ["controller", "lab [m]", "thesis [m]", "flight"], rows)


def compare_notes(lesson: Lesson, flights: Mapping[str, Flight], quick: bool) -> list[str]:
    """The notes of the headless lesson: the ranking (and the lesson's explanation if it
    differs from the thesis's), then the lesson's other notes."""
    first = next(iter(flights.values()))
    from lab.lessons.experiments.common import ordering_note, window

    t0, t1 = window(lesson, first.scenario)
    thesis = lesson.settings.get("thesis", {}).get("mean_error_m", {})
    notes = []
    if quick:
        notes.append(
            "Quick run: the flights are shorter than the thesis's 20 s window, so the lab's "
            "numbers are not comparable one to one."
        )
    texts = dict(lesson.settings.get("notes", {}))
    order_differs = texts.pop("order_differs", None)
    if thesis:
        errors = {k: f.result().mean_position_error(t0, t1) for k, f in flights.items()}
        note = ordering_note("mean position error", errors, thesis)
        notes.append(note)
        if order_differs and "the thesis ranks" in note:
            notes.append(" ".join(str(order_differs).split()))
    notes.extend(" ".join(str(text).split()) for text in texts.values())  # as headless
    return notes


def _cell(v: object) -> str:
    text = f"{v:.4g}" if isinstance(v, float) else str(v)
    return text.replace("|", "\\|")


def table_markdown(table: Table) -> str:
    """One results table as GitHub-flavoured Markdown."""
    lines = [f"**{table.title}**", ""]
    lines.append("| " + " | ".join(table.columns) + " |")
    lines.append("|" + "---|" * len(table.columns))
    for row in table.rows:
        lines.append("| " + " | ".join(_cell(v) for v in row) + " |")
    return "\n".join(lines)


def tables_markdown(tables: list[Table], notes: list[str]) -> str:
    """Tables and notes as Markdown (the lab's values beside the thesis's)."""
    parts = [table_markdown(t) for t in tables]
    parts += [f"- {n}" for n in notes]
    return "\n\n".join(parts) if parts else "_(the lesson produced no table)_"


def result_markdown(result: LessonResult) -> str:
    """A headless lesson result as Markdown."""
    return tables_markdown(result.tables, result.notes)
