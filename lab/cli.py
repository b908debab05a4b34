"""The ``l1lab`` command: run scenarios, list them, serve the browser lab, benchmark.

l1lab run SCENARIO_FILE_OR_NAME [--json PATH] [--csv PATH] [--controller FILE.py:ClassName]
          [--isolate] [--step-budget S] [--load-limit S]
l1lab list
l1lab serve [--host 127.0.0.1] [--port 8080] [--lesson NAME] [--presenter] [--controllers DIR]
            [--allow-origin URL] [--max-browsers N]
l1lab new-controller NAME
l1lab check FILE.py [--exercise NAME] [--quick] [--out DIR]
l1lab grade DIR --exercise NAME [--gradescope PATH] [--jobs N]   (lab.cli_course)
l1lab new-exercise NAME [--file FILE.py]
l1lab bench [--repeats N]
l1lab warm [--workers N]
l1lab vehicle --crazyflie udp://HOST:PORT [--airframe NAME_OR_FILE] [--scenario FILE_OR_NAME]
              [--duration S] [--delay S] [--hold-events]
l1lab fly SCENARIO --link URI [--controller FILE.py:ClassName] [--mocap KIND://HOST[/BODY]]
          [--dry-run] [--duration S] [--margin M] [--json PATH] [--csv PATH] [--figure PATH]
          [--watch PORT]

Every option is checked by its schema (:mod:`lab.schema.cli`) before anything runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NoReturn

from rich.console import Console
from rich.table import Table
from threadpoolctl import threadpool_limits

from lab.app.gate import DEFAULT_MAX_BROWSERS
from lab.control.plugins import ControllerError
from lab.model.errors import InputFileError, ParameterError
from lab.output import Outputs, check_folder, json_text, replace_folder, write_run
from lab.text import terminal

# wide enough for the tables when the output is a log file (CI), not a terminal
console = Console(width=None if sys.stdout.isatty() else 120)
err_console = Console(stderr=True, width=None if sys.stderr.isatty() else 120)


def _checked(args: argparse.Namespace) -> Any:
    """The command's options, checked by their schema (:mod:`lab.schema.cli`)."""
    from lab.schema.cli import options

    given = {k: v for k, v in vars(args).items() if k not in ("func", "command")}
    return options(args.command, given)


@contextmanager
def _in_file(path: str) -> Iterator[None]:
    """A refusal of the core while flying what a file describes (a vehicle that cannot
    hover, a controller that cannot be loaded) names that file too."""
    try:
        yield
    except ParameterError as exc:
        if isinstance(exc, InputFileError | ControllerError) or str(exc).startswith(path):
            raise  # it names its file already (a controller's: its own file and line)
        if exc.name == "scheduler":
            raise  # the cluster's, not the file's
        raise InputFileError(path, exc.name, exc.value, exc.reason) from None


@contextmanager
def _option(option: str, value: str) -> Iterator[None]:
    """A refusal of what an option brings (a controller the target cannot fly, a variant
    the lesson already has) names the option."""
    try:
        yield
    except ParameterError as exc:
        why = str(exc) if isinstance(exc, ControllerError) else exc.reason
        raise ParameterError(option, value, why) from None


def _isolating(default: Any) -> Any:
    """Run the command with controller files isolated (lab.control.isolation) unless
    ``--no-isolate``; ``default(args)``: whether they are without ``--isolate``. The limits
    are checked first: they are in force while the options' controller files are checked."""

    def wrap(command: Any) -> Any:
        def run(args: argparse.Namespace) -> int:
            from lab.control.isolation import isolated
            from lab.schema.cli import isolation_limits

            given = {k: getattr(args, k, None) for k in ("isolate", "step_budget", "load_limit")}
            limits = isolation_limits(given)
            on = default(args) if args.isolate is None else args.isolate
            with isolated(limits, on=on):
                return int(command(args))

        return run

    return wrap


def _is_lesson(args: argparse.Namespace) -> bool:
    """A lesson flies a student's file isolated; a scenario does with --isolate."""
    from lab.resources import find_lesson, lessons_dir

    return bool(args.target) and find_lesson(args.target, lessons_dir()) is not None


