"""
A custom risk measure and shape function
========================================

Subclass :class:`~rs3kit.risk.RiskMeasure` and
:class:`~rs3kit.shape.ShapeFunction`: implement the computation, let the base
class validate, and check the contract with :mod:`rs3kit.testing`. Here, a
blend of the mean and the CVaR, and rank-based weights (scale-free, like
CMA-ES's), on the static problem ``J = (u - xi)^2``, ``xi ~ Exponential(1)``.
"""

# %%
import os

import numpy as np
from scipy.stats import rankdata

from rs3kit import AdaptiveGaussian, SearchConfig, StochasticSearch
from rs3kit.risk import CVaR, Expectation, RiskMeasure
from rs3kit.shape import ShapeFunction
from rs3kit.testing import check_risk_measure, check_shape_function

SMOKE = os.environ.get("RS3KIT_TUTORIAL_SMOKE") == "1"


class MeanCVaR(RiskMeasure):
    """``(1 - lam) * mean + lam * CVaR(gamma)`` of each row of costs ``(N, M)``."""

    def __init__(self, lam: float, gamma: float = 0.9) -> None:
        self.lam = lam
        self._mean, self._cvar = Expectation(), CVaR(gamma)

    def _evaluate(self, costs: np.ndarray, weights: np.ndarray | None) -> np.ndarray:
        return (1 - self.lam) * self._mean(costs, weights) + self.lam * self._cvar(costs, weights)

    def __repr__(self) -> str:
        return f"MeanCVaR(lam={self.lam})"


class RankWeights(ShapeFunction):
    """Weights by rank, ``log(N/2 + 1) - log(rank + 1)`` for the better half, normalised.

    Ties share their average rank, so permuting the risks permutes the weights.
    """

    def _weights(self, values: np.ndarray) -> np.ndarray:
        n = values.shape[0]
        ranks = rankdata(values, method="average") - 1.0
        raw = np.clip(np.log(n / 2 + 1) - np.log(ranks + 1), 0.0, None)
        return raw / raw.sum()


check_risk_measure(MeanCVaR(0.5), rng=np.random.default_rng(0))
check_shape_function(RankWeights(), rng=np.random.default_rng(0))
print("both pass their contract checks")

# %%
# The static problem: choose ``u`` against 4000 exponential scenarios. The
# mean-optimal answer is 1; the more weight on the CVaR, the higher ``u``.
xi = np.random.default_rng(1).exponential(size=4000)
iterations = 40 if SMOKE else 200
for lam in (0.0, 0.5, 1.0):
    search = StochasticSearch(
        AdaptiveGaussian(mean=np.zeros(1), variance=np.ones(1)),
        MeanCVaR(lam),
        RankWeights(),
        SearchConfig(n_samples=64, n_iterations=iterations, polyak_from=0.5),
    )
    result = search.minimize(lambda eta: (eta - xi) ** 2, rng=np.random.default_rng(0))
    print(f"lam = {lam:.1f}: u = {result.averaged.mean[0]:.3f}")
