"""The contract checks catch broken implementations (they can fail)."""

import re
from pathlib import Path

import numpy as np
import pytest

from rs3kit.risk import Expectation, RiskMeasure
from rs3kit.sampling import (
    AdaptiveGaussian,
    Gaussian,
    SamplingDistribution,
    TimeIndexedDistribution,
    shift_blocks,
)
from rs3kit.shape import Exponential, ShapeFunction
from rs3kit.testing import check_risk_measure, check_sampling_distribution, check_shape_function


def rng() -> np.random.Generator:
    return np.random.default_rng(0)


# -- risk measures -----------------------------------------------------------


class Scaled(RiskMeasure):
    """Twice the mean: not translation-equivariant."""

    def _evaluate(self, costs, weights):
        return 2.0 * costs.mean(axis=-1)


class OrderDependent(RiskMeasure):
    """The first scenario's cost."""

    def _evaluate(self, costs, weights):
        return costs[:, 0].copy()


class IgnoresWeights(RiskMeasure):
    """The unweighted mean, whatever the weights."""

    def _evaluate(self, costs, weights):
        return costs.mean(axis=-1)


class NanOnInf(RiskMeasure):
    """The mean, but NaN where a cost is +inf."""

    def _evaluate(self, costs, weights):
        return np.where(np.isinf(costs).any(axis=-1), np.nan, Expectation()(costs, weights))


class Mutating(RiskMeasure):
    """Overwrites its input after use."""

    def _evaluate(self, costs, weights):
        risk = Expectation()(costs, weights)
        costs[...] = 0.0
        return risk


@pytest.mark.parametrize(
    ("measure", "message"),
    [
        (Scaled(), "translation-equivariant"),
        (OrderDependent(), "order of the scenarios"),
        (IgnoresWeights(), "order of weighted scenarios|weight 0"),
        (NanOnInf(), "NaN for \\+inf"),
        (Mutating(), "modified its input|not deterministic"),
    ],
)
def test_risk_check_catches(measure: RiskMeasure, message: str) -> None:
    with pytest.raises(AssertionError, match=message):
        check_risk_measure(measure, rng=rng())


# -- shape functions ---------------------------------------------------------


class Increasing(ShapeFunction):
    """Prefers high risks."""

    def _weights(self, values):
        return values - values.min() + 1.0


class PositionBased(ShapeFunction):
    """Weights by position, not by value."""

    def _weights(self, values):
        return np.linspace(2.0, 1.0, values.shape[0])


class Overflowing(ShapeFunction):
    """Exponential weights without subtracting the best value."""

    def _weights(self, values):
        with np.errstate(over="ignore"):
            weights = np.exp(-values)
        return np.where(np.isfinite(weights), weights, 1.0)


@pytest.mark.parametrize(
    ("shape", "message"),
    [
        (Increasing(), "not monotone"),
        (PositionBased(), "not monotone|permutation"),
        (Overflowing(), "not monotone|spanning"),
    ],
)
def test_shape_check_catches(shape: ShapeFunction, message: str) -> None:
    with pytest.raises(AssertionError, match=message):
        check_shape_function(shape, rng=rng())


def test_builtin_shape_passes() -> None:
    check_shape_function(Exponential(3.0), rng=rng())


# -- sampling distributions --------------------------------------------------


class WrongMeanStatistics(Gaussian):
    """Claims a mean statistic that its sampler does not have."""

    @property
    def mean_statistics(self):
        return self.mean + 0.1


class GlobalRandom(Gaussian):
    """Draws from NumPy's global random state."""

    def _sample(self, n, rng):
        return self.mean + np.random.standard_normal((n, self.dim))  # noqa: NPY002


class NotReproducible(Gaussian):
    """Ignores the generator it is given."""

    def _sample(self, n, rng):
        return self.mean + np.random.default_rng().standard_normal((n, self.dim))


class BrokenRoundTrip(Gaussian):
    """with_natural_parameters forgets the covariance."""

    def _with_natural_parameters(self, theta):
        return self._with_mean(theta)


class WrongWayStep(Gaussian):
    """Steps against the gradient."""

    def _step(self, gradient, step_size):
        return self._with_mean(self.mean - step_size * gradient)


class PlainGradientStep(Gaussian):
    """The paper's literal plain-gradient step, scaled by 25: theta + 25 alpha g."""

    def _step(self, gradient, step_size):
        return self._with_natural_parameters(self.natural_parameters + 25 * step_size * gradient)


class WrongFisher(Gaussian):
    """Claims twice the covariance as its Fisher information (and steps by it)."""

    @property
    def fisher_information(self):
        return 2.0 * self.cov

    def _step(self, gradient, step_size):
        return self._with_mean(self.mean + 0.5 * step_size * gradient)


