"""The ``l1lab`` command: run scenarios, list them, serve the browser lab, benchmark.

l1lab run SCENARIO_FILE_OR_NAME [--json PATH] [--csv PATH] [--controller FILE.py:ClassName]
l1lab list
l1lab serve [--host 127.0.0.1] [--port 8080] [--lesson NAME] [--presenter] [--controllers DIR]
l1lab new-controller NAME
l1lab check FILE.py [--quick] [--out DIR]
l1lab bench [--repeats N]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table
from threadpoolctl import threadpool_limits

from lab.model.errors import ParameterError

# wide enough for the tables when the output is a log file (CI), not a terminal
console = Console(width=None if sys.stdout.isatty() else 120)
err_console = Console(stderr=True, width=None if sys.stderr.isatty() else 120)


def _writable_folder(option: str, path: Path) -> Path:
    """``path`` as an output folder (created if missing), or a ParameterError saying why not."""
    if path.exists() and not path.is_dir():
        raise ParameterError(option, str(path), "is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError(
            option, str(path), f"cannot create the folder ({exc.strerror})"
        ) from None
    if not os.access(path, os.W_OK):
        raise ParameterError(option, str(path), "the folder is not writable")
    return path


def _writable_file(option: str, path: str | None) -> None:
    """Refuse an output file that cannot be written, before anything is flown."""
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise ParameterError(option, path, "is a folder; give a file name")
    _writable_folder(option, p.parent if str(p.parent) else Path("."))


def _cmd_run(args: argparse.Namespace) -> int:
    from lab.lessons.lesson_file import available_lessons, find_lesson

    if find_lesson(args.target) is not None:
        for option, given in (("--csv", args.csv), ("--series", args.series)):
            if given:
                raise ParameterError(
                    option,
                    args.target,
                    "applies to a scenario flight; a lesson writes its CSV files and "
                    "result.json to --out DIR",
                )
        return _run_lesson(args)
    from lab.sim.flight import simulate
    from lab.sim.scenario_file import available_scenarios, load_scenario

    target = Path(args.target)
    if not target.suffix and not target.exists() and args.target not in available_scenarios():
        raise ParameterError(
            "run",
            args.target,
            f"no such lesson or scenario; lessons: {available_lessons()}, "
            f"scenarios: {available_scenarios()} (or give a .md / .toml file)",
        )
    for option, given in (
        ("--out", args.out),
        ("--quick", args.quick),
        ("--scheduler", args.scheduler),
    ):
        if given:
            raise ParameterError(
                option, args.target, "applies to lessons; a scenario writes --json PATH, --csv PATH"
            )
    _writable_file("--json", args.json)
    _writable_file("--csv", args.csv)
    scenario = load_scenario(args.target)
    if args.controller:
        scenario = dataclasses.replace(scenario, controller=_controller(args.controller), l1=None)
    result = simulate(scenario, check_hover=scenario.controller != "motors")
    summary = result.summary()
    table = Table(title=f"{scenario.name}: {scenario.description}".rstrip(": "), show_header=False)
    table.add_row("controller", scenario.controller)
    table.add_row("stopped", result.stop_reason)
    table.add_row("t_final", f"{result.t_final:.3f} s")
    for k, v in summary["metrics"].items():  # type: ignore[union-attr]
        table.add_row(k, f"{v[0]:g}-{v[1]:g} s" if k == "window_s" else f"{v:.4f}")
    fs = result.final_state_dict()
    for k, v in fs.items():
        table.add_row(f"final {k}", "[" + ", ".join(f"{a:+.4f}" for a in v) + "]")
    console.print(table)
    if args.json:
        result.to_json(args.json, include_series=args.series)
        console.print(f"wrote {args.json}")
    if args.csv:
        result.to_csv(args.csv)
        console.print(f"wrote {args.csv}")
    return 0


def _run_lesson(args: argparse.Namespace) -> int:
    from lab.lessons.runner import print_result, run_lesson

    if args.scheduler:
        os.environ["L1LAB_SCHEDULER"] = args.scheduler
    from lab.lessons.lesson_file import load_lesson

    lesson = load_lesson(args.target)
    if args.controller:
        lesson = _lesson_with_controller(lesson, _controller(args.controller))
    out = _writable_folder("--out", Path(args.out or Path("out") / lesson.name))
    _writable_file("--json", args.json)
    result = run_lesson(lesson, quick=args.quick)
    console.print(f"[bold]{result.title}[/]" + (" (quick run)" if result.quick else ""))
    print_result(result, console)
    written = result.write(out)
    kinds = [
        f"{sum(p.suffix == ext for p in written)} {what}"
        for ext, what in ((".png", "figures"), (".csv", "CSV time series"))
        if any(p.suffix == ext for p in written)
    ]
    sheet = ["sheet.md"] if any(p.name == "sheet.md" for p in written) else []
    console.print(f"wrote {', '.join([*kinds, 'result.json', *sheet])} to {out}/")
    if args.json and Path(args.json).resolve() != (out / "result.json").resolve():
        import shutil

        shutil.copy(out / "result.json", args.json)
    return 0


def _controller(name: str) -> str:
    """A built-in controller name, or FILE.py:ClassName made absolute (checked: it loads)."""
    from lab.control.plugins import absolute_spec, is_spec, load_controller
    from lab.sim.scenario import CONTROLLERS

    if is_spec(name):
        spec = absolute_spec(name)
        load_controller(spec)
        return spec
    if name not in CONTROLLERS:
        raise ParameterError(
            "--controller", name, f"choose from {list(CONTROLLERS)} or give FILE.py:ClassName"
        )
    return name


def _lesson_with_controller(lesson, controller: str):  # type: ignore[no-untyped-def]
    """The lesson with ``controller`` flown too: a compare lesson's extra variant, or the
    controller an exercise lesson grades."""
    from lab.lessons.lesson_file import EXPERIMENT_KEYS

    exp = lesson.experiment
    if exp == "compare":
        variants = [*lesson.settings.get("variants", ["baseline"]), controller]
        return dataclasses.replace(lesson, settings={**lesson.settings, "variants": variants})
    if "controller" in EXPERIMENT_KEYS.get(exp, ()):
        return dataclasses.replace(lesson, settings={**lesson.settings, "controller": controller})
    raise ParameterError(
        "--controller", controller, f"applies to scenarios and compare lessons, not to {exp!r}"
    )


def _cmd_list(args: argparse.Namespace) -> int:
    from lab.sim.scenario_file import available_scenarios, load_scenario

    table = Table(title="built-in scenarios (l1lab run NAME)")
    table.add_column("name")
    table.add_column("controller")
    table.add_column("description")
    for name in available_scenarios():
        sc = load_scenario(name)
        table.add_row(name, sc.controller, sc.description)
    console.print(table)
    from lab.lessons.lesson_file import available_lessons, broken_lessons, load_lesson

    lessons = Table(title="lessons (l1lab run NAME [--out DIR] [--quick])")
    lessons.add_column("name")
    lessons.add_column("title")
    for name in available_lessons():
        lessons.add_row(name, load_lesson(name).title)
    console.print(lessons)
    for file, why in broken_lessons().items():
        err_console.print(f"lesson file {escape(file)} is left out: {escape(why)}", highlight=False)
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    if not 0 <= args.port < 65536:
        raise ParameterError(
            "--port", args.port, "must be a TCP port from 1 to 65535 (or 0: any free port)"
        )
    if args.controllers:
        from lab.app.session import add_controllers
        from lab.control.plugins import discover

        names = add_controllers(discover(args.controllers))
        console.print(f"controllers from {args.controllers}: {', '.join(names) or 'none found'}")
    from lab.app.server import serve

    serve(host=args.host, port=args.port, lesson=args.lesson, presenter=args.presenter)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from lab.bench import run_benchmark

    rep = run_benchmark(quick=args.quick, repeats=args.repeats)
    targets = {
        "realtime_factor": (">= 1625x", rep.realtime_factor >= 1625),
        "plugin_realtime_factor": (">= 50x", rep.plugin_realtime_factor >= 50),
        "ratio_vs_rotorpy": (
            ">= 150x",
            rep.ratio_vs_rotorpy is not None and rep.ratio_vs_rotorpy >= 150,
        ),
        "sweep_110_s": ("<= 1 s", rep.sweep_110_s is not None and rep.sweep_110_s <= 1.0),
        "ilc_lesson_s": ("<= 5 s", rep.ilc_lesson_s is not None and rep.ilc_lesson_s <= 5.0),
        "analysis_update_ms": ("<= 10 ms", rep.analysis_update_ms <= 10.0),
    }

    def fmt(v: float | None, unit: str) -> str:
        if v is None:
            return "n/a"
        return f"{v:,.0f}x" if unit == "x" else f"{v:.3g} {unit}"

    table = Table(title="l1lab bench" + (" (quick)" if rep.quick else ""))
    for col in ("figure", "value", "target", "met"):
        table.add_column(col)
    rows = [
        (
            "realtime_factor",
            "one flight, onboard + baseline + velocity L1",
            rep.realtime_factor,
            "x",
        ),
        (
            "realtime_factor_baseline",
            "one flight, onboard + baseline",
            rep.realtime_factor_baseline,
            "x",
        ),
        (
            "plugin_realtime_factor",
            "one flight, a controller in plain Python",
            rep.plugin_realtime_factor,
            "x",
        ),
        (
            "parametric_realtime_factor",
            "one flight, the parametric controller and its filter",
            rep.parametric_realtime_factor,
            "x",
        ),
        ("estimator_step_us", "the filter, per 200 Hz sample", rep.estimator_step_us, "us"),
        ("rotorpy_realtime_factor", "the same flight in rotorpy", rep.rotorpy_realtime_factor, "x"),
        ("ratio_vs_rotorpy", "lab / rotorpy", rep.ratio_vs_rotorpy, "x"),
        ("sweep_110_s", "Fig. 7.10 sweep, 110 flights of 20 s", rep.sweep_110_s, "s"),
        ("ilc_lesson_s", "the whole ILC lesson", rep.ilc_lesson_s, "s"),
        ("analysis_update_ms", "closed-loop L1 recompute + Bode", rep.analysis_update_ms, "ms"),
        ("first_flight_s", "first flight (compile or cache load)", rep.first_flight_s, "s"),
    ]
    for key, what, value, unit in rows:
        target, met = targets.get(key, ("", None))
        table.add_row(
            f"{key}: {what}",
            fmt(value, unit),
            target,
            "" if met is None else ("yes" if met else "NO"),
        )
    console.print(table)
    console.print(f"medians over {rep.repeats} repeats (flights), after one warm-up flight")
    for n in rep.notes:
        console.print(f"- {n}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rep.as_dict(), fh, indent=2)
        console.print(f"wrote {args.json}")
    return 0


def _cmd_new_controller(args: argparse.Namespace) -> int:
    from lab.control.exercise import template

    file, text = template(args.name)
    path = Path(file)
    if path.exists():
        raise ParameterError("NAME", args.name, f"{path} exists already; choose another name")
    _writable_file("NAME", str(path))
    path.write_text(text)
    console.print(f"wrote {path}: fill in adaptation_law and low_pass_filter, then")
    console.print(f"  l1lab check {path}")
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from lab.lessons.lesson_file import load_lesson
    from lab.lessons.runner import print_result, run_lesson

    lesson = load_lesson("own-adaptation-law")
    lesson = dataclasses.replace(lesson, settings={**lesson.settings, "controller": args.file})
    lesson = dataclasses.replace(lesson, path=Path.cwd() / "check.md")  # FILE from here
    result = run_lesson(lesson, quick=args.quick)
    print_result(result, console)
    if args.out:
        result.write(_writable_folder("--out", Path(args.out)))
        console.print(f"wrote figures, CSV and result.json to {args.out}/")
    return 0 if result.metrics["passed"] else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="l1lab",
        description="Quadrotor control with unknown mass properties: a teaching lab.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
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
    run.set_defaults(func=_cmd_run)
    lst = sub.add_parser("list", help="list the lessons and the built-in scenarios")
    lst.set_defaults(func=_cmd_list)
    srv = sub.add_parser("serve", help="launch the browser lab")
    srv.add_argument("--host", default="127.0.0.1", help="address to bind (0.0.0.0 for a class)")
    srv.add_argument("--port", type=int, default=8080)
    srv.add_argument(
        "--lesson", metavar="NAME", help="preselect a lesson in every browser (see 'l1lab list')"
    )
    srv.add_argument(
        "--presenter", action="store_true", help="every browser follows one shared flight"
    )
    srv.add_argument(
        "--controllers",
        metavar="DIR",
        help="offer the controller classes of DIR/*.py in every browser's controller list",
    )
    srv.set_defaults(func=_cmd_serve)
    new = sub.add_parser(
        "new-controller", help="write the adaptation-law exercise's template NAME.py"
    )
    new.add_argument("name", metavar="NAME")
    new.set_defaults(func=_cmd_new_controller)
    check = sub.add_parser(
        "check", help="grade an L1 axis (FILE.py) against the lab's, then fly both"
    )
    check.add_argument("file", metavar="FILE.py")
    check.add_argument("--quick", action="store_true", help="a shorter flight")
    check.add_argument("--out", metavar="DIR", help="write the figures and CSV here")
    check.set_defaults(func=_cmd_check)
    bench = sub.add_parser("bench", help="measure simulated seconds per wall second")
    bench.add_argument("--repeats", type=int, default=None, help="flights per figure")
    bench.add_argument("--quick", action="store_true", help="a short run (CI)")
    bench.add_argument("--json", metavar="PATH")
    bench.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    # The lab's matrices are small (3x3 trims, 5th-order filters, one ILC axis at a time):
    # one BLAS thread does them as fast, and idle BLAS threads spinning on the cores would
    # slow the flights and the browser sessions running beside them.
    threadpool_limits(1)
    try:
        return int(args.func(args))
    except ParameterError as exc:
        err_console.print(
            f"[bold red]error:[/] {escape(str(exc))}", markup=True, highlight=False, soft_wrap=True
        )
        return 2


if __name__ == "__main__":
    sys.exit(main())
