"""A static risk-sensitive problem whose mean and CVaR optima differ.

Choose ``u`` to minimise the cost ``J(u, xi) = (u - xi)**2`` with
``xi ~ Exponential(1)``. The expected cost is minimal at ``u = E[xi] = 1``;
the CVaR at level ``gamma`` is minimal further right, because the bad tail of
``xi`` is on the right (``u = 1.6597`` for ``gamma = 0.9``). The demonstration
runs the same stochastic search with both risk measures on the same
scenarios and compares each answer with a fine grid over those scenarios.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rs3kit._validation import check_positive_int, check_rng
from rs3kit.risk import CVaR, Expectation, RiskMeasure
from rs3kit.sampling import AdaptiveGaussian
from rs3kit.search import PowerSchedule, SearchConfig, StochasticSearch
from rs3kit.shape import Exponential

__all__ = ["StaticProblemResult", "grid_optimum", "solve_static_problem"]

FloatArray = NDArray[np.float64]


def _costs(u: FloatArray, xi: FloatArray) -> FloatArray:
    """Costs ``(u - xi)**2`` of candidates ``(N, 1)`` on scenarios ``(M,)`` -> ``(N, M)``."""
    return (u - xi) ** 2


def grid_optimum(
    risk: RiskMeasure, xi: FloatArray, grid: FloatArray, *, chunk: int = 2048
) -> float:
    """The grid point that minimises the risk of ``(u - xi)**2``.

    Parameters
    ----------
    risk : RiskMeasure
        The risk measure.
    xi : ndarray of shape (M,)
        The scenarios.
    grid : ndarray of shape (G,)
        Candidate values of ``u``.
    chunk : int, default 2048
        Grid points evaluated at once (bounds the memory to ``chunk * M``).

    Returns
    -------
    float
        The minimising grid point.
    """
    values = np.concatenate(
        [risk(_costs(grid[i : i + chunk, None], xi)) for i in range(0, grid.shape[0], chunk)]
    )
    return float(grid[np.argmin(values)])


@dataclass(frozen=True)
class StaticProblemResult:
    """The search's answer on the static problem and the grid reference.

    Parameters
    ----------
    risk : RiskMeasure
        The risk measure minimised.
    answer : float
        The mean of the Polyak-averaged sampling distribution.
    reference : float
        The grid optimum over the same scenarios.
    risk_of_answer : float
        The risk of ``answer`` on the scenarios.
    """

    risk: RiskMeasure
    answer: float
    reference: float
    risk_of_answer: float


def solve_static_problem(
    risk: RiskMeasure,
    *,
    rng: np.random.Generator,
    n_scenarios: int = 4000,
    n_samples: int = 64,
    n_iterations: int = 300,
) -> StaticProblemResult:
    """Minimise the risk of ``(u - xi)**2``, ``xi ~ Exponential(1)``, by RS3.

    Parameters
    ----------
    risk : RiskMeasure
        The risk measure to minimise.
    rng : numpy.random.Generator
        Draws the scenarios, then the candidates.
    n_scenarios : int, default 4000
        Scenarios ``M`` (drawn once, shared by every candidate and iteration).
    n_samples : int, default 64
        Candidates ``N`` per iteration.
    n_iterations : int, default 300
        Iterations ``K``; the last half are Polyak-averaged.

    Returns
    -------
    StaticProblemResult
        The answer, the grid optimum on the same scenarios and the risk.
    """
    check_rng(rng)
    check_positive_int(n_scenarios, "n_scenarios")
    n_iterations = check_positive_int(n_iterations, "n_iterations", minimum=2)
    xi = rng.exponential(size=n_scenarios)
    search = StochasticSearch(
        AdaptiveGaussian(np.zeros(1), np.ones(1)),
        risk,
        Exponential(kappa=5.0),
        SearchConfig(
            n_samples=n_samples,
            n_iterations=n_iterations,
            step_size=PowerSchedule(1.0, offset=1.0, power=0.6),
            polyak_from=0.5,
        ),
    )
    result = search.minimize(lambda eta: _costs(eta, xi), rng=rng)
    answer = float(result.averaged.mean[0])
    reference = grid_optimum(risk, xi, np.linspace(0.0, 4.0, 4001))
    return StaticProblemResult(
        risk=risk,
        answer=answer,
        reference=reference,
        risk_of_answer=float(risk(_costs(np.array([[answer]]), xi))[0]),
    )


def run_demo(*, seed: int, gamma: float) -> list[StaticProblemResult]:
    """Solve the static problem for CVaR(gamma) and for the expectation.

    Parameters
    ----------
    seed : int
        Seed of the random generator (the same scenarios for both measures).
    gamma : float
        The CVaR level.

    Returns
    -------
    list of StaticProblemResult
        CVaR first, then Expectation.
    """
    return [
        solve_static_problem(measure, rng=np.random.default_rng(seed))
        for measure in (CVaR(gamma), Expectation())
    ]
