"""Gaussian sampling distributions: fixed covariance and adaptive diagonal."""

from __future__ import annotations

import copy
from typing import Self

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import LinAlgError, cho_factor, cho_solve

from rs3kit._validation import as_array, check_finite, check_real
from rs3kit.sampling._common import frozen, parameter_vector
from rs3kit.sampling.base import TimeIndexedDistribution, shift_blocks

__all__ = ["AdaptiveGaussian", "Gaussian"]

FloatArray = NDArray[np.float64]


def _positive_vector(value: ArrayLike, name: str, dim: int) -> FloatArray:
    """Validate a vector of positive finite entries of shape ``(dim,)``.

    Parameters
    ----------
    value : array_like of shape (dim,)
        The vector.
    name : str
        Its name, for error messages.
    dim : int
        The required length.

    Returns
    -------
    ndarray of shape (dim,)
        A read-only float64 copy.
    """
    array = parameter_vector(value, name, dim)
    if (array < _TINY).any():
        message = (
            f"{name} must be positive and not subnormal (>= {_TINY:.3g}; its natural "
            f"parameters 1 / {name} would overflow), got {float(array.min())!r}"
        )
        raise ValueError(message)
    return array


_TINY = float(np.finfo(np.float64).tiny)


class Gaussian(TimeIndexedDistribution):
    r"""Multivariate normal with a fixed covariance: only the mean is searched.

    Parameters
    ----------
    mean : array_like of shape (D,)
        The initial mean :math:`\mu`.
    cov : array_like of shape (D,) or (D, D)
        The fixed covariance :math:`\Sigma`: a vector of positive variances
        (diagonal :math:`\Sigma`) or a symmetric positive-definite matrix.

    Notes
    -----
    Natural parameters :math:`\theta = \Sigma^{-1}\mu`, sufficient statistics
    :math:`T(\eta) = \eta`, mean statistics :math:`\nabla A(\theta) = \mu`,
    Fisher information :math:`\Sigma`. The natural-gradient step
    :math:`\theta + \alpha\Sigma^{-1} g` is exactly :math:`\mu + \alpha g`;
    with normalised weights :math:`w` and :math:`\alpha = 1` it sets
    :math:`\mu = \sum_n w_n \eta_n`, the MPPI update.
    :meth:`shift` moves the mean; the covariance stays as given.

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.sampling import Gaussian
    >>> dist = Gaussian(np.zeros(3), np.full(3, 0.25))
    >>> dist.sample(5, rng=np.random.default_rng(0)).shape
    (5, 3)
    """

    def __init__(self, mean: ArrayLike, cov: ArrayLike) -> None:
        self._mean = parameter_vector(mean, "mean")
        dim = self._mean.shape[0]
        cov_array = np.asarray(cov)
        if cov_array.ndim == 1:
            self._cov = _positive_vector(cov_array, "cov", dim)
            self._scale = frozen(np.sqrt(self._cov))
            self._factor = None
        else:
            matrix = as_array(cov_array, "cov", ndim=2, shape=(dim, dim))
            check_finite(matrix, "cov")
            if not np.allclose(matrix, matrix.T, rtol=1e-12, atol=0.0):
                message = "cov must be symmetric"
                raise ValueError(message)
            try:
                self._factor = cho_factor(matrix, lower=True)
            except LinAlgError as error:
                message = "cov must be positive definite"
                raise ValueError(message) from error
            self._cov = frozen(matrix)
            self._scale = frozen(np.tril(self._factor[0]))
        super().__init__(dim)
        self._initial_mean = self._mean

    def _refit(self, eta: FloatArray, weights: FloatArray, step_size: float) -> Self:
        """The moment refit: the mean moves to ``(1 - a) mu + a sum_n w_n eta_n``.

        With a fixed covariance the mean statistics are the mean, so the refit
        is the natural-gradient step itself.
        """
        return self._update(eta, weights, step_size)

    def _recentred(self, location: FloatArray) -> Self:
        """The same covariance around ``location``."""
        return self._with_mean(location)

    def _with_mean(self, mean: FloatArray) -> Self:
        """A copy with another mean, sharing everything else.

        Parameters
        ----------
        mean : ndarray of shape (D,)
            The new mean.

        Returns
        -------
        Gaussian
            The new distribution.
        """
        new = copy.copy(self)
        new._mean = frozen(mean)
        return new

    @property
    def n_statistics(self) -> int:
        """Length ``S = D`` of the statistics."""
        return self.dim

    @property
    def mean(self) -> FloatArray:
        r"""The mean :math:`\mu`, shape ``(D,)``."""
        return self._mean

    @property
    def cov(self) -> FloatArray:
        """The fixed covariance as given, shape ``(D,)`` (variances) or ``(D, D)``."""
        return self._cov

    @property
    def natural_parameters(self) -> FloatArray:
        r"""The natural parameters :math:`\theta = \Sigma^{-1}\mu`, shape ``(D,)``."""
        if self._factor is None:
            return self._mean / self._cov
        return cho_solve(self._factor, self._mean)

    @property
    def mean_statistics(self) -> FloatArray:
        r"""The mean statistics :math:`\nabla A(\theta) = \mu`, shape ``(D,)``."""
        return self._mean

    @property
    def fisher_information(self) -> FloatArray:
        r"""The Fisher information :math:`\Sigma`: ``(D,)`` variances or the ``(D, D)`` matrix."""
        return self._cov

    def _sample(self, n: int, rng: np.random.Generator) -> FloatArray:
        """Draw ``mu + L z`` with ``z`` standard normal (see base class)."""
        noise = rng.standard_normal((n, self.dim))
        if self._factor is None:
            return self._mean + noise * self._scale
        return self._mean + noise @ self._scale.T

    def _sufficient_statistics(self, eta: FloatArray) -> FloatArray:
        """``T(eta) = eta`` (see base class)."""
        return eta.copy()

    def _step(self, gradient: FloatArray, step_size: float) -> Self:
        """``mu + alpha g``, the exact natural-gradient step (see base class)."""
        return self._with_mean(self._mean + step_size * gradient)

    def _shift(self, steps: int, time_steps: int) -> Self:
        """Shift the mean, re-initialising its tail (see base class)."""
        return self._with_mean(shift_blocks(self._mean, self._initial_mean, steps, time_steps))

    def _with_natural_parameters(self, theta: FloatArray) -> Self:
        """``mu = Sigma theta`` (see base class)."""
        if self._factor is None:
            return self._with_mean(self._cov * theta)
        return self._with_mean(self._cov @ theta)

    def __repr__(self) -> str:
        """Summarise the distribution."""
        kind = "diagonal" if self._factor is None else "full"
        return f"Gaussian(dim={self.dim}, cov={kind})"


