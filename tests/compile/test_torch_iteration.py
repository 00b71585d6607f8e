"""The search iteration on the torch device: sampling, noise, risks, weights, the controller."""

import numpy as np
import pytest
from scipy import stats

from rs3kit import CVaR, Exponential, RS3Config, RS3Controller, TruncatedGaussian
from rs3kit.compile import compile_rollout, kernel_iteration
from rs3kit.costs import QuadraticCost
from rs3kit.policies import OpenLoopPolicy
from rs3kit.risk import Entropic, Expectation, VaR, WorstCase
from rs3kit.sampling import Gaussian
from rs3kit.scenarios import ControlNoise
from rs3kit.shape import Identity
from rs3kit.systems import Pendulum

torch = pytest.importorskip("torch")
from rs3kit.compile import TorchIteration  # noqa: E402
from rs3kit.compile.torch_iteration import torch_risk, truncated_normal  # noqa: E402

T = 10
COST = QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,))


@pytest.mark.parametrize(
    ("low", "high"),
    [
        (-1.0, 2.0),
        (0.5, 3.0),
        (-np.inf, -1.5),
        (2.0, np.inf),
        (5.0, 8.0),
        (20.3, 21.0),
        (-30.0, -29.3),
        (0.3, 0.3 + 1e-9),
        (-np.inf, np.inf),
    ],
    ids=[
        "two-sided",
        "above-the-location",
        "upper-only",
        "lower-only",
        "tail",
        "far-upper-tail",
        "far-lower-tail",
        "narrow",
        "unbounded",
    ],
)
def test_truncated_normal_has_scipys_distribution(low: float, high: float) -> None:
    loc, scale = 0.3, 1.0
    generator = torch.Generator().manual_seed(1)
    args = [torch.tensor([v], dtype=torch.float64) for v in (loc, scale, low, high)]
    samples = truncated_normal(*args, 20000, generator)[:, 0].numpy()
    assert samples.shape == (20000,)
    assert np.all(samples >= low)
    assert np.all(samples <= high)
    assert np.isfinite(samples).all()
    if high - low < 1e-6:  # scipy's moments of a 1e-9 box are rounding noise
        np.testing.assert_allclose(samples.mean(), (low + high) / 2, atol=1e-9)
        return
    reference = stats.truncnorm((low - loc) / scale, (high - loc) / scale, loc=loc, scale=scale)
    assert stats.kstest(samples, reference.cdf).pvalue > 1e-3
    np.testing.assert_allclose(samples.mean(), reference.mean(), atol=4 * reference.std() / 141)


RISKS = [Expectation(), VaR(0.7), VaR(0.9), CVaR(0.0), CVaR(0.5), CVaR(0.9), WorstCase()]


@pytest.mark.parametrize("m", [1, 7, 10, 40])
@pytest.mark.parametrize("risk", RISKS, ids=repr)
def test_torch_risk_equals_the_measure(risk, m: int) -> None:
    rng = np.random.default_rng(m)
    costs = rng.gamma(2.0, 5.0, size=(50, m))
    costs[3, 0] = np.inf  # a diverged scenario
    costs[4] = np.round(costs[4])  # ties
    result = torch_risk(risk, torch.as_tensor(costs)).numpy()
    np.testing.assert_allclose(result, risk(costs), rtol=1e-12)


def test_torch_risk_leaves_other_measures_to_numpy() -> None:
    assert torch_risk(Entropic(0.5), torch.zeros(2, 3, dtype=torch.float64)) is None


def _controller(**settings):
    model = Pendulum()
    defaults = {"n_samples": 64, "first_iterations": 4, "seed": 3}
    return RS3Controller(
        model,
        COST,
        OpenLoopPolicy(2, 1, T),
        TruncatedGaussian(np.zeros(T), np.full(T, 4.0), np.full(T, -10.0), np.full(T, 10.0)),
        Exponential(0.1),
        CVaR(0.9),
        ControlNoise(std=[0.5], params=model.nominal_parameters),
        RS3Config(**(defaults | settings)),
    )


def _iteration(per_candidate: bool = False, risk=None, shape=None):
    rollout = compile_rollout(Pendulum(), COST, T, backend="torch")
    return rollout, kernel_iteration(
        rollout,
        TruncatedGaussian(np.zeros(T), np.full(T, 4.0), np.full(T, -10.0), np.full(T, 10.0)),
        CVaR(0.9) if risk is None else risk,
        np.array([0.5]),
        per_candidate=per_candidate,
        shape=Exponential(0.1) if shape is None else shape,
    )


