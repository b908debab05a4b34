"""The metrics of thesis 7.2 and 7.5 against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from lab.sim.result import Result
from lab.sim.scenario import Scenario


def _result(errors_xyz: np.ndarray, cmd: np.ndarray, signals: np.ndarray, names) -> Result:
    n = len(errors_xyz)
    x = np.zeros((n, 12))
    x[:, :3] = [0.0, 0.0, 1.0]
    ref = np.zeros((n, 7))
    ref[:, :3] = x[:, :3] + errors_xyz
    z = np.zeros((n, 3))
    return Result(
        scenario=Scenario(), t=np.arange(n) * 0.1, x=x, bob=z, meas=x.copy(), ref=ref, cmd=cmd,
        forces=np.zeros((n, 4)), signals=signals, signal_names=names, stop_code=0,
        stop_reason="completed", t_final=n * 0.1, final_state=x[-1],
    )  # fmt: skip


ERRORS = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 0.0], [1.0, 2.0, 2.0], [0.0, 0.6, 0.8]])


def test_eq_7_7_mean_position_error():
    res = _result(ERRORS, np.zeros((4, 4)), np.zeros((4, 0)), ())
    # |e| = 5, 0, 3, 1: mean 9/4
    assert res.mean_position_error() == pytest.approx(2.25)
    assert res.mean_position_error(0.15) == pytest.approx(2.0)  # samples at 0.2, 0.3 s


def test_eq_7_9_cost_uses_the_l1_input_u():
    names = tuple(f"{n}_{a}" for n in ("sigma_hat", "u") for a in "xyz")
    sig = np.zeros((4, 6))
    sig[:, 3:6] = [[0.0, 0.0, 2.0], [3.0, 4.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    sig[:, 0:3] = 100.0  # sigma_hat must not count
    res = _result(ERRORS, np.full((4, 4), 50.0), sig, names)
    # 3 |e| + |u| = 15 + 2, 0 + 5, 9 + 0, 3 + 1: mean (17 + 5 + 9 + 4) / 4 = 8.75
    assert res.cost() == pytest.approx(8.75)


def test_eq_7_9_cost_of_the_baseline_uses_its_commands():
    cmd = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0], [2.0, 1.0, 2.0, 0.0], [0.0] * 4])
    res = _result(ERRORS, cmd, np.zeros((4, 0)), ())
    # 3 |e| + |cmd| = 15 + 1, 0, 9 + 3, 3: mean 31 / 4
    assert res.cost() == pytest.approx(7.75)
