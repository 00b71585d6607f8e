"""Gaussian truncated to box bounds, sampled so that every sample is feasible."""

from __future__ import annotations

import copy
import functools
from typing import Self

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_no_nan
from rs3kit.sampling._common import frozen, parameter_vector
from rs3kit.sampling._truncnorm import truncnorm_moments, truncnorm_sample
from rs3kit.sampling.base import TimeIndexedDistribution, shift_blocks

__all__ = ["TruncatedGaussian"]

FloatArray = NDArray[np.float64]

# The location is kept within this many standard deviations of the box: beyond
# it the distribution is all but a point mass at the bound, and the moments lose
# precision (see ``_truncnorm``).
LOCATION_MARGIN = 30.0


_TINY = float(np.finfo(np.float64).tiny)


class TruncatedGaussian(TimeIndexedDistribution):
    r"""Independent normals truncated to a box, with fixed variances.

    The box constraints of the controls are met by construction: every sample
    lies inside ``[lower, upper]`` (inverse-CDF sampling of the truncated
    normal, as Boutselis et al. 2019 and the paper do; nothing is clipped).

    Parameters
    ----------
    loc : array_like of shape (D,)
        The initial location :math:`\mu` (the mean before truncation).
    variance : array_like of shape (D,)
        The fixed variances :math:`\sigma^2 > 0` before truncation.
    lower, upper : array_like of shape (D,)
        The box, ``lower < upper``; either may be infinite on a coordinate.

    Notes
    -----
    Truncating to a fixed box keeps the normal an exponential family with
    :math:`T(\eta) = \eta` and :math:`\theta = \mu / \sigma^2`; only the
    log-partition changes, so :math:`\nabla A(\theta)` is the truncated mean
    :math:`m` (the :attr:`mean`) and the Fisher information is the truncated
    variance :math:`v`. The natural-gradient step is therefore

    .. math:: \mu' = \mu + \alpha\,\frac{\sigma^2}{v}\,
              \Big(\textstyle\sum_n w_n \eta_n - m\Big),

    one Newton step of :math:`m(\mu') = m + \alpha g`. The location is then
    kept within 30 standard deviations of the box. :meth:`shift` moves the
    location; variances and bounds are fixed.

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.sampling import TruncatedGaussian
    >>> dist = TruncatedGaussian(np.zeros(2), np.full(2, 4.0), -np.ones(2), np.ones(2))
    >>> samples = dist.sample(1000, rng=np.random.default_rng(0))
    >>> bool(np.all(np.abs(samples) <= 1.0))
    True
    """

    def __init__(
        self,
        loc: ArrayLike,
        variance: ArrayLike,
        lower: ArrayLike,
        upper: ArrayLike,
    ) -> None:
        self._loc = parameter_vector(loc, "loc")
        dim = self._loc.shape[0]
        self._variance = parameter_vector(variance, "variance", dim)
        if (self._variance < _TINY).any():
            message = (
                f"variance must be positive and not subnormal (>= {_TINY:.3g}; the natural "
                f"parameters loc / variance would overflow), got {float(self._variance.min())!r}"
            )
            raise ValueError(message)
        self._scale = frozen(np.sqrt(self._variance))
        bounds = []
        for name, value in (("lower", lower), ("upper", upper)):
            array = as_array(value, name, ndim=1, shape=(dim,))
            check_no_nan(array, name)
            bounds.append(frozen(array))
        self._lower, self._upper = bounds
        if not (self._lower < self._upper).all():
            message = "lower must be below upper on every coordinate"
            raise ValueError(message)
        # The truncated variance is at most width**2 / 12: it must stay a
        # normal float, or the natural step divides by zero.
        width = self._upper - self._lower
        if (width * width / 12.0 < _TINY).any():
            message = (
                "upper - lower must be at least 5.2e-154 on every coordinate (a narrower "
                f"box's variance underflows to 0), got {float(width.min())!r}"
            )
            raise ValueError(message)
        margin = LOCATION_MARGIN * self._scale
        self._loc_low, self._loc_high = frozen(self._lower - margin), frozen(self._upper + margin)
        self._check_location(self._loc)
        super().__init__(dim)
        self._initial_loc = self._loc

    def _location_range(self) -> tuple[FloatArray, FloatArray]:
        """The interval the location is kept in.

        Returns
        -------
        low, high : ndarray of shape (D,)
            ``lower - 30 sigma`` and ``upper + 30 sigma``.
        """
        return self._loc_low, self._loc_high

    def _check_location(self, loc: FloatArray) -> None:
        """Raise ``ValueError`` if ``loc`` is more than 30 sigma outside the box.

        Parameters
        ----------
        loc : ndarray of shape (D,)
            A location.
        """
        low, high = self._location_range()
        if ((loc < low) | (loc > high)).any():
            message = (
                "loc must lie within 30 standard deviations of the box "
                "[lower, upper] on every coordinate"
            )
            raise ValueError(message)

    @functools.cached_property
    def _moments(self) -> tuple[FloatArray, FloatArray]:
        """The truncated mean and variance, computed on first use.

        Lazy because a controller makes distributions whose moments it never
        reads (the last iterate of a solve, before averaging).
        """
        a = (self._lower - self._loc) / self._scale
        b = (self._upper - self._loc) / self._scale
        mean, variance = truncnorm_moments(a, b)
        return frozen(self._loc + self._scale * mean), frozen(self._variance * variance)

    def _cache_moments(self, mean: FloatArray, variance: FloatArray) -> None:
        """Take the moments from a faster implementation (the compiled kernel's).

        Parameters
        ----------
        mean, variance : ndarray of shape (D,)
            The truncated mean and variance of this distribution, as
            :attr:`_moments` would compute them (to about ``1e-12``).
        """
        if "_moments" not in self.__dict__:
            self.__dict__["_moments"] = (frozen(mean), frozen(variance))

    def _with_loc(self, loc: FloatArray) -> Self:
        """A copy with another location (clamped to the allowed range).

        Parameters
        ----------
        loc : ndarray of shape (D,)
            The new location.

        Returns
        -------
        TruncatedGaussian
            The new distribution.
        """
        new = copy.copy(self)
        new._loc = frozen(np.minimum(np.maximum(loc, self._loc_low), self._loc_high))
        new.__dict__.pop("_moments", None)
        return new

    @property
    def n_statistics(self) -> int:
        """Length ``S = D`` of the statistics."""
        return self.dim

    @property
    def loc(self) -> FloatArray:
        r"""The location :math:`\mu` before truncation, shape ``(D,)``."""
        return self._loc

    @property
    def location(self) -> FloatArray:
        """The location before truncation (:attr:`loc`), shape ``(D,)``."""
        return self._loc

    def _recentred(self, location: FloatArray) -> Self:
        """The same variances and bounds around the location ``location`` (clamped)."""
        return self._with_loc(location)

    @property
    def variance(self) -> FloatArray:
        """The fixed variances before truncation, shape ``(D,)``."""
        return self._variance

    @property
    def lower(self) -> FloatArray:
        """The lower bounds, shape ``(D,)``."""
        return self._lower

    @property
    def upper(self) -> FloatArray:
        """The upper bounds, shape ``(D,)``."""
        return self._upper

    @property
    def mean(self) -> FloatArray:
        """The truncated mean, always inside the box, shape ``(D,)``."""
        return self._moments[0]

    @property
    def truncated_variance(self) -> FloatArray:
        """The variances of the truncated distribution, shape ``(D,)``."""
        return self._moments[1]

    @property
    def natural_parameters(self) -> FloatArray:
        r"""The natural parameters :math:`\theta = \mu / \sigma^2`, shape ``(D,)``."""
        return self._loc / self._variance

    @property
    def mean_statistics(self) -> FloatArray:
        r"""The mean statistics: the truncated mean :math:`\nabla A(\theta)`, shape ``(D,)``."""
        return self._moments[0]

    @property
    def fisher_information(self) -> FloatArray:
        r"""The Fisher information: the truncated variances :math:`v`, shape ``(D,)``."""
        return self._moments[1]

    def _sample(self, n: int, rng: np.random.Generator) -> FloatArray:
        """Inverse-CDF samples inside the box (see base class)."""
        # random() lies in [0, 1 - 2**-53]; lifting 0 keeps the uniforms strictly
        # inside (0, 1), so an unbounded side never yields an infinite sample.
        uniform = np.maximum(rng.random((n, self.dim)), 2.0**-54)
        a = (self._lower - self._loc) / self._scale
        b = (self._upper - self._loc) / self._scale
        samples = self._loc + self._scale * truncnorm_sample(a, b, uniform)
        # Guard against the last-bit rounding of loc + scale * x only.
        return np.clip(samples, self._lower, self._upper)

    def _sufficient_statistics(self, eta: FloatArray) -> FloatArray:
        """``T(eta) = eta`` (see base class)."""
        return eta.copy()

    def _step(self, gradient: FloatArray, step_size: float) -> Self:
        """The natural-gradient step of the class notes (see base class)."""
        return self._with_loc(
            self._loc + step_size * self._variance / self._moments[1] * gradient
        )

    def _shift(self, steps: int, time_steps: int) -> Self:
        """Shift the location, re-initialising its tail (see base class)."""
        return self._with_loc(shift_blocks(self._loc, self._initial_loc, steps, time_steps))

    def _with_natural_parameters(self, theta: FloatArray) -> Self:
        """``mu = sigma^2 theta`` (see base class).

        A location a rounding error past the allowed range is clamped: the
        Polyak average of iterates held at the edge of the range (by steps
        that pushed them there) computes ``sigma^2 (mu / sigma^2)``, which may
        land an ulp outside it.
        """
        loc = theta * self._variance
        low, high = self._location_range()
        slack = 1e-12 * np.maximum(np.abs(low), np.abs(high))
        if ((loc < low - slack) | (loc > high + slack)).any():
            self._check_location(loc)  # raises, with the message
        return self._with_loc(loc)
