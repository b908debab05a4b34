"""Every stack's 2 s flight reproduces the numbers stored before the controller interface.

The data (``data/reference_flights.json``) was written by ``reference_flights.py`` from the
lab before its controllers were rewritten through :mod:`lab.control.interface`; a refactor
that keeps the arithmetic keeps these numbers. The tolerance allows rounding-level changes
only: a reordered floating-point sum moves a flight by about 1e-16 relative per step, which
2 s of a stable closed loop leaves far below 1e-9 of each series' magnitude, while any
change of a gain, a sign or an order of updates moves them by 1e-4 or more.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.sim.reference_flights import DATA, compute

STORED = json.loads(DATA.read_text())


@pytest.fixture(scope="module")
def flown() -> dict:
    return compute()


@pytest.mark.parametrize("stack", sorted(STORED))
def test_the_flight_matches_its_stored_numbers(stack, flown):
    for key, want in STORED[stack].items():
        got = np.asarray(flown[stack][key])
        want = np.asarray(want)
        scale = max(float(np.max(np.abs(want), initial=0.0)), 1e-3)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * scale, err_msg=f"{stack} {key}")


def test_the_stored_flights_did_something():
    for stack, data in STORED.items():
        moved = np.abs(np.asarray(data["final_state"][:3]) - [0.0, 0.0, 1.0])
        assert np.max(moved) > 0.05, stack
