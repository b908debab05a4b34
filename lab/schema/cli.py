"""The schema of the ``l1lab`` command line: each command's options, typed and bounded.

argparse reads the words; these models check them (a number where one goes, a port in
range, an address this machine has, an output path that can be written, a bounded number
of repeats) before anything runs. An option's mistake names the option (``--repeats``).

The commands of the link (``vehicle``, ``fly``) have their options in
:mod:`lab.schema.cli_link`, the course's (``check --exercise``, ``grade``, ``new-exercise``)
in :mod:`lab.schema.cli_course`; :data:`COMMANDS` names them all.
"""

from __future__ import annotations

import socket
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError
from pydantic_core import PydanticCustomError

from lab.model.errors import ParameterError
from lab.output import check_file
from lab.schema.cli_course import CheckExerciseOptions, GradeOptions, NewExerciseOptions
from lab.schema.cli_fields import (
    OPTIONS,
    Isolate,
    LoadLimit,
    OutFile,
    StepBudget,
    controller_name,
    out_folder,
    output_file,
)
from lab.schema.cli_link import FlyOptions, VehicleOptions
from lab.schema.controllers import SPEC_FORM, BlockName, refusal
from lab.schema.origin import parse_origin
from lab.schema.problems import Doc, problems_from

#: largest ``bench --repeats``: a repeat flies a 20 s flight with the velocity L1 and one
#: with the baseline, 0.083 s each measured (scripts/measure-limits, "bench-repeat"), and
#: every third repeat one with a plug-in controller (0.1 to 0.22 s at the README's 90 to
#: 200 times real time); the other figures are measured a fixed number of times: 1000
#: repeats add about 4 minutes
REPEATS_MAX = 1000
#: most ``serve --max-browsers``: 30 browsers fly in real time on two cores (README), and
#: each costs a flight and a display
MAX_BROWSERS_MAX = 1000


def bindable(host: str) -> str:
    """``host`` if this machine can listen on it (tried with a socket on a free port)."""
    try:
        infos = socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM)
    except (OSError, UnicodeError) as exc:
        raise PydanticCustomError(
            "host",
            "not an address of this machine ({why})",
            {"why": getattr(exc, "strerror", None) or str(exc)},
        ) from None
    family, kind, proto, _, address = infos[0]
    try:
        with socket.socket(family, kind, proto) as s:
            s.bind(address)
    except OSError as exc:
        raise PydanticCustomError(
            "host",
            "this machine cannot listen on it ({why}); use 127.0.0.1, 0.0.0.0 or an address it has",
            {"why": exc.strerror or str(exc)},
        ) from None
    return host


def _controllers(folder: str | None) -> str | None:
    """A folder of controller files of which at least one loads, if it has any (one file
    with a mistake does not stop the lab: it is listed in the browser with its reason)."""
    from lab.control import isolation
    from lab.control.plugins import discover_each

    if folder is not None and isolation.active() is not None:
        # each file is loaded in a process of its own by the lab's shelf (which refuses a
        # folder of which no file loads, in these words): here, only that it is a folder
        if not Path(folder).expanduser().is_dir():
            raise refusal(ParameterError("--controllers", folder, "is not a folder"))
    elif folder is not None:
        try:
            specs, problems = discover_each(folder)
        except ParameterError as exc:
            raise refusal(exc) from None
        if problems and not specs:
            raise refusal(next(iter(problems.values())))
    return folder


def _origins(texts: list[str]) -> list[str]:
    """Websocket origins "scheme://host[:port]", normalised
    (:func:`lab.schema.origin.parse_origin`)."""
    try:
        return [parse_origin(t) for t in texts]
    except ParameterError as exc:
        raise refusal(exc) from None


def _new_file(name: str) -> str:
    """The name of a template to write: a Python name whose file does not exist yet."""
    from lab.control.exercise import template

    try:
        file, _ = template(name)
        if Path(file).exists():
            raise ParameterError("NAME", name, f"{file} exists already; choose another name")
        check_file("NAME", file)
    except ParameterError as exc:
        raise refusal(exc) from None
    return name


#: the longest file name and path this system takes [bytes] (Linux: NAME_MAX, PATH_MAX)
NAME_MAX, PATH_MAX = 255, 4096


