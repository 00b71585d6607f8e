"""Colored-noise Gaussians: smooth plans from a ``1/f^beta`` power spectrum over the horizon.

White Gaussian plans chatter: each step's control is drawn apart from its
neighbours'. Drawing the deviations of a plan as a stationary process whose
power spectrum falls as ``1/f^beta`` (``beta = 0`` white, ``1`` pink, ``2``
brown) correlates neighbouring steps and makes the plans smooth, as iCEM does
(Pinneri et al., 2020). Here the process is a fixed covariance: a
:class:`~rs3kit.sampling.Gaussian` whose covariance over the ``T`` steps of
each control is the autocovariance of that spectrum, so the search, the
shift and every other part of the library take it as they take any Gaussian.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_positive_int, check_real, real_array
from rs3kit.sampling.gaussian import Gaussian

__all__ = ["colored_noise_covariance", "colored_noise_gaussian"]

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
