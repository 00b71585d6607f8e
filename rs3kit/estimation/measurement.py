"""Measurement models ``z = h(x) + v`` with Gaussian noise ``v ~ N(0, R)``."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import solve_triangular

from rs3kit._validation import (
    as_array,
    check_covariance,
    check_finite,
    check_positive_int,
    check_rng,
    real_array,
)
from rs3kit.exceptions import ShapeError

__all__ = ["FullStateMeasurement", "FunctionMeasurement", "LinearMeasurement", "MeasurementModel"]

FloatArray = NDArray[np.float64]


class MeasurementModel(ABC):
    """A sensor ``z = h(x) + v`` with additive Gaussian noise ``v ~ N(0, R)``.

    Subclasses implement :meth:`_observe`, ``h`` on a batch of states; the
    base validates, draws measurements and evaluates the Gaussian
    log-likelihood in log space (no underflow however far ``z`` lies).

    Parameters
    ----------
    nx : int
        The state dimension.
    nz : int
        The measurement dimension.
    covariance : array_like of shape (nz,) or (nz, nz)
        ``R`` (variances or a matrix); a singular ``R`` is a noise-free
        sensor, which can be sampled but has no likelihood.
    """

    def __init__(self, nx: int, nz: int, covariance: ArrayLike) -> None:
        self.nx = check_positive_int(nx, "nx")
        self.nz = check_positive_int(nz, "nz")
        self.covariance = check_covariance(covariance, self.nz, "covariance")
        self.covariance.setflags(write=False)
        try:
            factor = np.linalg.cholesky(self.covariance)
        except np.linalg.LinAlgError:
            self._whiten: FloatArray | None = None  # singular: no likelihood
        else:
            # Residuals r whiten as r @ inv(L).T; nz is small, so the inverse
            # of the triangular factor is exact enough and far cheaper per
            # call than a triangular solve.
            self._whiten = solve_triangular(factor, np.eye(self.nz), lower=True)
            self._log_norm = 2.0 * np.log(np.diag(factor)).sum() + self.nz * np.log(2.0 * np.pi)
        values, vectors = np.linalg.eigh(self.covariance)
        self._sqrt = vectors * np.sqrt(np.clip(values, 0.0, None))

    @abstractmethod
    def _observe(self, x: FloatArray) -> FloatArray:
        """``h`` on a validated batch ``(B, nx) -> (B, nz)``."""

    def predict(self, x: ArrayLike) -> FloatArray:
        """The noise-free measurements ``h(x)`` of a batch of states.

        Parameters
        ----------
        x : array_like of shape (B, nx)
            States.

        Returns
        -------
        ndarray of shape (B, nz)
            ``h(x)``.

        Raises
        ------
        ShapeError
            If ``x`` is not ``(B, nx)`` or ``h`` returns the wrong shape.
        """
        batch = as_array(x, "x", ndim=2, shape=(None, self.nx))
        z = np.asarray(self._observe(batch), dtype=np.float64)
        if z.shape != (batch.shape[0], self.nz):
            message = f"h returned shape {z.shape}, expected {(batch.shape[0], self.nz)}"
            raise ShapeError(message)
        return z

    def sample(self, x: ArrayLike, *, rng: np.random.Generator) -> FloatArray:
        """Draw a measurement of one state.

        Parameters
        ----------
        x : array_like of shape (nx,)
            The (true) state.
        rng : numpy.random.Generator
            Draws the noise.

        Returns
        -------
        ndarray of shape (nz,)
            ``h(x) + v`` (a perfect sensor, ``R = 0``, leaves ``rng``
            untouched).
        """
        check_rng(rng)
        state = as_array(x, "x", ndim=1, shape=(self.nx,))
        clean = self.predict(state[None])[0]
        if not self.covariance.any():
            return clean  # a perfect sensor draws nothing
        return clean + self._sqrt @ rng.standard_normal(self.nz)

    def validate(self, z: ArrayLike) -> FloatArray:
        """Check a measurement.

        Parameters
        ----------
        z : array_like of shape (nz,)
            The measurement.

        Returns
        -------
        ndarray of shape (nz,)
            It, as float64.

        Raises
        ------
        ShapeError
            If ``z`` is not ``(nz,)``.
        ValueError
            If ``z`` is not finite.
        """
        array = as_array(z, "z", ndim=1, shape=(self.nz,))
        check_finite(array, "z")
        return array

    def log_likelihood(self, z: ArrayLike, x: ArrayLike) -> FloatArray:
        """``log N(z; h(x_i), R)`` for each state of a batch.

        Parameters
        ----------
        z : array_like of shape (nz,)
            The measurement.
        x : array_like of shape (B, nx)
            States.

        Returns
        -------
        ndarray of shape (B,)
            The log-likelihoods (finite for finite inputs).

        Raises
        ------
        ValueError
            If ``R`` is singular, or ``z`` is not finite.
        """
        if self._whiten is None:
            message = "a noise-free sensor (singular covariance) has no likelihood"
            raise ValueError(message)
        measurement = self.validate(z)
        whitened = (measurement - self.predict(x)) @ self._whiten.T
        return -0.5 * (np.square(whitened).sum(axis=1) + self._log_norm)


class LinearMeasurement(MeasurementModel):
    """A linear sensor ``z = H x + v``.

    Parameters
    ----------
    matrix : array_like of shape (nz, nx)
        ``H``.
    covariance : array_like of shape (nz,) or (nz, nz)
        ``R``.

    Examples
    --------
    >>> import numpy as np
    >>> position = LinearMeasurement([[1.0, 0.0]], [0.01])
    >>> position.predict(np.array([[2.0, 3.0]]))
    array([[2.]])
    """

    def __init__(self, matrix: ArrayLike, covariance: ArrayLike) -> None:
        self.matrix = as_array(matrix, "matrix", ndim=2, shape=(None, None)).copy()
        check_finite(self.matrix, "matrix")
        self.matrix.setflags(write=False)
        super().__init__(self.matrix.shape[1], self.matrix.shape[0], covariance)

    def _observe(self, x: FloatArray) -> FloatArray:
        return x @ self.matrix.T


class FullStateMeasurement(LinearMeasurement):
    """The whole state with additive noise, ``z = x + v`` (the paper's sensor).

    Parameters
    ----------
    covariance : array_like of shape (nx,) or (nx, nx)
        ``R``; zeros give a perfect sensor.

    Examples
    --------
    >>> import numpy as np
    >>> sensor = FullStateMeasurement([0.7, 0.3])
    >>> sensor.sample(np.zeros(2), rng=np.random.default_rng(0)).shape
    (2,)
    """

    def __init__(self, covariance: ArrayLike) -> None:
        array = real_array(covariance, "covariance")
        if array.ndim not in (1, 2) or array.shape[0] == 0:
            message = f"covariance must have shape (nx,) or (nx, nx), got {array.shape}"
            raise ShapeError(message)
        super().__init__(np.eye(array.shape[0]), array)

    def _observe(self, x: FloatArray) -> FloatArray:
        return x.copy()


class FunctionMeasurement(MeasurementModel):
    """A user sensor ``z = h(x) + v`` from a vectorised function.

    Parameters
    ----------
    function : callable
        ``h(x (B, nx)) -> (B, nz)``, vectorised over the batch.
    nx, nz : int
        State and measurement dimensions.
    covariance : array_like of shape (nz,) or (nz, nz)
        ``R``.

    Examples
    --------
    >>> import numpy as np
    >>> angle = FunctionMeasurement(lambda x: x[:, :1], 2, 1, [0.01])
    >>> angle.predict(np.array([[1.0, 2.0]]))
    array([[1.]])
    """

    def __init__(
        self,
        function: Callable[[FloatArray], ArrayLike],
        nx: int,
        nz: int,
        covariance: ArrayLike,
    ) -> None:
        if not callable(function):
            message = "function must be callable"
            raise TypeError(message)
        self.function = function
        super().__init__(nx, nz, covariance)

    def _observe(self, x: FloatArray) -> FloatArray:
        return np.asarray(self.function(x), dtype=np.float64)
