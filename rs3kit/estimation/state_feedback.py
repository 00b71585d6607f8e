"""State feedback: the measured state is the estimate."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_covariance, check_finite, check_positive_int
from rs3kit.estimation.base import Estimator
from rs3kit.estimation.belief import Belief
from rs3kit.estimation.measurement import FullStateMeasurement

__all__ = ["StateFeedback"]

FloatArray = NDArray[np.float64]


class StateFeedback(Estimator):
    """The belief is centred at the last measured state, with a fixed spread.

    The sensor is the perfect full-state one (unless another full-state
    sensor is given), and the belief is ``N(z, covariance)``: a zero
    covariance (the default) is a deterministic, known state; a positive one
    makes the controller robust to that much initial-state uncertainty.
    :meth:`predict` keeps the last estimate (the next :meth:`update` replaces
    it).

    Parameters
    ----------
    nx, nu : int
        State and control dimensions.
    params : array_like of shape (n_params,)
        The model parameters of every scenario.
    covariance : array_like of shape (nx,) or (nx, nx), optional
        The spread of the initial-state scenarios (zero by default).
    measurement : FullStateMeasurement, optional
        The sensor model (perfect by default).

    Examples
    --------
    >>> import numpy as np
    >>> estimator = StateFeedback(2, 1, [10.0, 1.0, 1.0], covariance=[0.5, 0.5])
    >>> rng = np.random.default_rng(0)
    >>> estimator.reset(rng=rng)
    >>> estimator.update([np.pi, 0.0], rng=rng)
    >>> estimator.belief.sample(4, rng=rng)[0].shape
    (4, 2)
    """

    def __init__(
        self,
        nx: int,
        nu: int,
        params: ArrayLike,
        *,
        covariance: ArrayLike | None = None,
        measurement: FullStateMeasurement | None = None,
    ) -> None:
        nx = check_positive_int(nx, "nx")
        sensor = FullStateMeasurement(np.zeros(nx)) if measurement is None else measurement
        if not isinstance(sensor, FullStateMeasurement) or sensor.nx != nx:
            message = f"measurement must be a FullStateMeasurement of {nx} states"
            raise TypeError(message)
        super().__init__(check_positive_int(nu, "nu"), sensor)
        self.params = as_array(params, "params", ndim=1, shape=(None,), min_size=0).copy()
        check_finite(self.params, "params")
        self.covariance = check_covariance(
            np.zeros(nx) if covariance is None else covariance, nx, "covariance"
        )
        self._state: FloatArray | None = None

    def _reset(self, rng: np.random.Generator) -> None:
        self._state = None

    def _predict(self, u: FloatArray, rng: np.random.Generator) -> None:
        pass

    def _update(self, z: FloatArray, rng: np.random.Generator) -> None:
        self._state = z.copy()

    @property
    def belief(self) -> Belief:
        """``N(z, covariance)`` at the last measurement.

        Returns
        -------
        Belief
            A Gaussian belief over the state (no parameters estimated).

        Raises
        ------
        RuntimeError
            Before the first :meth:`update`.
        """
        if self._state is None:
            message = "StateFeedback has no measurement yet: call update(z, rng=...)"
            raise RuntimeError(message)
        return Belief(self._state, self.covariance, self.nx, self.params)
