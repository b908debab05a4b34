"""At a limit now: commands at the onboard clip and rotors at their thrust limits, read from
what a flight logs (against hand-made samples, and against the vehicle's own response)."""

from __future__ import annotations

import numpy as np
import pytest

from lab.control.onboard import OnboardParams
from lab.sim.flight import simulate
from lab.sim.limits import (
    LIMITS,
    ROTOR_BAND,
    VehicleLimits,
    at_limits,
    command_fractions,
    rotors_at_limit,
)
from lab.sim.reference import Steps
from lab.sim.scenario import Scenario


@pytest.fixture(scope="module")
def limits(ardrone) -> VehicleLimits:
    return VehicleLimits.of(OnboardParams(), ardrone.rotor)


def test_each_limit_is_read_from_its_own_command(limits: VehicleLimits) -> None:
    hover_forces = np.full((1, 4), 0.5 * (limits.F_min + limits.F_max))
    cases = {
        (0.0, 0.0, 0.0, 0.0): (False, False, False),
        (limits.tilt_max, 0.0, 0.0, 0.0): (True, False, False),
        (0.0, -1.2 * limits.tilt_max, 0.0, 0.0): (True, False, False),  # beyond: clipped
        (0.99 * limits.tilt_max, 0.0, 0.0, 0.0): (False, False, False),
        (0.0, 0.0, 0.0, -limits.climb_rate_max): (False, True, False),  # descents too
        (0.0, 0.0, 0.0, 0.99 * limits.climb_rate_max): (False, False, False),
        (0.0, 0.0, 2.0 * limits.yaw_rate_max, 0.0): (False, False, True),
    }
    for cmd, want in cases.items():
        got = at_limits(np.array([cmd]), hover_forces, limits)[0]
        assert tuple(got[:3]) == want, cmd
        assert not got[3]


def test_a_rotor_is_at_its_limit_within_one_percent_of_its_range(limits: VehicleLimits) -> None:
    span = limits.F_max - limits.F_min
    inside = 2.0 * ROTOR_BAND * span
    forces = np.array(
        [
            [limits.F_max, limits.F_min, limits.F_min + inside, limits.F_max - inside],
            [limits.F_max - 0.5 * ROTOR_BAND * span, 1.0, 1.0, 1.0],
        ]
    )
    assert rotors_at_limit(forces, limits).tolist() == [
        [True, True, False, False],
        [True, False, False, False],
    ]
    assert at_limits(np.zeros((2, 4)), forces, limits)[:, LIMITS.index("rotor thrust")].all()


def test_command_fractions_are_signed_fractions_of_the_limits(limits: VehicleLimits) -> None:
    cmd = np.array([[0.1, -0.2, 0.5, -0.25]])
    frac = command_fractions(cmd, limits)[0]
    assert frac == pytest.approx(
        [-0.2 / limits.tilt_max, -0.25 / limits.climb_rate_max, 0.5 / limits.yaw_rate_max]
    )


def test_a_long_climb_pins_the_climb_command_and_the_vehicle_climbs_at_the_limit(
    limits: VehicleLimits,
) -> None:
    """A 5 m step up: the baseline asks for more climb rate than the vehicle takes, so the
    command sits at the clip while the vehicle climbs at climb_rate_max (its own climb-rate
    loop tracks the clipped command), and leaves the clip near the target."""
    sc = Scenario(
        controller="baseline",
        reference=Steps((0.0, 0.0, 1.0), (1.0,), ((0.0, 0.0, 6.0),)),
        duration=14.0,
    )
    res = simulate(sc)
    climb = at_limits(res.cmd, res.forces, limits)[:, LIMITS.index("climb rate")]
    assert not climb[res.t < 1.0].any()  # hovering before the step
    pinned = res.t[climb]
    assert pinned.size > 0 and pinned[-1] - pinned[0] > 3.0  # about 5 m at 1 m/s
    steady = climb & (res.t > pinned[0] + 1.5) & (res.t < pinned[-1] - 0.5)
    vz = res.meas[steady, 8]  # measured inertial climb rate [m/s]
    assert np.median(vz) == pytest.approx(limits.climb_rate_max, rel=0.05)
    assert not climb[res.t > 12.0].any()  # at the target, off the clip