class StaleUpdate(Gaussian):
    """update forgets the step size."""

    def _update(self, eta, weights, step_size):
        return self._with_mean(weights @ eta)


class ShiftBackwards(Gaussian):
    """Shifts the blocks the wrong way (block t - 1 moves to t)."""

    def _shift(self, steps, time_steps):
        block = self.dim // time_steps
        head = self._initial_mean[: block * steps]
        return self._with_mean(np.concatenate([head, self.mean[: -block * steps]]))


class ShiftKeepsTail(Gaussian):
    """Moves the blocks but does not re-initialise the tail (repeats the last block)."""

    def _shift(self, steps, time_steps):
        block = self.dim // time_steps
        kept, last = self.mean[block * steps :], self.mean[-block:]
        return self._with_mean(np.concatenate([kept, np.tile(last, steps)]))


class ShiftMeanOnly(AdaptiveGaussian):
    """Shifts the mean but leaves the variances in place."""

    def _shift(self, steps, time_steps):
        mean = shift_blocks(self._mean, self._initial_mean, steps, time_steps)
        return self._with(mean, self._variance)


class UnitNormal(SamplingDistribution):
    """The minimal family: four members, the base class holds theta."""

    def __init__(self, mean):
        super().__init__(len(mean), natural_parameters=mean)

    @property
    def mean_statistics(self):
        return self.natural_parameters

    @property
    def fisher_information(self):
        return np.ones(self.dim)

    def _sample(self, n, rng):
        return self.natural_parameters + rng.standard_normal((n, self.dim))

    def _sufficient_statistics(self, eta):
        return eta


class TimeUnitNormal(TimeIndexedDistribution, UnitNormal):
    """The same family, time-indexed: the shift comes from the base class."""


class StaleSampler(UnitNormal):
    """Caches its mean at construction, so a step (a copy with new theta) samples the old one."""

    def __init__(self, mean):
        super().__init__(mean)
        self._cached = np.array(mean, dtype=float)

    def _sample(self, n, rng):
        return self._cached + rng.standard_normal((n, self.dim))


@pytest.mark.parametrize(
    ("distribution", "message"),
    [
        (WrongMeanStatistics(np.zeros(2), np.ones(2)), "mean_statistics"),
        (GlobalRandom(np.zeros(2), np.ones(2)), "reproducible|global random state"),
        (NotReproducible(np.zeros(2), np.ones(2)), "not reproducible"),
        (BrokenRoundTrip(np.ones(2), np.full(2, 4.0)), "round-trip"),
        (WrongWayStep(np.zeros(2), np.ones(2)), "natural-gradient step"),
        (PlainGradientStep(np.zeros(4), np.full(4, 4.0)), "natural-gradient step"),
        (WrongFisher(np.zeros(2), np.ones(2)), "fisher_information"),
        (StaleUpdate(np.zeros(2), np.ones(2)), "update"),
        (StaleSampler(np.zeros(2)), "mean_statistics"),
    ],
    ids=lambda value: type(value).__name__ if not isinstance(value, str) else value,
)
def test_sampling_check_catches(distribution: Gaussian, message: str) -> None:
    with pytest.raises(AssertionError, match=message):
        check_sampling_distribution(distribution, rng=rng())


@pytest.mark.parametrize(
    ("distribution", "message"),
    [
        (ShiftBackwards(np.arange(6.0), np.ones(6)), "block t \\+ 2 of the mean"),
        (ShiftKeepsTail(np.arange(6.0), np.ones(6)), "tail of the mean"),
        (ShiftMeanOnly(np.zeros(6), np.full(6, 2.0)), "of the mean statistics"),
    ],
    ids=lambda value: type(value).__name__ if not isinstance(value, str) else value,
)
def test_shift_check_catches(distribution: Gaussian, message: str) -> None:
    with pytest.raises(AssertionError, match=message):
        check_sampling_distribution(distribution, rng=rng(), time_steps=6)


def test_the_minimal_families_pass_and_shift() -> None:
    check_sampling_distribution(UnitNormal(np.array([0.0, 1.0])), rng=rng())
    family = TimeUnitNormal(np.arange(6.0))
    check_sampling_distribution(family, rng=rng(), time_steps=3)
    moved = family.step(np.full(6, 10.0), 1.0)
    np.testing.assert_allclose(moved.mean, np.arange(6.0) + 10.0)
    np.testing.assert_allclose(moved.shift(1, 3).mean, [12.0, 13.0, 14.0, 15.0, 4.0, 5.0])


