"""The :class:`SamplingDistribution` contract and the :class:`TimeIndexedDistribution` shift."""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from typing import Self

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import (
    as_array,
    check_finite,
    check_positive_int,
    check_real,
    check_rng,
    check_shift,
    check_weights,
)
from rs3kit.exceptions import ShapeError

__all__ = ["SamplingDistribution", "TimeIndexedDistribution", "shift_blocks"]

FloatArray = NDArray[np.float64]


def _frozen(array: ArrayLike) -> FloatArray:
    """A read-only float64 copy."""
    result = np.array(array, dtype=np.float64)
    result.setflags(write=False)
    return result


class SamplingDistribution(ABC):
    r"""An exponential-family distribution over flattened policy parameters.

    The density is :math:`p(\eta;\theta) = h(\eta)\exp(\theta^T T(\eta) -
    A(\theta))` over vectors :math:`\eta` of length ``D`` (the policy's
    parameters, flattened), with natural parameters :math:`\theta` and
    sufficient statistics :math:`T(\eta)`, both of length ``S``.

    A family implements four members, each a function of its natural
    parameters:

    - ``_sample(n, rng)``: ``n`` candidates ``(n, D)``;
    - ``_sufficient_statistics(eta)``: :math:`T(\eta)` ``(N, S)``;
    - :attr:`mean_statistics`: :math:`\nabla A(\theta) = \mathbb E[T(\eta)]`
      ``(S,)``;
    - :attr:`fisher_information`: :math:`F(\theta) = \nabla^2 A(\theta) =
      \operatorname{Cov}[T(\eta)]`, ``(S,)`` when diagonal or ``(S, S)``;

    and passes its natural parameters to ``super().__init__(dim,
    natural_parameters=theta)``. The base class then holds :math:`\theta`
    and derives everything else the search needs: :attr:`natural_parameters`
    and :meth:`with_natural_parameters` (for Polyak averaging; a copy of the
    object holding the new :math:`\theta`), :meth:`gradient`
    :math:`\sum_n w_n (T(\eta_n) - \nabla A(\theta))` of the paper's eq.
    ``update_law1``, the natural-gradient :meth:`step`
    :math:`\theta + \alpha F(\theta)^{-1} g`, :meth:`update` (both at
    once), :attr:`n_statistics` and :attr:`mean` (by default the first
    ``D`` mean statistics, which is :math:`\mathbb E[\eta]` when
    :math:`T(\eta)` starts with :math:`\eta`; override it otherwise).

    A family that keeps its own state (the built-ins keep means and
    variances, so that their steps are exact in their own coordinates)
    calls ``super().__init__(dim)`` instead and overrides
    :attr:`natural_parameters`, ``_with_natural_parameters(theta)`` and,
    for a closed-form step, ``_step(gradient, step_size)``; families may
    also override ``_update`` for a more stable combined update.
    Time-indexed families (whose parameters are one block per time step, so
    that the MPC can recede the horizon) derive from
    :class:`TimeIndexedDistribution`, which adds the paper's shift.

    Distributions are immutable: :meth:`step` and
    :meth:`with_natural_parameters` return new objects. The public methods
    validate their arguments, then call the protected ones.
    :func:`rs3kit.testing.check_sampling_distribution` checks a family
    against this contract: the moments against samples, the Fisher
    information against the covariance of :math:`T(\eta)`, the step against
    :math:`F^{-1} g`.

    Parameters
    ----------
    dim : int
        Length ``D`` of one parameter vector, ``>= 1``.
    natural_parameters : array_like of shape (S,), optional
        The natural parameters, for a family whose state the base class
        holds (see above).

    Examples
    --------
    A minimal family, the unit-variance normal: :math:`T(\eta) = \eta`,
    :math:`\theta = \mu = \nabla A(\theta)` and :math:`F = I`.

    >>> import numpy as np
    >>> from rs3kit.sampling import SamplingDistribution
    >>> from rs3kit.testing import check_sampling_distribution
    >>> class UnitNormal(SamplingDistribution):
    ...     def __init__(self, mean):
    ...         super().__init__(len(mean), natural_parameters=mean)
    ...     mean_statistics = property(lambda self: self.natural_parameters)
    ...     fisher_information = property(lambda self: np.ones(self.dim))
    ...     def _sample(self, n, rng):
    ...         return self.natural_parameters + rng.standard_normal((n, self.dim))
    ...     def _sufficient_statistics(self, eta):
    ...         return eta
    >>> check_sampling_distribution(UnitNormal([0.0, 1.0]), rng=np.random.default_rng(0))
    >>> UnitNormal([0.0, 1.0]).step(np.array([0.5, 0.5]), 1.0).mean
    array([0.5, 1.5])
    """

    def __init__(self, dim: int, *, natural_parameters: ArrayLike | None = None) -> None:
        self._dim = check_positive_int(dim, "dim")
        self._natural_parameters: FloatArray | None = None
        if natural_parameters is not None:
            theta = as_array(natural_parameters, "natural_parameters", ndim=1, shape=(None,))
            check_finite(theta, "natural_parameters")
            self._natural_parameters = _frozen(theta)
        self._initial_natural_parameters = self._natural_parameters

    @property
    def dim(self) -> int:
        """Length ``D`` of one parameter vector."""
        try:
            return self._dim
        except AttributeError:
            message = f"{type(self).__name__}.__init__ must call super().__init__(dim)"
            raise TypeError(message) from None

    # -- what a family implements -----------------------------------------
    @property
    @abstractmethod
    def mean_statistics(self) -> FloatArray:
        r"""The mean statistics :math:`\nabla A(\theta) = \mathbb E[T(\eta)]`, shape ``(S,)``."""

    @property
    @abstractmethod
    def fisher_information(self) -> FloatArray:
        r"""The Fisher information :math:`\nabla^2 A(\theta) = \operatorname{Cov}[T(\eta)]`.

        Shape ``(S,)`` (the diagonal of a diagonal matrix) or ``(S, S)``.
        """

    @abstractmethod
    def _sample(self, n: int, rng: np.random.Generator) -> FloatArray:
        """Draw ``n`` samples of shape ``(n, D)`` (``n >= 1``, validated)."""

    @abstractmethod
    def _sufficient_statistics(self, eta: FloatArray) -> FloatArray:
        """Map validated samples ``(N, D)`` to statistics ``(N, S)``."""

    # -- derived; override for a family with its own state ------------------
    @property
    def natural_parameters(self) -> FloatArray:
        r"""The natural parameters :math:`\theta`, shape ``(S,)``."""
        if self._natural_parameters is None:
            message = (
                f"{type(self).__name__} must pass natural_parameters to "
                "super().__init__ or override natural_parameters"
            )
            raise TypeError(message)
        return self._natural_parameters

    @property
    def n_statistics(self) -> int:
        """Length ``S`` of the sufficient statistics and the natural parameters."""
        return int(self.natural_parameters.shape[0])

    @property
    def mean(self) -> FloatArray:
        r"""The mean :math:`\mathbb E[\eta]` (the plan), shape ``(D,)``.

        By default the first ``D`` mean statistics (right when
        :math:`T(\eta)` starts with :math:`\eta`).
        """
        return self.mean_statistics[: self.dim]

    @property
    def location(self) -> FloatArray:
        """Where the distribution is centred, shape ``(D,)``: the mean by default.

        A truncated Gaussian's is its location before truncation. A policy
        whose parameters are not time blocks (a spline's knots) warm-starts
        the next solve by moving it (:meth:`recentred`).
        """
        return self.mean

    def recentred(self, location: ArrayLike) -> Self:
        """The same family and spread, centred at another :attr:`location`.

        Parameters
        ----------
        location : array_like of shape (D,)
            The new location (finite).

        Returns
        -------
        SamplingDistribution
            A new distribution.

        Raises
        ------
        TypeError
            If the family cannot be re-centred (the default: the built-in
            Gaussians, adaptive and truncated, can).
        ShapeError
            If ``location`` is not ``(D,)``.
        ValueError
            If it is not finite.
        """
        array = as_array(location, "location", ndim=1, shape=(self.dim,))
        check_finite(array, "location")
        return self._recentred(array)

    def _recentred(self, location: FloatArray) -> Self:
        """:meth:`recentred` on a validated location (families that can override it)."""
        message = f"a {type(self).__name__} cannot be re-centred (it defines no _recentred)"
        raise TypeError(message)

    def _with_natural_parameters(self, theta: FloatArray) -> Self:
        """A copy holding the validated natural parameters ``theta`` ``(S,)``."""
        if self._natural_parameters is None:
            message = (
                f"{type(self).__name__} keeps its own state: it must override "
                "_with_natural_parameters"
            )
            raise TypeError(message)
        new = copy.copy(self)
        new._natural_parameters = _frozen(theta)
        return new

    def _step(self, gradient: FloatArray, step_size: float) -> Self:
        r"""The natural-gradient step :math:`\theta + \alpha F^{-1} g` (validated input)."""
        fisher = np.asarray(self.fisher_information, dtype=np.float64)
        diagonal = fisher.ndim == 1
        direction = gradient / fisher if diagonal else np.linalg.solve(fisher, gradient)
        return self._with_natural_parameters(self.natural_parameters + step_size * direction)

    def _update(self, eta: FloatArray, weights: FloatArray, step_size: float) -> Self:
        """Gradient and step on validated input; families may compute it more stably."""
        gradient = weights @ self._sufficient_statistics(eta) - self.mean_statistics
        return self._step(gradient, step_size)

    def _refit(self, eta: FloatArray, weights: FloatArray, step_size: float) -> Self:
        r"""The moment refit: mean statistics :math:`(1 - \alpha) m + \alpha \sum_n w_n T(\eta_n)`.

        With a unit step the weighted maximum-likelihood fit of the
        candidates (the cross-entropy method's update with elite weights).
        Families with closed-form moments override it; the others cannot
        refit (``SearchConfig(update="refit")`` refuses them up front).
        """
        message = (
            f"{type(self).__name__} has no closed-form moment refit: use "
            "update='natural_gradient', or a Gaussian or AdaptiveGaussian"
        )
        raise NotImplementedError(message)

    @property
    def can_refit(self) -> bool:
        """Whether the family implements the moment refit (``SearchConfig(update="refit")``)."""
        return type(self)._refit is not SamplingDistribution._refit

    def __repr__(self) -> str:
        """Summarise the distribution."""
        return f"{type(self).__name__}(dim={self.dim})"

    def __copy__(self) -> Self:
        """A shallow copy (the families' ``_with_*`` methods start from one).

        The attributes are read-only arrays, so sharing them is safe; this is
        several times faster than :func:`copy.copy`'s generic path, and a
        controller makes one per search iteration.
        """
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        return new

    # -- validated public interface --------------------------------------
    def sample(self, n: int, *, rng: np.random.Generator) -> FloatArray:
        """Draw ``n`` parameter vectors.

        Parameters
        ----------
        n : int
            Number of samples, ``>= 1``.
        rng : numpy.random.Generator
            The source of randomness (the only one used).

        Returns
        -------
        ndarray of shape (n, D)
            The samples.

        Raises
        ------
        TypeError
            If ``rng`` is not a :class:`numpy.random.Generator`.
        """
        n = check_positive_int(n, "n")
        check_rng(rng)
        samples = np.asarray(self._sample(n, rng), dtype=np.float64)
        if samples.shape != (n, self.dim):
            message = (
                f"{type(self).__name__}._sample returned shape {samples.shape}, "
                f"expected {(n, self.dim)}"
            )
            raise ShapeError(message)
        return samples

    def sufficient_statistics(self, eta: ArrayLike) -> FloatArray:
        r"""Sufficient statistics :math:`T(\eta)` of each sample.

        Parameters
        ----------
        eta : array_like of shape (N, D)
            Parameter vectors, finite.

        Returns
        -------
        ndarray of shape (N, S)
            ``T(eta[n])`` in row ``n``.

        Raises
        ------
        ShapeError
            If ``eta`` is not ``(N, D)`` with ``N >= 1``.
        ValueError
            If ``eta`` is not finite.
        """
        array = as_array(eta, "eta", ndim=2, shape=(None, self.dim))
        check_finite(array, "eta")
        return np.asarray(self._sufficient_statistics(array), dtype=np.float64)

    def gradient(self, eta: ArrayLike, weights: ArrayLike) -> FloatArray:
        r"""The search gradient of eq. ``update_law1``.

        Parameters
        ----------
        eta : array_like of shape (N, D)
            The candidates that were evaluated.
        weights : array_like of shape (N,)
            Their normalised shape weights :math:`S(-r_n) / \sum_k S(-r_k)`
            (non-negative, summing to 1).

        Returns
        -------
        ndarray of shape (S,)
            :math:`g = \sum_n w_n (T(\eta_n) - \nabla A(\theta))`.

        Raises
        ------
        ShapeError
            If the shapes do not match.
        ValueError
            If ``eta`` is not finite or ``weights`` is not a probability vector.
        """
        statistics = self.sufficient_statistics(eta)
        checked = check_weights(weights, statistics.shape[0])
        return checked @ statistics - self.mean_statistics

    def step(self, gradient: ArrayLike, step_size: float) -> Self:
        r"""Take a natural-gradient step: :math:`\theta + \alpha F(\theta)^{-1} g`.

        Parameters
        ----------
        gradient : array_like of shape (S,)
            The search gradient :math:`g`, as from :meth:`gradient`.
        step_size : float
            The step :math:`\alpha \ge 0`.

        Returns
        -------
        SamplingDistribution
            A new distribution of the same family (``self`` is unchanged).

        Raises
        ------
        ShapeError
            If ``gradient`` is not ``(S,)``.
        ValueError
            If ``gradient`` is not finite or ``step_size`` is negative.

        Notes
        -----
        The paper's eq. ``update_law2`` steps along the plain gradient
        :math:`\theta + \alpha g`; rs3kit steps along the natural gradient
        :math:`F^{-1} g` (as GASS does, Zhou and Hu 2014), which moves the
        mean statistics by :math:`\alpha g` to first order whatever the
        scale of :math:`\theta`: for a fixed-covariance Gaussian the plain
        step moves the mean by :math:`\alpha\Sigma g`, so a step size tuned
        for one sampling variance would be wrong for another. Each family
        states in which coordinates it takes the step; they all agree to
        first order in :math:`\alpha`, and for a fixed-covariance Gaussian
        with :math:`\alpha = 1` the new mean is the weighted average of the
        samples (MPPI's update).
        """
        array = as_array(gradient, "gradient", ndim=1, shape=(self.n_statistics,))
        check_finite(array, "gradient")
        alpha = check_real(step_size, "step_size", low=0.0)
        return self._step(array, alpha)

    def update(self, eta: ArrayLike, weights: ArrayLike, step_size: float) -> Self:
        r""":meth:`gradient` followed by :meth:`step`, in one validated call.

        Parameters
        ----------
        eta : array_like of shape (N, D)
            The candidates that were evaluated.
        weights : array_like of shape (N,)
            Their normalised shape weights.
        step_size : float
            The step :math:`\alpha \ge 0`.

        Returns
        -------
        SamplingDistribution
            The updated distribution.

        Raises
        ------
        ShapeError
            If the shapes do not match.
        ValueError
            If ``eta`` is not finite, ``weights`` is not a probability vector
            or ``step_size`` is negative.
        """
        array = as_array(eta, "eta", ndim=2, shape=(None, self.dim))
        check_finite(array, "eta")
        checked = check_weights(weights, array.shape[0])
        alpha = check_real(step_size, "step_size", low=0.0)
        return self._update(array, checked, alpha)

    def with_natural_parameters(self, theta: ArrayLike) -> Self:
        """The same family with natural parameters ``theta``.

        Parameters
        ----------
        theta : array_like of shape (S,)
            Natural parameters, for instance a Polyak average of iterates'.

        Returns
        -------
        SamplingDistribution
            A new distribution (its initial distribution, for a shift, is
            that of ``self``).

        Raises
        ------
        ShapeError
            If ``theta`` is not ``(S,)``.
        ValueError
            If ``theta`` is not finite or outside the family's domain.
        """
        array = as_array(theta, "theta", ndim=1, shape=(self.n_statistics,))
        check_finite(array, "theta")
        return self._with_natural_parameters(array)


