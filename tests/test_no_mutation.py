"""Public functions never change the arrays they are given."""

import numpy as np

from rs3kit.compile import compile_rollout
from rs3kit.costs import QuadraticCost
from rs3kit.estimation import FullStateMeasurement, ParticleFilter, gaussian_prior
from rs3kit.policies import LinearFeedbackPolicy, OpenLoopPolicy
from rs3kit.risk import CVaR, Entropic, Expectation, MeanVariance, VaR, WorstCase
from rs3kit.sampling import AdaptiveGaussian, Gaussian, TruncatedGaussian
from rs3kit.shape import Exponential, Identity, Sigmoid
from rs3kit.sim import simulate
from rs3kit.systems import Pendulum


def _unchanged(call, *arrays: np.ndarray) -> None:
    """Run ``call(*arrays)`` and check that every array is as before."""
    before = [array.copy() for array in arrays]
    call(*arrays)
    for old, new in zip(before, arrays, strict=True):
        np.testing.assert_array_equal(new, old)


def test_risks_and_shapes_leave_their_inputs_alone() -> None:
    rng = np.random.default_rng(0)
    costs = rng.gamma(2.0, 10.0, (6, 5))
    weights = np.full(5, 0.2)
    for risk in (CVaR(0.8), VaR(0.5), Expectation(), WorstCase(), MeanVariance(1.0), Entropic(0.1)):
        _unchanged(risk, costs, weights)
    values = rng.normal(size=7)
    for shape in (Exponential(1.0), Identity(), Sigmoid(2.0, 0.3)):
        _unchanged(shape, values)


def test_distributions_leave_candidates_and_weights_alone() -> None:
    rng = np.random.default_rng(1)
    weights = np.full(8, 1 / 8)
    for distribution in (
        Gaussian(np.zeros(3), np.ones(3)),
        AdaptiveGaussian(np.zeros(3), np.ones(3)),
        TruncatedGaussian(np.zeros(3), np.ones(3), -np.ones(3), np.ones(3)),
    ):
        eta = distribution.sample(8, rng=rng)
        _unchanged(distribution.gradient, eta, weights)
        _unchanged(lambda e, w, d=distribution: d.update(e, w, 0.5), eta, weights)


def test_rollouts_policies_and_the_loop_leave_their_inputs_alone() -> None:
    rng = np.random.default_rng(2)
    model, cost = Pendulum(), QuadraticCost([1.0, 0.1], [0.01], [0.0, 0.0], angles=(0,))
    x0, blocks = rng.normal(size=(4, 2)), rng.normal(size=(3, 5, 1))
    noise = rng.normal(size=(4, 5, 1))
    params = np.tile(model.nominal_parameters, (4, 1))
    for backend in ("c", "numpy"):
        _unchanged(compile_rollout(model, cost, 5, backend=backend), x0, params, blocks, noise)
    states = rng.normal(size=(3, 4, 2))
    _unchanged(OpenLoopPolicy(2, 1, 5).act_batch, states, rng.normal(size=(3, 1)))
    # The feedback law wraps the angle of its error: on a copy, not on x.
    policy = LinearFeedbackPolicy(2, 1, 5, reference=[np.pi, 0.0], angles=(0,))
    _unchanged(policy.act_batch, 10.0 * states, rng.normal(size=(3, 3)))
    state, control = np.array([0.3, -0.2]), np.array([0.5])
    _unchanged(model.step, state, control)
    _unchanged(cost.running, state, control)

    class Fixed:
        def reset(self, seed=None):
            """Nothing to reset."""

        def act(self, x):
            return np.zeros(1), None

    _unchanged(
        lambda x, s: simulate(model, Fixed(), cost, x, 3, rng=rng, control_noise=s),
        state,
        np.array([0.1]),
    )


def test_filters_leave_measurements_and_controls_alone() -> None:
    model = Pendulum()
    prior = gaussian_prior(model, [0.1, 0.0], [0.1, 0.1])
    mean, covariance = prior.mean.copy(), prior.covariance.copy()
    rng = np.random.default_rng(3)
    estimator = ParticleFilter(model, FullStateMeasurement([0.1, 0.1]), prior, 50)
    estimator.reset(rng=rng)
    _unchanged(lambda u: estimator.predict(u, rng=rng), np.array([0.2]))
    _unchanged(lambda z: estimator.update(z, rng=rng), np.array([0.1, 0.0]))
    np.testing.assert_array_equal(prior.mean, mean)
    np.testing.assert_array_equal(prior.covariance, covariance)
