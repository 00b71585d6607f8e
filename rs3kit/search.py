r"""The GASS/RS3 search: the update, the iteration loop and a stochastic-search driver.

One iteration of RS3 (the paper's eqs. ``update_law1``--``update_law2`` and
Algorithm 2): sample ``N`` candidates from the sampling distribution, score
each by the risk of its ``M`` scenario costs, weight the candidates with the
shape function, and step the natural parameters along the search gradient.
:func:`search_step` is that update as a pure function; :func:`search_loop`
is the loop of ``K`` iterations with a step-size schedule and Polyak
averaging, written once: :func:`run_search` and :class:`StochasticSearch`
run it on a black-box objective and :class:`~rs3kit.RS3Controller` at every
solve of the MPC.

Where the code departs from the paper's literal equations, and why:

- The step is along the natural gradient :math:`F(\theta)^{-1} g`, not the
  plain gradient :math:`g` of eq. ``update_law2``
  (:meth:`SamplingDistribution.step
  <rs3kit.sampling.SamplingDistribution.step>`): it moves the mean
  statistics by :math:`\alpha g` whatever the scale of :math:`\theta`, so
  one step size serves every sampling variance, and a unit step with a
  fixed-covariance Gaussian and an exponential shape is MPPI's update.
- The MPC's default step is constant (``ConstantSchedule(1.0)``), outside
  the stochastic-approximation conditions the paper states: a solve runs a
  few iterations (``K = 4``) from a warm start, so a decreasing schedule
  would only shrink steps that never converge anyway; the offline search
  (:class:`SearchConfig`) defaults to ``PowerSchedule(1, 1, 0.75)``, which
  meets them.
"""

from __future__ import annotations

import warnings
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import (
    as_array,
    check_finite,
    check_no_nan,
    check_positive_int,
    check_real,
    check_rng,
    real_array,
)
from rs3kit.exceptions import ShapeError, StepSizeWarning
from rs3kit.risk.base import RiskMeasure
from rs3kit.sampling.base import SamplingDistribution
from rs3kit.shape.base import ShapeFunction

__all__ = [
    "UPDATES",
    "ConstantSchedule",
    "PowerSchedule",
    "SearchConfig",
    "SearchIteration",
    "SearchResult",
    "StepSchedule",
    "StochasticSearch",
    "candidates",
    "polyak_average",
    "run_search",
    "search_loop",
    "search_step",
]

FloatArray = NDArray[np.float64]


class StepSchedule(ABC):
    """A step-size schedule: iteration ``k = 0, 1, ...`` to step ``alpha_k > 0``.

    Subclasses implement :meth:`__call__`.
    """

    @abstractmethod
    def __call__(self, k: int) -> float:
        """The step size of iteration ``k``.

        Parameters
        ----------
        k : int
            The iteration, counted from 0.

        Returns
        -------
        float
            ``alpha_k > 0``.
        """


@dataclass(frozen=True)
class PowerSchedule(StepSchedule):
    r"""Decreasing steps :math:`\alpha_k = a / (k + A)^p`, ``k = 0, 1, ...``.

    Parameters
    ----------
    scale : float
        The numerator :math:`a > 0`.
    offset : float, default 1.0
        The offset :math:`A > 0` (so :math:`\alpha_0 = a / A^p`).
    power : float, default 1.0
        The exponent :math:`p > 0`.

    Warns
    -----
    StepSizeWarning
        If ``power`` is outside ``(0.5, 1]``, where the stochastic-approximation
        conditions :math:`\sum_k \alpha_k = \infty`,
        :math:`\sum_k \alpha_k^2 < \infty` fail.

    Examples
    --------
    >>> from rs3kit.search import PowerSchedule
    >>> schedule = PowerSchedule(1.0, offset=1.0, power=1.0)
    >>> [schedule(k) for k in range(3)]
    [1.0, 0.5, 0.3333333333333333]
    """

    scale: float
    offset: float = 1.0
    power: float = 1.0

    def __post_init__(self) -> None:
        """Validate the parameters; warn outside the SA conditions."""
        check_real(self.scale, "scale", low=0.0, low_open=True)
        check_real(self.offset, "offset", low=0.0, low_open=True)
        check_real(self.power, "power", low=0.0, low_open=True)
        if not 0.5 < self.power <= 1.0:
            message = (
                f"power={self.power} is outside (0.5, 1]: the steps a / (k + A)**p "
                "break the stochastic-approximation conditions (sum of steps "
                "infinite, sum of squares finite); use ConstantSchedule to ask for "
                "a constant step explicitly"
            )
            warnings.warn(message, StepSizeWarning, stacklevel=3)

    def __call__(self, k: int) -> float:
        """The step size of iteration ``k``.

        Parameters
        ----------
        k : int
            The iteration, counted from 0.

        Returns
        -------
        float
            :math:`a / (k + A)^p`.
        """
        k = check_positive_int(k, "k", minimum=0)
        return self.scale / (k + self.offset) ** self.power