def shift_blocks(
    current: ArrayLike, initial: ArrayLike, steps: int, time_steps: int
) -> FloatArray:
    """The paper's shift of one time-blocked vector: drop ``steps`` blocks, refill the tail.

    Parameters
    ----------
    current : array_like of shape (D,)
        The vector, ``time_steps`` consecutive blocks of ``D // time_steps``.
    initial : array_like of shape (D,)
        The vector the tail is re-initialised from (the family's initial one).
    steps : int
        Number of blocks to drop from the front, ``0 <= steps <= time_steps``.
    time_steps : int
        Number of blocks, a divisor of ``D``.

    Returns
    -------
    ndarray of shape (D,)
        Blocks ``steps, ..., time_steps - 1`` of ``current`` followed by the
        last ``steps`` blocks of ``initial``; read-only.

    Raises
    ------
    ShapeError
        If the two vectors are not ``(D,)`` alike.
    ValueError
        If ``time_steps`` does not divide ``D`` or ``steps`` is out of range.

    Examples
    --------
    >>> shift_blocks([1.0, 2.0, 3.0], [0.0, 0.0, 9.0], 1, 3)
    array([2., 3., 9.])
    """
    now = as_array(current, "current", ndim=1, shape=(None,))
    start = as_array(initial, "initial", ndim=1, shape=now.shape)
    size = now.shape[0]
    steps, blocks = check_shift(steps, time_steps, size)
    cut = steps * (size // blocks)
    return _frozen(np.concatenate([now[cut:], start[size - cut :]]))


class TimeIndexedDistribution(SamplingDistribution):
    r"""A sampling distribution over time-indexed parameters: it has the paper's shift.

    The parameters of a time-indexed policy (an open-loop plan ``(T, nu)``,
    linear feedback ``(T, nu * nx + nu)``) are ``T`` consecutive blocks of
    ``D // T``. Between control steps the MPC recedes the horizon with
    :meth:`shift` (the paper's shift operator :math:`\omega(\theta, \tau)`):
    block ``t + tau`` becomes block ``t``, and the last ``tau`` blocks are
    re-initialised to those of the distribution the family was constructed
    as. ``T`` is the policy's horizon, passed by the controller; the
    distribution does not store it.

    A family implements the four members of :class:`SamplingDistribution`.
    The default ``_shift`` shifts the natural parameters held by the base
    class, read as ``S // D`` vectors of ``D`` (one natural parameter per
    coordinate and statistic, as in a product of independent coordinates);
    a family with other state (or coupled coordinates) overrides
    ``_shift(steps, time_steps)``, typically with :func:`shift_blocks` on
    each of its per-coordinate arrays.

    Parameters
    ----------
    dim : int
        Length ``D`` of one parameter vector.
    natural_parameters : array_like of shape (S,), optional
        As for :class:`SamplingDistribution`.
    """

    def _shift(self, steps: int, time_steps: int) -> Self:
        """Shift the natural parameters held by the base class (see class notes)."""
        theta, initial = self._natural_parameters, self._initial_natural_parameters
        if theta is None or initial is None or theta.shape[0] % self.dim:
            message = (
                f"{type(self).__name__} must override _shift: the default shifts natural "
                "parameters held by the base class, S // D per coordinate"
            )
            raise TypeError(message)
        groups = theta.shape[0] // self.dim
        current = theta.reshape(groups, self.dim)
        start = initial.reshape(groups, self.dim)
        shifted = [
            shift_blocks(now, then, steps, time_steps)
            for now, then in zip(current, start, strict=True)
        ]
        return self._with_natural_parameters(np.concatenate(shifted))

    def shift(self, steps: int, time_steps: int) -> Self:
        """The paper's shift operator: recede the horizon by ``steps`` time steps.

        Parameters
        ----------
        steps : int
            Number of time blocks to drop, ``0 <= steps <= time_steps``.
        time_steps : int
            Number of time blocks ``T`` (the policy's horizon), a divisor of ``D``.

        Returns
        -------
        TimeIndexedDistribution
            Block ``t`` of the result is block ``t + steps`` of ``self``; the
            last ``steps`` blocks are those of the initial distribution.

        Raises
        ------
        ValueError
            If ``time_steps`` does not divide ``D`` or ``steps`` is out of range.
        """
        steps, blocks = check_shift(steps, time_steps, self.dim)
        if steps == 0:
            return self
        return self._shift(steps, blocks)
