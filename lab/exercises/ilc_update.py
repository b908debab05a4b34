"""Exercise ``ilc-update``: the learning law of L1-ILC (thesis 7.4, docs/ilc.md §2-§3),
graded on recorded iterations.

The student writes two functions of numpy arrays (one axis)::

    kalman_step(d_hat, p, E, F_DU, w, mv) -> (d_hat_next, p_next)
    next_correction(F, d_hat, s, D, alpha, bound) -> DU

``kalman_step``: the disturbance estimate after the run that gave the error record ``E``
[m] with the correction's modelled effect ``F_DU`` = F DU_j [m]: the random walk's
prediction (p + w), the gain k = p / (p + mv) and the update of d_hat and p (all
covariances scalar multiples of I). ``next_correction``: DU_{j+1} = argmin ||S (F DU +
d_hat)||^2 + alpha ||D DU||^2 with |DU| <= bound (``s`` the diagonal of S, 0 in the
lead-in; ``bound`` may be inf).

The iterations are recorded from the lab's own learner (:class:`lab.control.ilc.LiftedILC`,
the x axis of the ILC lesson's L1 model) learning a repeated disturbance on the lifted model
``E_j = F DU_j + d_j + v_j`` (a random walk d_j, noise v_j): each sample is the learner's
state at one iteration. Parts: ``kalman`` (d_hat and p at each iteration), ``unbounded``
(DU with no bound: the one minimiser) and ``bounded`` (DU with the bound active: within the
bound, and its cost the optimum's; any minimiser counts).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from lab.exercises.core import Part
from lab.exercises.sandbox import student_call

NAME = "ilc-update"
LESSON = "ilc-update-exercise"
FUNCTIONS = ("kalman_step", "next_correction")
FORBIDDEN = ("lab.control.ilc", "lab.exercises.solutions", "lab.lessons.experiments.ilc")
PARTS = (
    Part("kalman", "the disturbance estimate's Kalman step (docs/ilc.md §2)", 4.0),
    Part("unbounded", "the next correction with no bound (the least squares)", 3.0),
    Part("bounded", "the next correction within its bound (the box-constrained optimum)", 3.0),
)
#: the record: samples per axis, iterations recorded
N, ITERATIONS = 40, 8
#: how close an answer must be [-]: the estimate and DU (relative to their size), the cost
RTOL, COST_RTOL = 1e-8, 1e-7
#: the bounded part's bound [m] (the recorded corrections exceed it)
BOUND = 0.05


def new_learner() -> Any:
    """A new learner of the lab's: the x axis's L1 reference model of the ILC lesson
    (docs/ilc.md §4), nothing learned yet."""
    from lab.control.architectures import L1Config, default_axes
    from lab.control.ilc import ILCParams, LiftedILC
    from lab.control.ilc_models import l1_reference_model

    ax = default_axes("velocity")[0]
    model = l1_reference_model(ax.m, L1Config("velocity").K[0], ax.omega_c, ax.filter_order)
    params = ILCParams(lead_in=0.2, bound=math.inf)
    return LiftedILC([model] * 3, N, params)


@functools.cache
def _learner() -> Any:
    """The lab's learner, made once and only read (its parameters and matrices): graders on
    threads of one process share it, so nothing learns with it (:func:`_record` learns with
    a learner of its own)."""
    return new_learner()


@functools.cache
def _record() -> tuple[dict[str, Any], ...]:
    """The learner's state before and after each recorded iteration (x axis), learned by a
    learner of its own: two graders recording at once must not learn with one."""
    ilc = new_learner()
    prm = ilc.params
    F = ilc.lifted(0)
    rng = np.random.default_rng(74)
    t = ilc.output_times
    d = 0.3 * np.sin(2.0 * math.pi * t / t[-1]) * np.exp(-t)  # the repeated disturbance
    ilc.reset()
    out = []
    for _ in range(ITERATIONS):
        d = d + rng.normal(0.0, math.sqrt(prm.w), N)
        du = ilc.correction[:, 0]
        E = F @ du + d + rng.normal(0.0, math.sqrt(prm.mv), N)
        before = {"d_hat": ilc.d_hat[:, 0], "p": float(ilc.variance[0]), "E": E, "F_DU": F @ du}
        du_next = ilc.update(np.column_stack([E, E, E]))[:, 0]
        after = {"d_hat_next": ilc.d_hat[:, 0], "p_next": float(ilc.variance[0])}
        out.append(before | after | {"du_next": du_next})
    return tuple(out)


def _penalty() -> np.ndarray:
    from lab.control.ilc import penalty_matrix

    prm = _learner().params
    return penalty_matrix(prm.penalty, N, prm.Ts)


def inputs(part: str) -> list[list[Any]]:
    """The arguments of each sample (plain lists)."""
    ilc, rec = _learner(), _record()
    prm = ilc.params
    if part == "kalman":
        return [[r["d_hat"].tolist(), r["p"], r["E"].tolist(), r["F_DU"].tolist(), prm.w,
                 prm.mv] for r in rec]  # fmt: skip
    F, D, s = ilc.lifted(0).tolist(), _penalty().tolist(), ilc.weights.tolist()
    bound = math.inf if part == "unbounded" else BOUND
    return [[F, r["d_hat_next"].tolist(), s, D, prm.alpha, bound] for r in rec]


def outputs(module: ModuleType, part: str, given: list[list[Any]], path: Path) -> list[Any]:
    """The student's answers (run in the child): [d_hat..., p] or [DU...]."""
    out = []
    for sample in given:
        args = [np.array(a) if isinstance(a, list) else a for a in sample]
        if part == "kalman":
            value = student_call(path, "kalman_step", module.kalman_step, *args)
            try:
                d_hat, p = value
                row = [*_vector(d_hat, path, "kalman_step"), float(p)]
            except (TypeError, ValueError):
                raise _wrong(path, "kalman_step", value, "(d_hat_next, p_next)") from None
        else:
            value = student_call(path, "next_correction", module.next_correction, *args)
            row = _vector(value, path, "next_correction")
        out.append(row)
    return out