def _scenarios(m: int = 6):
    rng = np.random.default_rng(0)
    x0 = np.array([np.pi, 0.0]) + 0.1 * rng.normal(size=(m, 2))
    return x0, np.tile(Pendulum().nominal_parameters, (m, 1))


@pytest.mark.parametrize("per_candidate", [False, True], ids=["shared", "per_candidate"])
def test_an_iteration_scores_what_it_drew_like_the_c_kernel(per_candidate: bool) -> None:
    _, iteration = _iteration(per_candidate)
    assert isinstance(iteration, TorchIteration)
    distribution = TruncatedGaussian(
        np.full(T, 1.0), np.full(T, 2.0), np.full(T, -3.0), np.full(T, 3.0)
    )
    x0, params = _scenarios()
    carried = np.full((2, T), 0.25)
    draw = iteration(
        distribution,
        32,
        x0,
        params,
        None,
        include_mean=True,
        rng=np.random.default_rng(5),
        carried=carried,
    )
    assert draw.eta.shape == (32, T)
    np.testing.assert_array_equal(draw.eta[0], distribution.mean)
    np.testing.assert_array_equal(draw.eta[1:3], carried)
    assert np.all(draw.eta >= -3.0)
    assert np.all(draw.eta <= 3.0)
    lead = (32, 6) if per_candidate else (6,)
    assert draw.noise.shape == (*lead, T, 1)
    # The same candidates and noise through the C kernel and the measure.
    costs = compile_rollout(Pendulum(), COST, T, backend="c")(
        x0, params, draw.eta[:, :, None], draw.noise
    )
    np.testing.assert_allclose(draw.costs, costs, rtol=1e-10)
    np.testing.assert_allclose(draw.risks, CVaR(0.9)(costs), rtol=1e-10)
    np.testing.assert_allclose(draw.weights, Exponential(0.1)(draw.risks), rtol=1e-9)
    np.testing.assert_array_equal(
        draw.shared_noise(), draw.noise[0] if per_candidate else draw.noise
    )
    risks, violations = iteration.evaluate(
        draw.eta[:4], x0, params, None, draw.noise[:4] if per_candidate else draw.noise
    )
    np.testing.assert_allclose(risks, draw.risks[:4], rtol=1e-12)
    assert violations.shape == (4, 6, 0)


def test_an_iteration_is_reproducible_from_the_seed_and_draws_the_noise_std() -> None:
    _, iteration = _iteration()
    distribution = TruncatedGaussian(np.zeros(T), np.ones(T), np.full(T, -2.0), np.full(T, 2.0))
    x0, params = _scenarios(200)
    first = iteration(
        distribution, 64, x0, params, None, include_mean=False, rng=np.random.default_rng(9)
    )
    eta, noise = first.eta.copy(), first.noise.copy()
    again = iteration(
        distribution, 64, x0, params, None, include_mean=False, rng=np.random.default_rng(9)
    )
    np.testing.assert_array_equal(again.eta, eta)
    np.testing.assert_array_equal(again.noise, noise)
    other = iteration(
        distribution, 64, x0, params, None, include_mean=False, rng=np.random.default_rng(10)
    )
    assert not np.array_equal(other.eta, eta)
    # 200 x 10 noise values of standard deviation 0.5.
    assert abs(noise.std() - 0.5) < 0.03
    assert abs(noise.mean()) < 0.04


@pytest.mark.parametrize("risk", [Expectation(), CVaR(0.5)], ids=repr)
def test_an_overflowing_sum_of_finite_costs_is_rescaled_as_the_measure_does(risk) -> None:
    _, iteration = _iteration(risk=risk)
    costs = torch.tensor([[1e308, 1e308, 1e308], [1.0, np.inf, 2.0]], dtype=torch.float64)
    _, risks = iteration._risks(costs, None)
    np.testing.assert_allclose(risks, risk(costs.numpy()), rtol=1e-12)
    assert risks[0] == pytest.approx(1e308)
    assert risks[1] == np.inf


def test_evaluate_names_bad_shapes() -> None:
    from rs3kit.exceptions import ShapeError

    _, iteration = _iteration()
    x0, params = _scenarios(4)
    with pytest.raises(ShapeError, match="noise must have shape"):
        iteration.evaluate(np.zeros((2, T)), x0, params, None, np.zeros((1, T, 1)))
    with pytest.raises(ShapeError, match="eta"):
        iteration.evaluate(np.zeros((2, T + 1)), x0, params, None, np.zeros((4, T, 1)))
    with pytest.raises(ValueError, match="eta"):
        iteration.evaluate(np.full((2, T), np.nan), x0, params, None, np.zeros((4, T, 1)))


