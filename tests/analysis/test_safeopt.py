"""SafeOpt (lab/analysis/safeopt.py) against answers: functions whose minimum and safe region
are known, functions drawn from the model's own prior (the well-specified case the
algorithm's guarantee is about), and the posterior algebra against scikit-learn's own
refit (docs/safeopt.md §3)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage
from sklearn.gaussian_process import GaussianProcessRegressor

from lab.analysis.safeopt import SafeOpt, SafeOptParams, grid_domain
from lab.model.errors import ParameterError


def optimise(opt: SafeOpt, f: np.ndarray, n: int, noise: np.ndarray | None = None) -> list[int]:
    """Run ``n`` iterations on the tabulated cost ``f`` (one value per domain point)."""
    flown = []
    for k in range(n):
        i = opt.next_index()
        flown.append(i)
        opt.add(opt.domain[i], f[i] + (0.0 if noise is None else noise[k]))
    return flown


def bowl(D: np.ndarray) -> np.ndarray:
    """A 2-D bowl: minimum -1 at (3, 2.5), safe (<= 0) inside the circle of radius 1.5."""
    return ((D[:, 0] - 3.0) / 1.5) ** 2 + ((D[:, 1] - 2.5) / 1.5) ** 2 - 1.0


def test_a_parabola_is_minimised_without_a_step_outside_its_safe_interval():
    x = np.linspace(0.0, 4.0, 81)[:, None]
    f = (x[:, 0] - 2.0) ** 2 - 1.0  # safe where |x - 2| <= 1, minimum -1 at x = 2
    opt = SafeOpt(x, SafeOptParams(0.0, (1.0,), 1.0, 0.01, beta=3.0), np.array([[1.2]]))
    flown = optimise(opt, f, 20)
    assert flown[0] == 24  # the seed first
    assert np.all(f[flown] <= 0.0)
    assert opt.best() == (pytest.approx([2.0]), pytest.approx(-1.0, abs=1e-12))
    assert not np.any(opt.safe & (f > 0.0))  # everything it believes safe is safe
    assert opt.safe.sum() >= 0.9 * np.count_nonzero(f <= 0.0)  # and it learnt most of it


def test_a_bowl_is_minimised_in_two_dimensions_without_an_unsafe_sample():
    ax = np.linspace(0.0, 5.0, 26)
    D = grid_domain(ax, ax)
    f = bowl(D)
    opt = SafeOpt(D, SafeOptParams(0.0, (1.0, 1.0), 0.5, 0.01, beta=3.0), np.array([[2.0, 2.0]]))
    flown = optimise(opt, f, 30)
    assert np.all(f[flown] <= 0.0)
    assert not np.any(opt.safe & (f > 0.0))
    # the bowl's lowest grid value, within 5 % of its depth below the threshold
    assert opt.best()[1] <= f.min() + 0.05


def _prior_draw(p: SafeOptParams, D: np.ndarray, seed: int) -> np.ndarray:
    K = p.kernel()(D) + 1e-10 * np.eye(len(D))
    return p.mean + np.linalg.cholesky(K) @ np.random.default_rng(seed).standard_normal(len(D))


def _seed_and_region(
    f: np.ndarray, shape: tuple[int, ...], p: SafeOptParams
) -> tuple[int, np.ndarray]:
    """A seed well inside the safe set, and the region reachable from it: the connected
    part of {f <= threshold - margin} that holds it (SafeOpt can reach no further)."""
    deep = np.flatnonzero(f <= p.threshold - 3 * p.noise_std - 1.0)
    seed = int(deep[len(deep) // 2])
    labels, _ = ndimage.label((f <= p.threshold - 0.3 * p.signal_std).reshape(shape))
    labels = labels.reshape(-1)
    return seed, labels == labels[seed]


@pytest.mark.parametrize("draw", [1, 3, 5, 6, 7, 8])
def test_a_cost_drawn_from_the_prior_in_one_dimension(draw):
    """The well-specified case: the cost is a sample of the model's own Gaussian process,
    measured with the model's noise. No sample is unsafe, and the best one is the reachable
    minimum to a few hundredths of the prior's spread."""
    D = np.linspace(0.0, 10.0, 201)[:, None]
    p = SafeOptParams(0.0, (1.0,), 1.0, 0.05, beta=3.0)
    f = _prior_draw(p, D, draw)
    seed, region = _seed_and_region(f, (201,), p)
    opt = SafeOpt(D, p, D[seed][None])
    noise = p.noise_std * np.random.default_rng(100 + draw).standard_normal(30)
    flown = optimise(opt, f, 30, noise)
    assert np.all(f[flown] <= p.threshold)
    assert f[flown].min() <= f[region].min() + 0.05 * p.signal_std