@dataclass(frozen=True)
class ConstantSchedule(StepSchedule):
    r"""The same step at every iteration (explicitly outside the SA conditions).

    Parameters
    ----------
    step_size : float
        The step :math:`\alpha > 0`; ``1.0`` with an exponential shape and a
        fixed-covariance Gaussian is MPPI.

    Examples
    --------
    >>> from rs3kit.search import ConstantSchedule
    >>> ConstantSchedule(0.5)(10)
    0.5
    """

    step_size: float

    def __post_init__(self) -> None:
        """Validate the step size."""
        check_real(self.step_size, "step_size", low=0.0, low_open=True)

    def __call__(self, k: int) -> float:
        """The step size of iteration ``k``.

        Parameters
        ----------
        k : int
            The iteration, counted from 0.

        Returns
        -------
        float
            The constant step.
        """
        check_positive_int(k, "k", minimum=0)
        return self.step_size


def search_step(
    distribution: SamplingDistribution,
    eta: ArrayLike,
    risk: ArrayLike,
    shape: ShapeFunction,
    step_size: float,
) -> SamplingDistribution:
    r"""One RS3/GASS update of the sampling distribution.

    Parameters
    ----------
    distribution : SamplingDistribution
        The distribution the candidates were drawn from.
    eta : array_like of shape (N, D)
        The candidates.
    risk : array_like of shape (N,)
        Their risk values (for instance CVaR over ``M`` scenarios), lower is
        better; ``+inf`` for a diverged candidate.
    shape : ShapeFunction
        Turns the risks into normalised weights
        :math:`w_n = S(-r_n) / \sum_k S(-r_k)`.
    step_size : float
        The step :math:`\alpha_k \ge 0`.

    Returns
    -------
    SamplingDistribution
        The distribution after the step
        :math:`\theta + \alpha_k F^{-1} \sum_n w_n (T(\eta_n) - \nabla A(\theta))`.

    Raises
    ------
    ShapeError
        If ``eta`` is not ``(N, D)`` or ``risk`` is not ``(N,)``.
    ValueError
        If ``risk`` holds NaN or ``-inf``, or every risk is ``+inf``.

    Examples
    --------
    With an exponential shape, a fixed-covariance Gaussian and a unit step,
    the new mean is the weighted average of the candidates (MPPI):

    >>> import numpy as np
    >>> from rs3kit.sampling import Gaussian
    >>> from rs3kit.shape import Exponential
    >>> dist = Gaussian(np.zeros(1), np.ones(1))
    >>> eta = np.array([[-1.0], [1.0]])
    >>> search_step(dist, eta, np.array([0.0, np.log(3.0)]), Exponential(1.0), 1.0).mean
    array([-0.5])
    """
    candidates_array = as_array(eta, "eta", ndim=2, shape=(None, distribution.dim))
    n = candidates_array.shape[0]
    risk_array = real_array(risk, "risk")
    if risk_array.shape != (n,):
        message = (
            f"risk must have shape ({n},), one value per candidate (row of eta), "
            f"got {risk_array.shape}"
        )
        raise ShapeError(message)
    check_no_nan(risk_array, "risk")
    if np.isneginf(risk_array).any():
        message = "risk must not be -inf"
        raise ValueError(message)
    weights = shape(risk_array)
    return distribution.update(candidates_array, weights, step_size)


