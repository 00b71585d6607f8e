"""Gaussian and AdaptiveGaussian: moments, natural parameters, steps, shift."""

import numpy as np
import pytest

from rs3kit import ShapeError
from rs3kit.sampling import AdaptiveGaussian, Gaussian, SamplingDistribution
from rs3kit.testing import check_sampling_distribution

FULL_COV = np.array([[1.0, 0.3, 0.0], [0.3, 0.5, -0.1], [0.0, -0.1, 2.0]])

BUILT_INS = [
    Gaussian(np.array([1.0, -2.0, 0.5]), np.array([0.5, 1.0, 2.0])),
    Gaussian(np.array([1.0, -2.0, 0.5]), FULL_COV),
    Gaussian(np.arange(6.0), np.linspace(0.5, 2.0, 6)),
    AdaptiveGaussian(np.array([1.0, -2.0]), np.array([0.3, 2.0])),
    AdaptiveGaussian(np.arange(4.0), np.array([0.5, 1.0, 2.0, 4.0])),
]


@pytest.mark.parametrize("distribution", BUILT_INS, ids=repr)
def test_contract(distribution: SamplingDistribution) -> None:
    check_sampling_distribution(distribution, rng=np.random.default_rng(0))


@pytest.mark.parametrize(
    "distribution",
    [
        Gaussian(np.arange(6.0), np.full(6, 0.5)),
        Gaussian(np.arange(6.0), np.kron(np.eye(3), [[1.0, 0.3], [0.3, 0.5]])),
        AdaptiveGaussian(np.arange(6.0), np.tile([0.5, 2.0], 3)),
    ],
    ids=repr,
)
@pytest.mark.parametrize("time_steps", [3, 6])
def test_contract_with_the_shift(distribution: SamplingDistribution, time_steps: int) -> None:
    check_sampling_distribution(distribution, rng=np.random.default_rng(0), time_steps=time_steps)


def test_adaptive_fisher_information_is_the_covariance_of_the_statistics() -> None:
    mean, variance = np.array([0.7, -1.5]), np.array([0.4, 2.0])
    dist = AdaptiveGaussian(mean, variance)
    statistics = dist.sufficient_statistics(dist.sample(400_000, rng=np.random.default_rng(3)))
    np.testing.assert_allclose(
        dist.fisher_information, np.cov(statistics.T), rtol=0.03, atol=0.03
    )
    # The closed form: Var eta = s2, Cov(eta, eta^2) = 2 mu s2, Var eta^2 = 4 mu^2 s2 + 2 s2^2.
    np.testing.assert_allclose(np.diag(dist.fisher_information)[:2], variance)
    np.testing.assert_allclose(
        np.diag(dist.fisher_information)[2:], 4 * mean**2 * variance + 2 * variance**2
    )


def test_full_covariance_samples() -> None:
    mean = np.array([1.0, -2.0, 0.5])
    samples = Gaussian(mean, FULL_COV).sample(200_000, rng=np.random.default_rng(1))
    np.testing.assert_allclose(samples.mean(0), mean, atol=0.02)
    np.testing.assert_allclose(np.cov(samples.T), FULL_COV, atol=0.02)


def test_natural_parameters_of_fixed_covariance() -> None:
    mean = np.array([1.0, -2.0, 0.5])
    full = Gaussian(mean, FULL_COV)
    np.testing.assert_allclose(full.natural_parameters, np.linalg.solve(FULL_COV, mean), rtol=1e-12)
    np.testing.assert_array_equal(full.mean_statistics, mean)
    diagonal = Gaussian(mean, np.array([0.5, 1.0, 2.0]))
    np.testing.assert_allclose(diagonal.natural_parameters, mean / [0.5, 1.0, 2.0])
    theta = np.array([0.1, 0.2, 0.3])
    np.testing.assert_allclose(
        full.with_natural_parameters(theta).mean, FULL_COV @ theta, rtol=1e-12
    )