@pytest.mark.parametrize("draw", [0, 1, 2])
def test_a_cost_drawn_from_the_prior_in_two_dimensions_is_never_sampled_unsafe(draw):
    ax = np.linspace(0.0, 5.0, 21)
    D = grid_domain(ax, ax)
    p = SafeOptParams(0.0, (1.0, 1.0), 1.0, 0.05, beta=3.0)
    f = _prior_draw(p, D, draw)
    seed, region = _seed_and_region(f, (21, 21), p)
    opt = SafeOpt(D, p, D[seed][None])
    noise = p.noise_std * np.random.default_rng(200 + draw).standard_normal(40)
    safe_sizes = []
    for k in range(40):
        i = opt.next_index()
        assert f[i] <= p.threshold, f"iteration {k + 1} sampled an unsafe point"
        opt.add(D[i], f[i] + noise[k])
        safe_sizes.append(opt.safe.sum())
    assert np.all(np.diff(safe_sizes) >= 0)  # the safe set never loses a point
    assert opt.safe.sum() > 1 and f[region].size > 1


def test_the_posterior_covariance_is_scikit_learns():
    ax = np.linspace(0.0, 3.0, 7)
    D = grid_domain(ax, ax)
    p = SafeOptParams(1.0, (0.7, 1.3), 0.4, 0.02)
    opt = SafeOpt(D, p, D[[10]])
    for i, y in ((10, 0.3), (24, 0.8), (3, 1.1)):
        opt.add(D[i], y)
    _, cov = opt._gp.predict(D, return_cov=True)
    assert np.allclose(opt._posterior_cov(D, D), cov, rtol=0, atol=1e-10 * p.signal_std**2)
    _, sd = opt.posterior(D)
    assert np.allclose(sd**2, np.diag(cov), rtol=0, atol=1e-10 * p.signal_std**2)


def test_an_expander_is_what_one_more_optimistic_observation_would_make_it():
    """The rank-one fantasy update of :meth:`SafeOpt.expands` against a Gaussian process
    refitted with that observation added."""
    ax = np.linspace(0.0, 3.0, 13)
    D = grid_domain(ax, ax)
    p = SafeOptParams(1.0, (0.8, 0.8), 0.5, 0.02, beta=2.0)
    opt = SafeOpt(D, p, D[[84]])
    for i, y in ((84, 0.2), (85, 0.3), (71, 0.25)):
        opt.add(D[i], y)
    safe = np.flatnonzero(opt.safe)
    outside = np.flatnonzero(~opt.safe)
    found = opt.expands(safe)
    for k, x in enumerate(safe):
        gp = GaussianProcessRegressor(p.kernel(), alpha=p.noise_std**2, optimizer=None)
        gp.fit(np.vstack([opt.X, D[x]]), np.append(opt.y, opt.lower[x]) - p.mean)
        mu, sd = gp.predict(D[outside], return_std=True)
        upper = np.minimum(opt.upper[outside], mu + p.mean + p.beta * sd)
        assert found[k] == bool(np.any(upper <= p.threshold)), D[x]
    assert found.any() and not found.all()  # the comparison saw both answers


def test_the_next_point_is_the_widest_of_the_expanders_and_minimisers():
    ax = np.linspace(0.0, 5.0, 26)
    D = grid_domain(ax, ax)
    opt = SafeOpt(D, SafeOptParams(0.0, (1.0, 1.0), 0.5, 0.01, beta=3.0), np.array([[2.0, 2.0]]))
    optimise(opt, bowl(D), 6)
    union = opt.minimisers | opt.expanders()
    i = opt.next_index()
    assert union[i]
    assert opt.width[i] == pytest.approx(np.max(opt.width[union]))


def test_a_seed_off_the_grid_joins_the_domain_and_is_flown_first():
    D = np.linspace(0.0, 1.0, 11)[:, None]
    opt = SafeOpt(D, SafeOptParams(1.0, (0.3,), 0.5, 0.01), np.array([[0.55]]))
    assert len(opt.domain) == 12 and opt.safe[11] and opt.safe.sum() == 1
    assert opt.next() == pytest.approx([0.55])


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"signal_std": 0.0}, "safeopt.signal_std = 0.0: must be > 0"),
        ({"lengthscale": ()}, "needs one length scale per parameter"),
        ({"lengthscale": (1.0, -1.0)}, "safeopt.lengthscale[1] = -1.0: must be > 0"),
        ({"threshold": float("nan")}, "safeopt.threshold = nan: must be a finite number"),
        ({"nu": 2.0}, "must be 0.5, 1.5, 2.5 or inf"),
    ],
)
def test_impossible_settings_are_refused_with_the_reason(kwargs, words):
    args = {"threshold": 1.0, "lengthscale": (1.0, 1.0), "signal_std": 0.5, "noise_std": 0.01}
    with pytest.raises(ParameterError) as info:
        SafeOptParams(**{**args, **kwargs})
    assert words in str(info.value)


def test_bad_domains_and_costs_are_refused():
    p = SafeOptParams(1.0, (1.0, 1.0), 0.5, 0.01)
    with pytest.raises(ParameterError, match="must be \\(n, 2\\)"):
        SafeOpt(np.zeros((4, 3)), p, np.zeros((1, 2)))
    opt = SafeOpt(np.zeros((4, 2)), p, np.zeros((1, 2)))
    with pytest.raises(ParameterError, match="must be finite"):
        opt.add(np.zeros(2), float("inf"))
    with pytest.raises(ParameterError, match="nothing has been measured"):
        opt.best()
