"""The RS3/GASS update, step schedules, Polyak averaging and the search driver."""

import warnings

import numpy as np
import pytest
from scipy import integrate, optimize

from rs3kit import (
    AdaptiveGaussian,
    ConstantSchedule,
    CVaR,
    Expectation,
    Exponential,
    Gaussian,
    Identity,
    PowerSchedule,
    SearchConfig,
    ShapeError,
    Sigmoid,
    StepSizeWarning,
    StochasticSearch,
    TruncatedGaussian,
    polyak_average,
    search_step,
)
from rs3kit.demo import solve_static_problem

FULL_COV = np.array([[1.0, 0.3], [0.3, 0.5]])


# -- the update --------------------------------------------------------------


@pytest.mark.parametrize("cov", [np.array([0.5, 2.0]), FULL_COV], ids=["diagonal", "full"])
def test_exponential_shape_with_unit_step_is_mppi(cov: np.ndarray) -> None:
    rng = np.random.default_rng(0)
    dist = Gaussian(np.array([0.3, -0.7]), cov)
    eta = dist.sample(256, rng=rng)
    costs = (eta[:, :1] - 1.0) ** 2 + eta[:, 1:] ** 2 + rng.normal(size=(256, 8))
    # MPPI (Williams et al. 2017), written out independently: S_n the mean
    # cost, w_n = exp(-(S_n - min S) / lambda) / sum, new mean sum w_n eta_n.
    lam = 0.4
    cost_to_go = costs.mean(axis=1)
    w = np.exp(-(cost_to_go - cost_to_go.min()) / lam)
    w /= w.sum()
    mppi_mean = (w[:, None] * eta).sum(axis=0)
    new = search_step(dist, eta, Expectation()(costs), Exponential(1.0 / lam), 1.0)
    np.testing.assert_allclose(new.mean, mppi_mean, rtol=1e-13, atol=1e-15)


def test_driver_with_constant_unit_step_is_mppi() -> None:
    dist = Gaussian(np.zeros(3), np.full(3, 0.2))
    target = np.array([1.0, -1.0, 0.5])

    def evaluate(eta: np.ndarray) -> np.ndarray:
        return ((eta - target) ** 2).sum(axis=1, keepdims=True)

    config = SearchConfig(n_samples=50, n_iterations=3, step_size=ConstantSchedule(1.0))
    result = StochasticSearch(dist, Expectation(), Exponential(2.0), config).minimize(
        evaluate, rng=np.random.default_rng(4)
    )
    rng = np.random.default_rng(4)
    mean = np.zeros(3)
    for _ in range(3):
        eta = mean + np.sqrt(0.2) * rng.standard_normal((50, 3))
        cost = evaluate(eta)[:, 0]
        w = np.exp(-2.0 * (cost - cost.min()))
        mean = (w / w.sum()) @ eta
    np.testing.assert_allclose(result.distribution.mean, mean, rtol=1e-12)


def test_update_moves_toward_low_risk_candidates() -> None:
    dist = Gaussian(np.zeros(1), np.ones(1))
    eta = np.array([[-1.0], [1.0]])
    for shape in (Identity(), Exponential(1.0), Sigmoid(1.0, 0.5)):
        new = search_step(dist, eta, np.array([5.0, 1.0]), shape, 0.5)
        assert new.mean[0] > 0.0, shape


def test_diverged_candidates_get_no_weight() -> None:
    dist = Gaussian(np.zeros(1), np.ones(1))
    eta = np.array([[-1.0], [2.0], [100.0]])
    new = search_step(dist, eta, np.array([1.0, 1.0, np.inf]), Exponential(1.0), 1.0)
    np.testing.assert_allclose(new.mean, [0.5])


# -- schedules and averaging -------------------------------------------------


def test_power_schedule_values_and_warnings() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        schedule = PowerSchedule(2.0, offset=3.0, power=0.75)
        ConstantSchedule(0.5)
    np.testing.assert_allclose(
        [schedule(k) for k in range(3)], [2.0 / 3**0.75, 2.0 / 4**0.75, 2.0 / 5**0.75]
    )
    for power in (0.5, 0.3, 1.2):
        with pytest.warns(StepSizeWarning, match="stochastic-approximation"):
            PowerSchedule(1.0, power=power)
    assert ConstantSchedule(0.5)(1000) == 0.5
    with pytest.raises(ValueError, match="offset"):
        PowerSchedule(1.0, offset=0.0)
    with pytest.raises(ValueError, match="scale"):
        PowerSchedule(-1.0)
    with pytest.raises(ValueError, match="step_size"):
        ConstantSchedule(0.0)
    with pytest.raises(ValueError, match="k must be"):
        schedule(-1)


