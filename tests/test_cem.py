"""CEM and iCEM as compositions: Elite weights, the moment refit, colored samples, carry-over."""

import itertools

import numpy as np
import pytest
from scipy.optimize import minimize

import rs3kit.mpc
from rs3kit.costs import QuadraticCost
from rs3kit.demo import grid_optimum
from rs3kit.mpc import RS3Config, RS3Controller
from rs3kit.policies import OpenLoopPolicy
from rs3kit.risk import CVaR, Expectation
from rs3kit.sampling import (
    AdaptiveGaussian,
    ColoredGaussian,
    Gaussian,
    TruncatedGaussian,
    colored_noise_covariance,
    shift_blocks,
)
from rs3kit.scenarios import ControlNoise
from rs3kit.search import (
    ConstantSchedule,
    SearchConfig,
    StochasticSearch,
    candidates,
    search_loop,
)
from rs3kit.shape import Elite
from rs3kit.systems import Pendulum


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
        search_loop(truncated, lambda d, n, c: None, Elite(0.1), _cem())
    with pytest.raises(ValueError, match="update must be one of"):
        SearchConfig(update="cma")


# -- iCEM: colored samples, elite carry-over, a decaying sample count ----------------------


def _icem(**kw) -> SearchConfig:
    settings = {
        "n_samples": 200,
        "n_iterations": 100,
        "step_size": ConstantSchedule(0.9),  # iCEM's momentum 0.1
        "update": "refit",
        "sample_decay": 1.25,
        "min_samples": 100,
        "keep_elites": 10,
    }
    return SearchConfig(**{**settings, **kw})


def test_icem_reaches_the_minimiser_of_a_plan_quadratic_found_by_scipy() -> None:
    # A static problem over a plan of T = 12 steps: tracking a ramp with a
    # penalty on the steps' differences; scipy's BFGS is the reference. (With
    # beta = 2 the refit collapses about 0.03 short: strongly colored samples
    # explore the residual's high frequencies too little.)
    horizon = 12
    ramp = np.linspace(-1.0, 1.5, horizon)
    diff = np.diff(np.eye(horizon), axis=0)
    hessian = np.eye(horizon) + 2.0 * diff.T @ diff

    def cost(u: np.ndarray) -> np.ndarray:
        d = u - ramp
        return np.einsum("...i,ij,...j->...", d, hessian, d) + 0.3 * (u**2).sum(axis=-1)

    reference = minimize(lambda u: float(cost(u)), np.zeros(horizon), method="BFGS").x
    search = StochasticSearch(
        ColoredGaussian(np.zeros(horizon), np.full(horizon, 2.0), horizon=horizon, beta=1.0),
        Expectation(),
        Elite(0.1),
        _icem(),
    )
    result = search.minimize(lambda eta: cost(eta)[:, None], rng=np.random.default_rng(3))
    np.testing.assert_allclose(result.distribution.mean, reference, atol=1e-3)
    assert cost(result.distribution.mean) - cost(reference) < 1e-6


def test_the_sample_count_decays_to_its_floor() -> None:
    assert _icem(n_iterations=6, min_samples=90).sample_counts == (200, 160, 128, 103, 90, 90)
    assert SearchConfig(n_samples=64, n_iterations=3).sample_counts == (64, 64, 64)
    with pytest.raises(ValueError, match="sample_decay"):
        SearchConfig(sample_decay=0.5)
    with pytest.raises(ValueError, match="keep_elites"):
        SearchConfig(n_samples=10, keep_elites=10)
    with pytest.raises(ValueError, match="keep_elites"):
        SearchConfig(
            n_samples=100, sample_decay=2.0, min_samples=4, keep_elites=3, include_mean=True
        )


