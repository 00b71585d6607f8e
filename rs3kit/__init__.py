"""rs3kit: risk-sensitive stochastic search (RS3) for sampling-based control.

The subpackages hold one family each:
:mod:`rs3kit.risk` (risk measures), :mod:`rs3kit.shape` (shape functions),
:mod:`rs3kit.sampling` (sampling distributions), :mod:`rs3kit.search` (the
RS3 update, the iteration loop and the driver), :mod:`rs3kit.dynamics`, :mod:`rs3kit.costs`,
:mod:`rs3kit.compile` (models and compiled rollouts), :mod:`rs3kit.systems`,
:mod:`rs3kit.policies` (numeric and symbolic laws: open loop, linear feedback, neural),
:mod:`rs3kit.mpc` (the controller), :mod:`rs3kit.estimation` (filters),
:mod:`rs3kit.sim` (closed loop) and :mod:`rs3kit.testing` (contract checks).

The top level re-exports the parts a controller is composed of: every class
of :mod:`rs3kit.risk`, :mod:`rs3kit.shape`, :mod:`rs3kit.sampling`,
:mod:`rs3kit.policies`, :mod:`rs3kit.search` and :mod:`rs3kit.mpc` (the same
objects), the search functions (:func:`~rs3kit.search.search_step`,
:func:`~rs3kit.search.search_loop`, :func:`~rs3kit.search.run_search`,
:func:`~rs3kit.search.polyak_average`), :class:`~rs3kit.exceptions.ShapeError`
and :class:`~rs3kit.exceptions.StepSizeWarning`.
"""

from rs3kit.exceptions import ShapeError, StepSizeWarning
from rs3kit.mpc import ActInfo, PolicyController, RS3Config, RS3Controller
from rs3kit.policies import (
    LinearFeedbackPolicy,
    NeuralPolicy,
    OpenLoopPolicy,
    Policy,
    SplinePolicy,
    SymbolicPolicy,
)
from rs3kit.risk import (
    CVaR,
    Entropic,
    Expectation,
    MeanVariance,
    RiskConstraint,
    RiskMeasure,
    VaR,
    WorstCase,
)
from rs3kit.sampling import (
    AdaptiveGaussian,
    ColoredGaussian,
    Gaussian,
    SamplingDistribution,
    TimeIndexedDistribution,
    TruncatedGaussian,
)
from rs3kit.search import (
    ConstantSchedule,
    PowerSchedule,
    SearchConfig,
    SearchIteration,
    SearchResult,
    StepSchedule,
    StochasticSearch,
    polyak_average,
    run_search,
    search_loop,
    search_step,
)
from rs3kit.shape import Elite, Exponential, Identity, ShapeFunction, Sigmoid

__version__ = "0.1.0.dev0"

__all__ = [
    "ActInfo",
    "AdaptiveGaussian",
    "CVaR",
    "ColoredGaussian",
    "ConstantSchedule",
    "Elite",
    "Entropic",
    "Expectation",
    "Exponential",
    "Gaussian",
    "Identity",
    "LinearFeedbackPolicy",
    "MeanVariance",
    "NeuralPolicy",
    "OpenLoopPolicy",
    "Policy",
    "PolicyController",
    "PowerSchedule",
    "RS3Config",
    "RS3Controller",
    "RiskConstraint",
    "RiskMeasure",
    "SamplingDistribution",
    "SearchConfig",
    "SearchIteration",
    "SearchResult",
    "ShapeError",
    "ShapeFunction",
    "Sigmoid",
    "SplinePolicy",
    "StepSchedule",
    "StepSizeWarning",
    "StochasticSearch",
    "SymbolicPolicy",
    "TimeIndexedDistribution",
    "TruncatedGaussian",
    "VaR",
    "WorstCase",
    "__version__",
    "polyak_average",
    "run_search",
    "search_loop",
    "search_step",
]
