"""The schema of the ``l1lab`` command line: each command's options, typed and bounded.

argparse reads the words; these models check them (a number where one goes, a port in
range, an address this machine has, an output path that can be written, a bounded number
of repeats) before anything runs. An option's mistake names the option (``--repeats``).
"""

from __future__ import annotations

import socket
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError
from pydantic_core import PydanticCustomError

from lab.model.errors import ParameterError
from lab.output import check_file
from lab.schema.problems import Doc, problems_from

#: options come as text: "5" is five here (lax), but unknown options are refused
OPTIONS = ConfigDict(strict=False, extra="forbid", frozen=True, populate_by_name=True)

#: largest ``bench --repeats``: one repeat is one 20 s flight, 0.083 s measured
#: (scripts/measure-limits, "bench-repeat"), and the other figures are measured a fixed
#: number of times: 1000 repeats add 83 s
REPEATS_MAX = 1000


def _output(option: str) -> Any:
    def check(path: str | None) -> str | None:
        try:
            check_file(option, path)
        except ParameterError as exc:
            raise PydanticCustomError("output", exc.reason) from None
        return path

    return AfterValidator(check)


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


OutFile = Annotated[str | None, Doc(expects="a file path")]


class RunOptions(BaseModel):
    """``l1lab run TARGET``: fly a scenario or run a lesson."""

    model_config = OPTIONS
    target: Annotated[
        str, Field(min_length=1, description="lesson or scenario name, or a .md / .toml file")
    ]
    out: Annotated[str | None, Field(description="lesson output folder (default out/NAME)")] = None
    quick: Annotated[bool, Field(description="a shortened lesson run")] = False
    scheduler: Annotated[
        str | None, Field(min_length=1, description="a Dask scheduler for a lesson's sweeps")
    ] = None
    json_path: Annotated[
        OutFile,
        _output("--json"),
        Field(alias="json", description="write the result summary as JSON"),
    ] = None
    csv: Annotated[OutFile, _output("--csv"), Field(description="write the time series as CSV")] = (
        None
    )
    series: Annotated[bool, Field(description="include the time series in --json")] = False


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
        OutFile, _output("--json"), Field(alias="json", description="write the figures as JSON")
    ] = None


class ListOptions(BaseModel):
    """``l1lab list``: the lessons and the built-in scenarios."""

    model_config = OPTIONS


COMMANDS: dict[str, type[BaseModel]] = {
    "run": RunOptions, "list": ListOptions, "serve": ServeOptions, "bench": BenchOptions,
}  # fmt: skip


def options(command: str, given: dict[str, Any]) -> BaseModel:
    """The checked options of ``command``.

    Raises:
        ParameterError: naming the first wrong option (``--repeats = '0': must be >= 1``).
    """
    model = COMMANDS[command]
    try:
        return model.model_validate(given)
    except ValidationError as exc:
        first = problems_from(exc, model)[0]
        name = str(first.loc[0]) if first.loc else command
        option = name if name == "target" else "--" + name.replace("_", "-")
        raise ParameterError(option, given.get(name, first.value), first.reason) from None
