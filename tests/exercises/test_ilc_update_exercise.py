"""The ILC-update exercise graded through ``l1lab grade``: the reference solution to full
marks, each known mistake loses its part and is named by its idea, the template scores
zero; the recorded iterations are the lab's learner's, and its corrections exceed the
bounded part's bound (so that part tests the bounded problem)."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from lab.exercises import ilc_update as E
from tests.exercises.submissions import graded_class

SOLUTION = Path(E.__file__).parent / "solutions" / "ilc_update.py"
MISTAKES = {
    "no_predict": ("    p_pred = p + w  #", "    p_pred = p  #"),
    "no_fdu": ("d_hat + k * (E - F_DU - d_hat)", "d_hat + k * (E - d_hat)"),
    "clipped": (
        '    return lsq_linear(A, b, bounds=(-bound, bound), method="bvls", tol=1e-12).x\n',
        "    return np.clip(du, -bound, bound)\n",
    ),
}
POINTS = {"kalman": 4.0, "unbounded": 3.0, "bounded": 3.0}


@pytest.fixture(scope="module")
def rows(tmp_path_factory: pytest.TempPathFactory) -> dict:
    return graded_class(tmp_path_factory.mktemp("ilc"), "ilc-update", SOLUTION, MISTAKES)


def test_the_reference_scores_full_marks_and_the_template_zero(rows: dict) -> None:
    r = rows["correct"]
    assert [float(r[p]) for p in POINTS] == list(POINTS.values()), r
    assert float(rows["template"]["total"]) == 0.0


@pytest.mark.parametrize(
    ("case", "part", "words"),
    [
        ("no_predict", "kalman", "skip the random walk's prediction"),
        ("no_fdu", "kalman", "leaves out the correction's modelled effect"),
        ("clipped", "bounded", "clipped to the bound"),
    ],
)
def test_each_mistake_loses_its_part_only_and_is_named(
    rows: dict, case: str, part: str, words: str
) -> None:
    r = rows[case]
    for p, points in POINTS.items():
        assert (float(r[p]) < points) == (p == part), (p, r)
    assert "first wrong: iteration" in r["message"] and words in r["message"], r["message"]


def test_the_record_is_the_labs_learner_and_the_bound_is_active() -> None:
    rec = E._record()
    assert len(rec) == E.ITERATIONS
    # the variance falls towards the fixed point of p = (1 - k)(p + w) with the steady gain
    # k_inf of docs/ilc.md §2, i.e. p_inf = (1 - k_inf) w / k_inf
    prm = E._learner().params
    k_inf = prm.steady_state_gain
    p_inf = (1.0 - k_inf) * prm.w / k_inf
    ps = [r["p_next"] for r in rec]
    assert all(a > b for a, b in itertools.pairwise(ps))
    assert ps[-1] == pytest.approx(p_inf, rel=0.05)
    assert all(np.max(np.abs(r["du_next"])) > E.BOUND for r in rec)
    # the bounded optimum is feasible and no worse than the clipped unbounded correction
    for sample, best, r in zip(E.inputs("bounded"), E._optimum("bounded"), rec, strict=True):
        assert np.max(np.abs(best)) <= E.BOUND * (1 + 1e-9)
        clipped = np.clip(r["du_next"], -E.BOUND, E.BOUND)
        assert E.cost(sample, best) <= E.cost(sample, clipped)


RACE = """
import sys, threading
import numpy as np
from lab.exercises import ilc_update as E
alone = E._record.__wrapped__()
sys.setswitchinterval(1e-6)  # switch threads often, as a loaded machine does
made = []
for _ in range(10):
    start = threading.Barrier(4)
    def record():
        start.wait()
        made.append(E._record.__wrapped__())
    threads = [threading.Thread(target=record) for _ in range(4)]
    [t.start() for t in threads]
    [t.join() for t in threads]
differ = sum(any(not np.array_equal(r[j][k], alone[j][k]) for j in range(len(alone))
                 for k in alone[j]) for r in made)
print(len(made), differ)
"""


def test_the_record_is_the_same_when_graders_make_it_at_once() -> None:
    """``l1lab grade`` grades submissions on threads of one process, so the recorded
    iterations may be made by several at once: each must get the record a lone grader
    gets. They once shared the cached learner, and a class's reference solution lost points
    when two recordings interleaved. Run as its own process: in pytest's the threads did not
    interleave enough to show it."""
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", RACE], capture_output=True, text=True, check=True, timeout=300
    ).stdout.split()
    assert out == ["40", "0"], f"{out[1]} of {out[0]} records made at once differ"
