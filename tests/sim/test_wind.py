"""The wind in the loop: its gusts have the Dryden spectrum they claim (variance and break
frequency within the estimators' sampling error), the same seed gives the same gusts,
calm air changes nothing, a steady wind acts as the closed form says, and a windy flight
is the same however it is chunked."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import signal
from scipy.integrate import quad
from scipy.optimize import curve_fit
from scipy.spatial.transform import Rotation
from scipy.special import polygamma, psi

from lab.model.wind import Dryden, WindParams
from lab.sim.flight import Flight, simulate
from lab.sim.reference import Hold, Steps
from lab.sim.scenario import FlightVolume, InitialState, Scenario
from lab.sim.scenario_file import scenario_from_text
from lab.sim.wind import WindStream, steps_per_sample
from tests.tolerance import rk4_error, roundoff

DT = 1e-3  # the dynamics step the lab flies at
EVERY = steps_per_sample(DT)  # steps per gust sample (5: 200 Hz)
H = EVERY * DT  # the gusts' sample period [s]
#: a fast wind makes the gusts' correlation times short (T_u = L_u / V = 1.15 s, T_w =
#: 0.15 s), so that a 6000 s realisation holds thousands of them; the forms scale with V
#: alone. At 200 Hz the sampled spectrum's aliases add under 0.5 % up to 10 break
#: frequencies of w, well inside the estimators' errors
FAST = WindParams(speed=20.0, direction=40.0, turbulence="moderate", altitude=1.0, seed=3)
DURATION = 6000.0
SEGMENT = 2**15  # samples per periodogram (164 s: 140 T_u)
#: how many standard errors an estimate may lie from the truth: for a normal estimator,
#: a chance of 6e-5 per comparison
K_SIGMA = 4.0


def gusts(params: WindParams, seconds: float, chunk: int = 100 * EVERY) -> np.ndarray:
    """u, v, w gust samples [m/s] (n, 3), one per sample period, from the wind a flight
    draws step by step in chunks (each sample is held for EVERY steps)."""
    stream = WindStream(params, DT)
    n = round(seconds / DT)
    parts = [stream.draw(min(chunk, n - k))[::EVERY] for k in range(0, n, chunk)]
    return (np.concatenate(parts) - params.steady_I()) @ params.axes_I().T


@pytest.fixture(scope="module")
def fast_gusts() -> np.ndarray:
    return gusts(FAST, DURATION)


def shape(f: np.ndarray, log_s2: float, log_T: float, first_order: bool) -> np.ndarray:
    """ln of the Dryden one-sided PSD per Hz with variance e^log_s2 and time constant e^log_T."""
    d = Dryden(*(3 * [np.exp(0.5 * log_s2)]), *(3 * [np.exp(log_T)]), V=1.0)
    return np.log(d.psd(f)[:, 0 if first_order else 2])


@pytest.mark.parametrize("axis", [0, 1, 2], ids=["u", "v", "w"])
def test_the_gusts_have_the_variance_they_claim(fast_gusts, axis):
    """The mean square of a stationary Gaussian process over D seconds has the variance
    (1/D) int_0^inf P(f)^2 df (Isserlis, then Parseval), P the one-sided PSD."""
    d = FAST.dryden()
    sigma2 = d.sigmas[axis] ** 2
    fb = d.break_frequencies()[axis] / (2 * np.pi)

    def p2(f):
        return d.psd(np.array([f]))[0, axis] ** 2

    integral = quad(p2, 0, fb)[0] + quad(p2, fb, np.inf, limit=200)[0]
    std = np.sqrt(integral / DURATION)
    measured = np.mean(fast_gusts[:, axis] ** 2)
    assert abs(measured - sigma2) < K_SIGMA * std, (measured, sigma2, std)
    assert std < 0.05 * sigma2  # the check is sharp: a 10 % error in sigma^2 fails it


@pytest.mark.parametrize("axis", [0, 1, 2], ids=["u", "v", "w"])
def test_the_gusts_have_the_break_frequency_they_claim(fast_gusts, axis):
    """Fit the Dryden form (variance and time constant L / V free) to an averaged
    periodogram (Bartlett: K non-overlapping boxcar segments, so each bin is P chi2_2K / 2K,
    the bins independent): ln of a bin has the mean ln P + psi(K) - ln K and the variance
    psi'(K) exactly, which gives the fit its standard errors."""
    d = FAST.dryden()
    T = d.lengths[axis] / d.V
    f, P = signal.welch(
        fast_gusts[:, axis], fs=1 / H, window="boxcar", nperseg=SEGMENT, noverlap=0,
        detrend=False,
    )  # fmt: skip
    K = len(fast_gusts) // SEGMENT
    fb = 1 / (2 * np.pi * T)
    sel = (f > fb / 10) & (f < 10 * fb)
    bias = psi(K) - np.log(K)

    def model(f, log_s2, log_T):
        return shape(f, log_s2, log_T, axis == 0) + bias

    p0 = [np.log(d.sigmas[axis] ** 2) + 0.3, np.log(T) - 0.3]
    sd = np.sqrt(polygamma(1, K))
    est, cov = curve_fit(model, f[sel], np.log(P[sel]), p0=p0, sigma=np.full(sel.sum(), sd),
                         absolute_sigma=True)  # fmt: skip
    se = np.sqrt(np.diag(cov))
    assert abs(est[1] - np.log(T)) < K_SIGMA * se[1], (np.exp(est[1]), T, se[1])
    assert abs(est[0] - 2 * np.log(d.sigmas[axis])) < K_SIGMA * se[0]
    assert se[1] < 0.05  # the break frequency to within a few per cent


