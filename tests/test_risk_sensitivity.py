"""The CVaR controller lowers the tail of the episode cost where the risk-neutral one does not.

One decision next to a cliff: a point jumps to x = u + w (w ~ N(0, 0.3^2),
control noise) and pays (x - 1)^2, plus 200 (x - 1.1)^2 beyond the cliff edge
at 1.1. The reference plans are computed in this test (``optima``, once per
module), independently of rs3kit: over 200 000 noise samples from a seeded
numpy Generator, the empirical mean and CVaR(0.9) of the cost -- the CVaR by
the sorting formula VaR = inf{x : F(x) >= 0.9}, CVaR = VaR + mean((J -
VaR)^+) / 0.1 -- are minimised over the plans u in [-0.5, 1.5] in steps of
1e-3 (by bisection: both are convex in u). The CVaR-optimal jump falls short
of the mean-optimal one (about 0.36 against 0.50, for a CVaR about 20 % lower
at a mean about 18 % higher); the test checks that the two are far enough
apart to tell the controllers apart.

Measured through the closed loop (300 episodes, seeds 500..799, independent
plant and controller streams, M = 512 scenarios so that the 1 % cliff events
show in the tail): the controllers' plans, averaged over 20 solves, were 0.365
(CVaR) and 0.492 (risk-neutral); the episode costs had mean 0.514 and
CVaR(0.9) 1.456 against mean 0.422 and CVaR 1.629 (ratio 0.89). The test
asks for plans within 0.03 of the computed optima, a CVaR ratio of at most
0.95 and a higher mean for the CVaR controller. (An earlier version of this
test, on a 10-step problem, showed a 25 % margin that came from the plant's
noise repeating the controller's exploration noise; with independent streams
it shrank to 4 %.)
"""

import casadi as ca
import numpy as np
import pytest

from rs3kit import (
    CVaR,
    Expectation,
    Exponential,
    OpenLoopPolicy,
    RS3Config,
    RS3Controller,
    TruncatedGaussian,
)
from rs3kit.costs import SymbolicCost
from rs3kit.dynamics import SymbolicDynamics
from rs3kit.scenarios import ControlNoise
from rs3kit.sim import episode_streams, evaluate, simulate

NOISE = 0.3
GAMMA = 0.9
PLANS = np.round(np.arange(-0.5, 1.5 + 5e-4, 1e-3), 3)  # the grid of plans u


class Jump(SymbolicDynamics):
    """x' = x + u, one step, |u| <= 3."""

    def __init__(self) -> None:
        super().__init__(
            state_names=("x",),
            control_names=("u",),
            parameters={},
            dt=1.0,
            control_lower=[-3.0],
            control_upper=[3.0],
            time="discrete",
        )

    def equations(self, x, u, p):
        return x + u


class Cliff(SymbolicCost):
    """g(x) = (x - 1)^2 + 200 max(0, x - 1.1)^2; no running cost."""

    def symbolic_running(self, x, u):
        return 0.0 * u[0]

    def symbolic_terminal(self, x):
        return (x[0] - 1.0) ** 2 + 200.0 * ca.fmax(0.0, x[0] - 1.1) ** 2


def _run(risk):
    model, cost = Jump(), Cliff()
    controller = RS3Controller(
        model,
        cost,
        OpenLoopPolicy(1, 1, 1),
        TruncatedGaussian(np.zeros(1), np.full(1, 0.01), [-3.0], [3.0]),
        Exponential(20.0),
        risk,
        ControlNoise(std=[NOISE], params=[]),
        RS3Config(n_samples=64, n_scenarios=512, first_iterations=60),
    )

    def episode(seed):
        plant_rng, controller_seed = episode_streams(seed)
        return simulate(
            model,
            controller,
            cost,
            np.zeros(1),
            1,
            rng=plant_rng,
            control_noise=[NOISE],
            seed=controller_seed,
        )

    evaluation = evaluate(episode, 300, seed=500)
    plans = []
    for seed in range(20):
        controller.reset(seed)
        controller.act(np.zeros(1))
        plans.append(float(controller.plan_[0]))
    return evaluation, float(np.mean(plans))


