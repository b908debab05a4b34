"""A fleet's stretch in one compiled call (lab.sim.fleet_kernel): the same flight, bit for
bit, as the chunks flown from Python (``FleetFlight.compiled = False``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

import lab.sim.fleet as fleet_module
from lab.model.downwash import DownwashParams
from lab.sim import kernel as K
from lab.sim.fleet import Fleet, FleetFlight, FleetResult
from lab.sim.fleet_kernel import fma, fma_exact
from lab.sim.reference import Hold, Steps
from lab.sim.scenario_file import load_fleet, load_scenario

SERIES = ("t", "x", "bob", "meas", "ref", "cmd", "forces", "signals", "final_state")


@pytest.fixture
def calls(monkeypatch):
    """How many times the compiled fleet loop was called."""
    count = [0]
    fly = fleet_module.fly_fleet

    def counted(*args):
        count[0] += 1
        return fly(*args)

    monkeypatch.setattr(fleet_module, "fly_fleet", counted)
    return count


def _shortened(fleet: Fleet, duration: float) -> Fleet:
    scenarios = tuple(dataclasses.replace(sc, duration=duration) for sc in fleet.scenarios)
    return dataclasses.replace(fleet, scenarios=scenarios)


def _flown(fleet: Fleet, compiled: bool, pieces: tuple[float, ...] = ()) -> FleetResult:
    flight = FleetFlight(fleet)
    flight.compiled = compiled
    for seconds in pieces:
        flight.advance(seconds)
    flight.advance()
    return flight.result()


def assert_same(a: FleetResult, b: FleetResult) -> None:
    """Every number of the two results equal, bit for bit."""
    for ra, rb in zip(a.results, b.results, strict=True):
        for name in SERIES:
            assert np.array_equal(getattr(ra, name), getattr(rb, name)), name
        same = ("stop_code", "stop_reason", "t_final")
        assert [getattr(ra, k) for k in same] == [getattr(rb, k) for k in same]
    assert (a.stop_code, a.stop_reason, a.collision) == (b.stop_code, b.stop_reason, b.collision)
    assert np.array_equal(a.downwash_t, b.downwash_t)
    assert np.array_equal(a.downwash, b.downwash)
    assert a.min_clearance == b.min_clearance


def test_the_formation_flies_in_one_call_as_the_chunks_from_python(calls):
    fleet = _shortened(load_fleet("formation-stack"), 1.0)
    compiled = _flown(fleet, True)
    assert calls[0] == 1
    python = _flown(fleet, False)
    assert calls[0] == 1
    assert compiled.completed and np.any(compiled.downwash)
    assert_same(compiled, python)


def test_in_pieces_the_compiled_fleet_flies_the_same(calls):
    """Each ``advance`` starts a chunk (the browser app flies a frame at a time)."""
    fleet = _shortened(load_fleet("formation-stack"), 0.8)
    pieces = (0.333, 0.0155, 0.25)
    assert_same(_flown(fleet, True, pieces), _flown(fleet, False, pieces))
    assert calls[0] == 4


def test_without_the_downwash_the_compiled_fleet_flies_the_same(calls):
    stack = _shortened(load_fleet("formation-stack"), 0.5)
    fleet = dataclasses.replace(stack, downwash=DownwashParams(enabled=False))
    compiled = _flown(fleet, True)
    assert calls[0] == 1 and not np.any(compiled.downwash)
    assert_same(compiled, _flown(fleet, False))


@pytest.fixture(scope="module")
def hover():
    return dataclasses.replace(load_scenario("hover-step"), duration=1.5, reference=Hold((0, 0, 2)))


def test_a_collision_in_the_compiled_fleet_is_the_same(calls, hover):
    a = hover
    b = dataclasses.replace(hover, seed=2, reference=Steps((1.0, 0, 2), (0.2,), ((0.0, 0, 2),)))
    fleet = Fleet((a, b), ("alpha", "bravo"))
    compiled = _flown(fleet, True)
    assert calls[0] == 1
    assert compiled.stop_code == K.STOP_COLLISION and compiled.collision == (0, 1)
    assert compiled.results[0].t_final < hover.duration
    assert_same(compiled, _flown(fleet, False))


def test_a_vehicle_that_stops_stops_the_compiled_fleet_the_same(calls, hover):
    net = dataclasses.replace(hover.volume, xy_max=0.5)
    leaving = dataclasses.replace(
        hover, seed=2, volume=net, reference=Steps((0.0, 0.0, 1.0), (0.1,), ((1.0, 0, 1.0),))
    )
    fleet = Fleet((hover, leaving), ("stays", "leaves"))
    compiled = _flown(fleet, True)
    assert calls[0] == 1
    assert compiled.stop_code == K.STOP_VOLUME and "'leaves'" in compiled.stop_reason
    assert compiled.results[0].stop_code == K.STOP_FLEET
    assert_same(compiled, _flown(fleet, False))


def test_a_controller_in_python_keeps_the_chunks_from_python(calls, hover):
    fleet = Fleet((hover,))
    flight = FleetFlight(fleet, compiled=False)
    flight.advance(0.1)
    assert calls[0] == 0 and flight.t == pytest.approx(0.1)


# ------------------------------------------------------------------ the fused multiply-add
@njit
def _compiled_fma(a: float, b: float, c: float) -> float:
    return fma(a, b, c)


def test_the_fused_multiply_add_rounds_once():
    """(1 + 2^-30)^2 - (1 + 2^-29) is exactly 2^-60: a product rounded before the sum loses
    it (0.0), one rounding keeps it, compiled and in Python alike."""
    a, c = 1.0 + 2.0**-30, -(1.0 + 2.0**-29)
    assert a * a + c == 0.0
    assert _compiled_fma(a, a, c) == fma_exact(a, a, c) == 2.0**-60


@settings(max_examples=300, deadline=None)
@given(st.tuples(*[st.floats(-1e150, 1e150, allow_subnormal=False)] * 3))
def test_the_python_fused_multiply_add_is_llvms(abc):
    """The uncompiled path's fma (exact rationals, one rounding) equals LLVM's, bit for bit."""
    assert _compiled_fma(*abc) == fma_exact(*abc)