def test_polyak_average_is_the_running_mean() -> None:
    iterates = np.random.default_rng(0).normal(size=(7, 3))
    average = None
    for count, theta in enumerate(iterates):
        average = polyak_average(average, theta, count)
    np.testing.assert_allclose(average, iterates.mean(axis=0), rtol=1e-13)
    with pytest.raises(ValueError, match="average must be given"):
        polyak_average(None, iterates[0], 3)


def test_driver_averages_the_natural_parameters_of_the_later_iterates() -> None:
    dist = AdaptiveGaussian(np.zeros(2), np.ones(2))
    xi = np.random.default_rng(1).normal(size=(1, 30))

    def evaluate(eta: np.ndarray) -> np.ndarray:
        return (eta[:, :1] - xi) ** 2 + eta[:, 1:] ** 2

    schedule = PowerSchedule(1.0, power=0.8)
    config = SearchConfig(n_samples=20, n_iterations=12, step_size=schedule, polyak_from=0.5)
    result = StochasticSearch(dist, CVaR(0.8), Exponential(1.0), config).minimize(
        evaluate, rng=np.random.default_rng(2)
    )
    rng = np.random.default_rng(2)
    thetas = []
    current = dist
    for k in range(12):
        eta = current.sample(20, rng=rng)
        current = search_step(current, eta, CVaR(0.8)(evaluate(eta)), Exponential(1.0), schedule(k))
        thetas.append(current.natural_parameters)
    np.testing.assert_allclose(result.distribution.natural_parameters, thetas[-1], rtol=1e-12)
    np.testing.assert_allclose(
        result.averaged.natural_parameters, np.mean(thetas[6:], axis=0), rtol=1e-12
    )


# -- the driver --------------------------------------------------------------


def test_search_result_and_reproducibility() -> None:
    dist = TruncatedGaussian(np.zeros(2), np.ones(2), -np.ones(2), np.ones(2))

    def evaluate(eta: np.ndarray) -> np.ndarray:
        return np.repeat(((eta - 0.5) ** 2).sum(axis=1, keepdims=True), 4, axis=1)

    config = SearchConfig(n_samples=16, n_iterations=10, include_mean=True)
    search = StochasticSearch(dist, CVaR(0.5), Exponential(5.0), config)
    first = search.minimize(evaluate, rng=np.random.default_rng(9))
    second = search.minimize(evaluate, rng=np.random.default_rng(9))
    np.testing.assert_array_equal(first.risk_history, second.risk_history)
    assert first.risk_history.shape == (10, 16)
    assert first.averaged is first.distribution  # averaging is off
    assert first.best_risk == first.risk_history.min()
    np.testing.assert_allclose(evaluate(first.best_parameters[None])[0, 0], first.best_risk)
    # The first candidate of the first iteration is the initial mean (0, 0).
    np.testing.assert_allclose(first.risk_history[0, 0], 0.5)
    assert search.distribution is dist  # the search does not mutate its state


def test_scenario_weights_reach_the_risk_measure() -> None:
    dist = Gaussian(np.zeros(1), np.ones(1))
    costs = np.array([[0.0, 10.0]])
    config = SearchConfig(n_samples=1, n_iterations=1)
    search = StochasticSearch(dist, Expectation(), Exponential(1.0), config)
    result = search.minimize(
        lambda eta: costs, rng=np.random.default_rng(0), scenario_weights=[0.9, 0.1]
    )
    np.testing.assert_allclose(result.risk_history, [[1.0]])