def _target(value: str) -> str:
    """A lesson's or scenario's name, or a file's path, no longer than a path can be (the
    system would refuse to look it up)."""
    longest = max((len(part.encode()) for part in Path(value).parts), default=0)
    if longest > NAME_MAX or len(value.encode()) > PATH_MAX:
        raise PydanticCustomError(
            "target",
            "is {n} characters long: no lesson, scenario or file has so long a name (a file "
            "name is at most {name_max} bytes, a path {path_max})",
            {"n": len(value), "name_max": NAME_MAX, "path_max": PATH_MAX},
        )
    return value


class IsolationOptions(BaseModel):
    """The isolation options every command that flies a controller file shares."""

    model_config = ConfigDict(strict=False, extra="ignore", frozen=True)
    isolate: Isolate = None
    step_budget: StepBudget = None
    load_limit: LoadLimit = None


def isolation_limits(given: dict[str, Any]) -> Any:
    """The :class:`~lab.control.isolation.Limits` of a command's options (checked first:
    they are in force while the other options' controller files are checked)."""
    from lab.control.isolation import LOAD_TIME, Limits

    try:
        opts = IsolationOptions.model_validate(given)
    except ValidationError as exc:
        first = problems_from(exc, IsolationOptions)[0]
        name = str(first.loc[0]) if first.loc else "isolate"
        option = "--" + name.replace("_", "-")
        raise ParameterError(option, given.get(name, first.value), first.reason) from None
    return Limits(step=opts.step_budget, load=opts.load_limit or LOAD_TIME)


class RunOptions(BaseModel):
    """``l1lab run TARGET``: fly a scenario or run a lesson."""

    model_config = OPTIONS
    target: Annotated[
        str,
        AfterValidator(_target),
        Field(min_length=1, description="lesson or scenario name, or a .md / .toml file"),
    ]
    out: Annotated[str | None, Field(description="lesson output folder (default out/NAME)")] = None
    quick: Annotated[bool, Field(description="a shortened lesson run")] = False
    scheduler: Annotated[
        str | None, Field(min_length=1, description="a Dask scheduler for a lesson's sweeps")
    ] = None
    json_path: Annotated[
        OutFile,
        output_file("--json"),
        Field(alias="json", description="write the result summary as JSON"),
    ] = None
    csv: Annotated[
        OutFile, output_file("--csv"), Field(description="write the time series as CSV")
    ] = None
    series: Annotated[bool, Field(description="include the time series in --json")] = False
    controller: Annotated[
        str | None,
        AfterValidator(controller_name),
        Field(
            description="fly this controller (a scenario), fly it too (a compare lesson) or "
            "grade it (the adaptation-law exercise: an L1 axis block FILE.py)"
        ),
        Doc(
            expects=f"a built-in controller's name, a controller class {SPEC_FORM} or an L1 "
            'axis block "path/to/file.py" (relative to the working folder)'
        ),
    ] = None
    isolate: Isolate = None
    step_budget: StepBudget = None
    load_limit: LoadLimit = None

    def together(self) -> None:
        """Refuse options that contradict each other: ``--series`` without ``--json`` (it
        adds the time series to that file), one path for ``--json`` and ``--csv``."""
        if self.series and not self.json_path:
            raise ParameterError(
                "--series", self.target, "needs --json PATH: it writes the time series into "
                "that file (--csv PATH writes them alone)",
            )  # fmt: skip
        if self.json_path and self.csv and _same_file(self.json_path, self.csv):
            raise ParameterError(
                "--csv", self.csv, "is the path given to --json too; give each its own file"
            )


def _same_file(a: str, b: str) -> bool:
    """Whether two output paths name one file (the same path, or links to one file)."""
    pa, pb = Path(a), Path(b)
    if pa.exists() and pb.exists():
        return pa.samefile(pb)
    return pa.resolve() == pb.resolve()