@_isolating(_is_lesson)
def _cmd_run(args: argparse.Namespace) -> int:
    from lab.resources import find_lesson, lessons_dir

    opts = _checked(args)
    if find_lesson(opts.target, lessons_dir()) is not None:
        for option, given in (("--csv", opts.csv), ("--series", opts.series)):
            if given:
                raise ParameterError(
                    option,
                    opts.target,
                    "applies to a scenario flight; a lesson writes its CSV files and "
                    "result.json to --out DIR",
                )
        return _run_lesson(opts)
    from lab.sim.flight import simulate
    from lab.sim.scenario_file import available_fleets, available_scenarios, is_fleet, load_scenario

    target = Path(opts.target)
    known = [*available_scenarios(), *available_fleets()]
    if not target.suffix and not target.exists() and opts.target not in known:
        from lab.lessons.lesson_file import available_lessons  # the lesson schemas: on use

        raise ParameterError(
            "run",
            opts.target,
            f"no such lesson or scenario; lessons: {available_lessons()}, "
            f"scenarios: {known} (or give a .md / .toml file)",
        )
    for option, given in (
        ("--out", opts.out),
        ("--quick", opts.quick),
        ("--scheduler", opts.scheduler),
    ):
        if given:
            raise ParameterError(
                option, opts.target, "applies to lessons; a scenario writes --json PATH, --csv PATH"
            )
    if is_fleet(opts.target):
        from lab.cli_fleet import run_fleet

        with _in_file(opts.target):
            fleet_result = run_fleet(opts, console)
        write_run_files(opts, fleet_result)
        return 0
    scenario = load_scenario(opts.target)
    if opts.controller:
        with _option("--controller", opts.controller):
            scenario = dataclasses.replace(scenario, controller=opts.controller, l1=None)
    with _in_file(opts.target):
        result = simulate(scenario, check_hover=scenario.controller != "motors")
    summary = result.summary()
    title = f"{scenario.name}: {scenario.description}".rstrip(": ")
    table = Table(title=terminal(title), show_header=False)
    table.add_row("controller", terminal(scenario.controller))
    table.add_row("stopped", terminal(result.stop_reason))
    table.add_row("t_final", f"{result.t_final:.3f} s")
    for k, v in summary["metrics"].items():
        table.add_row(k, f"{v[0]:g}-{v[1]:g} s" if k == "window_s" else f"{v:.4f}")
    fs = result.final_state_dict()
    for k, v in fs.items():
        table.add_row(f"final {k}", "[" + ", ".join(f"{a:+.4f}" for a in v) + "]")
    console.print(table)
    write_run_files(opts, result)
    return 0


def write_run_files(opts: Any, result: Any) -> None:
    """A flight's (or a fleet's) ``--json`` and ``--csv`` files (:func:`lab.output.write_run`)."""
    for path in write_run(opts.json_path, opts.csv, opts.series, result):
        console.print(f"wrote {terminal(path)}")


def _run_lesson(opts: Any) -> int:
    from lab.lessons.runner import print_result, run_lesson

    if opts.scheduler:
        os.environ["L1LAB_SCHEDULER"] = opts.scheduler
    from lab.lessons.lesson_file import load_lesson

    lesson = load_lesson(opts.target)
    if opts.controller:
        with _option("--controller", opts.controller):
            lesson = _lesson_with_controller(lesson, opts.controller)
    # the lesson's name is checked (letters, digits, '-'): it cannot point out of out/
    out = check_folder("--out", Path(opts.out) if opts.out else Path("out") / lesson.name)
    with _in_file(str(lesson.path or opts.target)):
        result = run_lesson(lesson, quick=opts.quick)
    console.print(f"[bold]{terminal(result.title)}[/]" + (" (quick run)" if result.quick else ""))
    print_result(result, console)
    # the folder's results appear as a whole, or the previous ones stay (Ctrl-C, SIGTERM)
    with replace_folder("--out", out) as staging:
        written = result.write(staging)
    kinds = [
        f"{sum(p.suffix == ext for p in written)} {what}"
        for ext, what in ((".png", "figures"), (".csv", "CSV time series"))
        if any(p.suffix == ext for p in written)
    ]
    also = [n for n in ("sheet.md", "timings.json") if any(p.name == n for p in written)]
    console.print(f"wrote {', '.join([*kinds, 'result.json', *also])} to {terminal(out)}/")
    if opts.json_path and Path(opts.json_path).resolve() != (out / "result.json").resolve():
        with Outputs() as files, files.open("--json", opts.json_path) as fh:
            fh.write((out / "result.json").read_text())
    return 0


