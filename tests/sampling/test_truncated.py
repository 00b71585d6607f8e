"""TruncatedGaussian: feasibility, moments against scipy and mpmath, the step."""

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from rs3kit.sampling import TruncatedGaussian
from rs3kit.sampling._truncnorm import truncnorm_moments
from rs3kit.testing import check_sampling_distribution

LOC = np.array([0.0, 2.0, -3.0, 9.5, 0.0, 1.0])
VARIANCE = np.array([1.0, 4.0, 0.25, 9.0, 1.0, 0.01])
LOWER = np.array([-1.0, -10.0, -2.0, -10.0, -np.inf, 0.0])
UPPER = np.array([1.0, 10.0, 2.0, 10.0, 0.5, np.inf])


def _reference() -> TruncatedGaussian:
    return TruncatedGaussian(LOC, VARIANCE, LOWER, UPPER)


@pytest.mark.parametrize(
    "distribution",
    [
        _reference(),
        TruncatedGaussian(np.zeros(4), np.full(4, 4.0), -np.ones(4), np.ones(4)),
    ],
    ids=repr,
)
def test_contract(distribution: TruncatedGaussian) -> None:
    check_sampling_distribution(distribution, rng=np.random.default_rng(0))


def test_contract_with_the_shift() -> None:
    # The Table 1 layout: the same bounds and variance in every block of (T, nu = 2).
    dist = TruncatedGaussian(
        np.tile([0.3, -0.5], 4), np.tile([4.0, 1.0], 4), np.tile([-1.0, -2.0], 4), np.full(8, 2.0)
    )
    check_sampling_distribution(dist, rng=np.random.default_rng(0), time_steps=4)


def _scipy(loc: np.ndarray, variance: np.ndarray, lower: np.ndarray, upper: np.ndarray):
    scale = np.sqrt(variance)
    return stats.truncnorm((lower - loc) / scale, (upper - loc) / scale, loc=loc, scale=scale)


