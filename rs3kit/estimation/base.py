"""The Estimator ABC: a recursive filter whose belief supplies the controller's scenarios."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite, check_positive_int, check_rng
from rs3kit.estimation.belief import Belief
from rs3kit.estimation.measurement import MeasurementModel

__all__ = ["Estimator"]

FloatArray = NDArray[np.float64]


class Estimator(ABC):
    """A recursive estimator of the state (and possibly model parameters).

    The contract:

    - :meth:`reset` starts an episode from the prior;
    - :meth:`predict` propagates the belief through one step with the applied
      (commanded) control ``u`` of shape ``(nu,)``;
    - :meth:`update` conditions it on a measurement ``z`` of shape ``(nz,)``;
    - :attr:`belief` is the current :class:`~rs3kit.estimation.Belief`;
    - :attr:`log_likelihood` is the running log marginal likelihood of the
      measurements since :meth:`reset` (``nan`` if the estimator has none).

    The base validates: a control or measurement of the wrong size, or with
    a NaN, raises before anything changes, so a failed call leaves the
    estimator as it was. Subclasses implement ``_reset``, ``_predict`` and
    ``_update`` on validated arrays. Every call takes a keyword-only ``rng``
    (deterministic estimators ignore it).

    Parameters
    ----------
    nu : int
        The control dimension.
    measurement : MeasurementModel
        The sensor model the estimator assumes.

    Examples
    --------
    A minimal estimator that trusts the last measurement:

    >>> import numpy as np
    >>> from rs3kit.estimation import Belief, FullStateMeasurement
    >>> class LastMeasurement(Estimator):
    ...     def _reset(self, rng):
    ...         self._z = np.zeros(2)
    ...     def _predict(self, u, rng):
    ...         pass
    ...     def _update(self, z, rng):
    ...         self._z = z
    ...     @property
    ...     def belief(self):
    ...         return Belief(self._z, np.zeros((2, 2)), 2, np.zeros(0))
    >>> estimator = LastMeasurement(1, FullStateMeasurement([0.1, 0.1]))
    >>> estimator.reset(rng=np.random.default_rng(0))
    >>> estimator.update([1.0, 2.0], rng=np.random.default_rng(0))
    >>> estimator.belief.mean
    array([1., 2.])
    """

    def __init__(self, nu: int, measurement: MeasurementModel) -> None:
        if not isinstance(measurement, MeasurementModel):
            message = f"measurement must be a MeasurementModel, got {type(measurement).__name__}"
            raise TypeError(message)
        self.nu = check_positive_int(nu, "nu")
        self.measurement = measurement
        self.log_likelihood = float("nan")

    @property
    def nx(self) -> int:
        """The state dimension.

        Returns
        -------
        int
            The measurement model's ``nx``.
        """
        return self.measurement.nx

    def reset(self, *, rng: np.random.Generator) -> None:
        """Start an episode from the prior belief.

        Parameters
        ----------
        rng : numpy.random.Generator
            Draws the initial particles (when there are any).
        """
        check_rng(rng)
        self._reset(rng)

    def predict(self, u: ArrayLike, *, rng: np.random.Generator) -> None:
        """Propagate the belief through one step.

        Parameters
        ----------
        u : array_like of shape (nu,)
            The control sent to the plant.
        rng : numpy.random.Generator
            Draws process noise (when the estimator adds any).

        Raises
        ------
        ShapeError
            If ``u`` is not ``(nu,)``.
        ValueError
            If ``u`` is not finite.
        """
        control = as_array(u, "u", ndim=1, shape=(self.nu,))
        check_finite(control, "u")
        check_rng(rng)
        self._predict(control, rng)

    def update(self, z: ArrayLike, *, rng: np.random.Generator) -> None:
        """Condition the belief on a measurement.

        Parameters
        ----------
        z : array_like of shape (nz,)
            The measurement.
        rng : numpy.random.Generator
            Draws resampling uniforms (when the estimator resamples).

        Raises
        ------
        ShapeError
            If ``z`` is not ``(nz,)``.
        ValueError
            If ``z`` is not finite.
        """
        check_rng(rng)
        self._update(self.measurement.validate(z), rng)

    @property
    @abstractmethod
    def belief(self) -> Belief:
        """The current belief.

        Returns
        -------
        Belief
            Mean, covariance, and particles where there are any.
        """

    @abstractmethod
    def _reset(self, rng: np.random.Generator) -> None:
        """Set the prior belief."""

    @abstractmethod
    def _predict(self, u: FloatArray, rng: np.random.Generator) -> None:
        """Propagate a validated control."""

    @abstractmethod
    def _update(self, z: FloatArray, rng: np.random.Generator) -> None:
        """Condition on a validated measurement."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(nx={self.nx}, nu={self.nu})"
