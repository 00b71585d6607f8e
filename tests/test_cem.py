"""CEM as a composition: Elite weights with the moment refit of the search."""

import numpy as np
import pytest
from scipy.optimize import minimize

from rs3kit.demo import grid_optimum
from rs3kit.risk import CVaR, Expectation
from rs3kit.sampling import AdaptiveGaussian, Gaussian, TruncatedGaussian
from rs3kit.search import ConstantSchedule, SearchConfig, StochasticSearch, search_loop
from rs3kit.shape import Elite


def _cem(fraction: float = 0.1, alpha: float = 1.0, **kw) -> SearchConfig:
    return SearchConfig(n_samples=200, step_size=ConstantSchedule(alpha), update="refit", **kw)


def test_one_refit_step_with_elite_weights_is_the_elites_sample_fit() -> None:
    rng = np.random.default_rng(0)
    before = AdaptiveGaussian(np.zeros(3), np.ones(3))
    eta = before.sample(200, rng=rng)
    risk = ((eta - [0.5, -0.3, 0.1]) ** 2).sum(axis=1)
    after = before._refit(eta, Elite(0.1)(risk), 1.0)
    elites = eta[np.argsort(risk)[:20]]
    np.testing.assert_allclose(after.mean, elites.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(after.variance, elites.var(axis=0), rtol=1e-10)
    # A partial step mixes the mean statistics (mean, mean^2 + variance).
    half = before._refit(eta, Elite(0.1)(risk), 0.5)
    second = 0.5 * (before.mean**2 + before.variance) + 0.5 * (elites**2).mean(axis=0)
    np.testing.assert_allclose(half.mean, 0.5 * elites.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(half.variance, second - half.mean**2, rtol=1e-10)


def test_cem_reaches_the_minimiser_of_a_quadratic_found_by_scipy() -> None:
    a = np.array([[3.0, 1.0], [1.0, 2.0]])
    target = np.array([0.7, -1.2])

    def cost(u: np.ndarray) -> np.ndarray:
        d = u - target
        return np.einsum("...i,ij,...j->...", d, a, d)

    reference = minimize(lambda u: float(cost(u)), np.zeros(2), method="BFGS").x
    search = StochasticSearch(
        AdaptiveGaussian(np.zeros(2), np.full(2, 4.0)),
        Expectation(),
        Elite(0.1),
        _cem(n_iterations=40),
    )
    result = search.minimize(lambda eta: cost(eta)[:, None], rng=np.random.default_rng(1))
    np.testing.assert_allclose(result.distribution.mean, reference, atol=1e-3)
    assert result.distribution.variance.max() < 1e-5  # CEM collapses onto the optimum


@pytest.mark.parametrize("risk", [CVaR(0.9), Expectation()], ids=repr)
def test_cem_finds_the_demos_grid_optima(risk) -> None:
    # The demo's static problem: minimise the risk of (u - xi)^2, xi ~ Exponential(1),
    # over 4000 shared scenarios; a grid search is the independent reference.
    xi = np.random.default_rng(0).exponential(1.0, 4000)
    reference = grid_optimum(risk, xi, np.linspace(0.0, 4.0, 4001))
    search = StochasticSearch(
        AdaptiveGaussian(np.zeros(1), np.ones(1)),
        risk,
        Elite(0.2),
        _cem(alpha=0.7, n_iterations=60),
    )
    result = search.minimize(lambda eta: (eta - xi[None, :]) ** 2, rng=np.random.default_rng(2))
    assert result.distribution.mean[0] == pytest.approx(reference, abs=0.02)


def test_refit_is_refused_up_front_for_a_family_without_closed_form_moments() -> None:
    truncated = TruncatedGaussian(np.zeros(2), np.ones(2), -np.ones(2), np.ones(2))
    assert not truncated.can_refit
    assert AdaptiveGaussian(np.zeros(2), np.ones(2)).can_refit
    assert Gaussian(np.zeros(2), np.ones(2)).can_refit
    with pytest.raises(TypeError, match="update='refit' needs a distribution"):
        search_loop(truncated, lambda d: None, Elite(0.1), _cem())
    with pytest.raises(ValueError, match="update must be one of"):
        SearchConfig(update="cma")
