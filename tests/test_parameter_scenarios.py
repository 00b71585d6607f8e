"""ParameterScenarios: parameters drawn from a Gaussian prior, planned against by RS3."""

import numpy as np
import pytest

from rs3kit import RS3Config, RS3Controller
from rs3kit.costs import ObstacleCost
from rs3kit.policies import OpenLoopPolicy
from rs3kit.risk import CVaR
from rs3kit.sampling import TruncatedGaussian
from rs3kit.scenarios import ParameterScenarios
from rs3kit.shape import Exponential
from rs3kit.systems import Unicycle


def test_the_draws_follow_the_prior_and_fixed_entries_stay() -> None:
    source = ParameterScenarios([0.1, 0.1], [1.0, 1.0, 0.0, 0.5], [0.2, 0.0, 0.0, 0.1])
    x0, params, weights = source.sample_initial(
        np.array([1.0, 2.0, 0.3]), 20000, rng=np.random.default_rng(0)
    )
    assert weights is None
    np.testing.assert_array_equal(x0, np.tile([1.0, 2.0, 0.3], (20000, 1)))
    np.testing.assert_allclose(params.mean(axis=0), [1.0, 1.0, 0.0, 0.5], atol=0.005)
    np.testing.assert_allclose(params.std(axis=0), [0.2, 0.0, 0.0, 0.1], rtol=0.02, atol=1e-15)
    scenarios = source.sample(np.zeros(3), 5, 7, rng=np.random.default_rng(1))
    assert scenarios.params.shape == (5, 4)
    assert scenarios.noise.shape == (5, 7, 2)
    with pytest.raises(ValueError, match="parameter_std"):
        ParameterScenarios([0.1], [1.0], [-1.0])


def test_the_drawn_parameters_reach_the_rollout_and_the_controller() -> None:
    from rs3kit.compile import compile_rollout

    model = Unicycle()
    cost = ObstacleCost([3.0, 0.0], [[1.5, 0.0, 0.3]], nx=3, nu=2)
    horizon = 15
    policy = OpenLoopPolicy(3, 2, horizon)
    rollout = compile_rollout(model, cost, horizon, policy=policy)
    plan = policy.blocks(np.tile([0.8, 0.0], horizon)[None])
    rng = np.random.default_rng(2)
    for spread, distinct in ((0.0, False), (0.3, True)):
        source = ParameterScenarios([1e-12, 1e-12], model.nominal_parameters, [0, 0, 0, spread])
        scenarios = source.sample(np.zeros(3), 8, horizon, rng=rng)
        costs = rollout(scenarios.x0, scenarios.params, plan, scenarios.noise * 0.0)
        assert (np.ptp(costs) > 1e-6) == distinct
    lower, upper = np.tile(model.control_lower, horizon), np.tile(model.control_upper, horizon)
    controller = RS3Controller(
        model,
        cost,
        policy,
        TruncatedGaussian(
            np.tile([0.5, 0.0], horizon), np.tile([0.25, 1.0], horizon), lower, upper
        ),
        Exponential(1.0),
        CVaR(0.9),
        ParameterScenarios([0.05, 0.05], model.nominal_parameters, [0.1, 0.0, 0.0, 0.2]),
        RS3Config(n_samples=64, n_scenarios=8, first_iterations=10),
    )
    controller.reset(0)
    control, _ = controller.act(np.zeros(3))
    assert control.shape == (2,)
    assert np.isfinite(control).all()
