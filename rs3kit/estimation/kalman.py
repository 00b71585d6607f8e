"""Kalman and unscented Kalman filters: adapters around filterpy (the only filterpy user)."""

from __future__ import annotations

from typing import Any

import numpy as np
from filterpy.kalman import KalmanFilter as _FilterpyKF
from filterpy.kalman import MerweScaledSigmaPoints
from filterpy.kalman import UnscentedKalmanFilter as _FilterpyUKF
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_covariance, check_finite, check_real, check_std
from rs3kit.dynamics.base import Dynamics
from rs3kit.estimation.base import Estimator
from rs3kit.estimation.belief import Belief
from rs3kit.estimation.measurement import LinearMeasurement, MeasurementModel
from rs3kit.exceptions import ShapeError

__all__ = ["KalmanFilter", "UnscentedKalmanFilter"]

FloatArray = NDArray[np.float64]


def _check_prior(prior: Belief) -> Belief:
    if not isinstance(prior, Belief):
        message = f"prior must be a Belief, got {type(prior).__name__}"
        raise TypeError(message)
    return prior


class _FilterpyAdapter(Estimator):
    """What the two adapters share: predict, update, the log likelihood, the belief."""

    prior: Belief
    _filter: Any

    @staticmethod
    def _check_sensor(measurement: MeasurementModel) -> None:
        """A Kalman update inverts ``H P H' + R``: it needs ``R`` positive definite."""
        if isinstance(measurement, MeasurementModel) and measurement._whiten is None:
            message = (
                "measurement covariance must be positive definite for a Kalman filter "
                "(a singular one makes the innovation covariance singular); give every "
                "sensor channel a positive noise variance"
            )
            raise ValueError(message)

    def _predict(self, u: FloatArray, rng: np.random.Generator) -> None:
        self._filter.predict(u=u)

    def _update(self, z: FloatArray, rng: np.random.Generator) -> None:
        self._filter.update(z)
        self.log_likelihood += float(self._filter.log_likelihood)

    @property
    def belief(self) -> Belief:
        """The Gaussian posterior.

        Returns
        -------
        Belief
            ``N(x, P)`` of filterpy's filter (over ``[x, phi]`` where the
            prior estimates parameters), with the prior's bounds.
        """
        covariance = np.asarray(self._filter.P, dtype=np.float64)
        return Belief(
            np.asarray(self._filter.x, dtype=np.float64).reshape(-1),
            0.5 * (covariance + covariance.T),
            self.prior.nx,
            self.prior.parameters,
            self.prior.estimated,
            lower=self.prior.lower,
            upper=self.prior.upper,
        )


class KalmanFilter(_FilterpyAdapter):
    """The Kalman filter of a linear-Gaussian model (filterpy's ``KalmanFilter``).

    Model: ``x' = A x + B (u + w_u) + w``, ``w ~ N(0, Q)``,
    ``w_u ~ N(0, diag(control_noise^2))``; ``z = H x + v``, ``v ~ N(0, R)``.
    The belief is Gaussian and its :meth:`~rs3kit.estimation.Belief.sample`
    draws the controller's scenarios from it.

    Parameters
    ----------
    transition : array_like of shape (nx, nx)
        ``A``.
    control : array_like of shape (nx, nu)
        ``B``.
    measurement : LinearMeasurement
        ``H`` and ``R``.
    prior : Belief
        The Gaussian belief at the start of an episode (no estimated
        parameters); its ``parameters`` are the scenarios' model parameters.
    process_covariance : array_like of shape (nx,) or (nx, nx), optional
        ``Q`` (zero by default).
    control_noise : array_like of shape (nu,), optional
        Standard deviation of the additive control noise (zero by default).

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.estimation import Belief, FullStateMeasurement
    >>> kf = KalmanFilter(
    ...     [[1.0, 0.1], [0.0, 1.0]], [[0.0], [0.1]], FullStateMeasurement([0.1, 0.1]),
    ...     Belief(np.zeros(2), np.eye(2), 2, np.zeros(0)), process_covariance=[1e-3, 1e-3],
    ... )
    >>> rng = np.random.default_rng(0)
    >>> kf.reset(rng=rng)
    >>> kf.predict([1.0], rng=rng)
    >>> kf.update([0.0, 0.1], rng=rng)
    >>> kf.belief.covariance.shape
    (2, 2)
    """

    def __init__(
        self,
        transition: ArrayLike,
        control: ArrayLike,
        measurement: LinearMeasurement,
        prior: Belief,
        *,
        process_covariance: ArrayLike | None = None,
        control_noise: ArrayLike | None = None,
    ) -> None:
        if not isinstance(measurement, LinearMeasurement):
            message = "KalmanFilter needs a LinearMeasurement (z = H x + v)"
            raise TypeError(message)
        prior = _check_prior(prior)
        self._check_sensor(measurement)
        a = as_array(transition, "transition", ndim=2, shape=(measurement.nx, measurement.nx))
        b = as_array(control, "control", ndim=2, shape=(measurement.nx, None))
        check_finite(a, "transition")
        check_finite(b, "control")
        super().__init__(b.shape[1], measurement)
        if prior.estimated or prior.nx != self.nx:
            message = f"the prior must be over the {self.nx} states only"
            raise ShapeError(message)
        q = check_covariance(
            np.zeros(self.nx) if process_covariance is None else process_covariance,
            self.nx,
            "process_covariance",
        )
        std = check_std(control_noise, self.nu, "control_noise")
        self.prior = prior
        self._filter = _FilterpyKF(dim_x=self.nx, dim_z=measurement.nz, dim_u=self.nu)
        self._filter.F = a.copy()
        self._filter.B = b.copy()
        self._filter.H = np.array(measurement.matrix)
        self._filter.R = np.array(measurement.covariance)
        self._filter.Q = q + (b * np.square(std)) @ b.T

    def _reset(self, rng: np.random.Generator) -> None:
        self._filter.x = self.prior.mean.copy()
        self._filter.P = self.prior.covariance.copy()
        self.log_likelihood = 0.0


