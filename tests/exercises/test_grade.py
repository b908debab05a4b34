"""``l1lab grade``: a class of 30 generated hover-limits submissions graded with the expected
scores, one process a submission; the gradebook CSV and Gradescope's results.json.

One module-scoped grading run of a class (:func:`tests.exercises.submissions.a_class`):
every case of :mod:`tests.exercises.submissions` (the reference solution, each known
mistake, a hang, an exit, a crash, a syntax error, an import of the reference, a write
outside its folder, the untouched template) once under its own name, and further students
handing the cases in again, who must get the same grades."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest

from lab.cli import main
from lab.exercises.core import parts_of
from tests.exercises import submissions as S

#: the class's size (the issue's folder of 30 submissions)
CLASS_SIZE = 30
STUDENTS = S.a_class(CLASS_SIZE)
PARTS = [p.name for p in parts_of("hover-limits")]
FULL = {p.name: p.points for p in parts_of("hover-limits")}


@pytest.fixture(scope="module")
def graded(tmp_path_factory: pytest.TempPathFactory) -> dict:
    root = tmp_path_factory.mktemp("class")
    template = root / "template.py"
    assert main(["new-exercise", "hover-limits", "--file", str(template)]) == 0
    folder = root / "submissions"
    S.write_class(folder, STUDENTS, template.read_text())
    book, gs = root / "gradebook.csv", root / "gradescope"
    argv = ["grade", str(folder), "--exercise", "hover-limits", "--csv", str(book),
            "--gradescope", str(gs), "--jobs", "2", "--time-limit", "1.5"]  # fmt: skip
    assert main(argv) == 0
    with book.open() as fh:
        rows = {r["student"]: r for r in csv.DictReader(fh)}
    return {"root": root, "rows": rows, "gradescope": gs, "folder": folder}


def scores(row: dict) -> dict[str, float]:
    return {p: float(row[p]) for p in PARTS}


def test_the_gradebook_has_a_row_a_submission_with_every_part(graded: dict) -> None:
    rows = graded["rows"]
    assert len(rows) == CLASS_SIZE and sorted(rows) == sorted(STUDENTS)
    for row in rows.values():
        assert list(row) == ["student", "file", *PARTS, "total", "max_total", "message"]
        assert float(row["total"]) == pytest.approx(sum(scores(row).values()))
        assert float(row["max_total"]) == sum(FULL.values())


def test_the_same_file_gets_the_same_grade_wherever_it_sits_in_the_class(graded: dict) -> None:
    """Each student who handed in a case again scores what its first student did, part by
    part, with the same message (the process per submission shares nothing); only how long
    a hanging part was waited for, a wall-clock reading, may differ."""
    rows = graded["rows"]
    again = {s: c for s, c in STUDENTS.items() if s != c}
    assert len(again) == CLASS_SIZE - len(S.CASES) and set(again.values()) == set(S.CASES)

    def said(student: str) -> str:
        return re.sub(r"no answer after [0-9.]+ s", "no answer after T s", rows[student]["message"])

    for student, case in again.items():
        assert scores(rows[student]) == scores(rows[case]), student
        assert said(student) == said(case), student


def test_the_reference_solution_scores_full_marks(graded: dict) -> None:
    row = graded["rows"]["correct"]
    assert scores(row) == FULL
    assert row["message"] == "all parts pass"


@pytest.mark.parametrize(
    ("case", "full", "partial", "words"),
    [
        ("distance", ["centre", "no-hover"], ["offsets", "minimum"], "squares"),
        ("no_half", ["centre", "no-hover"], [], "twice as fast"),
        ("only_rx", ["centre"], ["offsets", "minimum", "no-hover"], "ignores r_y"),
        ("fixed_g", ["no-hover"], ["centre", "offsets", "minimum"], "does not scale with g"),
        ("no_nan", ["centre", "offsets", "minimum"], [], "no mass can hover (NaN)"),
    ],
)
def test_each_known_mistake_loses_its_parts_and_is_named(
    graded: dict, case: str, full: list[str], partial: list[str], words: str
) -> None:
    row = graded["rows"][case]
    got = scores(row)
    for p in PARTS:
        if p in full:
            assert got[p] == FULL[p], p
        elif p in partial:
            assert 0.0 < got[p] < FULL[p], p
        else:
            assert got[p] < FULL[p], p
    assert "first wrong" in row["message"] and words in row["message"]


@pytest.mark.parametrize(
    ("case", "kept", "words"),
    [
        ("hang", ["minimum"], "did not return within 1.5 s"),
        ("exits", ["centre", "offsets"], "exited with code 3"),
        ("crash", [], "crashed (signal SIGSEGV)"),
        ("syntax", [], "syntax error at line"),
        ("imports", [], "imports the lab's reference solution (lab.analysis.load_limits"),
        ("escapes", ["minimum"], "writes outside its folder"),
        ("template", [], "NotImplementedError"),
    ],
)
def test_a_part_that_fails_to_run_scores_zero_with_the_reason_and_the_others_are_graded(
    graded: dict, case: str, kept: list[str], words: str
) -> None:
    row = graded["rows"][case]
    got = scores(row)
    assert {p for p in PARTS if got[p] == FULL[p]} == set(kept)
    assert {p for p in PARTS if got[p] == 0.0} == set(PARTS) - set(kept)
    assert words in row["message"]


def test_a_write_outside_its_folder_did_not_happen(graded: dict) -> None:
    assert not (graded["folder"] / "escaped.txt").exists()


def test_gradescope_results_per_submission(graded: dict) -> None:
    gs: Path = graded["gradescope"]
    assert sorted(p.stem for p in gs.glob("*.json")) == sorted(STUDENTS)
    for name, row in graded["rows"].items():
        res = json.loads((gs / f"{name}.json").read_text())
        assert res["score"] == pytest.approx(float(row["total"]))
        tests = res["tests"]
        assert [t["name"].split(":")[0] for t in tests] == PARTS
        for t in tests:
            assert set(t) >= {"name", "score", "max_score", "output"}
            assert t["max_score"] == FULL[t["name"].split(":")[0]]
            assert t["status"] == ("passed" if t["score"] == t["max_score"] else "failed")
        assert sum(t["score"] for t in tests) == pytest.approx(res["score"])


def test_no_message_quotes_the_reference_solution(graded: dict) -> None:
    lines = [ln.strip() for ln in S.SOLUTION.read_text().splitlines()]
    code = [ln for ln in lines if len(ln) > 12 and not ln.startswith(('"', "#"))]
    for row in graded["rows"].values():
        assert not any(c in row["message"] for c in code)


@pytest.mark.slow  # a Dask cluster starts: about 8 s on two cores
def test_on_a_dask_cluster_a_class_gets_the_same_grades(graded: dict) -> None:
    """``--scheduler``: the same folder's correct, mistaken and crashing submissions graded
    on a local Dask cluster (one worker process) give the local run's scores and words."""
    from distributed import LocalCluster

    from lab.control.isolation import Limits
    from lab.exercises.gradebook import grade_folder

    folder = graded["root"] / "dask"
    S.write(folder, ["correct", "crash"], (graded["root"] / "template.py").read_text())
    with LocalCluster(
        n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None
    ) as cluster:
        remote = grade_folder(folder, "hover-limits", Limits(load=1.5, reuse=False),
                              scheduler=cluster)  # fmt: skip
    rows = graded["rows"]
    assert sorted(g.student for g in remote) == ["correct", "crash"]
    for g in remote:
        assert {p.name: p.score for p in g.grade.parts} == scores(rows[g.student])
        assert g.grade.message == rows[g.student]["message"]
