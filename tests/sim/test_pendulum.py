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

FAR = FlightVolume(ground_z=-1e6, xy_max=1e6, z_max=1e6, speed_max=1e3, rate_max=1e3)


def test_vehicle_and_bob_conserve_momentum_and_energy_without_gravity(ardrone_no_drag):
    """Zero gravity, rotors off, undamped string: the pair is an isolated system."""
    bob = SuspendedPayload(0.05, 0.55, (-0.12, 0.12, -0.04), swing=0.4, damping=0.0)
    sc = Scenario(
        airframe=ardrone_no_drag,
        controller="motors",
        gravity=0.0,
        duration=6.0,
        reference=Hold((0, 0, 5.0)),
        initial=InitialState((0.0, 0.0, 5.0), velocity_B=(0.3, 0.0, 0.2), omega_B=(0.0, 0.0, 0.3)),
        events=(Hang(0.0, bob),),
        sensor=SensorParams.noiseless(),
        volume=FAR,
    )
    f = Flight(sc, check_hover=False)
    mp = sc.truth

    def totals(x):
        v_I = C_IB(*x[3:6]) @ (x[6:9] - np.cross(mp.r_off, x[9:12]) * 0)  # O_B velocity
        p_vehicle = C_IB(*x[3:6]) @ (mp.m * (x[6:9] - np.cross(mp.r_off, x[9:12])))
        p = p_vehicle + bob.mass * x[15:18]
        # string potential: k/2 stretch^2 when taut
        att = x[:3] + C_IB(*x[3:6]) @ bob.attach_B
        stretch = max(np.linalg.norm(x[12:15] - att) - bob.length, 0.0)
        E = kinetic_energy(x[:12], mp) + 0.5 * bob.mass * x[15:18] @ x[15:18]
        E += 0.5 * bob.stiffness * stretch**2
        del v_I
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
    assert worst_p < 1e-9
    assert worst_E / E0 < 1e-4  # RK4 on a stiff string, 1 kHz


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
    assert np.linalg.norm(d) == pytest.approx(bob.length + 0.05 * 9.81 / bob.stiffness, abs=2e-4)
    assert d[2] < -0.54  # straight down


def test_the_baseline_is_pulled_away_and_l1_holds_position(ardrone):
    bob = SuspendedPayload(0.05, 0.55, ardrone.leg("back_left"), swing=0.2)
    sc = Scenario(reference=Hold((0, 0, 1.5)), duration=20.0, events=(Hang(2.0, bob),), seed=4)
    base = simulate(sc).mean_position_error(2, 20)
    l1 = simulate(dataclasses.replace(sc, controller="l1_velocity")).mean_position_error(2, 20)
    assert l1 < 0.5 * base