def test_driver_rejects_bad_input() -> None:
    dist = Gaussian(np.zeros(1), np.ones(1))
    search = StochasticSearch(
        dist, CVaR(0.9), Exponential(1.0), SearchConfig(n_samples=4, n_iterations=2)
    )
    with pytest.raises(ShapeError, match="N=4"):
        search.minimize(lambda eta: np.zeros((3, 2)), rng=np.random.default_rng(0))
    with pytest.raises(ShapeError):
        search.minimize(lambda eta: np.zeros(4), rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="NaN"):
        search.minimize(lambda eta: np.full((4, 2), np.nan), rng=np.random.default_rng(0))
    with pytest.raises(TypeError, match="risk must be a RiskMeasure"):
        StochasticSearch(dist, Exponential(1.0), Exponential(1.0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="polyak_from"):
        SearchConfig(n_iterations=5, polyak_from=1.0)
    with pytest.raises(TypeError, match="StepSchedule"):
        SearchConfig(step_size=0.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="n_samples"):
        SearchConfig(n_samples=0)


# -- the static problem: mean and CVaR optima differ -------------------------


@pytest.mark.parametrize("seed", [0, 1])
def test_static_problem_converges_to_each_optimum_on_shared_scenarios(seed: int) -> None:
    cvar = solve_static_problem(CVaR(0.9), rng=np.random.default_rng(seed))
    mean = solve_static_problem(Expectation(), rng=np.random.default_rng(seed))
    # Same seed, same scenarios: the references are grid optima over them.
    xi = np.random.default_rng(seed).exponential(size=4000)
    assert mean.reference == pytest.approx(xi.mean(), abs=1e-3)  # closed form of the SAA
    assert cvar.reference == _sorted_cvar_grid_optimum(xi, np.linspace(0.0, 4.0, 4001))
    assert abs(cvar.reference - mean.reference) > 0.5
    assert cvar.answer == pytest.approx(cvar.reference, abs=0.02)
    assert mean.answer == pytest.approx(mean.reference, abs=0.02)


def _sorted_cvar_grid_optimum(xi: np.ndarray, grid: np.ndarray) -> float:
    """The grid point of least empirical CVaR(0.9) of ``(u - xi)^2``: the mean of the worst 10 %.

    Written with numpy's sort, not rs3kit's risk measures. The CVaR of a convex
    loss is convex in ``u``: a coarse scan, then the fine points around its best.
    """
    tail = xi.shape[0] // 10  # 0.1 * 4000 = 400 worst scenarios, exactly

    def cvar(points: np.ndarray) -> np.ndarray:
        costs = np.sort((points[:, None] - xi[None, :]) ** 2, axis=1)
        return costs[:, -tail:].mean(axis=1)

    coarse = np.arange(0, grid.shape[0], 40)
    best = coarse[np.argmin(cvar(grid[coarse]))]
    near = np.arange(max(best - 40, 0), min(best + 41, grid.shape[0]))
    values = cvar(grid[near])
    # Neighbours differ by far more than rounding near the optimum: the argmin is unique.
    assert np.sort(values)[1] - values.min() > 1e-9 * values.min()
    return float(grid[near[np.argmin(values)]])


def _population_cvar(u: float, gamma: float) -> float:
    """CVaR of (u - xi)^2, xi ~ Exponential(1), by quadrature (independent of rs3kit)."""

    def cdf(t: float) -> float:
        return np.exp(-max(0.0, u - np.sqrt(t))) - np.exp(-(u + np.sqrt(t)))

    var = optimize.brentq(lambda t: cdf(t) - gamma, 0.0, 1e4, xtol=1e-14)
    root = np.sqrt(var)

    def excess(x: float) -> float:
        return ((u - x) ** 2 - var) * np.exp(-x)

    tail = integrate.quad(excess, u + root, np.inf, epsabs=1e-13)[0]
    if u > root:
        tail += integrate.quad(excess, 0.0, u - root, epsabs=1e-13)[0]
    return var + tail / (1.0 - gamma)


def test_static_problem_converges_to_the_population_cvar_optimum() -> None:
    optimum = optimize.minimize_scalar(
        _population_cvar, bounds=(0.0, 5.0), args=(0.9,), method="bounded", options={"xatol": 1e-9}
    ).x
    assert optimum == pytest.approx(1.6597, abs=1e-3)
    rng = np.random.default_rng(0)

    def fresh_scenarios(eta: np.ndarray) -> np.ndarray:
        return (eta - rng.exponential(size=2000)) ** 2  # new scenarios each call

    answers = {}
    for name, risk in (("cvar", CVaR(0.9)), ("mean", Expectation())):
        config = SearchConfig(
            n_samples=32,
            n_iterations=300,
            step_size=PowerSchedule(1.0, power=0.6),
            polyak_from=0.5,
        )
        search = StochasticSearch(
            AdaptiveGaussian(np.zeros(1), np.ones(1)), risk, Exponential(5.0), config
        )
        answers[name] = search.minimize(fresh_scenarios, rng=rng).averaged.mean[0]
    assert answers["cvar"] == pytest.approx(optimum, abs=0.05)
    assert answers["mean"] == pytest.approx(1.0, abs=0.05)  # E[xi]