def test_elites_are_carried_into_the_next_iteration() -> None:
    rng = np.random.default_rng(0)
    seen: list[tuple[np.ndarray, np.ndarray]] = []

    def draw(current, n, carried):
        eta = candidates(current, n, carried, include_mean=True, rng=rng)
        risk = (eta**2).sum(axis=1)
        seen.append((eta.copy(), risk))
        return eta, risk, None

    config = SearchConfig(
        n_samples=50,
        n_iterations=4,
        include_mean=True,
        keep_elites=5,
        sample_decay=1.5,
        min_samples=10,
    )
    given = np.full((2, 3), 0.25)
    result = search_loop(
        AdaptiveGaussian(np.ones(3), np.ones(3)), draw, Elite(0.2), config, carried=given
    )
    assert [eta.shape[0] for eta, _ in seen] == [50, 34, 23, 15]
    np.testing.assert_array_equal(seen[0][0][1:3], given)  # after the mean
    for (eta, risk), (following, _) in itertools.pairwise(seen):
        best = eta[np.argsort(risk, kind="stable")[:5]]
        np.testing.assert_array_equal(following[1:6], best)
    last_eta, last_risk = seen[-1]
    np.testing.assert_array_equal(result.elites, last_eta[np.argsort(last_risk)[:5]])
    assert np.isnan(result.risk_history[1, 34:]).all()
    assert np.isfinite(result.risk_history[1, :34]).all()


def test_colored_gaussian_samples_have_the_colored_correlation() -> None:
    horizon, nu = 8, 2
    variance = np.tile([1.0, 4.0], horizon)
    dist = ColoredGaussian(np.zeros(horizon * nu), variance, horizon=horizon, beta=2.0)
    plans = dist.sample(40000, rng=np.random.default_rng(5)).reshape(-1, horizon, nu)
    expected = colored_noise_covariance(horizon, 2.0)
    for j, scale in enumerate([1.0, 4.0]):
        np.testing.assert_allclose(np.cov(plans[:, :, j].T) / scale, expected, atol=0.03)
    cross = np.corrcoef(plans[:, 0, 0], plans[:, 0, 1])[0, 1]
    assert abs(cross) < 0.02  # the controls stay independent
    with pytest.raises(ValueError, match="multiple of horizon"):
        ColoredGaussian(np.zeros(5), np.ones(5), horizon=2, beta=1.0)
    refit = dist._refit(plans.reshape(-1, horizon * nu)[:100], np.full(100, 0.01), 1.0)
    assert isinstance(refit, ColoredGaussian)
    assert refit.beta == 2.0


def _pendulum_controller(kernel: bool) -> RS3Controller:
    model, horizon = Pendulum(), 10
    return RS3Controller(
        model,
        QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,)),
        OpenLoopPolicy(2, 1, horizon),
        TruncatedGaussian(
            np.zeros(horizon),
            np.full(horizon, 4.0),
            np.full(horizon, -10.0),
            np.full(horizon, 10.0),
        ),
        Elite(0.1),
        CVaR(0.9),
        ControlNoise(std=[1.0], params=model.nominal_parameters),
        RS3Config(
            n_samples=64,
            n_iterations=3,
            first_iterations=4,
            keep_elites=4,
            sample_decay=1.5,
            min_samples=16,
            kernel_sampling=kernel,
        ),
    )


@pytest.mark.parametrize("kernel", [True, False])
def test_the_mpc_carries_the_last_solves_elites_shifted(kernel: bool, monkeypatch) -> None:
    controller = _pendulum_controller(kernel)
    seen: list[tuple[int, np.ndarray]] = []
    real = rs3kit.mpc.candidates
    if kernel:
        inner = controller._kernel

        class Spy:
            def __getattr__(self, name):
                return getattr(inner, name)

            def __call__(self, distribution, n, *args, carried, **kwargs):
                seen.append((n, carried.copy()))
                draw = inner(distribution, n, *args, carried=carried, **kwargs)
                np.testing.assert_array_equal(draw.eta[1 : 1 + carried.shape[0]], carried)
                return draw

        controller._kernel = Spy()
    else:

        def spy(current, n, carried, **kwargs):
            seen.append((n, carried.copy()))
            return real(current, n, carried, **kwargs)

        monkeypatch.setattr(rs3kit.mpc, "candidates", spy)
    controller.reset(seed=0)
    controller.act(np.array([np.pi, 0.0]))
    elites = controller._elites.copy()
    assert elites.shape == (4, 10)
    controller.act(np.array([np.pi, 0.0]))
    assert [n for n, _ in seen] == [64, 43, 29, 19, 64, 43, 29]
    assert seen[0][1].shape == (0, 10)  # nothing to carry into the first solve
    initial = controller._initial_distribution.mean
    shifted = np.stack([shift_blocks(e, initial, 1, 10) for e in elites])
    np.testing.assert_array_equal(seen[4][1], shifted)
