"""Reading lesson files: Markdown with TOML front matter.

::

    +++
    name = "step"
    title = "Step input"
    experiment = "compare"
    ...settings of the experiment...
    +++
    # Step input
    ## What you will learn
    ...

The front matter is data (TOML), never code: a lesson file cannot run anything.
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lab.model.errors import ParameterError

MAX_LESSON_BYTES = 500_000

#: the lessons folder of the lab (override with L1LAB_LESSONS)
LESSON_DIR = Path(os.environ.get("L1LAB_LESSONS", Path(__file__).resolve().parents[2] / "lessons"))


@dataclass(frozen=True)
class Lesson:
    """A parsed lesson.

    Attributes:
        name: CLI name (``l1lab run NAME``).
        title: display title.
        experiment: which experiment runs it (see :mod:`lab.lessons.experiments`).
        settings: the front matter (experiment settings), as data.
        body: the lab sheet (Markdown).
        path: where it was read from.
    """

    name: str
    title: str
    experiment: str
    settings: dict[str, Any] = field(default_factory=dict)
    body: str = ""
    path: Path | None = None


class LessonFileError(ParameterError):
    """A lesson file that cannot be read."""


def parse_lesson(text: str, path: str | Path = "<lesson>") -> Lesson:
    """Parse a lesson from its text."""
    lines = text.splitlines()
    if not lines or lines[0].strip() != "+++":
        raise LessonFileError(str(path), "front matter", "a lesson starts with a '+++' line")
    try:
        end = next(i for i in range(1, len(lines)) if lines[i].strip() == "+++")
    except StopIteration:
        raise LessonFileError(str(path), "front matter", "no closing '+++' line") from None
    try:
        settings = tomllib.loads("\n".join(lines[1:end]))
    except tomllib.TOMLDecodeError as exc:
        raise LessonFileError(str(path), "front matter", f"not valid TOML ({exc})") from None
    for key in ("name", "title", "experiment"):
        if not isinstance(settings.get(key), str):
            raise LessonFileError(
                str(path), key, "missing (a string is required in the front matter)"
            )
    return Lesson(
        name=settings["name"],
        title=settings["title"],
        experiment=settings["experiment"],
        settings=settings,
        body="\n".join(lines[end + 1 :]).strip() + "\n",
        path=Path(path) if not isinstance(path, Path) else path,
    )


def available_lessons() -> list[str]:
    """Names of the lessons in the lessons folder, in course order."""
    return [load_lesson(p).name for p in sorted(LESSON_DIR.glob("*.md")) if p.name[0].isdigit()]


def find_lesson(name_or_path: str | Path) -> Path | None:
    """The file of a lesson named ``name_or_path`` or at that path, or None."""
    p = Path(name_or_path)
    if p.suffix == ".md":
        return p
    for f in sorted(LESSON_DIR.glob("*.md")):
        stem = f.stem.split("-", 1)[1] if f.stem[:2].isdigit() else f.stem
        if stem == str(name_or_path):
            return f
    return None


def load_lesson_by_name(name: str) -> Lesson:
    """Read a lesson of the lessons folder by its name only (never a path).

    For input from the browser: whatever a client sends, only a lesson listed by
    :func:`available_lessons` can be read.
    """
    if not isinstance(name, str) or name not in available_lessons():
        raise LessonFileError(
            "lesson", str(name)[:80], f"no such lesson; lessons: {available_lessons()}"
        )
    path = find_lesson(name)
    assert path is not None and path.parent == LESSON_DIR
    return load_lesson(path)


def load_lesson(name_or_path: str | Path) -> Lesson:
    """Read a lesson by name (``step``) or by path (a copy a teacher edited)."""
    path = find_lesson(name_or_path)
    if path is None:
        raise LessonFileError(
            "lesson", str(name_or_path), f"no such lesson; lessons: {available_lessons()}"
        )
    try:
        if path.stat().st_size > MAX_LESSON_BYTES:
            raise LessonFileError(str(path), "file", f"larger than {MAX_LESSON_BYTES} bytes")
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise LessonFileError(str(path), "file", "no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise LessonFileError(str(path), "file", f"cannot be read ({exc})") from None
    return parse_lesson(text, path)
