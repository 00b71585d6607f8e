"""Numerically stable pieces of the standard normal truncated to ``[a, b]``.

Every function works elementwise on arrays of standardised bounds
``a < b`` (``-inf`` and ``+inf`` allowed). Intervals in the upper half are
mirrored into the lower half first, where ``log_ndtr`` keeps full relative
precision of the tail masses.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.special import erfcx, log_ndtr, ndtri_exp

__all__ = ["truncnorm_moments", "truncnorm_sample"]

FloatArray = NDArray[np.float64]

_SQRT_HALF_PI = np.sqrt(0.5 * np.pi)
_SQRT_HALF = np.sqrt(0.5)

# Gauss-Legendre rule for narrow intervals, where the closed-form variance
# cancels: 16 nodes integrate exp(-x**2 / 2) over an interval on which it
# varies by less than a factor e to machine precision.
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(16)


def _orient(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Mirror intervals with ``a + b > 0`` to ``[-b, -a]``; return the signs.

    Parameters
    ----------
    a, b : ndarray of shape (D,)
        Standardised bounds, ``a < b``.

    Returns
    -------
    low, high : ndarray of shape (D,)
        Bounds with ``low + high <= 0`` (the full line stays as it is).
    sign : ndarray of shape (D,)
        ``-1.0`` where mirrored, ``1.0`` elsewhere.
    """
    with np.errstate(invalid="ignore"):
        mirror = (a + b) > 0
    sign = np.where(mirror, -1.0, 1.0)
    return np.where(mirror, -b, a), np.where(mirror, -a, b), sign


def _log_mass(low: FloatArray, high: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``log Phi(low)``, ``log Phi(high)`` and ``log(Phi(high) - Phi(low))``.

    Parameters
    ----------
    low, high : ndarray of shape (D,)
        Oriented bounds (``low + high <= 0`` or the full line).

    Returns
    -------
    log_low, log_high, log_mass : ndarray of shape (D,)
        The log CDF at each bound and the log probability of the interval.
    """
    log_low = log_ndtr(low)
    log_high = log_ndtr(high)
    log_mass = log_high + np.log1p(-np.exp(log_low - log_high))
    return log_low, log_high, log_mass


def truncnorm_moments(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Mean and variance of the standard normal truncated to ``[a, b]``.

    Parameters
    ----------
    a, b : ndarray of shape (D,)
        Standardised bounds, ``a < b``, possibly infinite.

    Returns
    -------
    mean, variance : ndarray of shape (D,)
        The moments. Relative accuracy is better than about ``1e-9`` while
        the interval's nearer end lies within 30 of the origin.

    Notes
    -----
    Written in few array operations: the controller calls it for every
    update of a :class:`~rs3kit.sampling.TruncatedGaussian` with ``D`` of
    ten or so, where each numpy call costs more than its arithmetic.
    """
    # Mirror into the lower half: where a + b > 0 the interval becomes
    # [-b, -a] (the minima below pick exactly that, without NaN for the full
    # line); then an infinite high end implies an infinite low end.
    mirror = a > -b
    low, high = np.minimum(a, -b), np.minimum(b, -a)
    log_low, log_high = log_ndtr(low), log_ndtr(high)
    # phi(high) / (Phi(high) - Phi(low)) through the scaled erfc, whose relative
    # accuracy holds deep in the lower tail (Phi(x) / phi(x) = sqrt(pi / 2)
    # erfcx(-x / sqrt(2))); then phi(low) / mass from the ratio of densities.
    mills = _SQRT_HALF_PI * erfcx(high * -_SQRT_HALF)
    ratio_high = 1.0 / (mills * -np.expm1(log_low - log_high))
    finite_low = np.isfinite(low)
    high_or_zero = np.where(np.isfinite(high), high, 0.0)
    # An infinite low end has no density: its ratio is 0 (and its exponent 0).
    low_or_high = np.where(finite_low, low, high_or_zero)
    density_ratio = np.exp(-0.5 * (low_or_high - high_or_zero) * (low_or_high + high_or_zero))
    ratio_low = np.where(finite_low, ratio_high * density_ratio, 0.0)
    mean = ratio_low - ratio_high
    variance = 1.0 + low_or_high * ratio_low - high_or_zero * ratio_high - mean * mean
    width = high_or_zero - low_or_high
    narrow = finite_low & (width * np.maximum(1.0, np.abs(low_or_high + high_or_zero) * 0.5) < 1.0)
    if np.count_nonzero(narrow):
        centre, width = (low[narrow] + high[narrow]) / 2, width[narrow]
        mean[narrow], variance[narrow] = _quadrature_moments(centre, width)
    np.negative(mean, out=mean, where=mirror)
    return mean, variance


def _quadrature_moments(centre: FloatArray, width: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Moments on narrow intervals ``centre +- width / 2`` by Gauss-Legendre quadrature.

    Parameters
    ----------
    centre, width : ndarray of shape (K,)
        Intervals with ``width * max(1, |centre|) < 1``.

    Returns
    -------
    mean, variance : ndarray of shape (K,)
        The moments, the variance computed about the mean (no cancellation).
    """
    x = centre[:, None] + 0.5 * width[:, None] * _NODES
    # The density relative to its value at the centre.
    density = _WEIGHTS * np.exp(-0.5 * (x - centre[:, None]) * (x + centre[:, None]))
    total = density.sum(axis=1)
    mean = (density * x).sum(axis=1) / total
    variance = (density * (x - mean[:, None]) ** 2).sum(axis=1) / total
    return mean, variance


def truncnorm_sample(a: FloatArray, b: FloatArray, uniform: FloatArray) -> FloatArray:
    """Standard normal samples truncated to ``[a, b]`` by the inverse CDF.

    Parameters
    ----------
    a, b : ndarray of shape (D,)
        Standardised bounds, ``a < b``, possibly infinite.
    uniform : ndarray of shape (N, D)
        Uniform draws in ``[0, 1)``.

    Returns
    -------
    ndarray of shape (N, D)
        Samples inside ``[a, b]``: ``Phi^-1(Phi(a) + u (Phi(b) - Phi(a)))``,
        evaluated in log space so that intervals far in a tail stay exact.
    """
    low, high, sign = _orient(a, b)
    log_low, log_high, _ = _log_mass(low, high)
    ratio = np.exp(log_low - log_high)
    log_p = log_high + np.log(ratio + uniform * (1.0 - ratio))
    standard = np.clip(ndtri_exp(log_p), low, high)
    return sign * standard
