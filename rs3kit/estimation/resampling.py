"""Resampling schemes for particle filters, and the effective sample size.

Every scheme takes normalised weights ``(P,)`` and an explicit
:class:`numpy.random.Generator` and returns ``P`` particle indices. The
systematic, stratified and multinomial schemes draw their uniforms exactly as
:mod:`filterpy.monte_carlo` does (one uniform, ``P`` uniforms, ``P``
uniforms), so under the same uniforms they return the same indices; the
residual scheme is the textbook algorithm (Liu and Chen 1998), which resamples
the residual ``P w_i - floor(P w_i)``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_no_nan, check_rng, check_weights

__all__ = [
    "RESAMPLERS",
    "effective_sample_size",
    "multinomial_resample",
    "normalize_log_weights",
    "residual_resample",
    "stratified_resample",
    "systematic_resample",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def normalize_log_weights(log_weights: ArrayLike) -> tuple[FloatArray, float]:
    """Normalise log-weights in log space.

    Parameters
    ----------
    log_weights : array_like of shape (P,)
        Unnormalised log-weights; ``-inf`` is a zero weight.

    Returns
    -------
    weights : ndarray of shape (P,)
        ``exp(log_weights - logsumexp(log_weights))``, summing to 1.
    log_total : float
        ``logsumexp(log_weights)``; ``-inf`` when every weight is zero (then
        ``weights`` is all NaN and the caller must recover).

    Raises
    ------
    ValueError
        If a log-weight is NaN or ``+inf``.
    """
    lw = as_array(log_weights, "log_weights", ndim=1, shape=(None,))
    check_no_nan(lw, "log_weights")
    if np.isposinf(lw).any():
        message = "log_weights must not be +inf"
        raise ValueError(message)
    top = float(lw.max())
    if top == -np.inf:
        return np.full(lw.shape, np.nan), -np.inf
    shifted = np.exp(lw - top)
    total = float(shifted.sum())
    return shifted / total, top + float(np.log(total))


def effective_sample_size(log_weights: ArrayLike) -> float:
    """Compute Kish's effective sample size ``1 / sum(w_i^2)`` of log-weights.

    Parameters
    ----------
    log_weights : array_like of shape (P,)
        Unnormalised log-weights (any common shift gives the same value).

    Returns
    -------
    float
        In ``[1, P]``; ``0.0`` when every weight is zero.

    Examples
    --------
    >>> effective_sample_size([1000.0, 1000.0, 1000.0, 1000.0])
    4.0
    """
    weights, log_total = normalize_log_weights(log_weights)
    if log_total == -np.inf:
        return 0.0
    return float(1.0 / np.square(weights).sum())


def _weights(weights: ArrayLike) -> FloatArray:
    array = as_array(weights, "weights", ndim=1, shape=(None,))
    return check_weights(array, array.shape[0])


def _cumulative(weights: FloatArray) -> FloatArray:
    cumulative = np.cumsum(weights)
    cumulative[-1] = 1.0  # round-off: the last bin ends exactly at 1
    return cumulative


def systematic_resample(weights: ArrayLike, *, rng: np.random.Generator) -> IntArray:
    """Systematic resampling: one uniform offset, ``P`` evenly spaced positions.

    Parameters
    ----------
    weights : array_like of shape (P,)
        Normalised weights.
    rng : numpy.random.Generator
        Draws one uniform.

    Returns
    -------
    ndarray of shape (P,)
        Indices of the resampled particles, sorted. Particle ``i`` is copied
        ``floor(P w_i)`` or ``ceil(P w_i)`` times.

    Raises
    ------
    ShapeError
        If ``weights`` is not one-dimensional.
    ValueError
        If the weights are negative, not finite or do not sum to 1.
    """
    check_rng(rng)
    w = _weights(weights)
    size = w.shape[0]
    positions = (rng.random() + np.arange(size)) / size
    return np.searchsorted(_cumulative(w), positions, side="right").astype(np.int64)


def stratified_resample(weights: ArrayLike, *, rng: np.random.Generator) -> IntArray:
    """Stratified resampling: one uniform position in each of ``P`` strata.

    Parameters
    ----------
    weights : array_like of shape (P,)
        Normalised weights.
    rng : numpy.random.Generator
        Draws ``P`` uniforms.

    Returns
    -------
    ndarray of shape (P,)
        Indices of the resampled particles, sorted.

    Raises
    ------
    ShapeError
        If ``weights`` is not one-dimensional.
    ValueError
        If the weights are negative, not finite or do not sum to 1.
    """
    check_rng(rng)
    w = _weights(weights)
    size = w.shape[0]
    positions = (rng.random(size) + np.arange(size)) / size
    return np.searchsorted(_cumulative(w), positions, side="right").astype(np.int64)


def multinomial_resample(weights: ArrayLike, *, rng: np.random.Generator) -> IntArray:
    """Multinomial resampling: ``P`` independent draws from the weights.

    Parameters
    ----------
    weights : array_like of shape (P,)
        Normalised weights.
    rng : numpy.random.Generator
        Draws ``P`` uniforms.

    Returns
    -------
    ndarray of shape (P,)
        Indices of the resampled particles (in draw order).

    Raises
    ------
    ShapeError
        If ``weights`` is not one-dimensional.
    ValueError
        If the weights are negative, not finite or do not sum to 1.
    """
    check_rng(rng)
    w = _weights(weights)
    return np.searchsorted(_cumulative(w), rng.random(w.shape[0])).astype(np.int64)


def residual_resample(weights: ArrayLike, *, rng: np.random.Generator) -> IntArray:
    """Residual resampling: ``floor(P w_i)`` copies, then multinomial on the rest.

    Parameters
    ----------
    weights : array_like of shape (P,)
        Normalised weights.
    rng : numpy.random.Generator
        Draws the uniforms of the multinomial part (``P - sum floor(P w)``).

    Returns
    -------
    ndarray of shape (P,)
        Indices of the resampled particles: the deterministic copies first.

    Raises
    ------
    ShapeError
        If ``weights`` is not one-dimensional.
    ValueError
        If the weights are negative, not finite or do not sum to 1.

    Notes
    -----
    The residual weights are ``P w_i - floor(P w_i)``, renormalised (Liu and
    Chen 1998), so every particle's expected number of copies is ``P w_i``.
    filterpy's ``residual_resample`` uses ``w_i - floor(P w_i)`` instead,
    which biases the draw; this function does not follow it.
    """
    check_rng(rng)
    w = _weights(weights)
    size = w.shape[0]
    scaled = size * w
    copies = np.floor(scaled).astype(np.int64)
    indices = np.repeat(np.arange(size, dtype=np.int64), copies)
    rest = size - indices.shape[0]
    if rest == 0:
        return indices
    residual = scaled - copies
    drawn = np.searchsorted(_cumulative(residual / residual.sum()), rng.random(rest))
    return np.concatenate([indices, drawn.astype(np.int64)])


Resampler = Callable[..., IntArray]

RESAMPLERS: dict[str, Resampler] = {
    "systematic": systematic_resample,
    "stratified": stratified_resample,
    "residual": residual_resample,
    "multinomial": multinomial_resample,
}
"""The resampling schemes by name (``ParticleFilter(resampling=...)``)."""