def test_moments_match_scipy() -> None:
    dist = _reference()
    reference = _scipy(LOC, VARIANCE, LOWER, UPPER)
    np.testing.assert_allclose(dist.mean, reference.mean(), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(dist.truncated_variance, reference.var(), rtol=1e-9)


def test_samples_are_feasible_and_match_scipy_moments() -> None:
    dist = _reference()
    size = 10**6
    samples = dist.sample(size, rng=np.random.default_rng(7))
    assert (samples >= LOWER).all()
    assert (samples <= UPPER).all()
    reference = _scipy(LOC, VARIANCE, LOWER, UPPER)
    mean, variance = reference.mean(), reference.var()
    # Standard errors of the sample mean and of the sample variance.
    fourth = (
        reference.moment(4)
        - 4 * mean * reference.moment(3)
        + 6 * mean**2 * reference.moment(2)
        - 3 * mean**4
    )
    mean_se = np.sqrt(variance / size)
    variance_se = np.sqrt((fourth - variance**2) / size)
    assert (np.abs(samples.mean(0) - mean) < 6 * mean_se).all()
    assert (np.abs(samples.var(0) - variance) < 6 * variance_se).all()
    # The truncation matters: the untruncated moments would fail this test.
    assert (np.abs(LOC[:4] - mean[:4]) > 6 * mean_se[:4]).any()


@given(
    loc=st.floats(-50.0, 50.0),
    log_variance=st.floats(-6.0, 6.0),
    lower=st.floats(-20.0, 20.0),
    width=st.floats(1e-3, 40.0),
    seed=st.integers(0, 2**32 - 1),
)
@settings(max_examples=200, deadline=None)
def test_samples_always_inside_the_box(
    loc: float, log_variance: float, lower: float, width: float, seed: int
) -> None:
    variance = np.exp(log_variance)
    upper = lower + width
    margin = 30.0 * np.sqrt(variance)
    loc = float(np.clip(loc, lower - margin, upper + margin))
    dist = TruncatedGaussian(
        np.array([loc]), np.array([variance]), np.array([lower]), np.array([upper])
    )
    samples = dist.sample(2000, rng=np.random.default_rng(seed))
    assert np.isfinite(samples).all()
    assert (samples >= lower).all()
    assert (samples <= upper).all()
    assert lower <= dist.mean[0] <= upper


def _mp_moments(a: float, b: float) -> tuple[float, float]:
    with mpmath.workdps(80):
        sign = 1
        a_mp, b_mp = mpmath.mpf(a), mpmath.mpf(b)
        if a_mp + b_mp > 0:
            a_mp, b_mp, sign = -b_mp, -a_mp, -1
        mass = mpmath.ncdf(b_mp) - mpmath.ncdf(a_mp)
        pa, pb = mpmath.npdf(a_mp), mpmath.npdf(b_mp)
        mean = (pa - pb) / mass
        variance = 1 + (a_mp * pa - b_mp * pb) / mass - mean**2
        return sign * float(mean), float(variance)


@pytest.mark.parametrize(
    ("a", "b"),
    [
        (-2.0, 1.0),
        (3.0, 8.0),
        (-60.0, -40.0),
        (40.0, 60.0),
        (-31.0, -30.0),
        (29.0, 35.0),
        (-5.0, 5.0),
    ],
)
def test_moments_far_in_the_tails_match_mpmath(a: float, b: float) -> None:
    mean, variance = truncnorm_moments(np.array([a]), np.array([b]))
    reference_mean, reference_variance = _mp_moments(a, b)
    np.testing.assert_allclose(mean, [reference_mean], rtol=1e-13)
    np.testing.assert_allclose(variance, [reference_variance], rtol=1e-8)


def test_step_is_a_newton_step_on_the_truncated_mean() -> None:
    dist = _reference()
    gradient = 0.05 * np.ones(6)
    for alpha in (1e-2, 1e-3):
        moved = dist.step(gradient, alpha)
        np.testing.assert_allclose(
            moved.loc, LOC + alpha * VARIANCE / dist.truncated_variance * gradient, rtol=1e-14
        )
        # First order: m(mu') = m + alpha g, with an O(alpha^2) error.
        error = np.abs(moved.mean - (dist.mean + alpha * gradient))
        assert (error < 50 * alpha**2 * np.abs(gradient)).all()


def test_update_concentrates_at_an_active_bound() -> None:
    # All weight on samples at the upper bound: the mean moves to the bound and
    # the location beyond it, but stays within 30 sigma.
    dist = TruncatedGaussian(np.zeros(1), np.ones(1), -np.ones(1), np.ones(1))
    for _ in range(200):
        dist = dist.update(np.ones((1, 1)), np.ones(1), 1.0)
    assert dist.mean[0] > 0.95
    assert dist.loc[0] <= 1.0 + 30.0
    samples = dist.sample(1000, rng=np.random.default_rng(0))
    assert (samples <= 1.0).all()
    assert (samples >= -1.0).all()


def test_shift_and_natural_parameters() -> None:
    dist = TruncatedGaussian(
        np.array([0.1, 0.2, 0.3, 0.4]), np.full(4, 2.0), -np.ones(4), np.ones(4)
    )
    np.testing.assert_allclose(dist.natural_parameters, [0.05, 0.1, 0.15, 0.2])
    moved = dist.with_natural_parameters(np.array([0.25, 0.25, 0.25, 0.25]))
    np.testing.assert_allclose(moved.loc, [0.5, 0.5, 0.5, 0.5])
    np.testing.assert_allclose(moved.shift(2, 4).loc, [0.5, 0.5, 0.3, 0.4])


def test_bad_construction() -> None:
    ones = np.ones(2)
    with pytest.raises(ValueError, match="below upper"):
        TruncatedGaussian(np.zeros(2), ones, ones, ones)
    with pytest.raises(ValueError, match="positive"):
        TruncatedGaussian(np.zeros(2), np.array([1.0, 0.0]), -ones, ones)
    with pytest.raises(ValueError, match="30 standard deviations"):
        TruncatedGaussian(np.array([0.0, 40.0]), ones, -ones, ones)
    with pytest.raises(ValueError, match="NaN"):
        TruncatedGaussian(np.zeros(2), ones, np.array([np.nan, -1.0]), ones)
    with pytest.raises(ValueError, match="below upper"):
        TruncatedGaussian(np.zeros(2), ones, np.array([np.inf, -1.0]), np.array([np.inf, 1.0]))
    dist = TruncatedGaussian(np.zeros(2), ones, -ones, ones)
    with pytest.raises(ValueError, match="30 standard deviations"):
        dist.with_natural_parameters(np.array([100.0, 0.0]))


def test_the_largest_uniform_draw_gives_a_finite_sample() -> None:
    class Extreme(np.random.Generator):
        def random(self, size=None, dtype=np.float64, out=None):
            return np.full(size, 1.0 - 2.0**-53) if self.flip else np.zeros(size)

    for flip in (True, False):
        generator = Extreme(np.random.PCG64(0))
        generator.flip = flip
        dist = TruncatedGaussian(
            np.zeros(2), np.ones(2), np.array([-np.inf, 0.0]), np.array([np.inf, 1.0])
        )
        samples = dist.sample(3, rng=generator)
        assert np.isfinite(samples).all()
        assert (samples[:, 1] >= 0.0).all()
        assert (samples[:, 1] <= 1.0).all()


def test_narrow_box_step_moves_the_right_way() -> None:
    dist = TruncatedGaussian(np.zeros(1), np.full(1, 1e6), np.array([-1e-4]), np.array([1e-4]))
    assert dist.truncated_variance[0] == pytest.approx((2e-4) ** 2 / 12, rel=1e-9)
    moved = dist.step(np.array([1e-6]), 0.5)
    assert moved.loc[0] > 0.0
    assert moved.mean[0] > dist.mean[0]


def test_a_location_held_at_the_edge_survives_the_natural_round_trip() -> None:
    # A step far past the box clamps the location to lower - 30 sigma; the
    # Polyak average rebuilds it as sigma^2 (loc / sigma^2), which rounds past
    # that edge (for this variance on every try). It must be clamped, not
    # refused: a tuning study's controller once stopped on it.
    variance = 13.26920926989762
    dist = TruncatedGaussian(
        np.zeros(10), np.full(10, variance), -np.full(10, 10.0), np.full(10, 10.0)
    )
    edge = -10.0 - 30.0 * np.sqrt(variance)
    held = dist.step(np.full(10, -1e6), 1.0)
    np.testing.assert_array_equal(held.loc, np.full(10, edge))
    assert (held.natural_parameters * variance < edge).any()  # the rounding it meets
    rebuilt = held.with_natural_parameters(held.natural_parameters)
    np.testing.assert_array_equal(rebuilt.loc, held.loc)
    with pytest.raises(ValueError, match="within 30 standard deviations"):
        held.with_natural_parameters(held.natural_parameters * 1.001)
