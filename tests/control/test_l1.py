"""Proof that the L1 block adapts (an L1 controller can silently never adapt).

The SISO harness flies one axis against an exact discretisation of the plant
y = M(s)(u + sigma), the structure the thesis assumes (6.1-6.3).
"""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np
import pytest

from lab.control.l1 import (
    L1AxisParams,
    filter_state_space,
    l1_axis_step,
    new_l1_state,
    pack_l1_axis,
)
from lab.model.errors import ParameterError
from lab.sim.flight import simulate
from lab.sim.scenario_file import load_scenario
from tests.tolerance import roundoff

T = 1.0 / 70.0


def fly_axis(p: L1AxisParams, sigma, r, n: int, plant_pole: float | None = None):
    """Run one L1 axis against y_dot = -a y + a (u + sigma(k)); return y, u, sigma_hat, y_tilde."""
    a = p.m if plant_pole is None else plant_pole
    phi = math.exp(-a * T)
    P, S = pack_l1_axis(p, T), new_l1_state(1)[0]
    y = 0.0
    out = np.zeros((n, 4))
    for k in range(n):
        u = l1_axis_step(P, S, r(k), y)
        out[k] = y, u, S["sigma_hat"], S["y_tilde"]
        y = phi * y + (1 - phi) * (u + sigma(k))  # exact ZOH of the plant
    return out


@pytest.mark.parametrize("law", ["projection", "piecewise"])
def test_sigma_hat_cancels_a_step_disturbance_and_the_output_returns(law):
    p = L1AxisParams(omega_c=1.8, m=2.1, law=law, filter_order=3)
    n = int(30 / T)
    k_on = int(5 / T)
    out = fly_axis(p, lambda k: 0.8 if k >= k_on else 0.0, lambda k: 1.0, n)
    late = slice(int(25 / T), n)
    # the sampled law (6.7) lags the disturbance by one sample: it converges to e^{-mT} sigma
    lag = 1.0 - math.exp(-p.m * T) if law == "piecewise" else 0.0
    # the steady state is exact; 20 s after the step the adaptation transient, whose envelope
    # decays at m / 2, is down to exp(-m / 2 * 20 s) = 8e-10 of the step (factor 10 for its
    # amplitude)
    tol = 10.0 * 0.8 * math.exp(-p.m / 2 * 20.0)
    np.testing.assert_allclose(out[late, 2], 0.8 * (1 - lag), rtol=0, atol=tol)
    np.testing.assert_allclose(out[late, 0], 1.0 + 0.8 * lag, rtol=0, atol=tol)
    np.testing.assert_allclose(out[late, 1], 1.0 - 0.8 * (1 - lag), rtol=0, atol=tol)
    # and it really was disturbed in between
    assert np.max(np.abs(out[k_on : k_on + int(3 / T), 0] - 1.0)) > 0.05


def test_plant_equal_to_predictor_follows_M_times_C():
    p = L1AxisParams(omega_c=1.6, m=2.85, filter_order=1)
    n = int(8 / T)
    r = np.ones(n)
    r[0] = 0.0
    out = fly_axis(p, lambda k: 0.0, lambda k: r[k], n)
    M = ct.tf([p.m], [1, p.m])
    A, B, C = filter_state_space(p.omega_c, 1)
    Cs = ct.ss(A, B.reshape(-1, 1), C.reshape(1, -1), 0)
    # in state space: a discrete transfer function's polynomial with two poles near z = 1
    # would itself be off by 1e-13
    cascade = ct.c2d(ct.ss(M), T, "zoh") * ct.c2d(Cs, T, "zoh")
    y_ref = ct.forced_response(cascade, np.arange(n) * T, r).outputs
    np.testing.assert_allclose(out[:, 0], y_ref, rtol=0, atol=roundoff(1.0, n))
    # y_hat - y cancels to round-off of the unit signals: sigma_hat stays at that level
    assert np.max(np.abs(out[:, 2])) <= roundoff(1.0, n) * p.Gamma * T
    # and what it follows ends at 1: M(0) C(0) = 1; the discrete DC gain C (I - A)^-1 B
    # divides by 1 - z for poles z near 1, which magnifies round-off by 1 / (1 - z)
    z_max = math.exp(-min(p.m, p.omega_c) * T)
    rel = roundoff(1.0, 16, condition=1.0 / (1.0 - z_max))
    assert float(ct.dcgain(cascade)) == pytest.approx(1.0, rel=rel, abs=0)


def test_projection_keeps_sigma_hat_within_its_bound():
    p = L1AxisParams(sigma_max=5.0, Gamma=5000.0, epsilon=0.1)
    out = fly_axis(p, lambda k: 50.0, lambda k: 0.0, int(10 / T))
    assert np.max(np.abs(out[:, 2])) <= 5.0  # clamped to the bound exactly
    assert np.max(np.abs(out[:, 2])) > 4.5  # it pushes against the bound


