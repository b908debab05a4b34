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

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lab.lessons import template
from lab.model.errors import ParameterError
from lab.resources import lessons_dir

MAX_LESSON_BYTES = 500_000

#: keys every lesson may have at the top of its front matter
COMMON_KEYS = ("name", "title", "experiment", "thesis", "notes")

#: the other top-level keys each experiment reads (its module docstring says what they mean)
EXPERIMENT_KEYS: dict[str, tuple[str, ...]] = {
    "compare": ("variants", "window", "quick_duration", "scenario", "sensitivity"),
    "model": ("offset", "quick_duration", "steady_window", "trim_cases", "tumble"),
    "load-limits": ("airframe", "n_points", "quick_n_points", "payloads", "vehicle"),
    "observability": ("airframe", "cases", "n_points", "quick_n_points", "seed", "symbolic"),
    "l1-basics": (
        "cutoffs", "duration", "gammas", "noise_std", "plant_pole", "quick_duration", "r_step_t",
        "rate", "seed", "sigma", "sigma_t", "zoom",
    ),
    "ilc": (
        "ilc", "initial_input_from_model", "iterations", "pendulum", "quick_iterations",
        "quick_sets", "sets", "trajectory",
    ),
    "tuning-contour": ("beyond", "grid", "quick_duration", "scenario", "window"),
    "auto-tune": (
        "domain", "grid", "landscape", "safeopt", "safety", "scenario", "target_ratio", "window",
    ),
    "adaptation-law": ("controller", "quick_duration", "scenario", "stress_offset", "window"),
    "tuning-guideline": (
        "L", "condition_points", "condition_range", "cutoffs", "designs", "onset_cutoffs",
        "onset_ripple", "quick_condition_points", "quick_duration", "quick_onset_cutoffs",
        "ripple_window", "scenario", "window",
    ),
}  # fmt: skip

#: the scenario tables a compare lesson's ``[[sensitivity]]`` item may override
SENSITIVITY_TABLES = ("onboard", "sensor")

#: ``[notes]`` keys an experiment shows only for some outcomes (its docstring says when);
#: every other note is shown after the experiment's own (:func:`plain_notes`)
CONDITIONAL_NOTES: dict[str, tuple[str, ...]] = {
    "compare": ("order_differs",),
    "tuning-contour": ("edge_minimum",),
    "auto-tune": ("unsafe", "short"),
}

#: the lessons folder of the lab (override with L1LAB_LESSONS)
LESSON_DIR = lessons_dir()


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
        front_matter: the front matter's TOML text, for locating keys in messages.
    """

    name: str
    title: str
    experiment: str
    settings: dict[str, Any] = field(default_factory=dict)
    body: str = ""
    path: Path | None = None
    front_matter: str = ""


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
    check_front_matter(settings, str(path))
    body = "\n".join(lines[end + 1 :]).strip() + "\n"
    for where, text in [("sheet", body), *prose(settings)]:
        template.check(text, f"{path} ({where})")
    return Lesson(
        name=settings["name"],
        title=settings["title"],
        experiment=settings["experiment"],
        settings=settings,
        body=body,
        path=Path(path) if not isinstance(path, Path) else path,
        front_matter="\n".join(lines[1:end]),
    )


def prose(settings: dict[str, Any]) -> list[tuple[str, str]]:
    """The texts of the front matter that a run shows (and fills in), with where they are:
    the ``[notes]``, and each ``[[sensitivity]]`` item's ``why`` and ``note``."""
    out = [(f"notes.{k}", v) for k, v in settings.get("notes", {}).items()]
    for i, item in enumerate(settings.get("sensitivity", [])):
        out += [(f"sensitivity[{i}].{k}", item[k]) for k in ("why", "note") if k in item]
    return [(where, text) for where, text in out if isinstance(text, str)]


def plain_notes(lesson: Lesson) -> list[str]:
    """The lesson's notes that are always shown (not one of :data:`CONDITIONAL_NOTES`)."""
    skip = CONDITIONAL_NOTES.get(lesson.experiment, ())
    notes = lesson.settings.get("notes", {})
    return [str(text).strip() for key, text in notes.items() if key not in skip]


def _number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and value == value