def _lesson_with_controller(lesson: Any, controller: str) -> Any:
    """The lesson with ``controller`` flown too (a compare lesson's extra variant), or the
    block an exercise lesson grades; checked by the lesson's schema."""
    from lab.lessons.lesson_file import EXPERIMENT_KEYS, with_settings

    exp = lesson.experiment
    if exp == "compare":
        return with_settings(lesson, variants=[*lesson.settings.get("variants", []), controller])
    if "controller" in EXPERIMENT_KEYS.get(exp, ()):
        return with_settings(lesson, controller=controller)
    raise ParameterError(
        "--controller",
        controller,
        f"applies to scenarios, compare lessons and the adaptation-law exercise, not to {exp!r}",
    )


def _cmd_list(args: argparse.Namespace) -> int:
    from lab.sim.scenario_file import (
        available_fleets,
        available_scenarios,
        load_fleet,
        load_scenario,
    )

    _checked(args)
    table = Table(title="built-in scenarios (l1lab run NAME)")
    table.add_column("name")
    table.add_column("controller")
    table.add_column("description")
    for name in available_scenarios():
        sc = load_scenario(name)
        table.add_row(terminal(name), terminal(sc.controller), terminal(sc.description))
    for name in available_fleets():
        fleet = load_fleet(name)
        controllers = ", ".join(dict.fromkeys(s.controller for s in fleet.scenarios))
        table.add_row(terminal(name), terminal(controllers), terminal(fleet.description))
    console.print(table)
    from lab.lessons.lesson_file import Lesson, course

    lessons = Table(title="lessons (l1lab run NAME [--out DIR] [--quick])")
    lessons.add_column("name")
    lessons.add_column("title")
    broken = []
    for path, lesson in course():
        if isinstance(lesson, Lesson):
            lessons.add_row(terminal(lesson.name), terminal(lesson.title))
        else:
            broken.append((path.name, lesson))
    console.print(lessons)
    for file, why in broken:
        err_console.print(
            f"lesson file {terminal(file)} is left out: {terminal(why)}",
            highlight=False,
            soft_wrap=True,
        )
    return 0


@_isolating(lambda args: True)
def _cmd_serve(args: argparse.Namespace) -> int:
    opts = _checked(args)
    shelf = None
    if opts.controllers:
        from lab.app.controllers import ControllerShelf

        shelf = ControllerShelf(opts.controllers)  # watched while the lab serves
        added = [n for n in shelf.names() if n not in shelf.built_in]
        shown = ", ".join(terminal(n) for n in added) or "none found"
        console.print(f"controllers from {terminal(opts.controllers)}: {shown}")
        for file, why in shelf.problems().items():
            err_console.print(
                f"{terminal(file)} is not offered: {terminal(why)}", highlight=False, soft_wrap=True
            )
    from lab.app.server import serve

    door = {} if opts.max_browsers is None else {"max_browsers": opts.max_browsers}
    serve(
        host=opts.host,
        port=opts.port,
        lesson=opts.lesson,
        presenter=opts.presenter,
        allowed_origins=tuple(opts.allow_origin),
        controllers=shelf,
        **door,
    )
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from lab.bench import report_rows, run_benchmark

    opts = _checked(args)
    rep = run_benchmark(quick=opts.quick, repeats=opts.repeats)
    table = Table(title="l1lab bench" + (" (quick)" if rep.quick else ""))
    for col in ("figure", "value", "target", "met"):
        table.add_column(col)
    for row in report_rows(rep):
        table.add_row(*row)
    console.print(table)
    console.print(f"medians over {rep.repeats} repeats (flights), after one warm-up flight")
    for n in rep.notes:
        console.print(f"- {n}")
    if opts.json_path:
        with Outputs() as out, out.open("--json", opts.json_path) as fh:
            fh.write(json_text(rep.as_dict(), indent=2))
        console.print(f"wrote {terminal(opts.json_path)}")
    return 0


def _cmd_warm(args: argparse.Namespace) -> int:
    from lab import NUMBA_CACHE_DIR
    from lab.sim.warm import warm

    opts = _checked(args)
    done = warm(opts.workers)
    for w in done:
        what = f"compiled {w.compiled} signatures" if w.compiled else "loaded from the cache"
        console.print(f"{w.group:<10} {w.seconds:6.1f} s  {what}")
    if not done:
        console.print("NUMBA_DISABLE_JIT=1: nothing is compiled")
    elif NUMBA_CACHE_DIR:
        console.print(f"cache: {terminal(str(NUMBA_CACHE_DIR))}")
    return 0


