"""Fuzzing the files the lab reads: every broken file runs, or exits 2 with one line.

Valid scenario, lesson and airframe documents are generated from the schemas (every key of
a table at its default, the required ones filled in), then broken by hypothesis: a value of
another type, a number past its bound (or nan, inf, 1e308), a key removed, an unknown key
added, a value nested hundreds of levels deep, odd text (rich markup, terminal escapes,
NULs, 10 000 characters). Each case is written as TOML and given to ``l1lab run`` in this
process, bounded in time; it must either run (exit 0) or exit 2 with one line naming the
file, a key and the reason. Never a traceback, never a hang. A few cases run as real
subprocesses to prove the exit code and that no traceback reaches the terminal.

The example counts are fixed (and the draws derandomized, tests/conftest.py), so the test
takes the same time on every run.
"""

from __future__ import annotations

import contextlib
import copy
import io
import math
import re
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from lab.model.airframe import AIRFRAME_DIR
from lab.schema.problems import unwrap
from lab.schema.scenario import ScenarioFile

ROOT = Path(__file__).resolve().parents[1]
#: a case that takes longer than this is a hang
CASE_SECONDS = 60
#: what each case was: (kind, mutation, top-level key); the report counts the distinct ones
SEEN: set[tuple[str, str, str]] = set()


# ----------------------------------------------------------------- documents from the schema
def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def from_schema(model: type[BaseModel], given: dict[str, Any]) -> dict[str, Any]:
    """A document of ``model``: every key at its default (sub-tables expanded), the keys of
    ``given`` as given (they fill the required ones)."""
    out: dict[str, Any] = {}
    for name, field in model.model_fields.items():
        key = field.alias or name
        if key in given:
            out[key] = copy.deepcopy(given[key])
            continue
        tp, _ = unwrap(field.annotation)
        if _is_model(tp) and not field.is_required():
            out[key] = from_schema(tp, {})
        elif (
            not field.is_required()
            and field.default is not None
            and not isinstance(field.default, BaseModel)
        ):
            default = field.default
            out[key] = list(default) if isinstance(default, tuple) else copy.deepcopy(default)
    return out


SCENARIOS = [
    from_schema(ScenarioFile, {"duration": 0.5}),
    from_schema(
        ScenarioFile,
        {
            "name": "fuzz",
            "duration": 0.6,
            "controller": "l1_velocity",
            "vehicle": {"mass": 0.45, "r_off": [0.005, 0.0, 0.0], "J_cg": [2.2e-3, 3e-3, 4.8e-3]},
            "model": {"mass": 0.43},
            "reference": {"type": "waypoints", "points": [{"t": 0.1, "position": [0, 0, 1]},
                                                          {"t": 0.5, "position": [0.1, 0, 1]}]},
            "events": [
                {"type": "attach", "t": 0.1, "name": "clamp", "mass": 0.03,
                 "position": "aft_right"},
                {"type": "push", "t": 0.2, "duration": 0.1, "force": [0.2, 0, 0]},
                {"type": "detach", "t": 0.4, "name": "clamp"},
                {"type": "hang", "t": 0.45, "name": "bob", "mass": 0.02, "length": 0.3,
                 "position": [-0.1, 0.1, -0.04]},
            ],
            "l1": {"omega_c": [1.8, 1.8, 1.45], "Gamma": 500.0, "law": "projection"},
        },
    ),
    from_schema(ScenarioFile, {"duration": 0.4, "controller": "motors", "gravity": 0.0,
                               "fixed_forces": [0.1, 0.1, 0.1, 0.1]}),
]  # fmt: skip
SMALL = {"duration": 0.5, "reference": {"type": "hold", "position": [0, 0, 1]}}
LESSONS = [
    {"name": "fuzz-compare", "title": "Fuzz", "experiment": "compare",
     "variants": ["baseline"], "window": [0.0, 0.5], "quick_duration": 0.4, "scenario": SMALL,
     "thesis": {"mean_error_m": {"baseline": 0.2}}, "notes": {"x": "a note"}},
    {"name": "fuzz-basics", "title": "Fuzz", "experiment": "l1-basics", "duration": 2.0,
     "quick_duration": 1.0, "r_step_t": 0.2, "sigma_t": 0.5, "zoom": 0.2, "gammas": [100.0],
     "cutoffs": [1.8]},
    {"name": "fuzz-observability", "title": "Fuzz", "experiment": "observability",
     "n_points": 1, "quick_n_points": 1, "symbolic": False,
     "cases": [{"name": "a", "outputs": ["position", "attitude"], "order": 1}]},
    {"name": "fuzz-contour", "title": "Fuzz", "experiment": "tuning-contour",
     "grid": {"omega_c": [1.0, 1.2, 0.1], "pole": [2.0, 2.2, 0.1]}, "scenario": SMALL,
     "quick_duration": 0.3},
    {"name": "fuzz-exercise", "title": "Fuzz", "experiment": "adaptation-law",
     "window": [0.0, 0.5], "quick_duration": 0.4, "stress_offset": 4.0, "scenario": SMALL},
]  # fmt: skip
AIRFRAME = __import__("tomllib").loads((AIRFRAME_DIR / "ardrone2.toml").read_text())


