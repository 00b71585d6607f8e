"""The built-in shape functions."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.special import expit

from rs3kit._quantile import lower_quantile
from rs3kit._validation import check_real
from rs3kit.shape.base import ShapeFunction

__all__ = ["Elite", "Exponential", "Identity", "Sigmoid"]

FloatArray = NDArray[np.float64]


def _distance_to_bound(values: FloatArray, upper_bound: float | None) -> FloatArray:
    r"""``max(U - r, 0)``, the paper's :math:`y - y_{lb}` with :math:`y = -r`, scaled to max 1.

    Parameters
    ----------
    values : ndarray of shape (K,)
        Finite risk values.
    upper_bound : float or None
        The bound ``U`` on the risks; ``None`` uses
        ``max(r) + (max(r) - min(r))``, so that the worst candidate keeps half
        the weight of the best (all equal if the risks are equal). Risks at or
        above a given bound get 0.

    Returns
    -------
    ndarray of shape (K,)
        ``max(U - r, 0) / max(U - r)``, in ``[0, 1]``.

    Raises
    ------
    ValueError
        If every risk value is at or above ``upper_bound``.
    """
    if upper_bound is not None and not (values < upper_bound).any():
        message = f"every risk value is at or above upper_bound={upper_bound!r}"
        raise ValueError(message)
    # Scale everything into [-1, 1] first, so that no difference overflows.
    scale = float(np.abs(values).max())
    if upper_bound is not None:
        scale = max(scale, abs(upper_bound))
    if scale == 0:  # every risk is 0 and there is no bound: all equal
        return np.ones_like(values)
    scaled = values / scale
    bound = 2 * scaled.max() - scaled.min() if upper_bound is None else upper_bound / scale
    distance = np.maximum(bound - scaled, 0.0)
    largest = distance.max()
    return distance / largest if largest > 0 else np.ones_like(values)


@dataclass(frozen=True)
class Identity(ShapeFunction):
    r"""Weights proportional to the distance of the risk below a bound.

    Parameters
    ----------
    upper_bound : float, optional
        A bound ``U`` above the risk values; risks at or above it get weight
        0, like diverged candidates. The paper's identity shape
        :math:`S(y) = y - y_{lb}` with :math:`y = -r` and
        :math:`y_{lb} = -U`; GASS needs :math:`S > 0`, hence the shift.
        ``None`` (default) takes ``U = max(r) + (max(r) - min(r))`` from the
        batch, so that the worst finite candidate keeps half the weight of
        the best.

    Notes
    -----
    :math:`w_n \propto \max(U - r_n, 0)`. Linear weights are scale-sensitive: far
    from the optimum, where the risks differ a lot, the update is greedy;
    near it, almost uniform.

    Examples
    --------
    >>> from rs3kit.shape import Identity
    >>> Identity(upper_bound=4.0)([1.0, 3.0])
    array([0.75, 0.25])
    """

    upper_bound: float | None = None

    def __post_init__(self) -> None:
        """Validate ``upper_bound``."""
        if self.upper_bound is not None:
            check_real(self.upper_bound, "upper_bound")

    def _weights(self, values: FloatArray) -> FloatArray:
        """Distances below the bound (see :meth:`ShapeFunction._weights`)."""
        return _distance_to_bound(values, self.upper_bound)


@dataclass(frozen=True)
class Exponential(ShapeFunction):
    r"""Exponential weights, :math:`w_n \propto \exp(-\kappa (r_n - \min_k r_k))`.

    Parameters
    ----------
    kappa : float
        Inverse temperature, ``> 0`` (MPPI's :math:`1/\lambda`). Large values
        concentrate the weight on the best candidates.

    Notes
    -----
    The paper's :math:`S(y) = \exp(\kappa y)` with :math:`y = -r`, which
    gives the information-theoretic MPPI update. Subtracting the best value
    before exponentiating changes nothing after normalisation and keeps the
    best candidate's weight at 1 before it, so nothing overflows and the sum
    never underflows.

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.shape import Exponential
    >>> Exponential(np.log(2.0))([0.0, 1.0])
    array([0.66666667, 0.33333333])
    """

    kappa: float

    def __post_init__(self) -> None:
        """Validate ``kappa``."""
        check_real(self.kappa, "kappa", low=0.0, low_open=True)

    def _weights(self, values: FloatArray) -> FloatArray:
        """Exponential weights (see :meth:`ShapeFunction._weights`)."""
        with np.errstate(over="ignore", under="ignore"):
            return np.exp(-self.kappa * (values - values.min()))


@dataclass(frozen=True)
class Elite(ShapeFunction):
    r"""Hard elite selection (the cross-entropy method): equal weight on the best fraction.

    The ``k = ceil(fraction K)`` candidates with the lowest risks (of the
    ``K`` finite ones) share the weight equally; the rest get none. Risks
    tied with the ``k``-th lowest share the weight left at the threshold
    equally, so equal risks always get equal weights (the contract's
    permutation rule) and exactly ``k`` candidates' worth of weight is given.

    Parameters
    ----------
    fraction : float
        The elite fraction ``rho``, in ``(0, 1]`` (iCEM and CEM commonly use
        0.1; ``1`` weighs every candidate equally).

    Notes
    -----
    With the cross-entropy method's refit (the elites' sample mean and
    variance) this is CEM; with the natural-gradient step of
    :func:`~rs3kit.search.search_step` and a unit step, the mean moves to the
    elites' mean exactly and the variance to their spread about the previous
    mean.

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.shape import Elite
    >>> Elite(0.5)(np.array([3.0, 1.0, 2.0, 4.0]))
    array([0. , 0.5, 0.5, 0. ])
    >>> Elite(0.5)(np.array([1.0, 2.0, 2.0, 2.0]))  # the threshold is tied
    array([0.5       , 0.16666667, 0.16666667, 0.16666667])
    """

    fraction: float

    def __post_init__(self) -> None:
        """Validate ``fraction``."""
        check_real(self.fraction, "fraction", low=0.0, high=1.0, low_open=True)

    def _weights(self, values: FloatArray) -> FloatArray:
        """Elite indicator weights (see :meth:`ShapeFunction._weights`)."""
        k = max(1, int(np.ceil(self.fraction * values.shape[0] - 1e-12)))
        threshold = np.partition(values, k - 1)[k - 1]
        below = values < threshold
        at = values == threshold
        weights = np.where(below, 1.0, 0.0)
        weights[at] = (k - int(below.sum())) / int(at.sum())
        return weights


@dataclass(frozen=True)
class Sigmoid(ShapeFunction):
    r"""The paper's sigmoid shape: a soft elite threshold (a smooth CEM).

    Parameters
    ----------
    kappa : float
        Steepness of the threshold, ``> 0``, in inverse units of the risk.
        ``kappa -> inf`` gives CEM's hard elite set (weighted by the distance
        to the bound).
    elite_fraction : float
        The elite fraction :math:`\rho` in ``(0, 1]``: the threshold is
        minus the lower empirical :math:`(1-\rho)`-quantile of the negated
        finite risks, so about :math:`\rho N` candidates lie below it.
    upper_bound : float, optional
        The bound ``U`` of :class:`Identity` (``None``: from the batch).

    Notes
    -----
    The paper's :math:`S(y;\kappa,\varphi) = (y - y_{lb})\,
    \sigma(\kappa (y - \varphi))` with :math:`y = -r`,
    :math:`y_{lb} = -U` and :math:`\varphi` the :math:`(1-\rho)`-quantile of
    :math:`y`; with :math:`q_\rho = -\varphi`:

    .. math:: w_n \propto (U - r_n)\,\sigma(\kappa (q_\rho - r_n)).

    Examples
    --------
    >>> from rs3kit.shape import Sigmoid
    >>> weights = Sigmoid(kappa=100.0, elite_fraction=0.5)([1.0, 2.0, 3.0, 4.0])
    >>> weights.round(3)
    array([0.462, 0.385, 0.154, 0.   ])
    """

    kappa: float
    elite_fraction: float
    upper_bound: float | None = None

    def __post_init__(self) -> None:
        """Validate the parameters."""
        check_real(self.kappa, "kappa", low=0.0, low_open=True)
        check_real(self.elite_fraction, "elite_fraction", low=0.0, high=1.0, low_open=True)
        if self.upper_bound is not None:
            check_real(self.upper_bound, "upper_bound")

    def _weights(self, values: FloatArray) -> FloatArray:
        """Soft elite weights (see :meth:`ShapeFunction._weights`)."""
        # The paper's threshold: the (1 - rho)-quantile of y = -r.
        threshold = -lower_quantile(-values[None, :], 1.0 - self.elite_fraction)[0]
        with np.errstate(over="ignore"):
            gate = expit(self.kappa * (threshold - values))
        return _distance_to_bound(values, self.upper_bound) * gate