def polyak_average(average: ArrayLike | None, theta: ArrayLike, count: int) -> FloatArray:
    """Fold one more iterate into a running (Polyak) average.

    Parameters
    ----------
    average : array_like of shape (S,) or None
        The average of the ``count`` iterates so far (``None`` when
        ``count == 0``).
    theta : array_like of shape (S,)
        The new iterate's natural parameters.
    count : int
        How many iterates ``average`` holds.

    Returns
    -------
    ndarray of shape (S,)
        The average of the ``count + 1`` iterates.

    Examples
    --------
    >>> polyak_average(np.array([1.0]), np.array([4.0]), 2)
    array([2.])
    """
    new = as_array(theta, "theta", ndim=1, shape=(None,))
    check_finite(new, "theta")
    count = check_positive_int(count, "count", minimum=0)
    if count == 0:
        return new.copy()
    if average is None:
        message = "average must be given when count > 0"
        raise ValueError(message)
    old = as_array(average, "average", ndim=1, shape=new.shape)
    check_finite(old, "average")
    return old + (new - old) / (count + 1)


@dataclass(frozen=True)
class SearchConfig:
    r"""Settings of the search loop (:func:`run_search`, :class:`StochasticSearch`).

    :class:`~rs3kit.RS3Config` holds the same settings under the same names
    for the MPC, with defaults for a warm-started solve.

    Parameters
    ----------
    n_samples : int, default 64
        Candidates ``N`` per iteration.
    n_iterations : int, default 50
        Iterations ``K``.
    step_size : StepSchedule, default ``PowerSchedule(1.0, offset=1.0, power=0.75)``
        The step schedule :math:`\alpha_k`, ``k = 0, ..., K - 1``.
    polyak_from : float or None, default None
        Average the natural parameters of the iterates after the updates
        ``k >= int(polyak_from * K)`` (Polyak averaging over the later
        iterates), a fraction in ``[0, 1)``; ``None`` turns averaging off.
    include_mean : bool, default False
        Replace the first candidate of every iteration by the current mean.
    update : {"natural_gradient", "refit"}, default "natural_gradient"
        The update of the distribution: RS3's natural-gradient step on the
        natural parameters, or the moment refit (the mean statistics move a
        step ``alpha`` towards the weighted moments of the candidates; with
        :class:`~rs3kit.shape.Elite` weights and ``alpha = 1`` this is the
        cross-entropy method). The refit needs a family with closed-form
        moments (``distribution.can_refit``: Gaussian, AdaptiveGaussian).
    sample_decay : float, default 1.0
        :math:`\gamma \ge 1`: iteration ``k`` draws
        :math:`N_k = \max(\lceil N \gamma^{-k} \rceil, N_{min})` candidates
        (iCEM's decaying sample count; ``1`` keeps ``N``).
    min_samples : int, default 2
        :math:`N_{min}`, the floor of the decaying count.
    keep_elites : int, default 0
        Carry the ``keep_elites`` lowest-risk candidates of every iteration
        into the next one's candidates, re-scored on its scenarios (iCEM's
        elite carry-over); the MPC also carries the last solve's, shifted,
        into the next solve.

    Examples
    --------
    >>> SearchConfig(n_samples=128, n_iterations=20, polyak_from=0.5).n_samples
    128
    >>> SearchConfig(n_samples=100, n_iterations=4, sample_decay=2.0).sample_counts
    (100, 50, 25, 13)
    """

    n_samples: int = 64
    n_iterations: int = 50
    step_size: StepSchedule = field(
        default_factory=lambda: PowerSchedule(1.0, offset=1.0, power=0.75)
    )
    polyak_from: float | None = None
    include_mean: bool = False
    update: str = "natural_gradient"
    sample_decay: float = 1.0
    min_samples: int = 2
    keep_elites: int = 0

    def __post_init__(self) -> None:
        """Validate the settings."""
        if self.update not in UPDATES:
            message = f"update must be one of {UPDATES}, got {self.update!r}"
            raise ValueError(message)
        check_positive_int(self.n_samples, "n_samples")
        check_positive_int(self.n_iterations, "n_iterations")
        if not isinstance(self.step_size, StepSchedule):
            message = (
                "step_size must be a StepSchedule (PowerSchedule, ConstantSchedule, ...), "
                f"got {type(self.step_size).__name__}"
            )
            raise TypeError(message)
        if self.polyak_from is not None:
            check_real(self.polyak_from, "polyak_from", low=0.0, high=1.0, high_open=True)
        if not isinstance(self.include_mean, bool):
            message = f"include_mean must be a bool, got {type(self.include_mean).__name__}"
            raise TypeError(message)
        check_real(self.sample_decay, "sample_decay", low=1.0)
        check_positive_int(self.min_samples, "min_samples")
        check_positive_int(self.keep_elites, "keep_elites", minimum=0)
        fewest = min(self.sample_counts)
        if self.keep_elites + int(self.include_mean) >= fewest:
            message = (
                f"keep_elites={self.keep_elites} (plus the mean when include_mean) must leave "
                f"room for new candidates in the smallest iteration, of {fewest}"
            )
            raise ValueError(message)

    @property
    def sample_counts(self) -> tuple[int, ...]:
        """The candidates :math:`N_k` of each iteration ``k = 0, ..., K - 1``."""
        n, decay = self.n_samples, float(self.sample_decay)
        return tuple(
            min(n, max(int(np.ceil(n / decay**k - 1e-9)), self.min_samples))
            for k in range(self.n_iterations)
        )