def _lesson_text(front: dict[str, Any]) -> str:
    return "+++\n" + tomli_w.dumps(front) + "+++\n# A lesson\n"


# ----------------------------------------------------------------- breaking them
def _paths(doc: Any, here: tuple = ()) -> list[tuple]:
    out = [here] if here else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*here, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, (*here, i))
    return out


def _get(doc: Any, path: tuple) -> Any:
    for p in path:
        doc = doc[p]
    return doc


def _set(doc: Any, path: tuple, value: Any) -> None:
    _get(doc, path[:-1])[path[-1]] = value


ODD_TEXT = [
    "a[/red]b[bold]c[/]", "\x1b[2J\x1b[31mred", "\x1b]0;title\x07", "nul\x00here", "\u202eevil",
    "", "x" * 10_000, "../../etc/passwd", "{{ not_a_metric }}", "é😀漢字", "<script>x</script>",
]  # fmt: skip
WRONG_TYPES = [True, False, "5", "abc", [], [1, 2], {}, {"a": 1}, 0, -1, 2**62, 1.5,
               __import__("datetime").date(2024, 1, 1)]  # fmt: skip
NUMBERS = [0.0, -1.0, -1e-300, 1e-300, 1e308, -1e308, math.nan, math.inf, -math.inf, 1e9, 3601.0]


def _nested(depth: int) -> Any:
    value: Any = 1
    for i in range(depth):
        value = {"a": value} if i % 2 else [value]
    return value


KINDS = ("type", "number", "missing", "extra", "deep", "text", "valid")


@st.composite
def broken(
    draw: st.DrawFn, docs: list[dict[str, Any]], kind: str
) -> tuple[dict[str, Any], str, tuple]:
    """One of ``docs`` broken in one way of ``kind`` (see the module docstring)."""
    doc = copy.deepcopy(draw(st.sampled_from(docs)))
    paths = _paths(doc)
    if kind == "valid" or not paths:
        return doc, "valid", ()
    path = draw(st.sampled_from(paths))
    if kind == "type":
        _set(doc, path, draw(st.sampled_from(WRONG_TYPES)))
    elif kind == "number":
        numeric = [
            p
            for p in paths
            if isinstance(_get(doc, p), int | float) and not isinstance(_get(doc, p), bool)
        ]
        if numeric:
            path = draw(st.sampled_from(numeric))
        _set(doc, path, draw(st.sampled_from(NUMBERS)))
    elif kind == "missing":
        del _get(doc, path[:-1])[path[-1]]
    elif kind == "extra":
        tables = [()] + [p for p in paths if isinstance(_get(doc, p), dict)]
        path = draw(st.sampled_from(tables))
        _get(doc, path)[draw(st.sampled_from(["speeed", "Mass", "type_", "x y", "é"]))] = 1
    elif kind == "deep":
        _set(doc, path, _nested(draw(st.sampled_from([5, 50, 300]))))
    else:
        texts = [p for p in paths if isinstance(_get(doc, p), str)] or paths
        path = draw(st.sampled_from(texts))
        _set(doc, path, draw(st.sampled_from(ODD_TEXT)))
    return doc, kind, path


# ----------------------------------------------------------------- running a case
class Hang(Exception):
    pass


def _alarm(signum: int, frame: object) -> None:
    raise Hang


def run_cli(argv: list[str]) -> tuple[int, str]:
    """``l1lab ARGV`` in this process: exit code and stderr, bounded by CASE_SECONDS."""
    from lab.cli import main

    err, out = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(CASE_SECONDS)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            code = main(argv)
    except Hang:
        pytest.fail(f"l1lab {' '.join(argv)} did not end within {CASE_SECONDS} s")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return code, err.getvalue()


MESSAGE = re.compile(
    r"^error: (?P<file>[^:]+?)(, line \d+)?: (?P<key>[^=:]+?)( = .*?)?: (?P<why>.+)$"
)