def _cliff(x):
    """The cost of landing at x, written here: (x - 1)^2 + 200 max(0, x - 1.1)^2."""
    return (x - 1.0) ** 2 + 200.0 * np.maximum(0.0, x - 1.1) ** 2


def _cvar_by_sorting(costs, gamma):
    """Kolla's CVaR: VaR = inf{x : F(x) >= gamma}, CVaR = VaR + mean((J - VaR)^+) / (1 - gamma).

    With n samples the VaR is the k-th smallest cost for the smallest k with
    k / n >= gamma (the float division rounds k / n and the decimal gamma
    to the same double where they are equal; ceil(gamma n) can be one off).
    """
    n = costs.size
    k = int(np.ceil(gamma * n))
    while k > 1 and (k - 1) / n >= gamma:
        k -= 1
    while k / n < gamma:
        k += 1
    value_at_risk = np.partition(costs, k - 1)[k - 1]  # the k-th order statistic
    return value_at_risk + np.maximum(costs - value_at_risk, 0.0).mean() / (1.0 - gamma)


def _grid_argmin(objective, grid):
    """The grid point that minimises a convex objective, by bisection on its differences.

    Both objectives are convex in u (the cost is convex in x = u + w, and the
    empirical mean and CVaR are convex, monotone functionals), so their
    differences along the grid change sign once: bisection finds the grid's
    argmin with about 2 log2(len(grid)) evaluations instead of len(grid).
    The neighbourhood of the result is checked point by point.
    """
    low, high = 0, grid.size - 1  # the argmin lies in [low, high]
    while low < high:
        middle = (low + high) // 2
        if objective(grid[middle + 1]) < objective(grid[middle]):
            low = middle + 1
        else:
            high = middle
    best = objective(grid[low])
    for i in range(max(0, low - 5), min(grid.size, low + 6)):
        assert objective(grid[i]) >= best, "the objective is not convex along the grid"
    return float(grid[low])


@pytest.fixture(scope="module")
def optima():
    """The mean- and CVaR-optimal plans over a fixed set of 200 000 noise samples."""
    w = np.random.default_rng(20240).normal(0.0, NOISE, 200_000)

    def mean(u):
        return _cliff(u + w).mean()

    def cvar(u):
        return _cvar_by_sorting(_cliff(u + w), GAMMA)

    plan_mean, plan_cvar = _grid_argmin(mean, PLANS), _grid_argmin(cvar, PLANS)
    return {
        "mean": plan_mean,
        "cvar": plan_cvar,
        # The CVaR-optimal plan's CVaR and mean, against the mean-optimal one's.
        "cvar ratio": cvar(plan_cvar) / cvar(plan_mean),
        "mean ratio": mean(plan_cvar) / mean(plan_mean),
    }


def test_the_reference_optima_tell_the_measures_apart(optima) -> None:
    # The CVaR-optimal jump falls clearly short of the mean-optimal one, and
    # is clearly better in CVaR and worse in mean: plans within 0.03 of one
    # cannot be within 0.03 of the other.
    assert optima["mean"] - optima["cvar"] > 0.1, optima
    assert optima["cvar ratio"] < 0.9, optima
    assert optima["mean ratio"] > 1.1, optima


def test_cvar_controller_has_a_lighter_tail_than_the_risk_neutral_one(optima) -> None:
    risk_averse, plan_averse = _run(CVaR(0.9))
    neutral, plan_neutral = _run(Expectation())
    assert plan_averse == pytest.approx(optima["cvar"], abs=0.03)
    assert plan_neutral == pytest.approx(optima["mean"], abs=0.03)
    assert risk_averse.cvar <= 0.95 * neutral.cvar, (risk_averse.cvar, neutral.cvar)
    # ... at the price of a higher mean: the trade-off is real.
    assert risk_averse.mean > neutral.mean