def _cmd_new_controller(args: argparse.Namespace) -> int:
    from lab.control.exercise import template

    opts = _checked(args)  # a Python name whose file does not exist yet
    file, text = template(opts.name)
    with Outputs() as out, out.open("NAME", file) as fh:
        fh.write(text)
    console.print(f"wrote {terminal(file)}: fill in adaptation_law and low_pass_filter, then")
    console.print(f"  l1lab check {terminal(file)}")
    return 0


@_isolating(lambda args: True)
def _cmd_check(args: argparse.Namespace) -> int:
    from lab.cli_course import check_lesson
    from lab.lessons.runner import print_result, run_lesson

    opts, lesson = check_lesson(args)  # the file made absolute (a block: it loads)
    result = run_lesson(lesson, quick=opts.quick)
    print_result(result, console)
    if opts.out:
        with replace_folder("--out", opts.out) as staging:
            result.write(staging)
        console.print(f"wrote the tables, figures, CSV and result.json to {terminal(opts.out)}/")
    return 0 if result.metrics["passed"] else 1


def _cmd_vehicle(args: argparse.Namespace) -> int:
    from lab.link.setup import vehicle_scenario
    from lab.link.vehicle_server import run_vehicle

    opts = _checked(args)
    with _in_file(opts.scenario or "crazyflie-hover"):
        scenario = vehicle_scenario(opts.scenario, opts.airframe)
    run_vehicle(
        scenario,
        opts.crazyflie,
        opts.duration,
        delay=opts.delay or 0.0,
        hold_events=opts.hold_events,
    )
    return 0


@_isolating(lambda args: True)
def _cmd_fly(args: argparse.Namespace) -> int:
    from lab.link.flying import fly

    opts = _checked(args)
    return fly(opts, console, _link_watch)


def _link_watch(scenario: Any, uri: str, port: int) -> Any:
    """The browser's view of ``l1lab fly --watch PORT`` (lab.app.watch)."""
    from lab.app.watch import LinkWatch

    return LinkWatch(scenario, uri, port)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="l1lab",
        description="Quadrotor control with unknown mass properties: a teaching lab.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_run(sub)
    lst = sub.add_parser("list", help="list the lessons and the built-in scenarios")
    lst.set_defaults(func=_cmd_list)
    _add_serve(sub)
    new = sub.add_parser(
        "new-controller", help="write the adaptation-law exercise's template NAME.py"
    )
    new.add_argument("name", metavar="NAME")
    new.set_defaults(func=_cmd_new_controller)
    check = sub.add_parser(
        "check", help="grade an L1 axis (FILE.py) against the lab's, then fly both"
    )
    check.add_argument("file", metavar="FILE.py")
    check.add_argument("--exercise", metavar="NAME", help="default own-adaptation-law")
    check.add_argument("--quick", action="store_true", help="a shorter flight")
    check.add_argument("--out", metavar="DIR", help="write the figures and CSV here")
    _isolation_arguments(check, "yes")
    check.set_defaults(func=_cmd_check)
    from lab.cli_course import add_commands

    add_commands(sub)
    bench = sub.add_parser("bench", help="measure simulated seconds per wall second")
    bench.add_argument("--repeats", default=None, help="flights per figure")
    bench.add_argument("--quick", action="store_true", help="a short run (CI)")
    bench.add_argument("--json", metavar="PATH")
    bench.set_defaults(func=_cmd_bench)
    warm = sub.add_parser(
        "warm", help="compile the lab's code once (after an install, before a class or a run)"
    )
    warm.add_argument("--workers", default=None, metavar="N", help="default: one a core")
    warm.set_defaults(func=_cmd_warm)
    from lab.link.flying import add_parsers as add_link_commands

    add_link_commands(sub, _isolation_arguments, _cmd_vehicle, _cmd_fly)
    return parser