class AdaptiveGaussian(TimeIndexedDistribution):
    r"""Normal with diagonal covariance, both mean and variances searched.

    Parameters
    ----------
    mean : array_like of shape (D,)
        The initial mean :math:`\mu`.
    variance : array_like of shape (D,)
        The initial variances :math:`\sigma^2 > 0`.
    min_variance : float, default 1e-12
        Floor applied to the variances after each step, so that the search
        never collapses to a point (and steps ``alpha > 1`` stay valid).
    reset_variance : bool, default False
        Let :meth:`shift` restore the initial variances everywhere (and move
        only the mean), as CEM and iCEM do between MPC steps: a refit
        collapses the variances within a solve, and the next solve must
        explore again.

    Notes
    -----
    Each coordinate is an independent normal with sufficient statistics
    :math:`T(\eta) = (\eta, \eta^2)` (the first ``D`` entries, then the
    second ``D``), natural parameters
    :math:`\theta = (\mu/\sigma^2, -1/(2\sigma^2))` and mean statistics
    :math:`(\mu, \mu^2 + \sigma^2)`. :meth:`step` takes the natural-gradient
    step in the coordinates :math:`(\mu, \sigma^2)`, as GASS does for the
    normal (Zhou and Hu 2014):

    .. math:: \mu' = \mu + \alpha \textstyle\sum_n w_n (\eta_n - \mu), \qquad
              \sigma'^2 = (1 - \alpha)\sigma^2 +
              \alpha \textstyle\sum_n w_n (\eta_n - \mu)^2 ,

    which keeps the variance positive for :math:`\alpha \le 1`.
    :meth:`shift` moves both mean and variances.

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.sampling import AdaptiveGaussian
    >>> dist = AdaptiveGaussian(np.zeros(2), np.ones(2))
    >>> dist.n_statistics
    4
    """

    def __init__(
        self,
        mean: ArrayLike,
        variance: ArrayLike,
        *,
        min_variance: float = 1e-12,
        reset_variance: bool = False,
    ) -> None:
        self._mean = parameter_vector(mean, "mean")
        self._variance = _positive_vector(variance, "variance", self._mean.shape[0])
        self._min_variance = check_real(min_variance, "min_variance", low=0.0, low_open=True)
        if not isinstance(reset_variance, bool):
            message = f"reset_variance must be a bool, got {type(reset_variance).__name__}"
            raise TypeError(message)
        self.reset_variance = reset_variance
        super().__init__(self._mean.shape[0])
        self._initial_mean = self._mean
        self._initial_variance = self._variance

    def _with(self, mean: FloatArray, variance: FloatArray) -> Self:
        """A copy with another mean and variance.

        Parameters
        ----------
        mean, variance : ndarray of shape (D,)
            The new parameters.

        Returns
        -------
        AdaptiveGaussian
            The new distribution.
        """
        new = copy.copy(self)
        new._mean = frozen(mean)
        new._variance = frozen(variance)
        return new

    @property
    def n_statistics(self) -> int:
        """Length ``S = 2 D`` of the statistics."""
        return 2 * self.dim

    @property
    def mean(self) -> FloatArray:
        r"""The mean :math:`\mu`, shape ``(D,)``."""
        return self._mean

    @property
    def variance(self) -> FloatArray:
        r"""The variances :math:`\sigma^2`, shape ``(D,)``."""
        return self._variance

    @property
    def natural_parameters(self) -> FloatArray:
        r"""The natural parameters :math:`(\mu/\sigma^2, -1/(2\sigma^2))`, shape ``(2 D,)``."""
        return np.concatenate([self._mean / self._variance, -0.5 / self._variance])

    @property
    def mean_statistics(self) -> FloatArray:
        r"""The mean statistics :math:`(\mu, \mu^2 + \sigma^2)`, shape ``(2 D,)``."""
        return np.concatenate([self._mean, self._mean**2 + self._variance])

    @property
    def fisher_information(self) -> FloatArray:
        r"""The covariance of :math:`T(\eta) = (\eta, \eta^2)`, shape ``(2 D, 2 D)``.

        Per coordinate :math:`\operatorname{Var}\eta = \sigma^2`,
        :math:`\operatorname{Cov}(\eta, \eta^2) = 2\mu\sigma^2` and
        :math:`\operatorname{Var}\eta^2 = 4\mu^2\sigma^2 + 2\sigma^4`;
        coordinates are independent.
        """
        mu, var = self._mean, self._variance
        cross = np.diag(2.0 * mu * var)
        return np.block([[np.diag(var), cross], [cross, np.diag(4.0 * mu**2 * var + 2.0 * var**2)]])

    def _sample(self, n: int, rng: np.random.Generator) -> FloatArray:
        """Draw ``mu + sigma z`` (see base class)."""
        return self._mean + rng.standard_normal((n, self.dim)) * np.sqrt(self._variance)

    def _sufficient_statistics(self, eta: FloatArray) -> FloatArray:
        """``T(eta) = (eta, eta**2)`` (see base class)."""
        return np.concatenate([eta, eta**2], axis=-1)

    def _step(self, gradient: FloatArray, step_size: float) -> Self:
        """The GASS step in ``(mu, sigma^2)`` coordinates (see class notes)."""
        first, second = gradient[: self.dim], gradient[self.dim :]
        mean = self._mean + step_size * first
        variance = self._variance + step_size * (second - 2.0 * self._mean * first)
        return self._with(mean, np.maximum(variance, self._min_variance))

    def _update(self, eta: FloatArray, weights: FloatArray, step_size: float) -> Self:
        """The same step from centred moments, without cancellation for ``|mu| >> sigma``."""
        centred = eta - self._mean
        mean = self._mean + step_size * (weights @ centred)
        with np.errstate(over="ignore"):
            variance = (1.0 - step_size) * self._variance + step_size * (weights @ centred**2)
        if not (np.isfinite(mean).all() and np.isfinite(variance).all()):
            message = (
                "eta is too far from the mean: the variance of the step overflows "
                f"(largest |eta - mean| = {float(np.abs(centred).max()):.3g})"
            )
            raise ValueError(message)
        return self._with(mean, np.maximum(variance, self._min_variance))

    def _refit(self, eta: FloatArray, weights: FloatArray, step_size: float) -> Self:
        r"""The moment refit (CEM): the weighted mean and the spread about the *new* mean.

        Mixing the mean statistics :math:`(\mu, \mu^2 + \sigma^2)` with the
        weighted moments of the candidates gives, with
        :math:`\delta = \sum_n w_n (\eta_n - \mu)`, the mean
        :math:`\mu + \alpha\delta` and the variance
        :math:`(1 - \alpha)\sigma^2 + \alpha \sum_n w_n (\eta_n - \mu)^2 -
        \alpha^2 \delta^2`: the natural-gradient step's variance less
        :math:`\alpha^2\delta^2`. A unit step sets both to the weighted sample
        moments.
        """
        updated = self._update(eta, weights, step_size)
        shift = updated._mean - self._mean
        variance = updated._variance - shift**2
        return self._with(updated._mean, np.maximum(variance, self._min_variance))

    def _recentred(self, location: FloatArray) -> Self:
        """The same variances (the initial ones with ``reset_variance``) around ``location``."""
        variance = self._initial_variance if self.reset_variance else self._variance
        return self._with(location, variance)

    def _shift(self, steps: int, time_steps: int) -> Self:
        """Shift mean and variances, re-initialising the tail (see base class)."""
        if self.reset_variance:
            variance = self._initial_variance
        else:
            variance = shift_blocks(self._variance, self._initial_variance, steps, time_steps)
        return self._with(shift_blocks(self._mean, self._initial_mean, steps, time_steps), variance)

    def _with_natural_parameters(self, theta: FloatArray) -> Self:
        r"""Invert :math:`\theta = (\mu/\sigma^2, -1/(2\sigma^2))` (see base class)."""
        precision_half = theta[self.dim :]
        if (precision_half >= 0).any():
            message = "the second half of theta (-1 / (2 variance)) must be negative"
            raise ValueError(message)
        variance = -0.5 / precision_half
        return self._with(theta[: self.dim] * variance, variance)
