"""The experiments that lessons run, by the name a lesson's front matter gives."""

from __future__ import annotations

import importlib
from collections.abc import Callable

from lab.lessons.lesson_file import Lesson
from lab.lessons.result import LessonResult
from lab.model.errors import ParameterError

#: experiment name -> module in this package (each has ``run(lesson, quick) -> LessonResult``)
EXPERIMENTS = {
    "compare": "compare",
    "model": "model",
    "load-limits": "load_limits",
    "observability": "observability",
    "l1-basics": "l1_basics",
    "ilc": "ilc",
    "tuning-contour": "tuning_contour",
    "tuning-guideline": "tuning_guideline",
    "adaptation-law": "adaptation_law",
    "auto-tune": "auto_tune",
    "shared-trajectory": "shared_trajectory",
    "wind": "wind",
    "estimate-or-adapt": "estimate_or_adapt",
}


def experiment(name: str) -> Callable[[Lesson, bool], LessonResult]:
    """The run function of experiment ``name``."""
    if name not in EXPERIMENTS:
        raise ParameterError(
            "experiment", name, f"unknown experiment; choose from {sorted(EXPERIMENTS)}"
        )
    module = importlib.import_module(f"lab.lessons.experiments.{EXPERIMENTS[name]}")
    return module.run
