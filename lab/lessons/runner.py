"""Run a lesson headless: print its tables, write its figures, CSV and result.json."""

from __future__ import annotations

from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table as RichTable

from lab.lessons.experiments import experiment
from lab.lessons.lesson_file import Lesson, load_lesson
from lab.lessons.result import LessonResult


def run_lesson(name_or_path: str | Path | Lesson, quick: bool = False) -> LessonResult:
    """Run a lesson (by name, path or parsed) and return its result."""
    lesson = name_or_path if isinstance(name_or_path, Lesson) else load_lesson(name_or_path)
    return experiment(lesson.experiment)(lesson, quick)


def print_result(result: LessonResult, console: Console | None = None) -> None:
    """Print a lesson's tables and notes."""
    console = console or Console()
    for t in result.tables:
        rt = RichTable(title=escape(t.title))
        for c in t.columns:
            rt.add_column(escape(c))
        for row in t.rows:
            rt.add_row(*[escape(f"{v:.4g}" if isinstance(v, float) else str(v)) for v in row])
        console.print(rt)
    for note in result.notes:
        # a note's line breaks come from the lesson file; let the terminal wrap it
        text = "\n\n".join(" ".join(par.split()) for par in note.split("\n\n"))
        console.print(f"- {escape(text)}", highlight=False)
