"""Beliefs over the augmented state ``y = [x, phi]``: Gaussian or weighted particles."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import (
    as_array,
    check_covariance,
    check_finite,
    check_positive_int,
    check_real,
    check_rng,
    check_weights,
)
from rs3kit.dynamics.base import Dynamics

__all__ = ["Belief", "gaussian_prior"]

FloatArray = NDArray[np.float64]


def _matrix_sqrt(covariance: FloatArray) -> FloatArray:
    """A factor ``L`` with ``L @ L.T == covariance`` (semi-definite allowed)."""
    try:
        return np.linalg.cholesky(covariance)
    except np.linalg.LinAlgError:
        values, vectors = np.linalg.eigh(covariance)
        return vectors * np.sqrt(np.clip(values, 0.0, None))


@dataclass(frozen=True, eq=False)
class Belief:
    r"""A distribution over the augmented state ``y = [x, phi_estimated]``.

    The first ``nx`` entries of ``y`` are the model's state; the rest are the
    model parameters listed in ``estimated`` (indices into the model's
    parameter vector). The other parameters take the values in
    ``parameters``. A belief is Gaussian (``particles is None``) or a
    weighted particle set; either way it has a mean and a covariance, and
    :meth:`sample` draws the controller's scenarios from it.

    Parameters
    ----------
    mean : ndarray of shape (d,)
        Mean of ``y``; ``d = nx + len(estimated)``.
    covariance : ndarray of shape (d, d)
        Covariance of ``y`` (positive semi-definite).
    nx : int
        The state dimension.
    parameters : ndarray of shape (n_params,)
        The model's parameter vector; the estimated entries are overwritten
        by each sample.
    estimated : tuple of int
        Indices of the estimated parameters, in the order they follow ``x``
        in ``y``.
    particles : ndarray of shape (P, d) or None
        The particles, for a particle belief.
    weights : ndarray of shape (P,) or None
        Their normalised weights.
    lower, upper : ndarray of shape (d,) or None
        Bounds that samples are clipped to (a mass must stay positive); no
        bound by default.

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.systems import Pendulum
    >>> belief = gaussian_prior(Pendulum(), [np.pi, 0.0], [0.1, 0.1], {"m": (5.0, 4.0)})
    >>> x0, params = belief.sample(8, rng=np.random.default_rng(0))
    >>> x0.shape, params.shape
    ((8, 2), (8, 3))
    """

    mean: FloatArray
    covariance: FloatArray
    nx: int
    parameters: FloatArray
    estimated: tuple[int, ...] = ()
    particles: FloatArray | None = None
    weights: FloatArray | None = None
    lower: FloatArray | None = None
    upper: FloatArray | None = None

    def __post_init__(self) -> None:
        """Validate shapes and values; store float64 copies."""
        nx = check_positive_int(self.nx, "nx")
        parameters = as_array(self.parameters, "parameters", ndim=1, shape=(None,), min_size=0)
        estimated = tuple(int(i) for i in self.estimated)
        if len(set(estimated)) != len(estimated) or any(
            not 0 <= i < parameters.shape[0] for i in estimated
        ):
            message = (
                f"estimated must be distinct indices into {parameters.shape[0]} parameters, "
                f"got {estimated}"
            )
            raise ValueError(message)
        d = nx + len(estimated)
        mean = as_array(self.mean, "mean", ndim=1, shape=(d,)).copy()
        check_finite(mean, "mean")
        covariance = check_covariance(self.covariance, d, "covariance")
        set_ = object.__setattr__
        set_(self, "nx", nx)
        set_(self, "parameters", parameters.copy())
        set_(self, "estimated", estimated)
        set_(self, "mean", mean)
        set_(self, "covariance", covariance)
        for name in ("lower", "upper"):
            bound = getattr(self, name)
            if bound is not None:
                bound = as_array(bound, name, ndim=1, shape=(d,)).copy()
                if np.isnan(bound).any():
                    message = f"{name} contains NaN"
                    raise ValueError(message)
                set_(self, name, bound)
        if self.lower is not None and self.upper is not None and (self.lower > self.upper).any():
            message = "lower must not exceed upper"
            raise ValueError(message)
        if (self.particles is None) != (self.weights is None):
            message = "particles and weights come together"
            raise ValueError(message)
        if self.particles is not None:
            particles = as_array(self.particles, "particles", ndim=2, shape=(None, d)).copy()
            check_finite(particles, "particles")
            weights = check_weights(self.weights, particles.shape[0]).copy()  # type: ignore[arg-type]
            set_(self, "particles", particles)
            set_(self, "weights", weights)

    def __repr__(self) -> str:
        kind = "Gaussian" if self.particles is None else f"{self.particles.shape[0]} particles"
        return f"Belief({kind}, d={self.dim}, mean={np.array2string(self.mean, precision=4)})"

    @property
    def dim(self) -> int:
        """``d``, the length of the augmented state.

        Returns
        -------
        int
            ``nx + len(estimated)``.
        """
        return self.mean.shape[0]

    @property
    def std(self) -> FloatArray:
        """Marginal standard deviations of ``y``.

        Returns
        -------
        ndarray of shape (d,)
            ``sqrt(diag(covariance))``.
        """
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))

    @classmethod
    def from_particles(
        cls,
        particles: ArrayLike,
        weights: ArrayLike,
        nx: int,
        parameters: ArrayLike,
        estimated: tuple[int, ...] = (),
        *,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
    ) -> Belief:
        """A particle belief; its mean and covariance are the weighted moments.

        Parameters
        ----------
        particles : array_like of shape (P, d)
            The particles.
        weights : array_like of shape (P,)
            Their normalised weights.
        nx : int
            The state dimension.
        parameters : array_like of shape (n_params,)
            The model's parameter vector.
        estimated : tuple of int, default ()
            Indices of the estimated parameters.
        lower, upper : array_like of shape (d,), optional
            Sample bounds.

        Returns
        -------
        Belief
            The particle belief.
        """
        p = as_array(particles, "particles", ndim=2, shape=(None, None))
        w = check_weights(weights, p.shape[0])
        mean = w @ p
        centred = p - mean
        covariance = (centred * w[:, None]).T @ centred
        covariance = 0.5 * (covariance + covariance.T)
        return cls(
            mean=mean,
            covariance=covariance,
            nx=nx,
            parameters=np.asarray(parameters, dtype=np.float64),
            estimated=estimated,
            particles=p,
            weights=w,
            lower=None if lower is None else np.asarray(lower, dtype=np.float64),
            upper=None if upper is None else np.asarray(upper, dtype=np.float64),
        )

    def split(self, y: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Split augmented states into states and full parameter vectors.

        Parameters
        ----------
        y : array_like of shape (B, d)
            Augmented states.

        Returns
        -------
        x : ndarray of shape (B, nx)
            The states.
        params : ndarray of shape (B, n_params)
            ``parameters`` with the estimated entries taken from ``y``.
        """
        array = as_array(y, "y", ndim=2, shape=(None, self.dim), min_size=0)
        params = np.repeat(self.parameters[None], array.shape[0], axis=0)
        if self.estimated:
            params[:, list(self.estimated)] = array[:, self.nx :]
        return np.ascontiguousarray(array[:, : self.nx]), params

    def clip(self, y: FloatArray) -> FloatArray:
        """Clip augmented states to the belief's bounds (in place and returned).

        Parameters
        ----------
        y : ndarray of shape (B, d)
            Augmented states.

        Returns
        -------
        ndarray of shape (B, d)
            ``y``, clipped.
        """
        if self.lower is not None or self.upper is not None:
            np.clip(y, self.lower, self.upper, out=y)
        return y

    def sample_augmented(self, n: int, *, rng: np.random.Generator) -> FloatArray:
        """Draw ``n`` i.i.d. augmented states.

        Parameters
        ----------
        n : int
            Number of samples.
        rng : numpy.random.Generator
            The source of randomness.

        Returns
        -------
        ndarray of shape (n, d)
            Particles drawn by their weights, or Gaussian draws; clipped to
            the bounds. A Gaussian with zero covariance returns its mean and
            leaves ``rng`` untouched.
        """
        n = check_positive_int(n, "n")
        check_rng(rng)
        if self.particles is not None and self.weights is not None:
            index = rng.choice(self.particles.shape[0], size=n, p=self.weights)
            y = self.particles[index]
        elif not self.covariance.any():
            y = np.repeat(self.mean[None], n, axis=0)  # a point mass draws nothing
        else:
            y = self.mean + rng.standard_normal((n, self.dim)) @ _matrix_sqrt(self.covariance).T
        return self.clip(y)

    def sample(self, n: int, *, rng: np.random.Generator) -> tuple[FloatArray, FloatArray]:
        """Draw ``n`` scenarios of initial state and parameters.

        Parameters
        ----------
        n : int
            ``M``, the number of scenarios.
        rng : numpy.random.Generator
            The source of randomness.

        Returns
        -------
        x0 : ndarray of shape (n, nx)
            Initial states.
        params : ndarray of shape (n, n_params)
            Model parameters.
        """
        return self.split(self.sample_augmented(n, rng=rng))


