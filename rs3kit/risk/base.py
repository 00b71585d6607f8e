"""The :class:`RiskMeasure` contract."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_no_nan, check_weights, returned_array

__all__ = ["RiskMeasure"]


class RiskMeasure(ABC):
    r"""A risk measure: reduces costs over scenarios to one value per candidate.

    Costs are minimised, so the upper tail is the bad one. Calling a risk
    measure on costs of shape ``(N, M)`` -- ``N`` candidate policies, each
    evaluated on the same ``M`` uncertainty scenarios -- returns ``(N,)`` risk
    values. Optional scenario weights of shape ``(M,)`` (for instance the
    normalised weights of a particle belief) replace the uniform ``1 / M``.

    The contract, checked by :func:`rs3kit.testing.check_risk_measure`:

    - the output has shape ``(N,)``, is finite for finite costs, and does not
      depend on the order of the scenarios (with their weights);
    - constant costs ``c`` have risk ``c``, and adding a constant to every
      cost adds it to the risk;
    - uniform weights give the same values as no weights, and a scenario of
      weight 0 does not count, whatever its cost;
    - a ``+inf`` cost (a diverged rollout) is legal; it never produces NaN;
    - the inputs are not modified.

    Subclasses implement one method, ``_evaluate(costs, weights)``:

    ``costs`` : ndarray of shape (N, M)
        float64, validated by the base class: 2-D with ``N, M >= 1``, no NaN,
        no ``-inf``; it may hold ``+inf`` (a diverged rollout). Do not
        modify it.
    ``weights`` : ndarray of shape (M,), or None
        ``None`` -- the common case, when the caller gave no weights -- means
        uniform weights ``1 / M``; otherwise finite, non-negative scenario
        probabilities summing to 1 (renormalised), some of them possibly 0.
        A scenario of weight 0 must not change the result, whatever its cost.
    returns : array_like of shape (N,)
        The risk of each row (the base class checks the shape and returns
        float64).

    The base class validates the inputs of :meth:`__call__` before calling
    :meth:`_evaluate`, so ``_evaluate`` never sees NaN, bad shapes or
    weights that are not a probability vector.

    Examples
    --------
    A user-defined measure, the weighted mean of the two worst scenarios
    (among those of positive weight); it passes
    :func:`~rs3kit.testing.check_risk_measure`:

    >>> import numpy as np
    >>> from rs3kit.risk import RiskMeasure
    >>> from rs3kit.testing import check_risk_measure
    >>> class MeanOfTwoWorst(RiskMeasure):
    ...     def _evaluate(self, costs, weights):
    ...         if weights is None:  # no weights given: every scenario 1 / M
    ...             weights = np.full(costs.shape[1], 1.0 / costs.shape[1])
    ...         keep = weights > 0  # a scenario of weight 0 does not count
    ...         costs, weights = costs[:, keep], weights[keep]
    ...         worst = np.argsort(costs, axis=1)[:, -2:]  # (N, 2) column indices
    ...         w = weights[worst]
    ...         return (w * np.take_along_axis(costs, worst, axis=1)).sum(axis=1) / w.sum(axis=1)
    >>> MeanOfTwoWorst()(np.array([[1.0, 5.0, 3.0]]))
    array([4.])
    >>> MeanOfTwoWorst()(np.array([[1.0, 5.0, 3.0]]), weights=[0.25, 0.0, 0.75])
    array([2.5])
    >>> check_risk_measure(MeanOfTwoWorst(), rng=np.random.default_rng(0))
    """

    def __call__(self, costs: ArrayLike, weights: ArrayLike | None = None) -> NDArray[np.float64]:
        """Evaluate the risk of each row of ``costs``.

        Parameters
        ----------
        costs : array_like of shape (N, M)
            Cost of candidate ``n`` in scenario ``m``. ``+inf`` is allowed;
            NaN and ``-inf`` are errors.
        weights : array_like of shape (M,), optional
            Scenario probabilities: finite, non-negative, summing to 1 (within
            ``1e-9``; they are renormalised to sum to 1). ``None`` (default)
            weights every scenario ``1 / M``.

        Returns
        -------
        ndarray of shape (N,)
            The risk of each candidate.

        Raises
        ------
        ShapeError
            If ``costs`` is not 2-D with ``N, M >= 1``, or ``weights`` is not
            ``(M,)``.
        ValueError
            If ``costs`` holds NaN or ``-inf``, or ``weights`` is not a
            probability vector.
        """
        array = as_array(costs, "costs", ndim=2, shape=(None, None))
        check_no_nan(array, "costs")
        if np.isneginf(array).any():
            message = "costs must not be -inf"
            raise ValueError(message)
        checked = None
        if weights is not None:
            checked = check_weights(weights, array.shape[1])
            checked = checked / checked.sum()
        return returned_array(self._evaluate(array, checked), array.shape[:1], self, "_evaluate")

    @abstractmethod
    def _evaluate(
        self, costs: NDArray[np.float64], weights: NDArray[np.float64] | None
    ) -> NDArray[np.float64]:
        """Compute the risk of validated costs (what a subclass implements).

        Parameters
        ----------
        costs : ndarray of shape (N, M)
            Validated costs: float64, no NaN or ``-inf``, maybe ``+inf``;
            not to be modified.
        weights : ndarray of shape (M,) or None
            Validated scenario probabilities (non-negative, summing to 1,
            maybe some 0), or ``None`` for uniform weights ``1 / M``.

        Returns
        -------
        ndarray of shape (N,)
            The risk of each row.
        """
