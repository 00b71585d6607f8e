"""The :class:`ShapeFunction` contract."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_no_nan
from rs3kit.exceptions import ShapeError

__all__ = ["ShapeFunction"]


class ShapeFunction(ABC):
    r"""A shape function: turns risk values into normalised candidate weights.

    In the paper the search maximises :math:`\mathbb E[S(-\mathrm{CVaR})]`
    for a non-decreasing, positive shape function :math:`S`; the update
    weights candidate ``n`` by :math:`S(-r_n) / \sum_k S(-r_k)`. A
    ``ShapeFunction`` maps risk values ``r`` of shape ``(N,)`` -- lower is
    better -- directly to those normalised weights.

    The contract, checked by :func:`rs3kit.testing.check_shape_function`:

    - the weights have shape ``(N,)``, are finite and non-negative, and sum
      to 1;
    - a lower risk never gets a smaller weight (monotone), and permuting the
      risks permutes the weights;
    - a ``+inf`` risk (a diverged candidate) gets weight 0;
    - weights stay finite for risks spanning many orders of magnitude;
    - the input is not modified.

    Subclasses implement :meth:`_weights`, which receives only the finite
    risks; the base class validates the input (1-D, ``N >= 1``, no NaN or
    ``-inf``, not all ``+inf``), gives ``+inf`` risks weight 0 and checks
    that the result is a probability vector.

    Examples
    --------
    A user-defined hard elite selection (plain CEM): equal weight on the
    best ``k`` candidates.

    >>> import numpy as np
    >>> from rs3kit.shape import ShapeFunction
    >>> class BestK(ShapeFunction):
    ...     def __init__(self, k):
    ...         self.k = k
    ...     def _weights(self, values):
    ...         elite = np.argsort(values, kind="stable")[: self.k]
    ...         weights = np.zeros_like(values)
    ...         weights[elite] = 1.0 / len(elite)
    ...         return weights
    >>> BestK(2)(np.array([3.0, 1.0, 2.0, np.inf]))
    array([0. , 0.5, 0.5, 0. ])
    """

    def __call__(self, values: ArrayLike) -> NDArray[np.float64]:
        """Compute the normalised weights of candidates with risks ``values``.

        Parameters
        ----------
        values : array_like of shape (N,)
            Risk of each candidate, lower is better. ``+inf`` is allowed (its
            weight is 0); NaN and ``-inf`` are errors.

        Returns
        -------
        ndarray of shape (N,)
            Non-negative weights summing to 1.

        Raises
        ------
        ShapeError
            If ``values`` is not 1-D with ``N >= 1``.
        ValueError
            If ``values`` holds NaN or ``-inf``, or every value is ``+inf``.
        """
        array = as_array(values, "values", ndim=1, shape=(None,))
        finite = np.isfinite(array)
        if finite.all():  # the common case, in as few array operations as possible
            return self._normalised(array, array.shape[0])
        check_no_nan(array, "values")
        if np.isneginf(array).any():
            message = "values must not be -inf"
            raise ValueError(message)
        if not finite.any():
            message = (
                "every risk value is +inf (all candidates diverged): no candidate can be weighted"
            )
            raise ValueError(message)
        weights = np.zeros_like(array)
        weights[finite] = self._normalised(array[finite], int(finite.sum()))
        return weights

    def _normalised(self, values: NDArray[np.float64], count: int) -> NDArray[np.float64]:
        """:meth:`_weights` of finite ``values``, checked and normalised to sum to 1."""
        partial = np.asarray(self._weights(values), dtype=np.float64)
        if partial.shape != (count,):
            message = (
                f"{type(self).__name__}._weights returned shape {partial.shape}, "
                f"expected {(count,)}"
            )
            raise ShapeError(message)
        # min and max are NaN if any weight is: one test covers NaN, inf and sign.
        smallest, largest = partial.min(), partial.max()
        if not (np.isfinite(largest) and np.isfinite(smallest) and smallest >= 0 and largest > 0):
            message = (
                f"{type(self).__name__}._weights must return finite, non-negative "
                "weights with a positive sum"
            )
            raise ValueError(message)
        scaled = partial / largest  # in [0, 1]: the sum cannot overflow
        scaled /= scaled.sum()
        return scaled

    @abstractmethod
    def _weights(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        """Unnormalised weights of finite risk values.

        Parameters
        ----------
        values : ndarray of shape (K,)
            The finite risk values (``K >= 1``), lower is better.

        Returns
        -------
        ndarray of shape (K,)
            Finite, non-negative weights with a positive sum; the base class
            normalises them.
        """