def check_outcome(code: int, err: str, file: Path, kind: str, path: tuple, what: str) -> None:
    lines = [line for line in err.splitlines() if line.strip() and "%|" not in line]
    assert code in (0, 2), (code, err)
    assert "Traceback" not in err
    SEEN.add((what, kind, str(path[0]) if path else "-"))
    if code == 0:
        assert not [line for line in lines if line.startswith("error")], err
        return
    errors = [line for line in lines if line.startswith("error")]
    assert len(errors) == 1, err
    m = MESSAGE.match(errors[0])
    assert m, errors[0]
    assert m.group("file") == str(file), errors[0]
    assert m.group("key").strip() and m.group("why").strip(), errors[0]


# ----------------------------------------------------------------- the tests
FUZZ = settings(max_examples=10, deadline=None, suppress_health_check=list(HealthCheck))


@pytest.mark.parametrize("kind", KINDS)
@FUZZ
@given(data=st.data())
def test_broken_scenario_files_run_or_are_refused_in_one_line(kind, data, tmp_path_factory):
    doc, kind, path = data.draw(broken(SCENARIOS, kind))
    folder = tmp_path_factory.mktemp("scenario")
    file = folder / "fuzz.toml"
    try:
        file.write_text(tomli_w.dumps(doc))
    except (TypeError, ValueError, RecursionError):
        return  # not writable as TOML: not a file a user can give
    code, err = run_cli(["run", str(file)])
    check_outcome(code, err, file, kind, path, "scenario")


@pytest.mark.parametrize("kind", KINDS)
@settings(FUZZ, max_examples=5)
@given(data=st.data())
def test_broken_lessons_run_or_are_refused_in_one_line(kind, data, tmp_path_factory):
    doc, kind, path = data.draw(broken(LESSONS, kind))
    folder = tmp_path_factory.mktemp("lesson")
    file = folder / "fuzz.md"
    try:
        file.write_text(_lesson_text(doc))
    except (TypeError, ValueError, RecursionError):
        return
    code, err = run_cli(["run", str(file), "--quick", "--out", str(folder / "out")])
    check_outcome(code, err, file, kind, path, "lesson")


@pytest.mark.parametrize("kind", KINDS)
@settings(FUZZ, max_examples=6)
@given(data=st.data())
def test_broken_airframe_files_fly_or_are_refused_in_one_line(kind, data, tmp_path_factory):
    doc, kind, path = data.draw(broken([AIRFRAME], kind))
    folder = tmp_path_factory.mktemp("airframe")
    try:
        (folder / "af.toml").write_text(tomli_w.dumps(doc))
    except (TypeError, ValueError, RecursionError):
        return
    file = folder / "fly.toml"
    file.write_text('duration = 0.3\n[vehicle]\nairframe = "af.toml"\n')
    code, err = run_cli(["run", str(file)])
    check_outcome(code, err, file, kind, path, "airframe")


#: a controller file beside the fuzzed files; CONTROLLER_BREAKS change it, SPECS name it
CONTROLLER = """\
from lab.control.interface import Command, Controller, Signal


class Ctl(Controller):
    signals = (Signal("e_z", "m", "height error"),)

    def step(self, t, y, r):
        e_z = r.position[2] - y.position[2]
        return Command(0.0, 0.0, 0.0, 1.5 * e_z), {"e_z": e_z}


class NotACtl:
    pass
"""
CONTROLLER_BREAKS = [
    ("", ""),  # as it is: it flies
    ("class Ctl(Controller):", "class Ctl(Controller)"),  # a syntax error
    ("from lab", "raise RuntimeError('no')\nfrom lab"),  # raises on import
    ("e_z = r.position[2]", "e_z = 1 / 0 + r.position[2]"),  # its step raises
    ("Command(0.0, 0.0", "Command(0.0, float('nan')"),  # a NaN command
    ("Command(0.0, 0.0, 0.0, 1.5 * e_z)", "[0.0, 1.5 * e_z]"),  # two numbers
    ('{"e_z": e_z}', '{"e_y": e_z}'),  # an undeclared signal
    ('{"e_z": e_z}', '{"e_z": "high"}'),  # a signal that is not a number
    ("def step(self, t, y, r):", "def step(self, y):"),  # the wrong signature
    ("    signals =", "    rate = 0.0\n    signals ="),  # no rate
    ("    signals =", "    rate = 'fast'\n    signals ="),
    ("    signals =", "    rate = 1e9\n    signals ="),  # faster than the dynamics
    ('signals = (Signal("e_z", "m", "height error"),)', 'signals = ["e_z"]'),
    ("    def step", "    def __init__(self, gain):\n        super().__init__()\n\n    def step"),
    ('return Command(0.0, 0.0, 0.0, 1.5 * e_z), {"e_z": e_z}', "return None"),
]
SPECS = [
    "ctl.py:Ctl", "ctl.py:Gone", "ctl.py:NotACtl", "ctl.py:1bad", "gone.py:Ctl", "ctl.txt:Ctl",
    "ctl.py", ":Ctl", ".py:Ctl", "ctl.py:Ctl:More", "folder.py:Ctl", "/nonexistent/x.py:Ctl",
    "../ctl.py:Ctl", "~/nowhere.py:Ctl", "nul\x00.py:Ctl", "a[/red].py:Ctl", "\x1b[2J.py:Ctl",
    "x" * 5000 + ".py:Ctl", "", "baseline", "l1_velocty",
]  # fmt: skip
CONTROLLER_TARGETS = ("scenario", "lesson", "option")


