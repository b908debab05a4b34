"""The suspended payload: a real coupled body (own states, string force on the airframe)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lab.model.dynamics import kinetic_energy
from lab.model.pendulum import SuspendedPayload
from lab.model.rotation import C_IB
from lab.sim.events import Hang
from lab.sim.flight import Flight, simulate
from lab.sim.reference import Hold
from lab.sim.scenario import FlightVolume, InitialState, Scenario
from lab.sim.sensors import SensorParams
from tests.tolerance import rk4_error, roundoff

FAR = FlightVolume(ground_z=-1e6, xy_max=1e6, z_max=1e6, speed_max=1e3, rate_max=1e3)


def _isolated_drift(airframe, rate: float) -> tuple[float, float, float]:
    """Zero gravity, rotors off, undamped string: the pair is an isolated system.

    Returns the largest relative drift of the total momentum and of the total energy over
    6 s integrated at ``rate`` [Hz], and the string's frequency sqrt(k / m_bob) [rad/s].
    """
    bob = SuspendedPayload(0.05, 0.55, (-0.12, 0.12, -0.04), swing=0.4, damping=0.0)
    sc = Scenario(
        airframe=airframe,
        controller="motors",
        gravity=0.0,
        duration=6.0,
        reference=Hold((0, 0, 5.0)),
        initial=InitialState((0.0, 0.0, 5.0), velocity_B=(0.3, 0.0, 0.2), omega_B=(0.0, 0.0, 0.3)),
        events=(Hang(0.0, bob),),
        sensor=SensorParams.noiseless(),
        volume=FAR,
    )
    sc = dataclasses.replace(sc, rates=dataclasses.replace(sc.rates, dynamics=rate))
    f = Flight(sc, check_hover=False)
    mp = sc.truth

    def totals(x):
        p_vehicle = C_IB(*x[3:6]) @ (mp.m * (x[6:9] - np.cross(mp.r_off, x[9:12])))
        p = p_vehicle + bob.mass * x[15:18]
        # string potential: k/2 stretch^2 when taut
        att = x[:3] + C_IB(*x[3:6]) @ bob.attach_B
        stretch = max(np.linalg.norm(x[12:15] - att) - bob.length, 0.0)
        E = kinetic_energy(x[:12], mp) + 0.5 * bob.mass * x[15:18] @ x[15:18]
        E += 0.5 * bob.stiffness * stretch**2
        return p, E

    # give the bob a sideways kick so the string goes taut and slack
    f.advance(0.001)
    f.x[15:18] += np.array([0.0, 0.3, 0.1])
    p0, E0 = totals(f.x)
    worst_p, worst_E = 0.0, 0.0
    while f.running:
        f.advance(0.05)
        p, E = totals(f.x)
        worst_p = max(worst_p, np.linalg.norm(p - p0))
        worst_E = max(worst_E, abs(E - E0))
    assert f.stop_code == 0
    return worst_p / np.linalg.norm(p0), worst_E / E0, np.sqrt(bob.stiffness / bob.mass)


def test_vehicle_and_bob_conserve_momentum_and_energy_without_gravity(ardrone_no_drag):
    """Both totals drift only by the integrator's error, and it shrinks with the step.

    The string pulls bob and airframe equally and oppositely, which RK4 keeps exactly; the
    momentum drifts through the 4th-order error of the vehicle's attitude in C_IB (halving
    the step divides it by about 16). The energy sees the string's taut/slack switches, a
    kink in its force across which RK4 is only about second order (measured: 1.8e-6 at
    1 kHz, 4.9e-7 at 2 kHz). Each total must shrink at least at half its order, and stay
    under the RK4 estimate (omega_s h)^4 omega_s T resp. the second-order (omega_s h)^2 for
    the string's frequency omega_s, the fastest motion here.
    """
    p1, E1, omega_s = _isolated_drift(ardrone_no_drag, 1000.0)
    p2, E2, _ = _isolated_drift(ardrone_no_drag, 2000.0)
    h = 1e-3
    floor = roundoff(1.0, 6.0 / h)  # below this round-off, not the step, sets the drift
    assert p1 < rk4_error(omega_s, h, 6.0) and (p1 > 8.0 * p2 or p1 < floor)
    assert E1 < (omega_s * h) ** 2 and (E1 > 2.0 * E2 or E1 < floor)


def test_the_bob_hangs_below_its_leg_stretched_by_its_weight(ardrone):
    bob = SuspendedPayload(0.05, 0.55, ardrone.leg("back_left"))
    sc = Scenario(
        controller="l1_velocity",
        reference=Hold((0, 0, 1.5)),
        duration=15.0,
        events=(Hang(1.0, bob),),
        sensor=SensorParams.noiseless(),
    )
    res = simulate(sc)
    assert res.completed
    x, b = res.x[-1], res.bob[-1]
    att = x[:3] + C_IB(*x[3:6]) @ bob.attach_B
    d = b - att
    stretch = 0.05 * 9.81 / bob.stiffness  # m g / k = 2.7 mm
    # within 2 % of the stretch: the bob still swings a little (the damping acts along the
    # string only) and its centripetal pull changes the stretch by a fraction of a per cent
    assert np.linalg.norm(d) == pytest.approx(bob.length + stretch, abs=0.02 * stretch)
    assert d[2] < -0.54  # straight down


def test_the_baseline_is_pulled_away_and_l1_holds_position(ardrone):
    bob = SuspendedPayload(0.05, 0.55, ardrone.leg("back_left"), swing=0.2)
    sc = Scenario(reference=Hold((0, 0, 1.5)), duration=20.0, events=(Hang(2.0, bob),), seed=4)
    base = simulate(sc).mean_position_error(2, 20)
    l1 = simulate(dataclasses.replace(sc, controller="l1_velocity")).mean_position_error(2, 20)
    assert l1 < 0.5 * base