class UnscentedKalmanFilter(_FilterpyAdapter):
    """An unscented Kalman filter over ``y = [x, phi]`` (filterpy's, Merwe sigma points).

    The transition is the model's step (parameters from ``y`` where the
    prior estimates them, held constant otherwise); the measurement is any
    :class:`~rs3kit.estimation.MeasurementModel`.

    Parameters
    ----------
    dynamics : Dynamics
        The filter's model.
    measurement : MeasurementModel
        The sensor model.
    prior : Belief
        The Gaussian belief at the start of an episode; its ``estimated``
        indices pick the parameters to learn.
    process_covariance : array_like of shape (d,) or (d, d), optional
        ``Q`` on the augmented state (zero by default).
    alpha, beta, kappa : float
        The sigma-point spread (defaults 1e-3, 2, 0 as filterpy's examples).

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.estimation import FullStateMeasurement, gaussian_prior
    >>> from rs3kit.systems import Pendulum
    >>> model = Pendulum()
    >>> ukf = UnscentedKalmanFilter(
    ...     model, FullStateMeasurement([0.1, 0.1]), gaussian_prior(model, [3.0, 0.0], [0.1, 0.1]),
    ...     process_covariance=[1e-4, 1e-4],
    ... )
    >>> rng = np.random.default_rng(0)
    >>> ukf.reset(rng=rng)
    >>> ukf.predict([0.0], rng=rng)
    >>> ukf.update([3.0, 0.1], rng=rng)
    >>> ukf.belief.mean.shape
    (2,)
    """

    def __init__(
        self,
        dynamics: Dynamics,
        measurement: MeasurementModel,
        prior: Belief,
        *,
        process_covariance: ArrayLike | None = None,
        alpha: float = 1e-3,
        beta: float = 2.0,
        kappa: float = 0.0,
    ) -> None:
        if not isinstance(dynamics, Dynamics):
            message = f"dynamics must be a Dynamics model, got {type(dynamics).__name__}"
            raise TypeError(message)
        prior = _check_prior(prior)
        super().__init__(dynamics.nu, measurement)
        self._check_sensor(measurement)
        try:
            np.linalg.cholesky(prior.covariance)
        except np.linalg.LinAlgError as error:
            message = (
                "prior covariance must be positive definite for the unscented filter (its "
                "sigma points take a Cholesky factor); give a known state or parameter a "
                "small positive variance"
            )
            raise ValueError(message) from error
        if prior.nx != dynamics.nx or measurement.nx != dynamics.nx:
            message = "the prior, the measurement and the model must have the same states"
            raise ShapeError(message)
        d = prior.dim
        q = check_covariance(
            np.zeros(d) if process_covariance is None else process_covariance,
            d,
            "process_covariance",
        )
        points = MerweScaledSigmaPoints(
            d,
            alpha=check_real(alpha, "alpha", low=0.0, low_open=True),
            beta=check_real(beta, "beta"),
            kappa=check_real(kappa, "kappa"),
        )
        self.dynamics = dynamics
        self.prior = prior
        self._points = points
        self._q = q
        self._filter = self._new_filter()

    def _new_filter(self) -> _FilterpyUKF:
        """A fresh filterpy filter at the prior (its sigma points are cached between calls)."""
        ukf = _FilterpyUKF(
            dim_x=self.prior.dim,
            dim_z=self.measurement.nz,
            dt=self.dynamics.dt,
            hx=self._hx,
            fx=self._fx,
            points=self._points,
        )
        ukf.Q = self._q.copy()
        ukf.R = np.array(self.measurement.covariance)
        ukf.x = self.prior.mean.copy()
        ukf.P = self.prior.covariance.copy()
        return ukf

    def _fx(self, y: FloatArray, dt: float, u: FloatArray) -> FloatArray:
        x, params = self.prior.split(y[None])
        moved = self.dynamics.step(x, u, params)[0]
        return np.concatenate([moved, y[self.prior.nx :]])

    def _hx(self, y: FloatArray) -> FloatArray:
        return self.measurement.predict(y[None, : self.prior.nx])[0]

    def _reset(self, rng: np.random.Generator) -> None:
        self._filter = self._new_filter()
        self.log_likelihood = 0.0