def test_fixed_covariance_step_is_exact_natural_gradient() -> None:
    # theta' = theta + alpha Sigma^-1 g, so mu' = Sigma theta' = mu + alpha g.
    mean = np.array([1.0, -2.0, 0.5])
    dist = Gaussian(mean, FULL_COV)
    gradient = np.array([0.3, -0.1, 0.2])
    stepped = dist.step(gradient, 0.4)
    np.testing.assert_allclose(stepped.mean, mean + 0.4 * gradient, rtol=1e-14)
    theta = dist.natural_parameters + 0.4 * np.linalg.solve(FULL_COV, gradient)
    np.testing.assert_allclose(stepped.natural_parameters, theta, rtol=1e-12)
    np.testing.assert_array_equal(dist.mean, mean)  # immutable


def test_adaptive_gaussian_step_matches_gass() -> None:
    rng = np.random.default_rng(2)
    mean, variance = np.array([0.5, -1.0]), np.array([1.0, 0.25])
    dist = AdaptiveGaussian(mean, variance)
    eta = dist.sample(50, rng=rng)
    weights = rng.dirichlet(np.ones(50))
    alpha = 0.3
    new = dist.update(eta, weights, alpha)
    # Zhou & Hu (2014): mu' = mu + alpha sum w (eta - mu),
    # var' = (1 - alpha) var + alpha sum w (eta - mu)^2
    np.testing.assert_allclose(new.mean, mean + alpha * weights @ (eta - mean), rtol=1e-13)
    np.testing.assert_allclose(
        new.variance, (1 - alpha) * variance + alpha * weights @ (eta - mean) ** 2, rtol=1e-12
    )
    np.testing.assert_allclose(
        dist.natural_parameters, np.concatenate([mean / variance, -0.5 / variance])
    )
    np.testing.assert_allclose(dist.mean_statistics, np.concatenate([mean, mean**2 + variance]))


def test_adaptive_gaussian_variance_floor() -> None:
    dist = AdaptiveGaussian(np.zeros(1), np.ones(1), min_variance=1e-3)
    # A step of 2 towards a single sample at the mean would make var negative.
    new = dist.update(np.zeros((1, 1)), np.ones(1), 2.0)
    np.testing.assert_array_equal(new.variance, [1e-3])
    with pytest.raises(ValueError, match="negative"):
        dist.with_natural_parameters(np.array([0.0, 0.5]))


@pytest.mark.parametrize("kind", ["gaussian", "adaptive"])
def test_shift_moves_the_plan_and_reinitialises_the_tail(kind: str) -> None:
    initial = np.arange(6.0)
    if kind == "gaussian":
        dist = Gaussian(initial, np.ones(6))
    else:
        dist = AdaptiveGaussian(initial, np.ones(6))
    moved = dist.step(np.concatenate([np.full(6, 10.0), np.zeros(dist.n_statistics - 6)]), 1.0)
    np.testing.assert_allclose(moved.mean, initial + 10.0)
    shifted = moved.shift(1, 3)  # blocks of 2: drop the first block
    np.testing.assert_allclose(shifted.mean, [12.0, 13.0, 14.0, 15.0, 4.0, 5.0])
    np.testing.assert_allclose(moved.shift(3, 3).mean, initial)
    np.testing.assert_allclose(moved.shift(1, 6).mean, [11.0, 12.0, 13.0, 14.0, 15.0, 5.0])
    assert moved.shift(0, 3) is moved
    with pytest.raises(ValueError, match="time_steps=3"):
        moved.shift(4, 3)
    with pytest.raises(ValueError, match="divide"):
        moved.shift(1, 4)


def test_adaptive_shift_moves_variances() -> None:
    dist = AdaptiveGaussian(np.zeros(4), np.array([1.0, 2.0, 3.0, 4.0]))
    narrowed = dist.update(np.zeros((1, 4)), np.ones(1), 0.5)
    np.testing.assert_allclose(narrowed.variance, [0.5, 1.0, 1.5, 2.0])
    np.testing.assert_allclose(narrowed.shift(1, 4).variance, [1.0, 1.5, 2.0, 4.0])