class ServeOptions(BaseModel):
    """``l1lab serve``: the browser lab."""

    model_config = OPTIONS
    host: Annotated[
        str, AfterValidator(bindable), Field(description="address to bind (0.0.0.0 for a class)")
    ] = "127.0.0.1"
    port: Annotated[
        int, Field(ge=0, le=65535, description="TCP port (0: any free port)"),
        Doc(why="a TCP port is 1 to 65535, or 0: any free port"),
    ] = 8080  # fmt: skip
    lesson: Annotated[str | None, Field(description="preselect a lesson in every browser")] = None
    presenter: Annotated[bool, Field(description="every browser follows one shared flight")] = False
    controllers: Annotated[
        str | None,
        AfterValidator(_controllers),
        Field(description="offer the controller classes of DIR/*.py in every browser"),
        Doc(expects="a folder of controller files"),
    ] = None
    allow_origin: Annotated[
        list[str],
        AfterValidator(_origins),
        Field(description="also accept browsers whose page comes from these origins"),
        Doc(expects="origins like http://host:8080"),
    ] = []
    max_browsers: Annotated[
        int | None,
        Field(
            ge=1,
            le=MAX_BROWSERS_MAX,
            description="browsers served at once; past it a page says the lab is full",
        ),
        Doc(why="each browser flies its own flight on the lab's cores"),
    ] = None
    isolate: Isolate = None
    step_budget: StepBudget = None
    load_limit: LoadLimit = None


class BenchOptions(BaseModel):
    """``l1lab bench``: simulated seconds per wall second."""

    model_config = OPTIONS
    repeats: Annotated[
        int | None,
        Field(ge=1, le=REPEATS_MAX, description="flights per figure (default 15, 3 with --quick)"),
        Doc(why="each repeat is a flight of 20 s"),
    ] = None
    quick: Annotated[bool, Field(description="a short run (CI)")] = False
    json_path: Annotated[
        OutFile, output_file("--json"), Field(alias="json", description="write the figures as JSON")
    ] = None


class WarmOptions(BaseModel):
    """``l1lab warm``: compile the lab's code into the compile cache, on every core."""

    model_config = OPTIONS
    workers: Annotated[
        int | None,
        Field(ge=1, le=64, description="processes at once (default: one a core)"),
        Doc(why="each compiles one group of the lab's code"),
    ] = None


class NewControllerOptions(BaseModel):
    """``l1lab new-controller NAME``: the adaptation-law exercise's template."""

    model_config = OPTIONS
    positional: ClassVar[dict[str, str]] = {"name": "NAME"}
    name: Annotated[
        str,
        AfterValidator(_new_file),
        Field(min_length=1, description="the file NAME.py to write"),
        Doc(expects="a Python name (letters, digits, _), in a folder or not: my_l1, labs/my_l1"),
    ]


class CheckOptions(BaseModel):
    """``l1lab check FILE.py``: grade an L1 axis block against the lab's, then fly both."""

    model_config = OPTIONS
    positional: ClassVar[dict[str, str]] = {"file": "FILE.py"}
    file: Annotated[BlockName, Field(description="the block (relative to the working folder)")]
    exercise: Annotated[
        Literal["own-adaptation-law"] | None,
        Field(description="the exercise (default own-adaptation-law; others: see below)"),
    ] = None
    quick: Annotated[bool, Field(description="a shorter flight")] = False
    out: Annotated[
        str | None,
        out_folder("--out"),
        Field(description="write the figures and CSV here"),
        Doc(expects="a folder path"),
    ] = None
    isolate: Isolate = None
    step_budget: StepBudget = None
    load_limit: LoadLimit = None


class ListOptions(BaseModel):
    """``l1lab list``: the lessons and the built-in scenarios."""

    model_config = OPTIONS


COMMANDS: dict[str, type[BaseModel]] = {
    "run": RunOptions, "list": ListOptions, "serve": ServeOptions, "bench": BenchOptions,
    "warm": WarmOptions,
    "new-controller": NewControllerOptions, "check": CheckOptions,
    "vehicle": VehicleOptions, "fly": FlyOptions, "check --exercise": CheckExerciseOptions,
    "grade": GradeOptions,
    "new-exercise": NewExerciseOptions,
}  # fmt: skip


def options(command: str, given: dict[str, Any]) -> BaseModel:
    """The checked options of ``command``.

    Raises:
        ParameterError: naming the first wrong option (``--repeats = '0': must be >= 1``).
    """
    model = COMMANDS[command]
    try:
        checked = model.model_validate(given)
    except ValidationError as exc:
        first = problems_from(exc, model)[0]
        name = str(first.loc[0]) if first.loc else command
        positional = {"target": "target", **getattr(model, "positional", {})}
        option = positional.get(name) or "--" + name.replace("_", "-")
        raise ParameterError(option, given.get(name, first.value), first.reason) from None
    together = getattr(checked, "together", None)
    if together is not None:
        together()
    return checked