def _vector(value: Any, path: Path, name: str) -> list[float]:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (N,) or not np.all(np.isfinite(v)):
        raise _wrong(path, name, value, f"{N} finite numbers")
    return v.tolist()


def _wrong(path: Path, name: str, value: Any, want: str) -> Exception:
    from lab.control.plugins import ControllerError

    return ControllerError(str(path), None, name, f"returned {value!r:.60}, not {want}")


def cost(sample: list[Any], du: np.ndarray) -> float:
    """||S (F DU + d_hat)||^2 + alpha ||D DU||^2 of docs/ilc.md §3."""
    F, d_hat, s, D, alpha, _ = (np.asarray(a) if isinstance(a, list) else a for a in sample)
    r = s * (F @ du + d_hat)
    return float(r @ r + alpha * np.sum((D @ du) ** 2))


@functools.cache
def _optimum(part: str) -> tuple[np.ndarray, ...]:
    """The optimal correction at each sample of ``part``: with no bound, the lab's learner's
    own (recorded); within the bound, scipy's bounded least squares of the stacked problem."""
    if part == "unbounded":
        return tuple(r["du_next"] for r in _record())
    from scipy.optimize import lsq_linear

    out = []
    for sample in inputs(part):
        F, d_hat, s, D, alpha, bound = (np.asarray(a) if isinstance(a, list) else a
                                        for a in sample)  # fmt: skip
        A = np.vstack([s[:, None] * F, math.sqrt(alpha) * D])
        b = np.concatenate([-s * d_hat, np.zeros(D.shape[0])])
        out.append(lsq_linear(A, b, bounds=(-bound, bound), method="bvls", tol=1e-12).x)
    return tuple(out)


def judge(part: str, given: list[list[Any]], answers: list[Any]) -> tuple[float, str]:
    """The fraction of iterations right and the first wrong one, in words."""
    if len(answers) != len(given):
        return 0.0, f"{len(answers)} answers for {len(given)} iterations"
    right, first = 0, ""
    for j, (sample, yours) in enumerate(zip(given, answers, strict=True)):
        why = _check(part, j, sample, np.asarray(yours, dtype=float))
        if why is None:
            right += 1
        elif not first:
            first = f"first wrong: iteration {j + 1}: {why}"
    n = len(given)
    if right == n:
        return 1.0, f"all {n} iterations right"
    return right / n, f"{right} of {n} iterations right; {first}"


