"""Sources of uncertainty scenarios for the controller: initial states, parameters, noise."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import (
    NOISE_MODELS,
    as_array,
    check_finite,
    check_noise_model,
    check_positive_int,
    check_rng,
    check_std,
)
from rs3kit.estimation.base import Estimator

__all__ = [
    "NOISE_MODELS",
    "BeliefScenarios",
    "ControlNoise",
    "GaussianNoiseScenarios",
    "ParameterScenarios",
    "ScenarioSource",
    "Scenarios",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Scenarios:
    """``M`` uncertainty scenarios for one search iteration.

    Parameters
    ----------
    x0 : ndarray of shape (M, nx)
        Initial states.
    params : ndarray of shape (M, n_params)
        Model parameters.
    noise : ndarray of shape (M, T, nu) or (N, M, T, nu)
        Additive control noise, shared by all candidates or per candidate.
    weights : ndarray of shape (M,) or None
        Scenario probabilities (``None``: ``1 / M`` each).
    """

    x0: FloatArray
    params: FloatArray
    noise: FloatArray
    weights: FloatArray | None = None


class ScenarioSource(ABC):
    """Draws the scenarios the controller scores its candidates on.

    :meth:`sample` is called once per search iteration with the current state
    estimate. The estimators of a later layer (particle filters) implement
    it from their belief; :class:`ControlNoise` is the known-state source of
    the paper's comparison experiments.

    Attributes
    ----------
    noise_model : {"clipped", "unclipped"}
        Where the scenarios' control noise ``w`` enters: ``"clipped"``
        (the default) applies ``clip(u + w)``, ``"unclipped"`` applies
        ``clip(u) + w``. :class:`~rs3kit.RS3Controller` compiles its rollout
        with it; the plant's (:func:`~rs3kit.sim.simulate`) should agree.
    """

    noise_model: str = "clipped"

    @abstractmethod
    def sample(
        self,
        state: FloatArray,
        n_scenarios: int,
        horizon: int,
        *,
        rng: np.random.Generator,
        n_candidates: int | None = None,
    ) -> Scenarios:
        """Draw scenarios.

        Parameters
        ----------
        state : ndarray of shape (nx,)
            The current state (estimate).
        n_scenarios : int
            ``M``.
        horizon : int
            ``T``.
        rng : numpy.random.Generator
            The source of randomness.
        n_candidates : int, optional
            ``N``: draw independent noise per candidate ``(N, M, T, nu)``;
            ``None`` shares it ``(M, T, nu)`` (common random numbers).

        Returns
        -------
        Scenarios
            The scenarios.
        """

    def nominal(self, state: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The scenario-free start: where closed-loop prediction centres its tube.

        :class:`~rs3kit.feedback.AncillaryLQR` rolls each candidate out from
        here, without noise, and feeds the scenarios' deviations from that
        nominal trajectory back. The built-in sources return the state (or
        the belief's mean) and their parameters' mean; a source of your own
        implements this to use closed-loop prediction.

        Parameters
        ----------
        state : ndarray of shape (nx,)
            The current state (estimate).

        Returns
        -------
        x0 : ndarray of shape (nx,)
            The nominal initial state.
        params : ndarray of shape (n_params,)
            The nominal model parameters.

        Raises
        ------
        NotImplementedError
            For a source that does not define its nominal scenario.
        """
        message = (
            f"{type(self).__name__} does not define its nominal scenario: implement "
            "nominal(state) -> (x0 (nx,), params (n_params,)) for closed-loop prediction"
        )
        raise NotImplementedError(message)


def _noise(
    std: FloatArray, m: int, horizon: int, rng: np.random.Generator, n_candidates: int | None
) -> FloatArray:
    """Gaussian control noise ``(M, T, nu)``, or ``(N, M, T, nu)`` per candidate."""
    horizon = check_positive_int(horizon, "horizon")
    lead = (m,) if n_candidates is None else (check_positive_int(n_candidates, "n_candidates"), m)
    return rng.standard_normal((*lead, horizon, std.shape[0])) * std


