"""Shape functions: hand-computed weights, limits and numerical range."""

import numpy as np
import pytest

from rs3kit import ShapeError
from rs3kit.shape import Elite, Exponential, Identity, ShapeFunction, Sigmoid
from rs3kit.testing import check_shape_function

BUILT_INS = [
    Identity(),
    Identity(upper_bound=1e6),
    Exponential(1.0),
    Exponential(1e-3),
    Exponential(1e3),
    Sigmoid(1.0, 0.1),
    Sigmoid(50.0, 0.5, upper_bound=1e9),
    Elite(0.1),
    Elite(0.5),
    Elite(1.0),
]


@pytest.mark.parametrize("shape", BUILT_INS, ids=repr)
def test_contract(shape: ShapeFunction) -> None:
    check_shape_function(shape, rng=np.random.default_rng(0))


def test_identity_weights() -> None:
    np.testing.assert_allclose(Identity(upper_bound=4.0)([1.0, 3.0]), [0.75, 0.25])
    # Default bound: max + (max - min) = 5, distances 4, 3, 2.
    np.testing.assert_allclose(Identity()([1.0, 2.0, 3.0]), np.array([4.0, 3.0, 2.0]) / 9.0)
    np.testing.assert_allclose(Identity()([2.0, 2.0]), [0.5, 0.5])
    # At or above the bound: weight 0; all of them: an error.
    np.testing.assert_allclose(Identity(upper_bound=2.0)([1.0, 2.0, 5.0]), [1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="at or above upper_bound"):
        Identity(upper_bound=2.0)([2.0, 3.0])


def test_exponential_is_mppi_weighting() -> None:
    values = np.array([10.0, 11.0, 13.0, np.inf])
    kappa = 0.7
    expected = np.exp(-kappa * (values[:3] - 10.0))
    expected /= expected.sum()
    np.testing.assert_allclose(Exponential(kappa)(values), [*expected, 0.0], rtol=1e-14)
    # Invariant to a shift of the risks (it subtracts the best value).
    np.testing.assert_allclose(
        Exponential(kappa)(values + 1e6), Exponential(kappa)(values), rtol=1e-9
    )


def test_sigmoid_formula_and_hard_limit() -> None:
    values = np.array([1.0, 2.0, 3.0, 4.0])
    kappa, rho = 2.0, 0.5
    # The paper's threshold: the lower (1 - rho)-quantile of y = -r. The
    # sorted y are -4, -3, -2, -1; ceil(0.5 * 4) = 2nd gives phi = -3.
    threshold = 3.0
    bound = 4.0 + 3.0
    expected = (bound - values) / (1 + np.exp(-kappa * (threshold - values)))
    np.testing.assert_allclose(Sigmoid(kappa, rho)(values), expected / expected.sum(), rtol=1e-14)
    # kappa -> inf: CEM's hard elite set, weighted by the distance to the bound;
    # the candidate on the threshold sits on the sigmoid's midpoint. With
    # rho = 0.25 the threshold is the 2nd best.
    np.testing.assert_allclose(
        Sigmoid(1e6, 0.25)(values), np.array([6.0, 2.5, 0.0, 0.0]) / 8.5, atol=1e-300
    )
    # rho = 1: the threshold is the worst risk, which keeps half its weight.
    np.testing.assert_allclose(Sigmoid(1e6, 1.0)(values), np.array([6.0, 5.0, 4.0, 1.5]) / 16.5)


def test_identity_bound_at_zero() -> None:
    with pytest.raises(ValueError, match="at or above upper_bound"):
        Identity(upper_bound=0.0)([0.0, 0.0])
    np.testing.assert_allclose(Identity()([0.0, 0.0]), [0.5, 0.5])


def test_wide_range_and_infinities() -> None:
    values = np.array([1e-300, 1e300, -1e308, 1.7e308, np.inf, 5.0])
    for shape in BUILT_INS:
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            weights = shape(values)
        assert np.isfinite(weights).all(), shape
        assert weights[4] == 0.0, shape
        assert weights[2] == weights.max(), shape
        np.testing.assert_allclose(weights.sum(), 1.0)


@pytest.mark.parametrize("shape", BUILT_INS, ids=repr)
def test_bad_values(shape: ShapeFunction) -> None:
    with pytest.raises(ValueError, match="every risk value is \\+inf"):
        shape([np.inf, np.inf])
    with pytest.raises(ValueError, match="NaN"):
        shape([1.0, np.nan])
    with pytest.raises(ValueError, match="-inf"):
        shape([1.0, -np.inf])
    with pytest.raises(ShapeError):
        shape(np.ones((2, 2)))
    with pytest.raises(ShapeError):
        shape(np.ones(0))


def test_bad_parameters() -> None:
    with pytest.raises(ValueError, match="kappa"):
        Exponential(0.0)
    with pytest.raises(ValueError, match="kappa"):
        Sigmoid(-1.0, 0.5)
    with pytest.raises(ValueError, match="elite_fraction"):
        Sigmoid(1.0, 0.0)
    with pytest.raises(ValueError, match="elite_fraction"):
        Sigmoid(1.0, 1.5)
    with pytest.raises(ValueError, match="upper_bound"):
        Identity(upper_bound=np.inf)


def test_subclass_returning_bad_weights_is_caught() -> None:
    class Negative(ShapeFunction):
        def _weights(self, values):
            return -np.ones_like(values)

    class WrongShape(ShapeFunction):
        def _weights(self, values):
            return np.ones(values.shape[0] + 1)

    with pytest.raises(ValueError, match="non-negative"):
        Negative()([1.0, 2.0])
    with pytest.raises(ShapeError, match="returned shape"):
        WrongShape()([1.0, 2.0])


def test_huge_unnormalised_weights_are_normalised_without_overflow() -> None:
    class Huge(ShapeFunction):
        def _weights(self, values):
            return np.full_like(values, 1e308)

    np.testing.assert_allclose(Huge()([1.0, 2.0, 3.0]), np.full(3, 1 / 3))


@pytest.mark.parametrize(
    ("n", "fraction", "k"), [(10, 0.1, 1), (10, 0.25, 3), (7, 1.0, 7), (3, 0.01, 1)]
)
def test_elite_weighs_the_best_ceil_fraction_n_equally(n, fraction, k) -> None:
    risks = np.random.default_rng(n).permutation(np.arange(n, dtype=float))
    weights = Elite(fraction)(risks)
    np.testing.assert_allclose(weights[np.argsort(risks)[:k]], 1.0 / k)
    assert weights[np.argsort(risks)[k:]].sum() == 0.0


def test_elite_shares_a_tied_threshold_and_skips_diverged_candidates() -> None:
    weights = Elite(0.4)(np.array([5.0, 1.0, 3.0, 3.0, 3.0, np.inf]))  # k = 2 of 5 finite
    np.testing.assert_allclose(weights, [0.0, 0.5, 1 / 6, 1 / 6, 1 / 6, 0.0])
    with pytest.raises(ValueError, match="fraction"):
        Elite(0.0)
    with pytest.raises(ValueError, match="fraction"):
        Elite(1.5)


def test_elite_with_a_unit_step_moves_the_mean_to_the_elites_mean() -> None:
    from rs3kit.sampling import AdaptiveGaussian
    from rs3kit.search import search_step

    rng = np.random.default_rng(0)
    before = AdaptiveGaussian(np.zeros(2), np.ones(2))
    eta = before.sample(200, rng=rng)
    risk = ((eta - [0.5, -0.3]) ** 2).sum(axis=1)
    after = search_step(before, eta, risk, Elite(0.1), 1.0)
    elites = eta[np.argsort(risk)[:20]]
    np.testing.assert_allclose(after.mean, elites.mean(axis=0), rtol=1e-12)
    # The natural-gradient step's variance: the elites' spread about the old mean.
    np.testing.assert_allclose(after.variance, (elites**2).mean(axis=0), rtol=1e-10)
