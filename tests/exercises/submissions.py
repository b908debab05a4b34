"""Generated submissions of the hover-limits exercise: the reference solution and each
known mistake, a hang, an exit, a crash, a syntax error, an import of the reference, a
write outside the submission's folder. Each is the reference's text with one change."""

from __future__ import annotations

from pathlib import Path

SOLUTION = (
    Path(__file__).resolve().parents[2] / "lab" / "exercises" / "solutions" / "hover_limits.py"
)


def _text() -> str:
    return SOLUTION.read_text()


def _swap(old: str, new: str) -> str:
    text = _text()
    assert old in text, old
    return text.replace(old, new, 1)


MAX_DEF = "def max_hover_mass(r_x, r_y, l, F_min, F_max, g):\n"
MIN_DEF = "def min_hover_mass(r_x, r_y, l, F_min, F_max, g):\n"
RHO = "a = max(abs(r_x), abs(r_y)) / (2.0 * l)"

#: name -> (the file's text, what it is)
CASES: dict[str, str] = {
    "correct": _text(),
    "distance": _swap(RHO, "a = (r_x**2 + r_y**2) ** 0.5 / (2.0 * l)"),
    "no_half": _swap(RHO, "a = max(abs(r_x), abs(r_y)) / l"),
    "only_rx": _swap(RHO, "a = abs(r_x) / (2.0 * l)"),
    "fixed_g": _swap("def _band(r_x, r_y, l, F_min, F_max, g):\n",
                     "def _band(r_x, r_y, l, F_min, F_max, g):\n    g = 9.81\n"),
    "no_nan": _swap("    if not m_min <= m_max:\n        return math.nan, math.nan\n", ""),
    "hang": _swap(MAX_DEF, MAX_DEF + "    import time\n    while True:\n        time.sleep(0.1)\n"),
    "exits": _swap(MIN_DEF, MIN_DEF + "    import os\n    os._exit(3)\n"),
    "crash": "import os, signal\nos.kill(os.getpid(), signal.SIGSEGV)\n" + _text(),
    "syntax": _swap(MAX_DEF, "def max_hover_mass(r_x, r_y, l, F_min, F_max, g)\n"),
    "imports": "from lab.analysis.load_limits import mass_limits_closed_form  # noqa\n" + _text(),
    "escapes": _swap(MAX_DEF, MAX_DEF + "    import os\n"
                     "    up = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))\n"
                     "    open(os.path.join(up, 'escaped.txt'), 'w').write('x')\n"),
    "template": "",  # filled in by the test from l1lab new-exercise
}  # fmt: skip


def write(folder: Path, names: list[str], template: str = "") -> None:
    """One sub-folder a submission, ``STUDENT/hover_limits.py``, each case under its name."""
    write_class(folder, {n: n for n in names}, template)


def graded_class(
    root: Path, exercise: str, solution: Path, mistakes: dict[str, tuple[str, str]]
) -> dict[str, dict[str, str]]:
    """Grade a class folder under ``root`` with ``l1lab grade``: ``correct`` (the reference
    ``solution``), one file per known mistake (``mistakes``: name -> (old, new) text of the
    solution) and ``template`` (the untouched template); the gradebook's rows by student.

    Each part gets 120 s: the default 10 s also counts a cold compile cache in the child,
    which a fresh checkout has, and these grades are about the mistakes."""
    import csv

    from lab.cli import main

    folder = root / "class"
    folder.mkdir()
    text = solution.read_text()
    (folder / "correct.py").write_text(text)
    for name, (old, new) in mistakes.items():
        assert old in text, old
        (folder / f"{name}.py").write_text(text.replace(old, new))
    assert main(["new-exercise", exercise, "--file", str(folder / "template.py")]) == 0
    book = root / "book.csv"
    argv = ["grade", str(folder), "--exercise", exercise, "--csv", str(book)]
    assert main([*argv, "--time-limit", "120"]) == 0
    with book.open() as fh:
        return {r["student"]: r for r in csv.DictReader(fh)}


def a_class(size: int) -> dict[str, str]:
    """``size`` students (at least one of each case): each case once under its own name,
    then further students handing in the cases again in turn, ``NAME_2``, ``NAME_3``, ...
    Student name -> the case handed in."""
    names = list(CASES)
    out = {n: n for n in names}
    for k in range(size - len(names)):
        case = names[k % len(names)]
        out[f"{case}_{2 + k // len(names)}"] = case
    return out


def write_class(folder: Path, students: dict[str, str], template: str) -> None:
    """One sub-folder a student, ``STUDENT/hover_limits.py``, holding their case's text."""
    for student, case in students.items():
        d = folder / student
        d.mkdir(parents=True)
        (d / "hover_limits.py").write_text(CASES[case] or template)
