"""The ``l1lab`` command: run scenarios, list them, serve the browser lab, benchmark.

l1lab run SCENARIO_FILE_OR_NAME [--json PATH] [--csv PATH]
l1lab list
l1lab serve [--host 127.0.0.1] [--port 8080]
l1lab bench [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from rich.console import Console
from rich.table import Table
from rich.table import Table as RichTable

from lab.model.errors import ParameterError

console = Console()
err_console = Console(stderr=True)


def _cmd_run(args: argparse.Namespace) -> int:
    from lab.lessons.lesson_file import find_lesson

    if find_lesson(args.target) is not None:
        return _run_lesson(args)
    from lab.sim.flight import simulate
    from lab.sim.scenario_file import load_scenario

    scenario = load_scenario(args.target)
    result = simulate(scenario, check_hover=scenario.controller != "motors")
    summary = result.summary()
    table = Table(title=f"{scenario.name}: {scenario.description}".rstrip(": "), show_header=False)
    table.add_row("controller", scenario.controller)
    table.add_row("stopped", result.stop_reason)
    table.add_row("t_final", f"{result.t_final:.3f} s")
    for k, v in summary["metrics"].items():  # type: ignore[union-attr]
        table.add_row(k, f"{v:.4f}")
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

    result = run_lesson(args.target, quick=args.quick)
    console.print(f"[bold]{result.title}[/]" + (" (quick run)" if result.quick else ""))
    print_result(result, console)
    out = Path(args.out or Path("out") / result.lesson)
    written = result.write(out)
    console.print(f"wrote {len(written)} files to {out}/ (figures, CSV, result.json)")
    if args.json:
        import shutil

        shutil.copy(out / "result.json", args.json)
    return 0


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
    from lab.lessons.lesson_file import available_lessons, load_lesson

    lessons = RichTable(title="lessons (l1lab run NAME [--out DIR] [--quick])")
    lessons.add_column("name")
    lessons.add_column("title")
    for name in available_lessons():
        lessons.add_row(name, load_lesson(name).title)
    console.print(lessons)
    return 0


def _cmd_serve(args: argparse.Namespace) -> int:
    from lab.app.server import serve

    serve(host=args.host, port=args.port)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from lab.sim.bench import run_benchmark

    rows = {c: run_benchmark(repeats=args.repeats, controller=c) for c in args.controllers}
    table = Table(
        title="l1lab benchmark: 20 s hover-then-step, 1 kHz RK4, 200 Hz onboard, 70 Hz outer"
    )
    for col in ("stack", "real-time factor (median)", "min .. max", "first flight (compile/cache)"):
        table.add_column(col, justify="right" if col != "stack" else "left")
    for c, res in rows.items():
        table.add_row(
            f"onboard + {c}",
            f"{res.realtime_factor:,.0f}x",
            f"{res.spread[0]:,.0f}x .. {res.spread[1]:,.0f}x",
            f"{res.first_run_s:.2f} s",
        )
    console.print(table)
    console.print(f"medians over {args.repeats} flights after one warm-up flight")
    if args.json:
        main_row = rows.get("l1_velocity") or next(iter(rows.values()))
        with open(args.json, "w") as fh:
            json.dump(
                {
                    "realtime_factor": main_row.realtime_factor,
                    "per_stack": {
                        c: {
                            "realtime_factor": r.realtime_factor,
                            "min": r.spread[0],
                            "max": r.spread[1],
                            "first_run_s": r.first_run_s,
                        }
                        for c, r in rows.items()
                    },
                    "repeats": args.repeats,
                },
                fh,
                indent=2,
            )
    return 0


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
    run.add_argument("--json", metavar="PATH", help="write the result summary as JSON")
    run.add_argument("--csv", metavar="PATH", help="write the time series as CSV")
    run.add_argument("--series", action="store_true", help="include the time series in --json")
    run.set_defaults(func=_cmd_run)
    lst = sub.add_parser("list", help="list the built-in scenarios")
    lst.set_defaults(func=_cmd_list)
    srv = sub.add_parser("serve", help="launch the browser lab")
    srv.add_argument("--host", default="127.0.0.1", help="address to bind (0.0.0.0 for a class)")
    srv.add_argument("--port", type=int, default=8080)
    srv.set_defaults(func=_cmd_serve)
    bench = sub.add_parser("bench", help="measure simulated seconds per wall second")
    bench.add_argument("--repeats", type=int, default=15)
    bench.add_argument(
        "--controllers", nargs="+", default=["baseline", "l1_velocity"], metavar="NAME"
    )
    bench.add_argument("--json", metavar="PATH")
    bench.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ParameterError as exc:
        err_console.print(f"[bold red]error:[/] {exc}", markup=True, highlight=False)
        return 2


if __name__ == "__main__":
    sys.exit(main())
