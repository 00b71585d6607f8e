"""Colored-noise Gaussians: smooth plans from a ``1/f^beta`` power spectrum over the horizon.

White Gaussian plans chatter: each step's control is drawn apart from its
neighbours'. Drawing the deviations of a plan as a stationary process whose
power spectrum falls as ``1/f^beta`` (``beta = 0`` white, ``1`` pink, ``2``
brown) correlates neighbouring steps and makes the plans smooth, as iCEM does
(Pinneri et al., 2020). Here the process is a fixed covariance: a
:class:`~rs3kit.sampling.Gaussian` whose covariance over the ``T`` steps of
each control is the autocovariance of that spectrum, so the search, the
shift and every other part of the library take it as they take any Gaussian.
:class:`ColoredGaussian` is iCEM's own sampler: the same correlation, with
each step's mean and variance searched (refitted, for CEM) as an
:class:`~rs3kit.sampling.AdaptiveGaussian`'s.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_positive_int, check_real, real_array
from rs3kit.sampling.gaussian import AdaptiveGaussian, Gaussian

__all__ = ["ColoredGaussian", "colored_noise_covariance", "colored_noise_gaussian"]

FloatArray = NDArray[np.float64]


def colored_noise_covariance(horizon: int, beta: float) -> FloatArray:
    r"""The correlation over ``T`` steps of a stationary process with spectrum ``1/f^beta``.

    The power spectrum ``S(f) = f^{-beta}`` on the frequencies ``k / (2T)``,
    ``k = 1..T`` (the zero frequency takes the lowest one's power, so the
    process has a finite variance), is turned into an autocovariance by an
    inverse FFT over ``2T`` points; the ``T x T`` Toeplitz block of it is
    the covariance (a principal block of a positive semi-definite circulant,
    so positive semi-definite itself, and stationary: the same for every
    window of ``T`` steps). Scaled to unit variance.

    Parameters
    ----------
    horizon : int
        Steps ``T``.
    beta : float
        The spectrum's exponent, ``>= 0``: 0 gives the identity (white noise).

    Returns
    -------
    ndarray of shape (T, T)
        The correlation matrix, ones on the diagonal.

    Examples
    --------
    >>> colored_noise_covariance(3, 0.0)
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    >>> bool(colored_noise_covariance(10, 2.0)[0, 1] > 0.8)  # brown noise: neighbours alike
    True
    """
    horizon = check_positive_int(horizon, "horizon")
    beta = check_real(beta, "beta", low=0.0)
    length = 2 * horizon
    frequencies = np.fft.rfftfreq(length)  # 0, 1/L, ..., 1/2
    frequencies[0] = frequencies[1] if horizon > 1 else 1.0
    power = frequencies ** (-beta)
    autocovariance = np.fft.irfft(power, n=length)[:horizon]
    lags = np.abs(np.subtract.outer(np.arange(horizon), np.arange(horizon)))
    covariance = autocovariance[lags]
    return covariance / autocovariance[0]


def colored_noise_gaussian(
    mean: ArrayLike, variance: float | ArrayLike, *, horizon: int, beta: float
) -> Gaussian:
    r"""A Gaussian over time-blocked plans whose deviations are ``1/f^beta`` noise.

    Parameters
    ----------
    mean : array_like of shape (T * nu,)
        The initial plan, time-blocked (``u_0``, then ``u_1``, ...), as
        :class:`~rs3kit.policies.OpenLoopPolicy` reads it.
    variance : float or array_like of shape (nu,)
        The variance of each control at every step.
    horizon : int
        Steps ``T`` (``nu`` is ``len(mean) / T``).
    beta : float
        The spectrum's exponent, ``>= 0`` (iCEM uses 2 to 4 for smooth
        motions; 0 is the diagonal Gaussian).

    Returns
    -------
    Gaussian
        Mean ``mean`` and covariance ``kron(C_beta, diag(variance))``
        ``(T nu, T nu)``, with ``C_beta`` from
        :func:`colored_noise_covariance` (a small ridge, ``1e-9`` of the
        variance, keeps it positive definite for large ``beta``). The search
        moves the mean; the covariance stays.

    Raises
    ------
    ValueError
        If ``len(mean)`` is not a multiple of ``horizon``, a variance is not
        positive or ``beta`` is negative.

    Examples
    --------
    >>> import numpy as np
    >>> dist = colored_noise_gaussian(np.zeros(20), 4.0, horizon=20, beta=2.0)
    >>> plans = dist.sample(1000, rng=np.random.default_rng(0))
    >>> steps = np.abs(np.diff(plans, axis=1)).mean()
    >>> white = np.abs(np.diff(np.random.default_rng(0).normal(0, 2, (1000, 20)), axis=1)).mean()
    >>> bool(steps < white / 3)
    True
    """
    horizon = check_positive_int(horizon, "horizon")
    plan = as_array(mean, "mean", ndim=1, shape=(None,))
    if plan.shape[0] % horizon:
        message = f"mean has {plan.shape[0]} entries, not a multiple of horizon={horizon}"
        raise ValueError(message)
    nu = plan.shape[0] // horizon
    spread = real_array(variance, "variance")
    spread = np.full(nu, float(spread)) if spread.ndim == 0 else spread
    spread = as_array(spread, "variance", ndim=1, shape=(nu,))
    if not (np.isfinite(spread).all() and (spread > 0).all()):
        message = f"variance must be positive and finite, got {spread}"
        raise ValueError(message)
    correlation = colored_noise_covariance(horizon, beta)
    correlation = correlation + 1e-9 * np.eye(horizon)
    return Gaussian(plan, np.kron(correlation, np.diag(spread)))


class ColoredGaussian(AdaptiveGaussian):
    r"""The sampler of iCEM: per-step means and variances, ``1/f^beta`` correlation in time.

    A candidate is :math:`\mu + \sigma \odot z` with :math:`z` the
    time-blocked plan of ``nu`` independent unit-variance processes, each
    correlated over the ``T`` steps by :func:`colored_noise_covariance`
    (Pinneri et al., 2020). The mean and the variances are those of an
    :class:`~rs3kit.sampling.AdaptiveGaussian` and move as its do: the
    moment refit (``update="refit"``, iCEM's update: the elites' mean and
    per-step variance) or the GASS step on the marginals; the correlation
    stays. The statistics, the Fisher information and the natural
    parameters are the marginals' (those of the diagonal family), which the
    updates use; the density of the correlated family is not.

    Parameters
    ----------
    mean : array_like of shape (T * nu,)
        The initial plan, time-blocked.
    variance : array_like of shape (T * nu,)
        The initial variance of each step's control (``> 0``).
    horizon : int
        Steps ``T``.
    beta : float
        The spectrum's exponent, ``>= 0`` (0: the diagonal
        :class:`~rs3kit.sampling.AdaptiveGaussian` itself).
    min_variance : float, default 1e-12
        The variances' floor after each step.
    reset_variance : bool, default False
        Restore the initial variances at every shift (iCEM's between MPC steps).

    Raises
    ------
    ValueError
        If ``len(mean)`` is not a multiple of ``horizon``, or ``beta`` is negative.

    Examples
    --------
    >>> import numpy as np
    >>> dist = ColoredGaussian(np.zeros(20), np.full(20, 4.0), horizon=20, beta=2.0)
    >>> plans = dist.sample(2000, rng=np.random.default_rng(0))
    >>> bool(abs(plans.var(axis=0).mean() - 4.0) < 0.3)  # the marginal variances
    True
    >>> bool(np.abs(np.diff(plans, axis=1)).mean() < 1.0)  # white noise: about 2.26
    True
    """

    def __init__(
        self,
        mean: ArrayLike,
        variance: ArrayLike,
        *,
        horizon: int,
        beta: float,
        min_variance: float = 1e-12,
        reset_variance: bool = False,
    ) -> None:
        super().__init__(mean, variance, min_variance=min_variance, reset_variance=reset_variance)
        self.horizon = check_positive_int(horizon, "horizon")
        if self.dim % self.horizon:
            message = f"mean has {self.dim} entries, not a multiple of horizon={self.horizon}"
            raise ValueError(message)
        self.beta = check_real(beta, "beta", low=0.0)
        correlation = colored_noise_covariance(self.horizon, self.beta)
        # A small ridge keeps the factor real for large beta; rescaled to unit diagonal.
        ridge = correlation + 1e-9 * np.eye(self.horizon)
        factor = np.linalg.cholesky(ridge)
        self._factor = factor / np.sqrt((factor**2).sum(axis=1))[:, None]

    def _sample(self, n: int, rng: np.random.Generator) -> FloatArray:
        """Draw ``mu + sigma * z`` with ``z`` colored over the steps (see the class)."""
        nu = self.dim // self.horizon
        white = rng.standard_normal((n, self.horizon, nu))
        colored = np.einsum("ts,nsu->ntu", self._factor, white).reshape(n, self.dim)
        return self._mean + colored * np.sqrt(self._variance)

    def __repr__(self) -> str:
        """Summarise the distribution."""
        return f"ColoredGaussian(dim={self.dim}, horizon={self.horizon}, beta={self.beta})"