def test_piecewise_law_drives_the_prediction_error_to_zero_with_the_sample_time():
    """After one sample |y_tilde| = (1 - e^{-mT}) |sigma|: zero in the limit T -> 0."""
    global T
    errors = []
    for rate in (70.0, 700.0):
        T_saved, T = T, 1.0 / rate
        try:
            p = L1AxisParams(law="piecewise", omega_c=1.1, m=0.9, filter_order=1)
            out = fly_axis(p, lambda k: 0.3, lambda k: 1.0, int(5 / T))
            expected = (1.0 - math.exp(-p.m * T)) * 0.3
            # y_tilde = y_hat - y cancels signals of size |y| <= 1.3
            tol = roundoff(np.max(np.abs(out[:, 0])), 16)
            np.testing.assert_allclose(np.abs(out[2:, 3]), expected, rtol=0, atol=tol)
            errors.append(np.max(np.abs(out[2:, 3])))
        finally:
            T = T_saved
    assert errors[1] < errors[0] / 9.0


@pytest.mark.parametrize("order", [1, 3])
def test_discrete_filter_matches_the_continuous_step_response(order):
    p = L1AxisParams(omega_c=1.8, filter_order=order)
    P, S = pack_l1_axis(p, T), new_l1_state(1)[0]
    l1_axis_step(P, S, 0.0, 0.0)
    u = np.array([l1_axis_step(P, S, 1.0, S["y_hat"]) for _ in range(600)])
    A, B, C = filter_state_space(p.omega_c, order)
    Cs = ct.ss(A, B.reshape(-1, 1), C.reshape(1, -1), 0)
    _, y = ct.step_response(Cs, np.arange(600) * T)
    np.testing.assert_allclose(u, y, rtol=0, atol=roundoff(1.0, 600))  # 600 steps of size 1
    assert ct.dcgain(Cs) == pytest.approx(1.0, rel=roundoff(1.0, 16), abs=0)


@pytest.mark.parametrize(
    ("kwargs", "name", "words"),
    [
        ({"omega_c": 0.0}, "l1.omega_c", "cutoff"),
        ({"m": -2.0}, "l1.m", "stable"),
        ({"Gamma": 0.0}, "l1.Gamma", "adaptation rate"),
        ({"sigma_max": -1.0}, "l1.sigma_max", "projection bound"),
        ({"filter_order": 2}, "l1.filter_order", "orders are 1 and 3"),
        ({"law": "gradient"}, "l1.law", "choose"),
        ({"omega_c": float("nan")}, "l1.omega_c", "finite"),
    ],
)
def test_bad_l1_parameters_are_named(kwargs, name, words):
    with pytest.raises(ParameterError) as info:
        L1AxisParams(**kwargs)
    assert info.value.name == name and words in str(info.value)


@pytest.mark.parametrize("controller", ["l1_position", "l1_velocity", "l1_attitude"])
def test_each_architecture_beats_the_baseline_after_the_clamp(controller):
    """63 g attached 0.17 m out on the aft-right leg at t = 2 s; mean error over 20 s."""
    sc = load_scenario("hover-disturbance-baseline")
    base = simulate(sc).mean_position_error(2.0, 22.0)
    res = simulate(dataclasses.replace(sc, controller=controller))
    assert res.completed
    err = res.mean_position_error(2.0, 22.0)
    assert err < 0.5 * base, (err, base)
    # sigma_hat moved to compensate the disturbance: its mean over the clamped hover (x, y)
    # lies far outside the mean it has without the clamp (sensor noise alone makes single
    # samples of sigma_hat large, so a threshold on samples proves nothing)
    calm = simulate(dataclasses.replace(sc, controller=controller, events=()))
    shift = np.linalg.norm(res.signals[res.t > 10, :2].mean(axis=0))
    assert shift > 10.0 * np.linalg.norm(calm.signals[calm.t > 10, :2].mean(axis=0))


def test_the_stability_bound_of_the_sampled_adaptation_is_real():
    from lab.control.l1 import max_stable_gamma

    bound = max_stable_gamma(2.1, T)
    assert bound > 1000.0  # the thesis's Gamma = 1000 at 70 Hz is inside it
    with pytest.raises(ParameterError, match="too large for the L1 loop rate"):
        pack_l1_axis(L1AxisParams(Gamma=1.01 * bound), T)
    # just inside the bound sigma_hat stays bounded; beyond it (projection off) it would grow
    ok = fly_axis(
        L1AxisParams(Gamma=0.95 * bound, sigma_max=1e9), lambda k: 0.5, lambda k: 0.0, 2000
    )
    assert np.all(np.isfinite(ok)) and np.max(np.abs(ok[-200:, 2])) < 1.0


@pytest.mark.parametrize(
    ("theta", "y", "expected"),
    [
        # inside the set: f = ((1.1)(0.25) - 1) / 0.1 = -7.25 < 0, Proj = y
        (0.5, 2.0, 2.0),
        # in the boundary layer, pushing out: f = (1.1 (0.9409) - 1) / 0.1 = 0.3499,
        # Proj = y (1 - f) = 2 (0.6501) = 1.3002
        (0.97, 2.0, 1.3002),
        # the same point pushing back in (grad f . y < 0): Proj = y
        (0.97, -2.0, -2.0),
        # on the bound (f = (1.1 - 1)/0.1 = 1): the outward component is removed
        (1.0, 2.0, 0.0),
        # the mirror image at -0.97 pushing out (y < 0): -2 (0.6501)
        (-0.97, -2.0, -1.3002),
    ],
)
def test_projection_operator_against_hand_computed_values(theta, y, expected):
    """Proj(theta, y) of eqs. 6.5-6.6 with theta_max = 1, epsilon = 0.1."""
    from lab.control.l1 import projection

    assert projection(theta, y, 1.0, 0.1) == pytest.approx(expected, abs=1e-12)