def test_failure_messages_name_the_class() -> None:
    class Anonymous(UnitNormal):
        def __repr__(self):
            return object.__repr__(self)

        @property
        def mean_statistics(self):
            return self.natural_parameters + 1.0

    with pytest.raises(AssertionError, match=r"^Anonymous: ") as caught:
        check_sampling_distribution(Anonymous(np.zeros(2)), rng=rng())
    assert "0x" not in str(caught.value)


# -- errors raised by the checked code become AssertionErrors ----------------


class PowerShape(ShapeFunction):
    """``1 / (1 + r - r_min)^2``: overflows for risks spanning 1e308."""

    def _weights(self, values):
        return 1.0 / (1.0 + values - values.min()) ** 2


class MeanPlusStd(RiskMeasure):
    """The weighted mean plus a tenth of the standard deviation: ``inf - inf`` on +inf costs."""

    def _evaluate(self, costs, weights):
        w = np.full(costs.shape[1], 1.0 / costs.shape[1]) if weights is None else weights
        mean = costs @ w
        return mean + 0.1 * np.sqrt(((costs - mean[:, None]) ** 2) @ w)


class RefusesWeights(RiskMeasure):
    """The mean, but raises on weights (a TypeError from user code)."""

    def _evaluate(self, costs, weights):
        if weights is not None:
            raise TypeError("weights are not supported")
        return costs.mean(axis=1)


class TypeErrorOnNaN(RiskMeasure):
    """Bypasses the base class's validation and raises TypeError for NaN."""

    def __call__(self, costs, weights=None):
        if np.isnan(np.asarray(costs)).any():
            raise TypeError("no NaN here")
        return super().__call__(costs, weights)

    def _evaluate(self, costs, weights):
        return Expectation()._evaluate(costs, weights)


class BrokenStatistics(UnitNormal):
    """Its sufficient statistics raise (an IndexError from user code)."""

    def _sufficient_statistics(self, eta):
        return eta[:, self.dim + 5]


def test_a_floating_point_error_in_a_shape_function_names_the_property() -> None:
    with pytest.raises(AssertionError) as caught:
        check_shape_function(PowerShape(), rng=rng())
    message = str(caught.value)
    assert message.startswith("PowerShape: raised FloatingPointError (overflow encountered in")
    assert "while checking that risks spanning 1e-300..1e308 give finite weights" in message
    assert "on risks of shape (50,) from -1e300 to 1.7e308" in message
    assert isinstance(caught.value.__cause__, FloatingPointError)


def test_a_floating_point_error_in_a_risk_measure_names_the_property() -> None:
    with pytest.raises(AssertionError) as caught:
        check_risk_measure(MeanPlusStd(), rng=rng())
    message = str(caught.value)
    assert message.startswith(
        "MeanPlusStd: raised FloatingPointError (invalid value encountered in subtract)"
    )
    assert "while checking that +inf costs (diverged rollouts) give no NaN" in message
    assert "every cost of row 1 +inf" in message
    assert isinstance(caught.value.__cause__, FloatingPointError)


def test_any_exception_of_the_checked_code_becomes_an_assertion_error() -> None:
    with pytest.raises(AssertionError, match=r"^RefusesWeights: raised TypeError \(weights are "):
        check_risk_measure(RefusesWeights(), rng=rng())
    with pytest.raises(AssertionError, match=r"TypeError \(no NaN here\) for NaN costs") as caught:
        check_risk_measure(TypeErrorOnNaN(), rng=rng())
    assert isinstance(caught.value.__cause__, TypeError)
    broken = r"^BrokenStatistics\(dim=2\): raised IndexError"
    with pytest.raises(AssertionError, match=broken) as caught:
        check_sampling_distribution(BrokenStatistics(np.zeros(2)), rng=rng())
    assert "while checking the moments of T(eta)" in str(caught.value)
    assert isinstance(caught.value.__cause__, IndexError)


def test_the_contract_failures_themselves_are_not_wrapped() -> None:
    with pytest.raises(AssertionError, match=r"^NanOnInf: gave NaN for \+inf costs$") as caught:
        check_risk_measure(NanOnInf(), rng=rng())
    assert caught.value.__cause__ is None


def test_the_contracts_module_has_no_control_characters() -> None:
    import rs3kit.testing.contracts as contracts

    source = Path(contracts.__file__).read_bytes()
    assert not re.search(rb"[\x00-\x08\x0b-\x1f]", source)
    doc = check_sampling_distribution.__doc__ or ""
    assert r":math:`\theta`" in doc
    assert r":math:`\alpha F^{-1} g`" in doc
