"""Risk measured out of sample, and a risk constraint calibrated, on a problem with closed forms.

The plant jumps to where the control sends it: ``x' = u + w`` with
``w ~ N(0, s^2)``; the cost is ``(x' - 2)^2`` and the constraint ``x' <= 1``
(one step, ``T = 1``). A plan ``u`` has

- the violation probability :math:`P(u + w > 1) = 1 - \\Phi((1 - u) / s)`,
- the violation risk :math:`h(u) = \\mathrm{CVaR}_\\beta(u + w - 1) = u - 1 + s
  \\varphi(\\Phi^{-1}(\\beta)) / (1 - \\beta)`,

so every solve's plan can be judged exactly. On the scenarios the search
optimised on, ``h`` is biased low (the search pushed exactly those down);
on fresh ones (``evaluation_scenarios``) the bias is the 64-sample
estimator's own, an order of magnitude smaller. And with the multiplier
driven by the fresh ``h``, a constraint at level ``beta`` keeps
``P(violation) <= 1 - beta + 0.02`` in at least 95 % of the solves from
``M = 16`` scenarios on (the promise of ``RiskConstraint``).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import norm

from rs3kit import Expectation, Exponential, OpenLoopPolicy, RS3Config, RS3Controller
from rs3kit.costs.base import Cost
from rs3kit.dynamics import Dynamics
from rs3kit.risk import RiskConstraint
from rs3kit.sampling import TruncatedGaussian
from rs3kit.scenarios import ControlNoise

SPREAD, WALL, SOLVES = 0.3, 1.0, 200


class Jump(Dynamics):
    """``x' = u``: the noise on the control is all there is."""

    def __init__(self) -> None:
        super().__init__(
            state_names=("x",),
            control_names=("u",),
            parameters={},
            dt=1.0,
            control_lower=[-10.0],
            control_upper=[10.0],
        )

    def _step(self, x, u, params):
        return u.copy()


class Wall(Cost):
    """``(x - 2)^2`` at the end; the constraint ``x <= 1``."""

    nx, nu, n_constraints = 1, 1, 1

    def _running(self, x, u):
        return np.zeros(x.shape[0])

    def _terminal(self, x):
        return (x[:, 0] - 2.0) ** 2

    def _constraints(self, x, u):
        return x[:, :1] - WALL


def _tail(level: float) -> float:
    """``CVaR_level`` of ``N(0, s^2)``."""
    return SPREAD * norm.pdf(norm.ppf(level)) / (1.0 - level)


def _solves(m: int, evaluation: int, level: float = 0.9, seed: int = 0) -> tuple:
    """The plans and the reported ``h`` of ``SOLVES`` receding solves of the same problem."""
    controller = RS3Controller(
        Jump(),
        Wall(),
        OpenLoopPolicy(1, 1, 1),
        TruncatedGaussian([0.0], [1.0], [-10.0], [10.0]),
        Exponential(10.0),
        Expectation(),
        ControlNoise([SPREAD], np.zeros(0)),
        RS3Config(
            n_samples=64,
            n_scenarios=m,
            n_iterations=4,
            first_iterations=20,
            evaluation_scenarios=evaluation,
            seed=seed,
        ),
        constraint=RiskConstraint(level=level, penalty=1e3),
    )
    plans, reported = [], []
    for _ in range(SOLVES):
        _, info = controller.act(np.zeros(1))
        plans.append(controller.plan_[0])
        reported.append(info.violation_risk)
    return np.array(plans), np.array(reported)


def test_the_plans_violation_risk_is_biased_low_in_sample_and_not_out_of_sample() -> None:
    level = 0.9
    for evaluation, low in ((0, True), (64, False)):
        plans, reported = _solves(8, evaluation, level)
        error = reported - (plans - WALL + _tail(level))  # the reported h minus the true one
        mean, se = error.mean(), error.std() / np.sqrt(error.size)
        if low:  # on the optimised scenarios: a fifth of the noise's spread too low
            assert mean < -0.05
            assert mean < -4 * se
        else:  # on 64 fresh ones: the estimator's own small bias, within a fortieth
            assert abs(mean) < 0.0075 + 3 * se


@pytest.mark.parametrize("m", [16, 64])
def test_a_risk_constraint_keeps_its_promise_in_95_percent_of_solves(m: int) -> None:
    level = 0.9
    plans, _ = _solves(m, 64, level)
    violation = 1.0 - norm.cdf((WALL - plans) / SPREAD)  # each plan's exact P(violation)
    assert np.mean(violation <= 1.0 - level + 0.02) >= 0.95
    # Not by retreating: the plans stay near the exact CVaR constraint's boundary.
    exact = WALL - _tail(level)
    assert abs(np.median(plans) - exact) < 0.1