#: The updates of :class:`SearchConfig`: RS3's natural-gradient step, or CEM's moment refit.
UPDATES: tuple[str, ...] = ("natural_gradient", "refit")


@dataclass(frozen=True)
class SearchIteration:
    r"""What a search callback receives after each iteration (for logging and plots).

    Parameters
    ----------
    iteration : int
        The iteration ``k``, counted from 0.
    step_size : float
        The step :math:`\alpha_k` it took.
    best_risk, median_risk, worst_risk : float
        The lowest, median and highest risk of its ``N`` candidates (``+inf``
        for diverged ones).
    distribution : SamplingDistribution
        The distribution after the step (before Polyak averaging).
    """

    iteration: int
    step_size: float
    best_risk: float
    median_risk: float
    worst_risk: float
    distribution: SamplingDistribution


@dataclass(frozen=True)
class SearchResult:
    """What a search found (:func:`run_search`, :meth:`StochasticSearch.minimize`).

    Parameters
    ----------
    distribution : SamplingDistribution
        The distribution after the last iteration.
    averaged : SamplingDistribution
        The Polyak-averaged distribution (``distribution`` when averaging is
        off); its :attr:`~SamplingDistribution.mean` is the answer.
    best_parameters : ndarray of shape (D,)
        The candidate with the lowest risk seen in any iteration.
    best_risk : float
        Its risk (estimated on the scenarios of its own iteration).
    risk_history : ndarray of shape (K, N)
        The risk of every candidate of every iteration (NaN past the
        :math:`N_k` candidates of an iteration with a decaying count).
    elites : ndarray of shape (E, D)
        The ``keep_elites`` lowest-risk candidates of the last iteration
        (``E = 0`` without carry-over), best first.
    """

    distribution: SamplingDistribution
    averaged: SamplingDistribution
    best_parameters: FloatArray
    best_risk: float
    risk_history: FloatArray
    elites: FloatArray = field(default_factory=lambda: np.empty((0, 0)))


def _check_component(name: str, value: object, kind: type) -> None:
    """Raise :class:`TypeError` naming ``name`` unless ``value`` is a ``kind``."""
    if not isinstance(value, kind):
        message = f"{name} must be a {kind.__name__}, got {type(value).__name__}"
        raise TypeError(message)