def _add_run(sub: Any) -> None:
    """``l1lab run``: a lesson or a scenario, by name or file."""
    run = sub.add_parser("run", help="run a lesson or fly a scenario (a name or a file)")
    run.add_argument(
        "target", help="lesson or scenario name (see 'l1lab list'), or a .md / .toml file"
    )
    run.add_argument("--out", metavar="DIR", help="lesson output folder (default out/NAME)")
    run.add_argument("--quick", action="store_true", help="a shortened lesson run (for tests)")
    run.add_argument(
        "--scheduler", metavar="ADDRESS", help="fly a lesson's sweeps on a Dask cluster"
    )
    run.add_argument("--json", metavar="PATH", help="write the result summary as JSON")
    run.add_argument("--csv", metavar="PATH", help="write the time series as CSV")
    run.add_argument("--series", action="store_true", help="include the time series in --json")
    run.add_argument(
        "--controller",
        metavar="FILE.py:ClassName",
        help="fly this controller (a scenario), or fly it too (a compare lesson)",
    )
    _isolation_arguments(run, "a scenario: no; a lesson: yes")
    run.set_defaults(func=_cmd_run)


def _add_serve(sub: Any) -> None:
    """``l1lab serve``: the browser lab, for one student or a class."""
    srv = sub.add_parser("serve", help="launch the browser lab")
    srv.add_argument("--host", default="127.0.0.1", help="address to bind (0.0.0.0 for a class)")
    srv.add_argument("--port", default=8080, help="TCP port (0: any free port)")
    srv.add_argument(
        "--lesson", metavar="NAME", help="preselect a lesson in every browser (see 'l1lab list')"
    )
    srv.add_argument(
        "--presenter",
        action="store_true",
        help="one shared flight, presented from the browser on this machine; the others follow",
    )
    srv.add_argument(
        "--allow-origin",
        action="append",
        default=[],
        metavar="URL",
        help="also accept browsers whose page comes from this origin, e.g. "
        "http://lab.school.edu:8080 (repeatable; the lab's own address is always accepted)",
    )
    srv.add_argument(
        "--max-browsers",
        metavar="N",
        help="browsers served at once; past it a page says the lab is full "
        f"(default {DEFAULT_MAX_BROWSERS})",
    )
    srv.add_argument(
        "--controllers",
        metavar="DIR",
        help="offer the controller classes of DIR/*.py in every browser's controller list",
    )
    _isolation_arguments(srv, "yes")
    srv.set_defaults(func=_cmd_serve)


def _isolation_arguments(parser: argparse.ArgumentParser, default: str) -> None:
    parser.add_argument(
        "--isolate",
        action=argparse.BooleanOptionalAction,
        default=None,
        help=f"run each controller file in a process of its own (default: {default})",
    )
    parser.add_argument(
        "--step-budget",
        metavar="S",
        help="an isolated controller's time for one step (default 5 command periods)",
    )
    parser.add_argument(
        "--load-limit",
        metavar="S",
        help="an isolated controller's time to load, reset and take its first step (10 s)",
    )


class _Parser(argparse.ArgumentParser):
    """argparse with its mistakes in one line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        err_console.print(
            f"[bold red]error:[/] {terminal(self.prog)}: {terminal(message)}",
            highlight=False,
            soft_wrap=True,
        )
        sys.exit(2)


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    # The lab's matrices are small (3x3 trims, 5th-order filters, one ILC axis at a time):
    # one BLAS thread does them as fast, and idle BLAS threads spinning on the cores would
    # slow the flights and the browser sessions running beside them.
    threadpool_limits(1)
    if threading.current_thread() is threading.main_thread():
        # SIGTERM stops a run as Ctrl-C does: outputs not yet complete are removed, the
        # previous ones stay, pool workers end
        signal.signal(signal.SIGTERM, _interrupt)
    try:
        return int(args.func(args))
    except ParameterError as exc:
        err_console.print(
            f"[bold red]error:[/] {terminal(exc)}", markup=True, highlight=False, soft_wrap=True
        )
        return 2
    except KeyboardInterrupt:
        err_console.print("interrupted: no output was written or changed", highlight=False)
        return 130
    except Exception as exc:  # a bug: one line, the traceback with L1LAB_DEBUG=1
        if os.environ.get("L1LAB_DEBUG"):
            raise
        err_console.print(
            f"[bold red]internal error:[/] {terminal(type(exc).__name__)}: {terminal(exc)} "
            "(L1LAB_DEBUG=1 shows where)",
            highlight=False,
            soft_wrap=True,
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