class GaussianNoiseScenarios(ScenarioSource):
    """Scenarios with additive Gaussian control noise ``N(0, std^2)``.

    Subclasses set ``std`` (``(nu,)``) and implement :meth:`sample_initial`,
    the initial states, parameters and weights; :meth:`sample` adds the
    noise. The split lets the compiled kernel draw the noise itself
    (:class:`~rs3kit.compile.KernelIteration`).
    """

    std: FloatArray

    @abstractmethod
    def sample_initial(
        self, state: FloatArray, n_scenarios: int, *, rng: np.random.Generator
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        """Draw the scenarios' initial states, parameters and weights.

        Parameters
        ----------
        state : ndarray of shape (nx,)
            The current state (estimate).
        n_scenarios : int
            ``M``, at least 1.
        rng : numpy.random.Generator
            The source of randomness.

        Returns
        -------
        x0 : ndarray of shape (M, nx)
            Initial states.
        params : ndarray of shape (M, n_params)
            Model parameters.
        weights : ndarray of shape (M,) or None
            Scenario probabilities (``None``: ``1 / M`` each).
        """

    def sample(
        self,
        state: FloatArray,
        n_scenarios: int,
        horizon: int,
        *,
        rng: np.random.Generator,
        n_candidates: int | None = None,
    ) -> Scenarios:
        """Draw the initial conditions, then the noise (see :class:`ScenarioSource`).

        Parameters
        ----------
        state : ndarray of shape (nx,)
            The current state (estimate).
        n_scenarios : int
            ``M``.
        horizon : int
            ``T``.
        rng : numpy.random.Generator
            The source of randomness.
        n_candidates : int, optional
            ``N`` for independent noise per candidate.

        Returns
        -------
        Scenarios
            :meth:`sample_initial`'s states, parameters and weights, and
            Gaussian noise.
        """
        check_rng(rng)
        m = check_positive_int(n_scenarios, "n_scenarios")
        x0, params, weights = self.sample_initial(state, m, rng=rng)
        noise = _noise(self.std, m, horizon, rng, n_candidates)
        return Scenarios(x0=x0, params=params, noise=noise, weights=weights)


def _state(state: ArrayLike) -> FloatArray:
    """The checked state ``(nx,)`` (a copy)."""
    known = as_array(state, "state", ndim=1, shape=(None,))
    check_finite(known, "state")
    return known.copy()


def _known_state(state: ArrayLike, n_scenarios: int, rng: np.random.Generator) -> FloatArray:
    """The checked state repeated for ``M`` scenarios ``(M, nx)`` (``rng`` checked too)."""
    check_rng(rng)
    m = check_positive_int(n_scenarios, "n_scenarios")
    return np.repeat(_state(state)[None, :], m, axis=0)


class ControlNoise(GaussianNoiseScenarios):
    """The state is known; the applied control gets Gaussian noise ``N(0, std^2)``.

    Parameters
    ----------
    std : array_like of shape (nu,)
        Standard deviation of the additive control noise, ``>= 0``.
    params : array_like of shape (n_params,)
        The model parameters of every scenario (the controller's model).
    noise_model : {"clipped", "unclipped"}, default "clipped"
        Where the noise enters: ``clip(u + w)`` or ``clip(u) + w`` (see
        :class:`ScenarioSource`).

    Examples
    --------
    >>> import numpy as np
    >>> source = ControlNoise(std=[1.0], params=[10.0, 1.0, 1.0])
    >>> source.sample(np.zeros(2), 8, 5, rng=np.random.default_rng(0)).noise.shape
    (8, 5, 1)
    """

    def __init__(self, std: ArrayLike, params: ArrayLike, *, noise_model: str = "clipped") -> None:
        self.noise_model = check_noise_model(noise_model)
        self.std = check_std(std, None, "std")
        self.params = as_array(params, "params", ndim=1, shape=(None,), min_size=0).copy()
        check_finite(self.params, "params")
        self.params.setflags(write=False)
        self._params_rows: dict[int, FloatArray] = {}

    def sample_initial(
        self, state: FloatArray, n_scenarios: int, *, rng: np.random.Generator
    ) -> tuple[FloatArray, FloatArray, None]:
        """The known state and the given parameters in every scenario.

        Parameters
        ----------
        state : ndarray of shape (nx,)
            The current state.
        n_scenarios : int
            ``M``.
        rng : numpy.random.Generator
            Unused (nothing here is random).

        Returns
        -------
        x0 : ndarray of shape (M, nx)
            ``state`` repeated.
        params : ndarray of shape (M, n_params)
            ``params`` repeated.
        weights : None
            Uniform.
        """
        x0 = _known_state(state, n_scenarios, rng)
        m = x0.shape[0]
        rows = self._params_rows.get(m)
        if rows is None:  # the same M on every call of a controller: made once
            rows = self._params_rows[m] = np.broadcast_to(self.params, (m, self.params.shape[0]))
        return x0, rows, None

    def nominal(self, state: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The state and the given parameters (see :meth:`ScenarioSource.nominal`).

        Parameters
        ----------
        state : ndarray of shape (nx,)
            The current state.

        Returns
        -------
        x0 : ndarray of shape (nx,)
            ``state``.
        params : ndarray of shape (n_params,)
            ``params``.
        """
        return _state(state), self.params.copy()


class ParameterScenarios(GaussianNoiseScenarios):
    """The state is known; the model's parameters are uncertain, with a Gaussian prior.

    Every call draws ``M`` parameter vectors ``params + parameter_std * z``,
    ``z ~ N(0, I)`` (entries with a zero spread stay at their value), and the
    control noise of :class:`ControlNoise`: a controller that minimises the
    CVaR over them plans against the bad parameters too, with no estimator.

    Parameters
    ----------
    std : array_like of shape (nu,)
        Standard deviation of the additive control noise, ``>= 0``.
    params : array_like of shape (n_params,)
        The prior mean of the parameters.
    parameter_std : array_like of shape (n_params,)
        The prior's standard deviation of each parameter, ``>= 0``.
    noise_model : {"clipped", "unclipped"}, default "clipped"
        Where the noise enters (see :class:`ScenarioSource`).

    Examples
    --------
    >>> import numpy as np
    >>> source = ParameterScenarios([0.1], [1.0, 0.0], [0.0, 0.2])
    >>> x0, params, _ = source.sample_initial(np.zeros(3), 4, rng=np.random.default_rng(0))
    >>> params[:, 0].tolist()  # no spread: the value itself
    [1.0, 1.0, 1.0, 1.0]
    """

    def __init__(
        self,
        std: ArrayLike,
        params: ArrayLike,
        parameter_std: ArrayLike,
        *,
        noise_model: str = "clipped",
    ) -> None:
        self.noise_model = check_noise_model(noise_model)
        self.std = check_std(std, None, "std")
        self.params = as_array(params, "params", ndim=1, shape=(None,), min_size=0).copy()
        check_finite(self.params, "params")
        self.parameter_std = check_std(parameter_std, self.params.shape[0], "parameter_std")

    def sample_initial(
        self, state: FloatArray, n_scenarios: int, *, rng: np.random.Generator
    ) -> tuple[FloatArray, FloatArray, None]:
        """The known state, and parameters drawn from the prior.

        Parameters
        ----------
        state : ndarray of shape (nx,)
            The current state.
        n_scenarios : int
            ``M``.
        rng : numpy.random.Generator
            Draws the parameters.

        Returns
        -------
        x0 : ndarray of shape (M, nx)
            ``state`` repeated.
        params : ndarray of shape (M, n_params)
            ``params + parameter_std * z``.
        weights : None
            Uniform.
        """
        x0 = _known_state(state, n_scenarios, rng)
        z = rng.standard_normal((x0.shape[0], self.params.shape[0]))
        return x0, self.params + self.parameter_std * z, None

    def nominal(self, state: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The state and the prior's mean (see :meth:`ScenarioSource.nominal`).

        Parameters
        ----------
        state : ndarray of shape (nx,)
            The current state.

        Returns
        -------
        x0 : ndarray of shape (nx,)
            ``state``.
        params : ndarray of shape (n_params,)
            The prior mean ``params``.
        """
        return _state(state), self.params.copy()


class BeliefScenarios(GaussianNoiseScenarios):
    """Scenarios from an estimator's current belief: the paper's adaptive loop.

    Every call draws ``M`` initial states and parameter vectors from
    ``estimator.belief`` (particles by their weights, or the Gaussian), so
    the controller optimises the risk under what the filter currently
    believes; the control noise is Gaussian as in :class:`ControlNoise`.

    Parameters
    ----------
    estimator : Estimator
        The filter; its belief is read at every call (after the latest
        ``update``).
    std : array_like of shape (nu,)
        Standard deviation of the additive control noise (zeros for none).
    noise_model : {"clipped", "unclipped"}, default "clipped"
        Where the noise enters (see :class:`ScenarioSource`).

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.estimation import StateFeedback
    >>> estimator = StateFeedback(2, 1, [10.0, 1.0, 1.0], covariance=[0.1, 0.1])
    >>> rng = np.random.default_rng(0)
    >>> estimator.reset(rng=rng)
    >>> estimator.update([np.pi, 0.0], rng=rng)
    >>> BeliefScenarios(estimator, [1.0]).sample(np.zeros(2), 8, 5, rng=rng).x0.shape
    (8, 2)
    """

    def __init__(
        self, estimator: Estimator, std: ArrayLike, *, noise_model: str = "clipped"
    ) -> None:
        self.noise_model = check_noise_model(noise_model)
        if not isinstance(estimator, Estimator):
            message = f"estimator must be an Estimator, got {type(estimator).__name__}"
            raise TypeError(message)
        self.estimator = estimator
        self.std = check_std(std, None, "std")

    def sample_initial(
        self, state: FloatArray, n_scenarios: int, *, rng: np.random.Generator
    ) -> tuple[FloatArray, FloatArray, None]:
        """Initial states and parameters drawn from the belief.

        Parameters
        ----------
        state : ndarray of shape (nx,)
            The current state estimate (unused: the belief says more).
        n_scenarios : int
            ``M``.
        rng : numpy.random.Generator
            The source of randomness.

        Returns
        -------
        x0 : ndarray of shape (M, nx)
            Initial states.
        params : ndarray of shape (M, n_params)
            Parameters.
        weights : None
            Uniform (particles are drawn by their weights).
        """
        check_rng(rng)
        m = check_positive_int(n_scenarios, "n_scenarios")
        x0, params = self.estimator.belief.sample(m, rng=rng)
        return x0, params, None

    def nominal(self, state: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The belief's mean state and parameters (see :meth:`ScenarioSource.nominal`).

        Parameters
        ----------
        state : ndarray of shape (nx,)
            The current state estimate (unused: the belief's mean is the nominal).

        Returns
        -------
        x0 : ndarray of shape (nx,)
            The mean state.
        params : ndarray of shape (n_params,)
            The parameters with the estimated ones at their mean.
        """
        belief = self.estimator.belief
        x0, params = belief.split(belief.mean[None])
        return x0[0], params[0]
