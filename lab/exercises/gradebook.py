"""Grading a class: every submission of a folder, in parallel, into a gradebook.

``l1lab grade DIR --exercise NAME [--csv gradebook.csv] [--gradescope results.json]
[--jobs N] [--scheduler ADDRESS]``:

- **submissions** (:func:`submissions`): each ``DIR/*.py`` is one; each sub-folder of
  ``DIR`` is one (its only ``.py`` file, or the one named like the exercise's template,
  ``hover_limits.py``), named by the folder;
- **grading** (:func:`grade_folder`): each submission by
  :func:`lab.exercises.core.grade_file` (its parts in a child process of its own, within
  the time and memory limits), ``jobs`` at once (threads, each driving its children: the
  work is in the children, over the cores), or one a Dask worker with ``--scheduler`` (a
  large class on a cluster whose machines see the folder at the same path); locally the
  compile cache is filled first (:func:`lab.sim.warm.ensure_warm`), so that no part's time
  limit counts the compiler;
- **the gradebook** (:func:`gradebook_csv`): one row a submission: the student, the file,
  the score of each part, the total, the maximum and the first problem (or "all parts
  pass");
- **Gradescope** (:func:`gradescope_results`): the ``results.json`` an autograder writes
  (Gradescope's format, as gradescope-utils writes it): ``score``, ``execution_time``,
  ``output`` and ``tests``, one a part, each with ``name``, ``number``, ``score``,
  ``max_score``, ``status`` and ``output`` (the reason). Gradescope grades one student a
  run (``/autograder/submission``): with one submission in ``DIR`` the file is that
  ``results.json``; with several, the path is a folder of ``STUDENT.json``, one each.
"""

from __future__ import annotations

import csv
import io
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lab.control import isolation
from lab.exercises import exercise_module
from lab.exercises.core import Grade, PartGrade, grade_file, parts_of
from lab.model.errors import ParameterError
from lab.sim.warm import ensure_warm


@dataclass(frozen=True)
class Submission:
    """One student's submission: their name (the file's stem or the folder's name), the
    file to grade (None if the folder has none to pick) and why not."""

    student: str
    file: Path | None
    problem: str = ""


@dataclass(frozen=True)
class Graded:
    """A submission's grade and the wall time it took [s]."""

    student: str
    grade: Grade
    seconds: float


def template_file(exercise: str) -> str:
    """The file name ``l1lab new-exercise`` gives an exercise's template."""
    return exercise_module(exercise).__name__.rpartition(".")[2] + ".py"


def submissions(folder: str | Path, exercise: str) -> list[Submission]:
    """The submissions of ``folder`` (see the module docstring), sorted by student.

    Raises:
        ParameterError: the folder does not exist or holds no submission.
    """
    root = Path(folder).expanduser()
    if not root.is_dir():
        raise ParameterError("DIR", str(folder), "no such folder")
    out: list[Submission] = []
    for entry in sorted(root.iterdir()):
        if entry.name.startswith((".", "__")):
            continue
        if entry.is_file() and entry.suffix == ".py":
            out.append(Submission(entry.stem, entry))
        elif entry.is_dir():
            files = sorted(p for p in entry.glob("*.py") if p.is_file())
            named = entry / template_file(exercise)
            if len(files) == 1:
                out.append(Submission(entry.name, files[0]))
            elif named in files:
                out.append(Submission(entry.name, named))
            else:
                why = "holds no .py file" if not files else (
                    f"holds {len(files)} .py files: name the one to grade {named.name}"
                )  # fmt: skip
                out.append(Submission(entry.name, None, f"the folder {why}"))
    if not out:
        raise ParameterError("DIR", str(folder), "holds no submission (FILE.py or FOLDER/)")
    return out


def _graded(sub: Submission, exercise: str, limits: isolation.Limits) -> Graded:
    start = time.monotonic()
    if sub.file is None:
        parts = tuple(PartGrade(p.name, p.title, 0.0, p.points, sub.problem)
                      for p in parts_of(exercise))  # fmt: skip
        grade = Grade(sub.student, exercise, parts)
    else:
        grade = grade_file(sub.file, exercise, limits)
    return Graded(sub.student, grade, time.monotonic() - start)


def graded_or_failed(sub: Submission, exercise: str, limits: isolation.Limits) -> Graded:
    """``sub`` graded; if the grader itself fails (the lab's failure, not the student's),
    every part zero with that said. A module-level function: a Dask worker runs it."""
    try:
        return _graded(sub, exercise, limits)
    except Exception as exc:
        why = f"not graded: the grader failed ({type(exc).__name__}: {exc})"
        parts = tuple(PartGrade(p.name, p.title, 0.0, p.points, why)
                      for p in parts_of(exercise))  # fmt: skip
        return Graded(sub.student, Grade(str(sub.file), exercise, parts), 0.0)


def grade_folder(
    folder: str | Path,
    exercise: str,
    limits: isolation.Limits | None = None,
    jobs: int | None = None,
    scheduler: str | Any | None = None,
) -> list[Graded]:
    """Every submission of ``folder`` graded, ``jobs`` at once (default: one a core), or on
    the Dask cluster ``scheduler`` (an address or a cluster; :func:`lab.sim.batch.run_jobs`:
    each worker grades a submission, its parts in child processes of the worker's machine,
    which must see ``folder`` at the same path)."""
    lim = limits or isolation.Limits(reuse=False)
    if scheduler is not None:  # the workers open the files by their absolute paths
        subs = submissions(Path(folder).resolve(), exercise)
        from lab.sim.batch import run_jobs

        return run_jobs(graded_or_failed, [(s, exercise, lim) for s in subs], scheduler=scheduler)
    subs = submissions(folder, exercise)
    n = jobs or max(1, os.cpu_count() or 1)
    # each part's child loads the lab's compiled code: from a filled cache that is seconds,
    # but on an empty one (the first grade after an install) every child would compile it
    # within its part's time limit
    ensure_warm(n)
    return isolation.in_parallel(lambda s: graded_or_failed(s, exercise, lim), subs, workers=n)


def gradebook_csv(graded: list[Graded], exercise: str) -> str:
    """The gradebook: one row a submission (student, file, each part, total, of, message)."""
    parts = parts_of(exercise)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["student", "file", *(p.name for p in parts), "total", "max_total", "message"])
    for g in graded:
        scores = {p.name: p.score for p in g.grade.parts}
        w.writerow([
            g.student, Path(g.grade.file).name, *(f"{scores[p.name]:g}" for p in parts),
            f"{g.grade.total:g}", f"{g.grade.max_total:g}", g.grade.message,
        ])  # fmt: skip
    return buf.getvalue()


def gradescope_results(g: Graded) -> dict[str, Any]:
    """Gradescope's ``results.json`` of one submission (see the module docstring)."""
    tests = [
        {
            "name": f"{p.name}: {p.title}",
            "number": str(i),
            "score": p.score,
            "max_score": p.max_score,
            "status": "passed" if p.score >= p.max_score else "failed",
            "output": p.message,
            "visibility": "visible",
        }
        for i, p in enumerate(g.grade.parts, start=1)
    ]
    total, top = g.grade.total, g.grade.max_total
    return {
        "score": total,
        "execution_time": round(g.seconds, 3),
        "output": f"{g.grade.exercise}: {total:g} of {top:g} points; {g.grade.message}",
        "visibility": "visible",
        "stdout_visibility": "hidden",
        "tests": tests,
    }