def test_weighted_scenarios_and_other_measures_reduce_in_numpy() -> None:
    rollout, iteration = _iteration(risk=Entropic(0.1), shape=Identity())
    distribution = Gaussian(np.zeros(T), np.full(T, 2.0))
    x0, params = _scenarios()
    weights = np.array([0.3, 0.1, 0.1, 0.2, 0.2, 0.1])
    draw = iteration(
        distribution, 16, x0, params, weights, include_mean=False, rng=np.random.default_rng(2)
    )
    costs = rollout(x0, params, draw.eta[:, :, None], draw.noise)
    np.testing.assert_allclose(draw.risks, Entropic(0.1)(costs, weights), rtol=1e-12)
    assert draw.weights is None  # the loop applies the shape


def test_the_controller_runs_the_iteration_on_torch_reproducibly() -> None:
    controller = _controller(backend="torch")
    assert isinstance(controller._kernel, TorchIteration)
    state = np.array([np.pi, 0.0])
    first = [controller.act(state)[0] for _ in range(3)]
    controller.reset()
    again = [controller.act(state)[0] for _ in range(3)]
    np.testing.assert_array_equal(np.array(first), np.array(again))
    info = controller.act(state)[1]
    assert np.isfinite(info.risk)


def test_the_torch_controller_swings_the_pendulum_up_like_the_c_one() -> None:
    model = Pendulum()
    returns = {}
    for backend in ("c", "torch"):
        controller = _controller(backend=backend, n_samples=128, first_iterations=20)
        x, total = np.array([np.pi, 0.0]), 0.0
        for _ in range(60):
            u, _ = controller.act(x)
            x = model.step(x, u, model.nominal_parameters)
            total += COST.running(x, u)
        returns[backend] = total
        # Upright at the end: the wrapped angle near zero.
        assert abs((x[0] + np.pi) % (2 * np.pi) - np.pi) < 0.5, backend
    # Different random streams, the same controller: costs of the same size.
    assert 0.6 < returns["torch"] / returns["c"] < 1.6, returns


@pytest.mark.parametrize(
    ("settings", "match"),
    [
        ({"backend": "gpu"}, "backend must be one of"),
        ({"dtype": "float16"}, "dtype must be one of"),
        ({"device": "cuda"}, "need backend='torch'"),
        ({"torch_compile": "step"}, "need backend='torch'"),
    ],
)
def test_bad_backend_settings_are_named(settings, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        RS3Config(**settings)


def test_backend_settings_with_a_given_rollout_are_refused() -> None:
    model = Pendulum()
    with pytest.raises(ValueError, match="with rollout= given, pass them to compile_rollout"):
        RS3Controller(
            model,
            COST,
            OpenLoopPolicy(2, 1, T),
            TruncatedGaussian(np.zeros(T), np.ones(T), np.full(T, -1.0), np.full(T, 1.0)),
            Exponential(0.1),
            CVaR(0.9),
            ControlNoise(std=[0.5], params=model.nominal_parameters),
            RS3Config(backend="torch"),
            rollout=compile_rollout(model, COST, T),
        )


def test_a_neural_policy_searches_on_the_torch_device() -> None:
    from rs3kit.policies import NeuralPolicy

    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(2, 8), torch.nn.Tanh(), torch.nn.Linear(8, 1))
    policy = NeuralPolicy(net, 2, 1, T)
    model = Pendulum()

    def controller() -> RS3Controller:
        return RS3Controller(
            model,
            COST,
            policy,
            policy.initial_distribution(variance=0.1),
            Exponential(0.1),
            CVaR(0.9),
            ControlNoise(std=[0.5], params=model.nominal_parameters),
            RS3Config(n_samples=32, first_iterations=3, backend="torch", seed=1),
        )

    first = controller()
    # The network's one block is broadcast over the steps on the device.
    assert isinstance(first._kernel, TorchIteration)
    state = np.array([0.5, 0.0])
    controls = [first.act(state)[0] for _ in range(2)]
    again = controller()
    np.testing.assert_array_equal([again.act(state)[0] for _ in range(2)], controls)
    # The search moved the weights, and the plan's risk is the stepped
    # rollout's CVaR of the new weights on the same scenarios.
    assert np.abs(first.plan_ - policy.initial_parameters()).max() > 1e-3
    x0, params = np.tile(state, (8, 1)), np.tile(model.nominal_parameters, (8, 1))
    noise = 0.5 * np.random.default_rng(0).normal(size=(8, T, 1))
    risks, _ = first._kernel.evaluate(first.plan_[None], x0, params, None, noise)
    stepped = compile_rollout(model, COST, T, policy=policy)
    expected = CVaR(0.9)(stepped(x0, params, policy.blocks(first.plan_[None]), noise))
    np.testing.assert_allclose(risks, expected, rtol=1e-9)