def _numbers_only(where: str, value: object, path: str) -> None:
    """The thesis's numbers: every leaf of a ``[thesis]`` table is a number."""
    if isinstance(value, dict):
        for k, v in value.items():
            _numbers_only(f"{where}.{k}", v, path)
    elif not _number(value):
        raise LessonFileError(path, f"{where} = {value!r}", "the thesis's values are numbers")


def check_front_matter(settings: dict[str, Any], path: str = "<lesson>") -> None:
    """Refuse front matter the experiment would misread: an unknown key (a typo is silently
    ignored otherwise), an impossible metric window, an empty list of controllers.

    Raises:
        LessonFileError: naming the file, the key and the reason.
    """
    from lab.control.plugins import is_spec, load_controller
    from lab.sim.scenario import CONTROLLERS

    exp = settings.get("experiment")
    if exp not in EXPERIMENT_KEYS:
        raise LessonFileError(
            path,
            f"experiment = {exp!r}",
            f"unknown experiment; choose from {sorted(EXPERIMENT_KEYS)}",
        )
    allowed = COMMON_KEYS + EXPERIMENT_KEYS[exp]
    for key in settings:
        if key not in allowed:
            raise LessonFileError(
                path, key, f"unknown key for a {exp!r} lesson; allowed: {sorted(allowed)}"
            )
    if "window" in settings:
        w = settings["window"]
        if not (isinstance(w, list) and len(w) == 2 and all(_number(v) for v in w)):
            raise LessonFileError(path, f"window = {w!r}", "must be [t0, t1], two times in seconds")
        if not 0.0 <= w[0] < w[1]:
            raise LessonFileError(path, f"window = {w!r}", "must have 0 <= t0 < t1 [s]")
    for key in (
        "duration", "quick_duration", "iterations", "quick_iterations", "sets", "quick_sets",
        "n_points", "quick_n_points", "quick_condition_points",
    ):  # fmt: skip
        if key in settings and not (_number(settings[key]) and settings[key] > 0):
            raise LessonFileError(path, f"{key} = {settings[key]!r}", "must be a number > 0")
    if "variants" in settings:
        v = settings["variants"]
        if not isinstance(v, list) or not v:
            raise LessonFileError(path, f"variants = {v!r}", "must list at least one controller")
        for c in v:
            if is_spec(c):  # a controller class in a file, relative to the lesson file
                try:
                    load_controller(c, Path(path).parent)
                except ParameterError as exc:
                    raise LessonFileError(path, f"variants: {c!r}", str(exc)) from None
            elif c not in CONTROLLERS:
                raise LessonFileError(
                    path, f"variants: {c!r}", f"unknown controller; choose from {list(CONTROLLERS)}"
                )
    if "thesis" in settings:
        _numbers_only("thesis", settings["thesis"], path)
    if "notes" in settings and not (
        isinstance(settings["notes"], dict)
        and all(isinstance(t, str) for t in settings["notes"].values())
    ):
        raise LessonFileError(path, "notes", 'must be a table of texts (key = "...")')
    keys = ("name", "why", "note", *SENSITIVITY_TABLES)
    for i, item in enumerate(settings.get("sensitivity", [])):
        extra = set(item) - set(keys) if isinstance(item, dict) else {""}
        if extra or not isinstance(item.get("name"), str):
            raise LessonFileError(
                path,
                f"sensitivity[{i}]",
                f"unknown key(s) {sorted(extra)}; a sensitivity has {', '.join(keys)}"
                if extra
                else "needs a name",
            )


def _course_files() -> list[Path]:
    return [p for p in sorted(LESSON_DIR.glob("*.md")) if p.name[0].isdigit()]


def available_lessons() -> list[str]:
    """Names of the readable lessons in the lessons folder, in course order.

    A file with a mistake is left out (one teacher's typo must not hide every lesson);
    :func:`broken_lessons` says which and why.
    """
    names = []
    for p in _course_files():
        try:
            names.append(load_lesson(p).name)
        except ParameterError:
            continue
    return names


def broken_lessons() -> dict[str, str]:
    """Lesson files of the lessons folder that cannot be read, with the reason."""
    out = {}
    for p in _course_files():
        try:
            load_lesson(p)
        except ParameterError as exc:
            out[p.name] = str(exc)
    return out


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
