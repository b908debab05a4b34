"""The compiled loop against invariants: torque-free motion and free fall over whole flights."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from lab.model.dynamics import G_EARTH, kinetic_energy, momenta_inertial
from lab.model.mass_properties import MassProperties
from lab.sim.flight import Flight, simulate
from lab.sim.reference import Hold
from lab.sim.scenario import FlightVolume, InitialState, Scenario
from lab.sim.sensors import SensorParams
from tests.tolerance import assert_close, rk4_energy_error, rk4_error, roundoff

FAR = FlightVolume(ground_z=-1e6, xy_max=1e6, z_max=1e6, speed_max=1e3, rate_max=1e3)


def full_offset_body() -> MassProperties:
    R = Rotation.from_euler("xyz", [0.3, -0.2, 0.4]).as_matrix()
    J_cg = R @ np.diag([2.3e-3, 3.0e-3, 4.9e-3]) @ R.T
    return MassProperties.from_cg_inertia(0.49, (0.02, -0.03, -0.015), J_cg)


def drift_tolerance(
    mp: MassProperties, thrust: float, duration: float, height: float, theta: float = 0.0
) -> np.ndarray:
    """Round-off bound (12) on how far a state that is exact to follow drifts in a flight.

    Each step's derivative is exact up to the round-off of its terms, M^-1 (gravity wrench
    + rotor wrench); those errors add up over the flight: rates over T, angles over T^2, the
    tilt they leave moves the vehicle through g. ``height`` is the largest |r_I| reached.
    """
    r = np.linalg.norm(mp.r_off)
    terms = mp.m * G_EARTH * np.array([1, 1, 1, r, r, r]) + thrust * np.array(
        [1, 1, 1, 0.19, 0.19, 0.016]
    )
    accel = np.abs(np.linalg.inv(mp.mass_matrix())) @ terms
    T, steps = duration, round(duration * 1000.0)
    rates = T * roundoff(accel[3:].max(), 64)
    angles = T * rates / np.cos(theta)
    velocity = T * roundoff(accel[:3].max(), 64) + G_EARTH * T * angles
    position = roundoff(height, 4 * steps) + T * velocity
    return np.repeat([position, angles, velocity, rates], 3)


def motors_scenario(airframe, mass, duration, gravity, initial, forces=(0, 0, 0, 0)):
    return Scenario(
        airframe=airframe,
        truth_mass=mass,
        controller="motors",
        fixed_forces=forces,
        reference=Hold((0.0, 0.0, 5.0)),
        duration=duration,
        gravity=gravity,
        initial=initial,
        sensor=SensorParams.noiseless(),
        volume=FAR,
    )


def test_torque_free_motion_conserves_energy_and_momenta_for_10_s(ardrone_no_drag):
    mp = full_offset_body()
    init = InitialState((0.0, 0.0, 5.0), (0.05, -0.04, 0.3), (0.4, -0.2, 0.1), (0.3, -0.2, 4.0))
    sc = motors_scenario(ardrone_no_drag, mp, 10.0, 0.0, init)
    res = simulate(sc, check_hover=False)
    assert res.completed, res.stop_reason
    x0 = res.x[0]
    T0 = kinetic_energy(x0, mp)
    p0, h0 = momenta_inertial(x0, mp)
    T = np.array([kinetic_energy(x, mp) for x in res.x])
    P = np.array([momenta_inertial(x, mp)[0] for x in res.x])
    H = np.array([momenta_inertial(x, mp)[1] for x in res.x])
    # RK4's global error at the fastest body rate: (omega h)^4 omega T for the momenta (the
    # phase of the motion), one order more for the energy (its amplitude); a second-order
    # integrator misses both by orders of magnitude, a wrong gyroscopic term by far more
    omega, h = np.max(np.linalg.norm(res.x[:, 9:12], axis=1)), 1.0 / sc.rates.dynamics
    assert np.max(np.abs(T - T0)) / T0 < rk4_energy_error(omega, h, 10.0)
    tol = rk4_error(omega, h, 10.0)
    assert np.max(np.linalg.norm(P - p0, axis=1)) / np.linalg.norm(p0) < tol
    assert np.max(np.linalg.norm(H - h0, axis=1)) / np.linalg.norm(h0) < tol
    # it really tumbles: body rates change direction (full J, offset CG)
    assert np.ptp(res.x[:, 9]) > 0.1


@pytest.mark.parametrize("euler", [(0.0, 0.0, 0.0), (0.6, -0.4, 2.0), (-1.0, 0.9, -0.5)])
def test_free_fall_in_the_loop_follows_the_closed_form(ardrone_no_drag, euler):
    mp = full_offset_body()
    init = InitialState((1.0, -2.0, 50.0), euler)
    sc = motors_scenario(ardrone_no_drag, mp, 2.0, G_EARTH, init)
    res = simulate(sc, check_hover=False)
    t = res.t
    # RK4 integrates a constant acceleration exactly: only round-off is left
    tol = drift_tolerance(mp, 0.0, 2.0, 50.0, theta=euler[1])
    expected = np.zeros((len(t), 12))
    expected[:, :6] = [1.0, -2.0, 50.0, *euler]
    expected[:, 2] -= 0.5 * G_EARTH * t**2
    for k in (0, 1, 2, 3, 4, 5, 9, 10, 11):  # v_B changes with the attitude: not compared
        assert_close(res.x[:, k], expected[:, k], tol[k], f"state {k}")


def test_eq_4_48_forces_hold_an_offset_cg_vehicle_still_in_the_loop(ardrone_no_drag):
    from lab.model.equilibrium import hover_trim

    mp = full_offset_body()
    trim = hover_trim(mp, ardrone_no_drag.rotor)
    init = InitialState((0.0, 0.0, 2.0), (0.0, 0.0, 0.8))
    res = simulate(
        motors_scenario(ardrone_no_drag, mp, 3.0, G_EARTH, init, tuple(trim.forces)),
        check_hover=False,
    )
    assert res.completed
    tol = drift_tolerance(mp, float(np.sum(trim.forces)), 3.0, 2.0)
    assert_close(res.final_state, [0, 0, 2.0, 0, 0, 0.8, 0, 0, 0, 0, 0, 0], tol, "final state")


def test_ground_impact_stops_the_flight_with_a_reason(ardrone):
    init = InitialState((0.0, 0.0, 1.0))
    sc = dataclasses.replace(
        motors_scenario(ardrone, ardrone.mass, 5.0, G_EARTH, init), volume=FlightVolume()
    )
    res = simulate(sc, check_hover=False)
    assert res.stop_code == 1 and "ground impact" in res.stop_reason
    # it fell 1 m level (CG at the centre), against the linear drag d_z on v_z:
    # z(t) = 1 - (g / k) (t - (1 - exp(-k t)) / k), k = d_z / m; the check after each
    # 1 ms step stops it within one step of the impact
    k = ardrone.drag_B[2] / ardrone.mass.m
    t_hit = brentq(lambda t: 1.0 - G_EARTH / k * (t - (1.0 - np.exp(-k * t)) / k), 0.1, 1.0)
    assert 0.0 <= res.t_final - t_hit <= 1.0 / sc.rates.dynamics + 1e-12
    assert np.all(np.isfinite(res.final_state))


def test_flipping_over_stops_at_the_euler_singularity(ardrone):
    init = InitialState((0.0, 0.0, 5.0))
    sc = dataclasses.replace(
        motors_scenario(ardrone, ardrone.mass, 5.0, G_EARTH, init, (2.0, 1.0, 0.1, 1.0)),
        volume=FlightVolume(),
    )
    res = simulate(sc, check_hover=False)
    assert res.stop_code == 2 and "singularity" in res.stop_reason
    assert abs(res.final_state[4]) > np.radians(80)


def test_leaving_the_net_and_diverging_stop_with_reasons(ardrone):
    init = InitialState((0.0, 0.0, 5.0), velocity_B=(8.0, 0.0, 0.0))
    base = motors_scenario(ardrone, ardrone.mass, 5.0, 0.0, init)
    res = simulate(dataclasses.replace(base, volume=FlightVolume(xy_max=3.0)), check_hover=False)
    assert res.stop_code == 5 and "flight volume" in res.stop_reason
    fast = dataclasses.replace(base, initial=InitialState((0, 0, 5.0), velocity_B=(80.0, 0, 0)))
    res = simulate(dataclasses.replace(fast, volume=FlightVolume()), check_hover=False)
    assert res.stop_code == 4 and "divergence" in res.stop_reason


def test_a_flight_in_chunks_equals_the_flight_in_one_go(ardrone):
    from lab.sim.reference import Steps

    sc = Scenario(reference=Steps((0, 0, 1), (1.0,), ((0.5, -0.5, 1.2),)), duration=3.0, seed=7)
    whole = simulate(sc)
    f = Flight(sc)
    while f.running:
        f.advance(0.0173)
    chunked = f.result()
    assert np.array_equal(whole.x, chunked.x)
    assert np.array_equal(whole.meas, chunked.meas)
    assert np.array_equal(whole.cmd, chunked.cmd)
    assert np.array_equal(whole.final_state, chunked.final_state)
