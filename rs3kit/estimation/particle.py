"""A bootstrap particle filter over the augmented state ``y = [x, phi]`` (appendix C)."""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import (
    check_covariance,
    check_positive_int,
    check_real,
    check_std,
)
from rs3kit.dynamics.base import Dynamics
from rs3kit.estimation.base import Estimator
from rs3kit.estimation.belief import Belief, _matrix_sqrt
from rs3kit.estimation.measurement import MeasurementModel
from rs3kit.estimation.resampling import (
    RESAMPLERS,
    effective_sample_size,
    normalize_log_weights,
)
from rs3kit.exceptions import DegeneracyWarning, ShapeError

__all__ = ["ParticleFilter"]

FloatArray = NDArray[np.float64]

# Below this log marginal likelihood, the particle weights would all
# underflow in linear space: the measurement lies far outside the cloud.
_LOG_TINY = float(np.log(np.finfo(np.float64).tiny))


class ParticleFilter(Estimator):
    r"""Bootstrap particle filter with optional parameter estimation.

    The particles are augmented states ``y = [x, phi]`` (the prior's layout
    says which parameters are estimated). Each :meth:`predict` moves every
    particle through the model in one batched call of the compiled step,
    with the filter's model of the control noise and the artificial process
    noise ``w ~ N(0, Sigma)`` of appendix C; each :meth:`update` multiplies
    the weights by the Gaussian measurement likelihood, in log space, and
    resamples when the effective sample size falls below
    ``ess_threshold * P``.

    Parameters
    ----------
    dynamics : Dynamics
        The filter's model ``F-hat`` (no process noise of its own).
    measurement : MeasurementModel
        The sensor model (its covariance must be positive definite).
    prior : Belief
        The belief at the start of an episode; its ``estimated`` indices
        pick the parameters to learn, its bounds clip the particles (for
        instance to keep a mass positive).
    n_particles : int, default 1000
        ``P``.
    process_noise : array_like of shape (d,) or (d, d), optional
        Covariance of the artificial noise added to every particle after the
        model step (zero by default). ``d = nx + len(prior.estimated)``.
    control_noise : array_like of shape (nu,), optional
        Standard deviation of the additive control noise the plant applies;
        each particle gets its own draw (``clip(u + w)``), so the filter
        models stochastic dynamics.
    resampling : {"systematic", "stratified", "residual", "multinomial"}
        The resampling scheme (systematic by default).
    ess_threshold : float, default 0.5
        Resample when ESS < ``ess_threshold * P``; 1 resamples every step.

    Attributes
    ----------
    ess_ : float
        The effective sample size after the last update (before resampling).
    resampled_ : bool
        Whether the last update resampled.
    log_likelihood : float
        ``sum_t log p(z_t | z_<t)`` since :meth:`reset`, estimated as
        ``sum_t log sum_i w_i p(z_t | y_i)``.

    Notes
    -----
    Degeneracy is recovered from, never turned into NaN:

    - a particle whose step is not finite gets zero weight (and keeps its
      previous value, so the arrays stay finite);
    - if every particle has zero weight, a :class:`DegeneracyWarning` is
      issued and the filter restarts from its prior;
    - if the measurement is so unlikely under every particle that the
      weights would underflow in linear space, a :class:`DegeneracyWarning`
      is issued and the update goes on in log space: the particles nearest
      the measurement take the weight, and are resampled. The filter may
      have lost track: raise ``process_noise``.

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.estimation import FullStateMeasurement, gaussian_prior
    >>> from rs3kit.systems import Pendulum
    >>> model = Pendulum()
    >>> prior = gaussian_prior(
    ...     model, [np.pi, 0.0], [0.1, 0.1], {"m": (5.0, 4.0)}, parameter_lower={"m": 0.1}
    ... )
    >>> pf = ParticleFilter(
    ...     model, FullStateMeasurement([1.0, 1.0]), prior, 500, process_noise=[1e-5, 1e-5, 1e-9]
    ... )
    >>> rng = np.random.default_rng(0)
    >>> pf.reset(rng=rng)
    >>> pf.predict([1.0], rng=rng)
    >>> pf.update([3.1, 0.1], rng=rng)
    >>> pf.belief.particles.shape
    (500, 3)
    """

    def __init__(
        self,
        dynamics: Dynamics,
        measurement: MeasurementModel,
        prior: Belief,
        n_particles: int = 1000,
        *,
        process_noise: ArrayLike | None = None,
        control_noise: ArrayLike | None = None,
        resampling: str = "systematic",
        ess_threshold: float = 0.5,
    ) -> None:
        if not isinstance(dynamics, Dynamics):
            message = f"dynamics must be a Dynamics, got {type(dynamics).__name__}"
            raise TypeError(message)
        if not isinstance(prior, Belief):
            message = f"prior must be a Belief, got {type(prior).__name__}"
            raise TypeError(message)
        super().__init__(dynamics.nu, measurement)
        if measurement.nx != dynamics.nx or prior.nx != dynamics.nx:
            message = (
                f"state sizes differ: dynamics {dynamics.nx}, measurement {measurement.nx}, "
                f"prior {prior.nx}"
            )
            raise ShapeError(message)
        if prior.parameters.shape != (dynamics.n_params,):
            message = (
                f"the prior has {prior.parameters.shape[0]} parameters, the model "
                f"{dynamics.n_params}"
            )
            raise ShapeError(message)
        if resampling not in RESAMPLERS:
            message = f"resampling must be one of {sorted(RESAMPLERS)}, got {resampling!r}"
            raise ValueError(message)
        self.dynamics = dynamics
        self.prior = prior
        self.n_particles = check_positive_int(n_particles, "n_particles")
        d = prior.dim
        self.process_noise = check_covariance(
            np.zeros(d) if process_noise is None else process_noise, d, "process_noise"
        )
        self._noise_factor = _matrix_sqrt(self.process_noise)
        self._noisy = bool(np.any(self.process_noise))
        self.control_noise = check_std(control_noise, dynamics.nu, "control_noise")
        self.resampling = resampling
        self.ess_threshold = check_real(ess_threshold, "ess_threshold", low=0.0, high=1.0)
        self._particles: FloatArray | None = None
        self._log_weights = np.zeros(0)
        self._belief: Belief | None = None
        self.ess_ = float("nan")
        self.resampled_ = False

    # -- the estimator contract ------------------------------------------

    def _reset(self, rng: np.random.Generator) -> None:
        self._set(self.prior.sample_augmented(self.n_particles, rng=rng), None)
        self.log_likelihood = 0.0
        self.ess_ = float(self.n_particles)
        self.resampled_ = False

    def _predict(self, u: FloatArray, rng: np.random.Generator) -> None:
        particles = self._require()
        nx, count = self.dynamics.nx, self.n_particles
        x, params = self.prior.split(particles)
        controls = np.broadcast_to(u, (count, u.shape[0]))
        if self.control_noise.any():
            controls = controls + self.control_noise * rng.standard_normal(controls.shape)
        with np.errstate(all="ignore"):
            moved = self.dynamics.step(x, controls, params)
        new = particles.copy()
        new[:, :nx] = moved
        if self._noisy:
            new += rng.standard_normal(new.shape) @ self._noise_factor.T
        self.prior.clip(new)
        log_weights = self._log_weights.copy()
        broken = ~np.isfinite(new).all(axis=1)
        if broken.any():
            new[broken] = particles[broken]
            log_weights[broken] = -np.inf
        if np.isneginf(log_weights).all():
            self._restart(rng, "every particle's step diverged")
            return
        self._set(new, log_weights)

    def _update(self, z: FloatArray, rng: np.random.Generator) -> None:
        particles = self._require()
        x, _ = self.prior.split(particles)
        log_likelihood = self.measurement.log_likelihood(z, x)
        weights, log_total = normalize_log_weights(self._log_weights + log_likelihood)
        if log_total == -np.inf:
            self._restart(rng, "every particle has zero weight")
            return
        if log_total < _LOG_TINY:
            warnings.warn(
                "particle filter: the measurement is far outside the particle cloud (every "
                "weight would underflow); the update continued in log space, but the filter "
                "may have lost track; raise process_noise",
                DegeneracyWarning,
                stacklevel=3,
            )
        self.log_likelihood += log_total
        with np.errstate(divide="ignore"):
            log_weights = np.log(weights)
        self.ess_ = effective_sample_size(log_weights)
        self.resampled_ = self.ess_ < self.ess_threshold * self.n_particles
        if self.resampled_:
            index = RESAMPLERS[self.resampling](weights, rng=rng)
            self._set(particles[index], None)
        else:
            self._set(particles, log_weights)

    @property
    def belief(self) -> Belief:
        """The weighted particle belief.

        Returns
        -------
        Belief
            Particles ``(P, d)``, weights ``(P,)``, their mean and covariance.

        Raises
        ------
        RuntimeError
            Before :meth:`reset`.
        """
        particles = self._require()
        if self._belief is None:
            weights, _ = normalize_log_weights(self._log_weights)
            self._belief = Belief.from_particles(
                particles,
                weights,
                self.prior.nx,
                self.prior.parameters,
                self.prior.estimated,
                lower=self.prior.lower,
                upper=self.prior.upper,
            )
        return self._belief

    # -- helpers ------------------------------------------------------------

    def _require(self) -> FloatArray:
        if self._particles is None:
            message = "call reset(rng=...) before using the filter"
            raise RuntimeError(message)
        return self._particles

    def _set(self, particles: FloatArray, log_weights: FloatArray | None) -> None:
        self._particles = particles
        if log_weights is None:
            log_weights = np.full(particles.shape[0], -np.log(particles.shape[0]))
        self._log_weights = log_weights
        self._belief = None

    def _restart(self, rng: np.random.Generator, reason: str) -> None:
        warnings.warn(
            f"particle filter degenerated ({reason}); restarting from the prior",
            DegeneracyWarning,
            stacklevel=4,
        )
        self._set(self.prior.sample_augmented(self.n_particles, rng=rng), None)
        self.resampled_ = True

    def __repr__(self) -> str:
        return (
            f"ParticleFilter(particles={self.n_particles}, d={self.prior.dim}, "
            f"resampling={self.resampling!r})"
        )