@pytest.mark.parametrize("target", CONTROLLER_TARGETS)
@settings(FUZZ, max_examples=len(CONTROLLER_BREAKS) + len(SPECS))  # as many as there are
@given(
    case=st.one_of(
        st.tuples(st.just("ctl.py:Ctl"), st.sampled_from(CONTROLLER_BREAKS)),
        st.tuples(st.sampled_from(SPECS), st.just(("", ""))),
    )
)
def test_broken_controllers_fly_or_are_refused_in_one_line(
    target, case, tmp_path_factory, monkeypatch
):
    """A controller named in a scenario file, a lesson's variants or ``--controller`` (with
    the file beside it, broken one way, or a broken name): it flies, or the run exits 2 with
    one line naming the file that names it (the option) or the controller's own file."""
    spec, change = case
    folder = tmp_path_factory.mktemp("controller")
    ctl = folder / "ctl.py"
    ctl.write_text(CONTROLLER.replace(*change) if change[0] else CONTROLLER)
    (folder / "folder.py").mkdir()
    monkeypatch.chdir(folder)  # --controller is relative to the working folder
    small = {"duration": 0.3, "reference": {"type": "hold", "position": [0, 0, 1]}}
    if target == "scenario":
        file = folder / "fuzz.toml"
        file.write_text(tomli_w.dumps({**small, "controller": spec}))
        argv = ["run", str(file)]
    elif target == "lesson":
        file = folder / "fuzz.md"
        front = {"name": "fuzz-plugin", "title": "Fuzz", "experiment": "compare",
                 "variants": ["baseline", spec], "scenario": small}  # fmt: skip
        file.write_text(_lesson_text(front))
        argv = ["run", str(file), "--quick", "--out", str(folder / "out")]
    else:
        file = folder / "fuzz.toml"
        file.write_text(tomli_w.dumps(small))
        argv = ["run", str(file), "--controller", spec]
    code, err = run_cli(argv)
    SEEN.add(("controller", target, spec[:20]))
    assert code in (0, 2), (code, err)
    assert "Traceback" not in err
    errors = [line for line in err.splitlines() if line.startswith("error")]
    if code == 0:
        assert not errors, err
        return
    assert len(errors) == 1 and errors[0] == err.strip().splitlines()[-1], err
    if target == "option" and errors[0].startswith("error: --controller = "):
        return  # the option names itself
    m = MESSAGE.match(errors[0])
    assert m, errors[0]
    # a mistake found when the name is checked names the file that names it; one found in
    # flight names the controller's file and line
    assert m.group("file") in (str(file), str(ctl)), errors[0]


DEEP = "duration = 1.0\nx = " + "{a = " * 1500 + "1" + "}" * 1500 + "\n"


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ('duration = 2.0\ncontroller = "l1_velocity"\n[l1]\nK = "abc"\n', "l1.K = 'abc'"),
        ('name = "a[/red]b"\nduration = 0.2\n', None),
        (DEEP, "nest too deeply"),
    ],
)
def test_as_a_process_the_exit_code_is_2_and_no_traceback_is_printed(tmp_path, text, words):
    file = tmp_path / "f.toml"
    file.write_text(text)
    proc = subprocess.run(
        [sys.executable, "-m", "lab.cli", "run", str(file)],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert "Traceback" not in proc.stderr + proc.stdout
    if words is None:  # markup in a name: printed as text, the flight runs
        assert proc.returncode == 0 and "a[/red]b" in proc.stdout, proc.stderr
        return
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and words in proc.stderr, proc.stderr


def test_the_fuzz_cases_cover_every_kind_of_mistake():
    """Run last in this module (pytest keeps file order): what the fuzz tests covered."""
    kinds = {(what, kind) for what, kind, _ in SEEN}
    for what in ("scenario", "lesson", "airframe"):
        for kind in ("type", "number", "missing", "extra", "deep", "text"):
            assert (what, kind) in kinds, (what, kind)
    for target in CONTROLLER_TARGETS:
        assert ("controller", target) in kinds, target
    print(f"\nfuzz: {len(SEEN)} distinct (file kind, mistake, key) cases")