def test_the_same_seed_gives_the_same_gusts_and_another_seed_others():
    p = WindParams(speed=2.0, direction=30.0, turbulence="light", seed=5)
    a = WindStream(p, DT).draw(3000)
    b = WindStream(p, DT).draw(3000)
    c = WindStream(dataclasses.replace(p, seed=6), DT).draw(3000)
    assert np.array_equal(a, b)
    assert np.max(np.abs(a - c)) > 0.1
    # the wind's stream is not the sensor's: same seed number, independent numbers
    sensor = np.random.default_rng(5).standard_normal(5)
    assert not np.any(np.isin(WindStream(p, DT)._x, sensor))
    assert len(np.unique(a[::EVERY, 0])) == 3000 // EVERY


def test_drawing_in_chunks_gives_the_same_wind():
    p = WindParams(speed=2.0, turbulence="moderate", seed=1)
    whole = WindStream(p, DT).draw(5000)
    s = WindStream(p, DT)
    parts = np.concatenate([s.draw(n) for n in (1, 17, 982, 0, 2, 1, 3997)])
    assert np.array_equal(whole, parts)
    # each 200 Hz sample is held for its steps, and the samples change
    blocks = whole.reshape(-1, EVERY, 3)
    assert np.array_equal(blocks, np.broadcast_to(blocks[:, :1], blocks.shape))
    assert EVERY == 5 and np.all(np.any(np.diff(blocks[:, 0], axis=0) != 0.0, axis=1))


def test_the_discrete_filter_keeps_the_stationary_covariance():
    """Exact discretisation: P = Phi P Phi^T + Q_d for the continuous stationary P."""
    f = WindStream(WindParams(speed=2.0, turbulence="light"), DT).filter
    assert f.dt == H
    P = f.P_factor @ f.P_factor.T
    Q = f.G @ f.G.T
    np.testing.assert_allclose(
        f.Phi @ P @ f.Phi.T + Q, P, rtol=0, atol=roundoff(np.abs(P).max(), 64)
    )
    # the outputs' variances are the intensities squared
    d = WindParams(speed=2.0, turbulence="light").dryden()
    np.testing.assert_allclose(np.diag(f.C @ P @ f.C.T), d.sigmas**2, rtol=1e-9)


def windy(controller: str = "l1_velocity", **wind) -> Scenario:
    params = {"speed": 2.0, "direction": 30.0, "turbulence": "light", "seed": 2} | wind
    return Scenario(
        controller=controller,
        reference=Steps((0, 0, 1), (1.0,), ((0.5, -0.5, 1.2),)),
        duration=3.0,
        seed=7,
        wind=WindParams(**params),
    )


