"""rs3kit: risk-sensitive stochastic search (RS3) for sampling-based control.

The public API is re-exported here; the subpackages hold one family each:
:mod:`rs3kit.risk` (risk measures), :mod:`rs3kit.shape` (shape functions),
:mod:`rs3kit.sampling` (sampling distributions), :mod:`rs3kit.search` (the
RS3 update, the iteration loop and the driver), :mod:`rs3kit.dynamics`, :mod:`rs3kit.costs`,
:mod:`rs3kit.compile` (models and compiled rollouts), :mod:`rs3kit.systems`,
:mod:`rs3kit.policies` (numeric and symbolic laws: open loop, linear feedback, neural),
:mod:`rs3kit.mpc` (the controller), :mod:`rs3kit.estimation` (filters),
:mod:`rs3kit.sim` (closed loop) and :mod:`rs3kit.testing` (contract checks).
"""

from rs3kit.exceptions import ShapeError, StepSizeWarning
from rs3kit.mpc import PolicyController, RS3Config, RS3Controller
from rs3kit.policies import (
    LinearFeedbackPolicy,
    NeuralPolicy,
    OpenLoopPolicy,
    Policy,
    SymbolicPolicy,
)
from rs3kit.risk import CVaR, Entropic, Expectation, MeanVariance, RiskMeasure, VaR, WorstCase
from rs3kit.sampling import (
    AdaptiveGaussian,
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
from rs3kit.shape import Exponential, Identity, ShapeFunction, Sigmoid

__version__ = "0.1.0.dev0"

__all__ = [
    "AdaptiveGaussian",
    "CVaR",
    "ConstantSchedule",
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
    "RiskMeasure",
    "SamplingDistribution",
    "SearchConfig",
    "SearchIteration",
    "SearchResult",
    "ShapeError",
    "ShapeFunction",
    "Sigmoid",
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