def run_search(
    distribution: SamplingDistribution,
    evaluate: Callable[[FloatArray], tuple[ArrayLike, ArrayLike | None]],
    risk: RiskMeasure,
    shape: ShapeFunction,
    config: SearchConfig,
    *,
    rng: np.random.Generator,
    callback: Callable[[SearchIteration], None] | None = None,
) -> SearchResult:
    """The RS3 iteration loop on a black-box objective.

    Each of ``K = config.n_iterations`` iterations draws ``N`` candidates
    (the first one the current mean if ``config.include_mean``), gets their
    scenario costs from ``evaluate``, reduces each row with the risk
    measure and hands the risks to :func:`search_loop`, which steps the
    distribution and keeps the Polyak average.

    Parameters
    ----------
    distribution : SamplingDistribution
        The initial distribution over parameter vectors ``(D,)``.
    evaluate : callable
        ``evaluate(eta)`` maps candidates ``(N, D)`` to ``(costs,
        weights)``: costs ``(N, M)``, each candidate on the same ``M``
        scenarios, and the scenarios' probabilities ``(M,)`` (or ``None``
        for ``1 / M`` each). It is called once per iteration, after the
        candidates are drawn from ``rng``, and may draw new scenarios.
    risk : RiskMeasure
        Reduces each candidate's scenario costs to one value.
    shape : ShapeFunction
        Turns risks into candidate weights.
    config : SearchConfig
        Iterations, samples, step schedule, averaging.
    rng : numpy.random.Generator
        Draws the candidates.
    callback : callable, optional
        Called with a :class:`SearchIteration` after every iteration.

    Returns
    -------
    SearchResult
        The final and averaged distributions, the best candidate and the
        risk history.

    Raises
    ------
    ShapeError
        If ``evaluate`` returns costs that are not ``(N, M)``.
    """
    check_rng(rng)
    _check_component("risk", risk, RiskMeasure)
    _check_component("config", config, SearchConfig)

    def draw(
        current: SamplingDistribution, n: int, carried: FloatArray
    ) -> tuple[FloatArray, FloatArray, None]:
        eta = candidates(current, n, carried, include_mean=config.include_mean, rng=rng)
        raw_costs, weights = evaluate(eta)
        costs = as_array(raw_costs, "evaluate(eta) costs", ndim=2, shape=(None, None))
        if costs.shape[0] != n:
            message = f"evaluate(eta) must return costs (N={n}, M), got {costs.shape}"
            raise ShapeError(message)
        return eta, risk(costs, weights), None

    return search_loop(distribution, draw, shape, config, callback=callback)


def candidates(
    distribution: SamplingDistribution,
    n: int,
    carried: FloatArray,
    *,
    include_mean: bool,
    rng: np.random.Generator,
) -> FloatArray:
    """An iteration's candidates: the mean and the carried elites first, new draws after.

    ``n`` rows are drawn and the first ones overwritten, so the generator's
    stream does not depend on how many are carried.

    Parameters
    ----------
    distribution : SamplingDistribution
        The current distribution.
    n : int
        The number of candidates.
    carried : ndarray of shape (E, D)
        Candidates carried over from the previous iteration.
    include_mean : bool
        Make row 0 the distribution's mean.
    rng : numpy.random.Generator
        Draws the new candidates.

    Returns
    -------
    ndarray of shape (n, D)
        ``[mean], carried, draws``.
    """
    eta = distribution.sample(n, rng=rng)
    first = int(include_mean)
    if include_mean:
        eta[0] = distribution.mean
    eta[first : first + carried.shape[0]] = carried
    return eta


_Draw = Callable[
    [SamplingDistribution, int, FloatArray], tuple[FloatArray, FloatArray, FloatArray | None]
]