def test_calm_air_keys_change_nothing():
    base = "duration = 3.0\nseed = 4\ncontroller = 'l1_velocity'\n"
    plain = simulate(scenario_from_text(base))
    keys = "[wind]\nspeed = 0.0\ndirection = 75.0\nturbulence = 'none'\nseed = 9\naltitude = 2.0\n"
    calm = simulate(scenario_from_text(base + keys))
    for key in ("t", "x", "meas", "cmd", "forces", "signals"):
        assert np.array_equal(getattr(plain, key), getattr(calm, key)), key
    assert WindStream(calm.scenario.wind, DT).draw(100).shape == (0, 3)


def test_a_windy_flight_is_the_same_flight_in_chunks_and_through_python():
    sc = windy()
    whole = simulate(sc)
    f = Flight(sc)
    while f.running:
        f.advance(0.0173)
    chunked = f.result()
    python = simulate(sc, compiled=False)  # the loop resumes at each command tick
    for other in (chunked, python):
        assert np.array_equal(whole.x, other.x)
        assert np.array_equal(whole.meas, other.meas)
        assert np.array_equal(whole.cmd, other.cmd)
    calm = simulate(dataclasses.replace(sc, wind=WindParams()))
    assert np.max(np.abs(whole.x[:, :3] - calm.x[:, :3])) > 0.01  # the wind did something


def test_the_same_windy_scenario_flies_the_same_flight():
    a, b = simulate(windy("baseline")), simulate(windy("baseline"))
    assert np.array_equal(a.x, b.x)
    c = simulate(windy("baseline", seed=3))
    assert not np.array_equal(a.x, c.x)


def test_a_steady_wind_drags_a_free_body_to_its_speed(ardrone):
    """No gravity, no thrust, CG at O_B: each body axis relaxes to the wind, v_B(t) = C_BI w +
    (v0 - C_BI w) exp(-d t / m), and the attitude stays (the drag acts at the CG)."""
    euler = (0.1, -0.2, 0.3)
    wind = WindParams(speed=3.0, direction=30.0)
    sc = Scenario(
        airframe=ardrone,
        controller="motors",
        reference=Hold((0.0, 0.0, 5.0)),
        duration=5.0,
        gravity=0.0,
        initial=InitialState((0.0, 0.0, 5.0), euler, (0.5, 0.0, -0.2)),
        volume=FlightVolume(ground_z=-1e6, xy_max=1e6, z_max=1e6),
        wind=wind,
    )
    res = simulate(sc, check_hover=False)
    C_BI = Rotation.from_euler("ZYX", euler[::-1]).as_matrix().T
    w_B = C_BI @ wind.steady_I()
    rate = ardrone.drag_B / ardrone.mass.m
    t = res.t[:, None]
    want = w_B + (np.array([0.5, 0.0, -0.2]) - w_B) * np.exp(-rate * t)
    steps = round(sc.duration / DT)
    tol = 3.0 * (rk4_error(rate.max(), DT, sc.duration) + roundoff(1.0, 16 * steps))
    np.testing.assert_allclose(res.x[:, 6:9], want, rtol=0, atol=tol)
    np.testing.assert_allclose(res.x[:, 3:6], np.broadcast_to(euler, (len(t), 3)), rtol=0,
                               atol=roundoff(1.0, 16 * steps))  # fmt: skip


def test_the_readme_scenario_example_reads_with_its_wind():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    block = text.split("## Writing a scenario")[1].split("```toml")[1].split("```")[0]
    sc = scenario_from_text(block, "README.md")
    assert sc.wind.turbulent and sc.wind.speed > 0


def test_the_python_api_flies_a_wind():
    from lab.api import WindParams as ApiWind
    from lab.api import fly

    res = fly(Scenario(duration=1.0), wind=ApiWind(speed=1.0, direction=180.0))
    assert res.scenario.wind.speed == 1.0 and res.completed
