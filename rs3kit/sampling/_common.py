"""Helpers shared by the built-in sampling distributions."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite

__all__ = ["frozen", "parameter_vector"]

FloatArray = NDArray[np.float64]


def frozen(array: FloatArray) -> FloatArray:
    """A read-only float64 copy of ``array``.

    Parameters
    ----------
    array : ndarray of any shape
        The array to copy.

    Returns
    -------
    ndarray of the same shape
        A copy whose ``writeable`` flag is off.
    """
    copy = np.array(array, dtype=np.float64)
    copy.setflags(write=False)
    return copy


def parameter_vector(value: ArrayLike, name: str, dim: int | None = None) -> FloatArray:
    """Validate a finite parameter vector of shape ``(D,)``.

    Parameters
    ----------
    value : array_like of shape (D,)
        The vector.
    name : str
        Its name, for error messages.
    dim : int, optional
        The required length ``D`` (free when ``None``).

    Returns
    -------
    ndarray of shape (D,)
        A read-only float64 copy.
    """
    array = as_array(value, name, ndim=1, shape=(dim,))
    check_finite(array, name)
    return frozen(array)