def _check(part: str, j: int, sample: list[Any], y: np.ndarray) -> str | None:
    """Why the answer at iteration ``j`` is wrong, or None."""
    if part == "kalman":
        r = _record()[j]
        want = np.append(r["d_hat_next"], r["p_next"])
        scale = np.append(np.full(N, max(np.max(np.abs(want[:N])), 1e-12)), want[N])
        bad = np.flatnonzero(~(np.abs(y - want) <= RTOL * scale))
        if bad.size == 0:
            return None
        i = int(bad[0])
        what = "p_next" if i == N else f"d_hat_next[{i}]"
        return f"{what}: yours {y[i]:.9g}, the lab's {want[i]:.9g}" + _kalman_hint(sample, y)
    best = _optimum(part)[j]
    bound = sample[5]
    over = np.flatnonzero(np.abs(y) > bound * (1.0 + 1e-9))
    if over.size:
        return f"DU[{int(over[0])}] = {y[int(over[0])]:.6g} m is outside the bound {bound:g} m"
    c_yours, c_best = cost(sample, y), cost(sample, best)
    if c_yours <= c_best * (1.0 + COST_RTOL) + 1e-15:
        return None
    hint = ""
    clipped = np.clip(_optimum("unbounded")[j], -bound, bound)
    if part == "bounded" and np.allclose(y, clipped, rtol=0, atol=1e-10 * bound):
        hint = ": your DU is the unbounded optimum clipped to the bound, which is not the "
        hint += "bounded optimum (the free samples move when others are held at the bound)"
    return f"its cost {c_yours:.9g} is above the optimum's {c_best:.9g}{hint}"


def _kalman_hint(sample: list[Any], y: np.ndarray) -> str:
    """A known mistake of the Kalman step, named by its idea."""
    d_hat, p, E, _, w, mv = (np.asarray(a) if isinstance(a, list) else a for a in sample)
    k_no_predict = p / (p + mv)
    if abs(y[N] - (1.0 - k_no_predict) * p) <= RTOL * abs(y[N]):
        return ": your gain and variance skip the random walk's prediction p + w"
    k = (p + w) / (p + w + mv)
    if np.allclose(y[:N], d_hat + k * (E - d_hat), rtol=RTOL, atol=0.0):
        return ": your innovation leaves out the correction's modelled effect F DU"
    return ""


TEMPLATE = '''"""The learning law of L1-ILC: the disturbance estimate and the next correction.

Exercise ilc-update (thesis 7.4, docs/ilc.md §2-§3). Fill in the two functions, then
    l1lab check {file} --exercise ilc-update
grades them on iterations recorded from the lab's own learner.
"""

import numpy as np  # noqa: F401


def kalman_step(d_hat, p, E, F_DU, w, mv):
    """The Kalman filter of the repeated disturbance after one run: d_hat (N) [m] and its
    variance p [m^2] before the run, the run's error record E (N) [m], the correction's
    modelled effect F_DU = F DU_j (N) [m], the random walk's variance w and the noise's mv
    [m^2]. Returns (d_hat_next, p_next)."""
    # TODO docs/ilc.md §2: predict (the disturbance is a random walk), the gain, the update
    raise NotImplementedError("kalman_step")


def next_correction(F, d_hat, s, D, alpha, bound):
    """DU_{{j+1}} (N) [m] = argmin ||S (F DU + d_hat)||^2 + alpha ||D DU||^2 subject to
    |DU| <= bound (bound may be inf): F (N, N) the lifted matrix, d_hat (N) [m], s (N) the
    diagonal of S, D the penalty matrix, alpha >= 0."""
    # TODO docs/ilc.md §3: the stacked least squares [S F; sqrt(alpha) D] DU = [-S d_hat; 0];
    #      with the bound active, a bounded least squares (scipy.optimize.lsq_linear)
    raise NotImplementedError("next_correction")
'''