def test_sampling_is_reproducible_and_uses_only_the_generator() -> None:
    dist = Gaussian(np.zeros(3), FULL_COV)
    a = dist.sample(10, rng=np.random.default_rng(5))
    b = dist.sample(10, rng=np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)
    with pytest.raises(TypeError, match="Generator"):
        dist.sample(10, rng=np.random.RandomState(0))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="Generator"):
        dist.sample(10, rng=5)  # type: ignore[arg-type]


def test_bad_construction() -> None:
    with pytest.raises(ValueError, match="positive definite"):
        Gaussian(np.zeros(2), np.array([[1.0, 2.0], [2.0, 1.0]]))
    with pytest.raises(ValueError, match="symmetric"):
        Gaussian(np.zeros(2), np.array([[1.0, 0.5], [0.0, 1.0]]))
    with pytest.raises(ValueError, match="positive"):
        Gaussian(np.zeros(2), np.array([1.0, 0.0]))
    with pytest.raises(ShapeError):
        Gaussian(np.zeros(2), np.ones(3))
    with pytest.raises(ShapeError):
        Gaussian(np.zeros((2, 1)), np.ones(2))
    with pytest.raises(ValueError, match="finite"):
        Gaussian(np.array([0.0, np.nan]), np.ones(2))
    with pytest.raises(ValueError, match="positive"):
        AdaptiveGaussian(np.zeros(2), np.array([1.0, -1.0]))
    with pytest.raises(ValueError, match="min_variance"):
        AdaptiveGaussian(np.zeros(2), np.ones(2), min_variance=0.0)


def test_bad_calls() -> None:
    dist = Gaussian(np.zeros(2), np.ones(2))
    with pytest.raises(ValueError, match="divide"):
        dist.shift(1, 3)
    with pytest.raises(ShapeError):
        dist.step(np.zeros(3), 0.1)
    with pytest.raises(ValueError, match="step_size"):
        dist.step(np.zeros(2), -0.1)
    with pytest.raises(ValueError, match="finite"):
        dist.step(np.array([np.inf, 0.0]), 0.1)
    with pytest.raises(ShapeError):
        dist.sufficient_statistics(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="sum to 1"):
        dist.gradient(np.zeros((2, 2)), np.array([0.5, 0.6]))
    with pytest.raises(ValueError, match="n must be"):
        dist.sample(0, rng=np.random.default_rng(0))


def test_parameters_are_read_only() -> None:
    dist = Gaussian(np.zeros(2), np.ones(2))
    with pytest.raises(ValueError, match="read-only"):
        dist.mean[0] = 1.0


def test_subclass_that_skips_the_base_initialiser_gets_a_clear_error() -> None:
    class Forgetful(Gaussian):
        def __init__(self) -> None:
            pass

    with pytest.raises(TypeError, match=r"super\(\)\.__init__"):
        Forgetful().sample(1, rng=np.random.default_rng(0))


@pytest.mark.parametrize("location", [0.0, 1e5, 1e6, -1e7])
def test_adaptive_update_is_exact_far_from_the_origin(location: float) -> None:
    rng = np.random.default_rng(3)
    dist = AdaptiveGaussian(np.full(2, location), np.full(2, 1e-4))
    eta = dist.sample(40, rng=rng)
    weights = rng.dirichlet(np.ones(40))
    new = dist.update(eta, weights, 0.5)
    centred = eta - location
    expected = 0.5 * 1e-4 + 0.5 * weights @ centred**2
    np.testing.assert_allclose(new.variance, expected, rtol=1e-9)
    np.testing.assert_allclose(new.mean - location, 0.5 * weights @ centred, rtol=1e-6, atol=1e-9)
