"""Where the lab's data folders are: the lessons, the drawn vehicle, the built-in scenarios.

In the repository the lessons and the assets sit at the top (``lessons/``, ``assets/``),
where a teacher finds them. A wheel carries the same folders inside the package
(``lab/_lessons``, ``lab/_assets``: ``pyproject.toml`` maps them there at build time), so an
installed lab is the whole lab. These functions return whichever of the two exists, the
installed one first.
"""

from __future__ import annotations

import os
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def _data_dir(name: str) -> Path:
    installed = _PACKAGE / f"_{name}"
    return installed if installed.is_dir() else _PACKAGE.parent / name


def lessons_dir() -> Path:
    """The lessons folder (``L1LAB_LESSONS`` overrides it)."""
    override = os.environ.get("L1LAB_LESSONS")
    return Path(override) if override else _data_dir("lessons")


def assets_dir() -> Path:
    """The folder of the drawn vehicle's geometry (``quadrotor.toml``)."""
    return _data_dir("assets")


def scenarios_dir() -> Path:
    """The built-in scenario files (part of the package in both layouts)."""
    return _PACKAGE / "sim" / "scenarios"


def find_lesson(name_or_path: str | Path, folder: Path) -> Path | None:
    """The file of the lesson named ``name_or_path`` in ``folder`` (``NN-NAME.md``), or the
    path itself if it ends in ``.md``; None if there is no such lesson."""
    p = Path(name_or_path)
    if p.suffix == ".md":
        return p
    for f in sorted(folder.glob("*.md")):
        stem = f.stem.split("-", 1)[1] if f.stem[:2].isdigit() else f.stem
        if stem == str(name_or_path):
            return f
    return None