def search_loop(
    distribution: SamplingDistribution,
    draw: _Draw,
    shape: ShapeFunction,
    config: SearchConfig,
    *,
    callback: Callable[[SearchIteration], None] | None = None,
    carried: ArrayLike | None = None,
) -> SearchResult:
    """The RS3 iteration loop: the one implementation behind the search and the MPC.

    Each of ``K = config.n_iterations`` iterations asks ``draw`` for
    candidates and their risks, weights them with the shape function (unless
    the draw did), takes the step of :func:`search_step` with
    ``config.step_size(k)`` and folds the new natural parameters into the
    Polyak average from ``int(config.polyak_from * K)`` on.
    :func:`run_search` draws with the distribution's own sampler and a
    black-box objective; the MPC may draw, roll out and score inside one
    compiled kernel call (:class:`~rs3kit.compile.KernelIteration`).

    Parameters
    ----------
    distribution : SamplingDistribution
        The initial distribution over parameter vectors ``(D,)``.
    draw : callable
        ``draw(current, n, carried)`` returns ``(eta, risk, weights)``:
        ``n`` (:attr:`SearchConfig.sample_counts`) candidates ``(n, D)``
        drawn from the current distribution -- the first one its mean if
        ``config.include_mean``, then the ``carried`` ones ``(E, D)``, then
        new draws (:func:`candidates`) -- their risks ``(n,)`` (``+inf`` for
        a diverged candidate) and either ``None`` or the weights
        ``shape(risk)`` computed by the draw itself (the compiled kernel
        does for an exponential shape). The arrays may be overwritten by the
        next call.
    shape : ShapeFunction
        Turns risks into candidate weights.
    config : SearchConfig
        Iterations, samples, step schedule, averaging.
    callback : callable, optional
        Called with a :class:`SearchIteration` after every iteration.
    carried : array_like of shape (E, D), optional
        Candidates for the first iteration (elites of an earlier search; at
        most ``config.keep_elites`` are used).

    Returns
    -------
    SearchResult
        The final and averaged distributions, the best candidate, the
        risk history and the last iteration's elites.

    Raises
    ------
    ShapeError
        If ``draw`` returns arrays of the wrong shape.
    """
    _check_component("distribution", distribution, SamplingDistribution)
    _check_component("shape", shape, ShapeFunction)
    _check_component("config", config, SearchConfig)
    n_samples, n_iterations = config.n_samples, config.n_iterations
    refit = config.update == "refit"
    if refit and not distribution.can_refit:
        message = (
            f"update='refit' needs a distribution with closed-form moments (Gaussian, "
            f"AdaptiveGaussian); {type(distribution).__name__} has none"
        )
        raise TypeError(message)
    start = None if config.polyak_from is None else int(config.polyak_from * n_iterations)
    history = np.full((n_iterations, n_samples), np.nan)
    initial = distribution
    best_risk, best_parameters = np.inf, None
    average, count = None, 0
    keep = config.keep_elites
    elites = np.empty((0, distribution.dim))
    if carried is not None and keep:
        given = as_array(carried, "carried", ndim=2, shape=(None, distribution.dim), min_size=0)
        check_finite(given, "carried")
        elites = given[:keep]
    for k, n in enumerate(config.sample_counts):
        eta, values, weights = draw(distribution, n, elites)
        if eta.shape != (n, distribution.dim) or values.shape != (n,):
            message = (
                f"draw must return candidates {(n, distribution.dim)} and risks "
                f"{(n,)}, got {eta.shape} and {values.shape}"
            )
            raise ShapeError(message)
        if not np.isfinite(eta).all():
            message = "draw returned candidates that are not finite"
            raise ValueError(message)
        history[k, :n] = values
        if keep:
            order = np.argsort(values, kind="stable")[:keep]
            elites = eta[order[np.isfinite(values[order])]].copy()
        best = int(np.argmin(values))
        if values[best] < best_risk:
            best_risk, best_parameters = float(values[best]), eta[best].copy()
        alpha = float(config.step_size(k))
        if not alpha >= 0.0:  # also NaN
            message = f"step_size({k}) must be a non-negative number, got {alpha}"
            raise ValueError(message)
        # search_step on checked input: finite candidates of the right shape,
        # weights from the shape function (non-negative, summing to 1).
        if weights is None:
            weights = shape(values)
        if refit:
            distribution = distribution._refit(eta, weights, alpha)
        else:
            distribution = distribution._update(eta, weights, alpha)
        if start is not None and k >= start:
            average = polyak_average(average, distribution.natural_parameters, count)
            count += 1
        if callback is not None:
            callback(
                SearchIteration(
                    iteration=k,
                    step_size=alpha,
                    best_risk=float(values[best]),
                    median_risk=float(np.median(values)),
                    worst_risk=float(values.max()),
                    distribution=distribution,
                )
            )
    # The average of finite iterates: the checked call is not needed.
    averaged = distribution if average is None else distribution._with_natural_parameters(average)
    return SearchResult(
        distribution=distribution,
        averaged=averaged,
        # Every candidate diverged: the initial mean stands for the best.
        best_parameters=initial.mean.copy() if best_parameters is None else best_parameters,
        best_risk=best_risk,
        risk_history=history,
        elites=elites,
    )


