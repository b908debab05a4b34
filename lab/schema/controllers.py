"""The controllers a file or an option names: a built-in name, a controller class in a
Python file (``"path/to/file.py:ClassName"``), or the exercise's L1 axis block.

The file is found relative to the file that names it (the validation context's ``base``:
scenario files, lessons) or to the working folder (the command line), and it is loaded and
checked (:mod:`lab.control.plugins`, :mod:`lab.control.exercise`) when the name is checked:
the checked value is the name with its file made absolute.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from pydantic import AfterValidator, ValidationInfo
from pydantic_core import PydanticCustomError

from lab.control.plugins import ControllerError
from lab.model.errors import ParameterError
from lab.schema.fields import _plain_text
from lab.schema.problems import Doc


def base_folder(info: ValidationInfo) -> Path | None:
    """The folder a file's paths are relative to: the validation context's ``base`` (the
    file's own folder), else None (the working folder)."""
    base = (info.context or {}).get("base")
    return Path(base) if base is not None else None


def refusal(exc: ParameterError) -> PydanticCustomError:
    """The core's refusal of a value as a schema error (a controller file's mistake names
    that file and its line)."""
    why = str(exc) if isinstance(exc, ControllerError) else exc.reason
    return PydanticCustomError("controller", "{why}", {"why": why})


def _controller(name: str, info: ValidationInfo) -> str:
    from lab.sim.scenario import resolve_controller

    try:
        return resolve_controller(name, base_folder(info))
    except ParameterError as exc:
        raise refusal(exc) from None


def _block(spec: str, info: ValidationInfo) -> str:
    from lab.control.exercise import block_spec

    try:
        return block_spec(spec, base_folder(info))
    except ParameterError as exc:
        raise refusal(exc) from None


#: how a controller class in a file is named
SPEC_FORM = '"path/to/file.py:ClassName"'

#: a controller: a built-in name, or a controller class in a file (made absolute once it
#: loads and follows the interface, lab.control.plugins)
ControllerName = Annotated[
    str,
    AfterValidator(_plain_text),
    AfterValidator(_controller),
    Doc(
        expects=f"a built-in controller's name or a controller class {SPEC_FORM} (the file "
        "relative to the one that names it)"
    ),
]

#: the adaptation-law exercise's L1 axis block: "path/to/file.py" (its one L1AxisBlock) or
#: "path/to/file.py:ClassName" (made absolute once it loads, lab.control.exercise)
BlockName = Annotated[
    str,
    AfterValidator(_plain_text),
    AfterValidator(_block),
    Doc(expects='an L1 axis block: "path/to/file.py" or "path/to/file.py:ClassName"'),
]
