"""Re-centring a distribution: the same spread around a new location."""

import numpy as np
import pytest

from rs3kit.exceptions import ShapeError
from rs3kit.sampling import (
    AdaptiveGaussian,
    ColoredGaussian,
    Gaussian,
    SamplingDistribution,
    TruncatedGaussian,
)


def test_the_built_in_families_move_only_their_centre() -> None:
    target = np.array([0.5, -0.25, 1.0])
    gaussian = Gaussian(np.zeros(3), np.diag([1.0, 2.0, 3.0]))
    moved = gaussian.recentred(target)
    np.testing.assert_array_equal(moved.mean, target)
    np.testing.assert_array_equal(moved.cov, gaussian.cov)
    adaptive = AdaptiveGaussian(np.zeros(3), np.ones(3))._with(np.ones(3), np.full(3, 0.1))
    np.testing.assert_array_equal(adaptive.recentred(target).variance, np.full(3, 0.1))
    resetting = AdaptiveGaussian(np.zeros(3), np.ones(3), reset_variance=True)
    shrunk = resetting._with(np.ones(3), np.full(3, 0.1))
    np.testing.assert_array_equal(shrunk.recentred(target).variance, np.ones(3))
    colored = ColoredGaussian(np.zeros(4), np.ones(4), horizon=4, beta=1.0)
    assert isinstance(colored.recentred(np.ones(4)), ColoredGaussian)
    truncated = TruncatedGaussian(np.zeros(3), np.ones(3), -np.ones(3), np.ones(3))
    moved_truncated = truncated.recentred(target)
    np.testing.assert_array_equal(moved_truncated.location, target)
    np.testing.assert_array_equal(moved_truncated.loc, target)
    assert not np.allclose(moved_truncated.mean, target)  # the truncated mean differs


def test_bad_locations_and_families_are_refused() -> None:
    gaussian = Gaussian(np.zeros(2), np.ones(2))
    with pytest.raises(ShapeError, match="location"):
        gaussian.recentred(np.zeros(3))
    with pytest.raises(ValueError, match="location"):
        gaussian.recentred(np.array([0.0, np.nan]))

    class Plain(Gaussian):
        _recentred = SamplingDistribution._recentred  # the base's: refuses

    with pytest.raises(TypeError, match="cannot be re-centred"):
        Plain(np.zeros(2), np.ones(2)).recentred(np.zeros(2))