def gaussian_prior(
    dynamics: Dynamics,
    state_mean: ArrayLike,
    state_covariance: ArrayLike,
    parameters: Mapping[str, tuple[float, float]] | None = None,
    *,
    params: ArrayLike | None = None,
    parameter_lower: Mapping[str, float] | None = None,
) -> Belief:
    """A Gaussian belief over a model's state and some of its parameters.

    Parameters
    ----------
    dynamics : Dynamics
        The model (its parameter names and nominal values).
    state_mean : array_like of shape (nx,)
        Mean of the initial state.
    state_covariance : array_like of shape (nx,) or (nx, nx)
        Its variances or covariance (zeros: a known state).
    parameters : mapping of str to (float, float), optional
        ``name -> (mean, variance)`` of each estimated parameter, for
        instance ``{"m": (5.0, 4.0)}``; none by default.
    params : array_like of shape (n_params,), optional
        Values of the parameters that are not estimated (the model's
        nominal ones by default).
    parameter_lower : mapping of str to float, optional
        Lower bounds for estimated parameters (a mass must stay positive).

    Returns
    -------
    Belief
        Independent state and parameter parts.

    Raises
    ------
    KeyError
        If a name is not one of the model's parameters.
    TypeError
        If ``dynamics`` is not a model, a parameter prior is not a
        ``(mean, variance)`` pair, or a value is not a real number.
    ValueError
        If a value is not finite, a variance is negative, the covariance is
        not positive semi-definite, or a given parameter leaves its domain
        (:meth:`Dynamics.check_parameters <rs3kit.dynamics.Dynamics.check_parameters>`).
    ShapeError
        If ``state_mean``, ``state_covariance`` or ``params`` has the wrong shape.
    """
    parameters = {} if parameters is None else dict(parameters)
    bounds = {} if parameter_lower is None else dict(parameter_lower)
    if not isinstance(dynamics, Dynamics):
        message = f"dynamics must be a Dynamics model, got {type(dynamics).__name__}"
        raise TypeError(message)
    nx = dynamics.nx
    state_mean = as_array(state_mean, "state_mean", ndim=1, shape=(nx,))
    check_finite(state_mean, "state_mean")
    state_covariance = check_covariance(state_covariance, nx, "state_covariance")
    base = (
        dynamics.nominal_parameters
        if params is None
        else as_array(params, "params", ndim=1, shape=(dynamics.n_params,), min_size=0)
    )
    for name, pair in parameters.items():
        if isinstance(pair, (str, bytes)) or np.shape(pair) != (2,):
            message = f"parameters[{name!r}] must be a (mean, variance) pair, got {pair!r}"
            raise TypeError(message)
        check_real(pair[0], f"parameters[{name!r}] mean")
        check_real(pair[1], f"parameters[{name!r}] variance", low=0.0)
    # The values of the estimated parameters in params are placeholders:
    # check the others (their domains included).
    given = base.copy()
    for name in parameters:
        given[dynamics.parameter_index(name)] = dynamics.nominal_parameters[
            dynamics.parameter_index(name)
        ]
    dynamics.check_parameters(given)
    for name, bound in bounds.items():
        check_real(bound, f"parameter_lower[{name!r}]")
    unknown = [name for name in bounds if name not in parameters]
    if unknown:
        message = f"parameter_lower names parameters that are not estimated: {unknown}"
        raise KeyError(message)
    estimated = tuple(dynamics.parameter_index(name) for name in parameters)
    d = nx + len(estimated)
    mean = np.concatenate([state_mean, [mean for mean, _ in parameters.values()]])
    covariance = np.zeros((d, d))
    covariance[:nx, :nx] = state_covariance
    for k, (_, variance) in enumerate(parameters.values()):
        covariance[nx + k, nx + k] = variance
    lower = None
    if bounds:
        lower = np.full(d, -np.inf)
        for k, name in enumerate(parameters):
            lower[nx + k] = bounds.get(name, -np.inf)
    return Belief(
        mean=mean, covariance=covariance, nx=nx, parameters=base, estimated=estimated, lower=lower
    )
