"""The identified velocity plant A(s) and the L1-norm condition on it (issue: thesis 6.3)."""

from __future__ import annotations

import numpy as np
import pytest

from lab.analysis.l1_closed_loop import VelocityL1Params, analyze_velocity_l1
from lab.analysis.plant_id import identify_velocity_plant
from lab.control.onboard import OnboardParams


@pytest.fixture(scope="module")
def fit_x():
    return identify_velocity_plant(0)


def test_the_fit_describes_the_flown_response(fit_x):
    assert fit_x.rms_residual < 0.01  # better than 1 % of the step
    assert fit_x.rms_residual < fit_x.rms_residual_first_order
    # the DC gain follows from the proportional velocity loop against the linear drag:
    # k = k_d / (k_d + d/m), k_d = 2 zeta / tau_xy = 2.02 1/s, d/m = 0.25 / 0.429 1/s
    k_d = 2 * 0.707 / 0.7
    # a gain is as good as the fit that found it: its RMS residual relative to the step
    assert fit_x.gain == pytest.approx(k_d / (k_d + 0.25 / 0.429), rel=fit_x.rms_residual)
    assert 1.0 < fit_x.omega_n < 20.0 and 0.3 < fit_x.zeta < 1.5


def test_the_fitted_dead_time_is_the_command_link_delay(fit_x):
    """The fitted dead time falls by about the link's 0.1 s when the link has no delay (what
    remains is the attitude lag and the 70 Hz hold). Not exactly: the delay sits inside the
    baseline's velocity loop, so the closed loop's shape changes with it too."""
    assert OnboardParams().command_delay == 0.1
    direct = identify_velocity_plant(0, onboard=OnboardParams(command_delay=0.0))
    # within 20 %: the closed loop around the delay changes its shape too (measured 12 %)
    assert fit_x.delay - direct.delay == pytest.approx(0.1, rel=0.2)
    assert 0.0 <= direct.delay < 0.06


def test_x_and_y_axes_are_alike(fit_x):
    fit_y = identify_velocity_plant(1)
    # the "+" layout is symmetric: the same data up to round-off, fitted by least_squares,
    # which stops when a step changes the parameters by less than xtol = 1e-8 (relative)
    assert (fit_y.omega_n, fit_y.zeta) == pytest.approx((fit_x.omega_n, fit_x.zeta), rel=2e-8)


def test_condition_holds_for_the_thesis_tuning_and_fails_for_a_far_too_high_cutoff(fit_x):
    ok = analyze_velocity_l1(VelocityL1Params(A=fit_x.tf(), omega_c=1.8, m=2.1, K=0.5))
    assert ok.condition_holds and "holds" in ok.verdict
    for v in (ok.G_l1, ok.margin, ok.rho_r, ok.gamma_ratio):
        assert np.isfinite(v)
    bad = analyze_velocity_l1(VelocityL1Params(A=fit_x.tf(), omega_c=200.0, m=2.1, K=0.5))
    assert not bad.condition_holds and "fails" in bad.verdict and "unstable" in bad.verdict