class StochasticSearch:
    """Risk-sensitive stochastic search (RS3) on a black-box objective.

    Parameters
    ----------
    distribution : SamplingDistribution
        The initial sampling distribution over parameter vectors ``(D,)``.
    risk : RiskMeasure
        Reduces each candidate's scenario costs ``(M,)`` to one value.
    shape : ShapeFunction
        Turns risks into candidate weights.
    config : SearchConfig, optional
        Iterations, samples, step schedule, averaging.

    Examples
    --------
    Minimise the CVaR of ``(u - xi)**2`` over ``xi ~ Exponential(1)``:

    >>> import numpy as np
    >>> from rs3kit import CVaR, Exponential, Gaussian, SearchConfig, StochasticSearch
    >>> xi = np.random.default_rng(1).exponential(size=2000)
    >>> search = StochasticSearch(
    ...     Gaussian(np.zeros(1), np.full(1, 0.1)),
    ...     CVaR(0.9),
    ...     Exponential(2.0),
    ...     SearchConfig(n_samples=32, n_iterations=100, polyak_from=0.5),
    ... )
    >>> result = search.minimize(lambda eta: (eta - xi) ** 2, rng=np.random.default_rng(0))
    >>> result.averaged.mean.round(1)  # the mean-optimal answer would be 1.0
    array([1.6])
    """

    def __init__(
        self,
        distribution: SamplingDistribution,
        risk: RiskMeasure,
        shape: ShapeFunction,
        config: SearchConfig | None = None,
    ) -> None:
        _check_component("distribution", distribution, SamplingDistribution)
        _check_component("risk", risk, RiskMeasure)
        _check_component("shape", shape, ShapeFunction)
        self.distribution = distribution
        self.risk = risk
        self.shape = shape
        self.config = SearchConfig() if config is None else config
        _check_component("config", self.config, SearchConfig)

    def minimize(
        self,
        evaluate: Callable[[FloatArray], ArrayLike],
        *,
        rng: np.random.Generator,
        scenario_weights: ArrayLike | None = None,
        callback: Callable[[SearchIteration], None] | None = None,
    ) -> SearchResult:
        """Run the search.

        Parameters
        ----------
        evaluate : callable
            ``evaluate(eta)`` maps candidates ``(N, D)`` to costs ``(N, M)``:
            each candidate on the same ``M`` scenarios (common random numbers).
            It may draw new scenarios on every call.
        rng : numpy.random.Generator
            Draws the candidates.
        scenario_weights : array_like of shape (M,), optional
            Probabilities of the scenarios, passed to the risk measure.
        callback : callable, optional
            Called with a :class:`SearchIteration` after every iteration.

        Returns
        -------
        SearchResult
            The final and averaged distributions, the best candidate and the
            risk history.

        Raises
        ------
        ShapeError
            If ``evaluate`` returns costs that are not ``(N, M)``.
        """
        check_rng(rng)
        return run_search(
            self.distribution,
            lambda eta: (evaluate(eta), scenario_weights),
            self.risk,
            self.shape,
            self.config,
            rng=rng,
            callback=callback,
        )
