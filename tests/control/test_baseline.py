"""The baseline controller on the nominal vehicle: hover, 1 m steps, signs, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from lab.control.baseline import horizontal_to_attitude
from lab.model.mass_properties import RigidPayload
from lab.sim.events import Attach
from lab.sim.flight import Flight, simulate
from lab.sim.reference import Hold, Steps
from lab.sim.scenario import Scenario
from tests.tolerance import roundoff


def test_baseline_holds_hover():
    res = simulate(Scenario(reference=Hold((0.0, 0.0, 1.0)), duration=10.0, seed=1))
    assert res.completed
    assert res.mean_position_error() < 0.01  # sensor noise only
    assert np.max(res.position_error()) < 0.03


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_baseline_settles_a_1_m_step_without_steady_state_error(axis):
    target = np.array([0.0, 0.0, 1.0])
    target[axis] += 1.0
    sc = Scenario(reference=Steps((0, 0, 1), (1.0,), (tuple(target),)), duration=16.0, seed=2)
    res = simulate(sc)
    assert res.completed
    late = res.t > 12.0
    err = res.x[late, :3] - target
    assert np.max(np.abs(np.mean(err, axis=0))) < 5e-3  # no steady-state error
    assert np.max(np.abs(err)) < 0.03
    # it actually moved: halfway there within 3 s
    assert res.x[np.searchsorted(res.t, 4.0), axis] - (1.0 if axis == 2 else 0.0) > 0.5


def test_attitude_command_signs_in_the_lab_frame():
    g = 9.81
    zero = roundoff(1.0, 4)  # a rotation of tilts of size <= 1 by cos/sin(psi): zero up to that
    # +x acceleration wanted: pitch nose down (positive theta)
    phi, theta = horizontal_to_attitude(1.0, 0.0, g, 0.0, 0.95)
    assert theta > 0 and abs(phi) <= zero
    # +y acceleration wanted: roll must be negative (positive roll tilts the thrust to -y)
    phi, theta = horizontal_to_attitude(0.0, 1.0, g, 0.0, 0.95)
    assert phi < 0 and abs(theta) <= zero
    # yawed 90 degrees, +y_I is forward: pitch, not roll
    phi, theta = horizontal_to_attitude(0.0, 1.0, g, np.pi / 2, 0.95)
    assert theta > 0 and abs(phi) <= zero
    # clamps: huge demands saturate at asin(0.95)
    phi, theta = horizontal_to_attitude(1e3, -1e3, g, 0.0, 0.95)
    assert theta == np.arcsin(0.95) and phi == np.arcsin(0.95)  # the clip, exactly


def test_same_seed_same_flight_other_seed_other_noise():
    sc = Scenario(reference=Steps((0, 0, 1), (1.0,), ((1.0, 0.5, 1.5),)), duration=4.0, seed=11)
    a, b = simulate(sc), simulate(sc)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.meas, b.meas)
    c = simulate(Scenario(reference=sc.reference, duration=4.0, seed=12))
    assert not np.array_equal(a.meas, c.meas)


def test_a_payload_changes_the_truth_but_not_the_controllers_model(ardrone):
    clamp = RigidPayload(0.063, ardrone.leg("aft_right"), name="clamp")
    sc = Scenario(reference=Hold((0, 0, 1)), duration=12.0, events=(Attach(2.0, clamp),), seed=3)
    f = Flight(sc)
    model_before = f.model.copy()
    f.advance(1.0)
    assert f.payloads == () and f.truth_now().m == 0.429
    f.advance(2.0)
    assert f.payloads == ("clamp",) and f.truth_now().m == pytest.approx(
        0.492, rel=roundoff(1, 2), abs=0
    )
    assert np.array_equal(f.model, model_before)
    f.advance()
    res = f.result()
    assert res.completed
    # the clamp makes it sag, the onboard climb-rate integrator recovers the height
    z = res.x[:, 2]
    assert np.min(z[(res.t > 2) & (res.t < 4)]) < 0.99
    assert abs(np.mean(z[res.t > 10]) - 1.0) < 0.01
    # the aft-right CG offset leaves a horizontal error that the PD baseline cannot remove
    xy = res.x[res.t > 8, :2]
    assert np.linalg.norm(np.mean(xy, axis=0)) > 0.05


def test_eqs_7_1_to_7_6_against_hand_computed_values():
    """One measurement and reference worked through eqs. 7.1-7.6 by hand.

    tau_xy = 0.7 s, zeta = 0.707, tau_z = 0.7 s, tau_w = 1.5 s, g = 9.81 m/s^2;
    measured position (0.1, -0.2, 0.9) m, psi = 0.3 rad, velocity (0.2, 0.1, -0.05) m/s;
    desired position (1, 0.5, 1.2) m at rest, psi_des = 0.5 rad.
    """
    from lab.control.baseline import BASELINE_STATE, BaselineParams, baseline_step
    from lab.model.records import records

    g = BaselineParams().kernel()
    state = records(BASELINE_STATE)[0]
    meas = np.array([0.1, -0.2, 0.9, 0.0, 0.0, 0.3, 0.2, 0.1, -0.05, 0.0, 0.0, 0.0])
    ref = np.array([1.0, 0.5, 1.2, 0.0, 0.0, 0.0, 0.5])
    cmd, acc = np.zeros(4), np.zeros(3)
    baseline_step(g, 9.81, state, meas, ref, 1 / 70, cmd, acc)
    # (7.1) x_ddot = 2(0.707)/0.7 (0 - 0.2) + (1 - 0.1)/0.49 = -0.404 + 1.836735 = 1.432735
    # (7.2) y_ddot = 2.02 (0 - 0.1) + (0.5 + 0.2)/0.49 = -0.202 + 1.428571 = 1.226571
    # (7.3) first sample: no acceleration measured yet, T_m = g = 9.81
    # (7.4) [nx, ny] = [0.146048, 0.125032]; rotated by -psi (cos 0.3 = 0.955336,
    #       sin 0.3 = 0.295520): x_b = 0.176475, y_b = 0.076288
    # (7.5) theta = asin(0.176475) = 0.177404, phi = -asin(0.076288) = -0.076362
    # (7.6) r = (0.5 - 0.3)/1.5 = 0.133333, z_dot = (1.2 - 0.9)/0.49 = 0.612245
    np.testing.assert_allclose(cmd, [-0.076362, 0.177404, 0.133333, 0.612245], atol=2e-6)
    # next sample, 1/70 s later: x velocity 0.26, z velocity 0.05 m/s. The acceleration
    # filter (tau 0.05 s): alpha = (1/70)/(0.05 + 1/70) = 0.222222, so r_ddot =
    # 0.222222 (0.06, 0, 0.1) 70 = (0.933333, 0, 1.555556) and
    # T_m = sqrt(0.933333^2 + (9.81 + 1.555556)^2) = 11.403814
    meas[6], meas[8] = 0.26, 0.05
    baseline_step(g, 9.81, state, meas, ref, 1 / 70, cmd, acc)
    np.testing.assert_allclose(acc, [0.933333, 0.0, 1.555556], atol=2e-6)
    # x_ddot = 2.02 (-0.26) + 1.836735 = 1.311535; x_b = (0.955336 (1.311535)
    # + 0.295520 (1.226571)) / 11.403814 = 0.141657 -> theta = 0.142135
    # y_b = (-0.295520 (1.311535) + 0.955336 (1.226571)) / 11.403814 = 0.068767
    # -> phi = -0.068821
    np.testing.assert_allclose(cmd[:2], [-0.068821, 0.142135], atol=2e-6)
