"""A batch flown in one parallel call gives every flight bit for bit as flown alone."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lab.control.onboard import OnboardParams
from lab.model.errors import ParameterError
from lab.model.wind import WindParams
from lab.sim import kernel as K
from lab.sim.batch_kernel import fly_batch, fly_batches
from lab.sim.flight import simulate
from lab.sim.result import Result
from lab.sim.scenario import Scenario
from tests.sim.reference_flights import scenarios

#: every array a result logs, and its final state
LOGGED = ("t", "x", "bob", "meas", "ref", "cmd", "forces", "signals", "final_state")


def mixed() -> list[Scenario]:
    """Every stack with a payload, a push and a pendulum (tests/sim/reference_flights.py),
    the fixed motor forces (a shorter flight), other seeds and durations, wind, a jittery
    command link and a flight that falls (it stops early)."""
    stacks = scenarios()
    ref = stacks["l1_velocity"]
    return [
        *stacks.values(),
        dataclasses.replace(stacks["baseline"], seed=8, duration=1.5, events=()),
        dataclasses.replace(ref, seed=9, wind=WindParams(speed=1.5, turbulence="light")),
        dataclasses.replace(ref, onboard=OnboardParams(command_delay=0.03, command_jitter=0.02)),
        Scenario(controller="motors", duration=3.0, fixed_forces=(0.2, 0.2, 0.2, 0.2)),
    ]


def same(a: Result, b: Result) -> None:
    for name in LOGGED:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert (a.stop_code, a.stop_reason, a.t_final) == (b.stop_code, b.stop_reason, b.t_final)
    assert a.signal_names == b.signal_names


@pytest.mark.parametrize("threads", [1, 2])
def test_a_batch_is_bit_identical_to_its_flights_flown_one_by_one(threads):
    scs = mixed()
    alone = [simulate(sc, check_hover=sc.controller != "motors") for sc in scs]
    batch = fly_batch(scs[:-1], threads=threads) + fly_batch([scs[-1]], check_hover=False)
    for a, b in zip(alone, batch, strict=True):
        same(a, b)
    assert alone[-1].stop_code == K.STOP_GROUND  # the falling flight stopped early
    assert not np.array_equal(alone[0].x, alone[5].x)  # the flights differ


def test_a_batch_refuses_a_controller_written_in_python():
    sc = Scenario(controller="parametric", duration=0.1)
    with pytest.raises(ParameterError, match="built-in controllers only"):
        fly_batch([Scenario(duration=0.1), sc])
    assert fly_batch([]) == []


def test_batches_flown_while_the_next_is_set_up_keep_the_order_and_the_bits():
    scs = [dataclasses.replace(s, duration=0.5, events=()) for s in mixed()[:-1]]
    alone = [simulate(sc) for sc in scs]
    for a, b in zip(alone, fly_batches(scs, 3, threads=2), strict=True):
        same(a, b)
