"""Linear-feedback and neural policies: exactness, the stepped path, contracts."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from rs3kit.compile import SteppedRollout, compile_rollout
from rs3kit.costs import QuadraticCost
from rs3kit.policies import LinearFeedbackPolicy, OpenLoopPolicy
from rs3kit.sampling import TimeIndexedDistribution
from rs3kit.systems import CartPole, Pendulum
from rs3kit.testing import check_policy

T = 12


def _pendulum_problem(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x0 = np.tile([np.pi, 0.0], (6, 1)) + 0.3 * rng.standard_normal((6, 2))
    eta = rng.standard_normal((20, T * 3)) * np.tile([1.0, 0.3, 3.0], T)
    noise = rng.standard_normal((6, T, 1))
    return x0, eta, noise


def test_zero_gain_equals_open_loop_exactly() -> None:
    model = Pendulum()
    cost = QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,))
    feedback = LinearFeedbackPolicy(2, 1, T, angles=(0,))
    open_loop = OpenLoopPolicy(2, 1, T)
    x0, eta, noise = _pendulum_problem(0)
    blocks = feedback.blocks(eta).copy()
    blocks[:, :, :2] = 0.0
    ours = compile_rollout(model, cost, T, policy=feedback).trajectories(x0, None, blocks, noise)
    theirs = compile_rollout(model, cost, T, policy=open_loop).trajectories(
        x0, None, blocks[:, :, 2:], noise
    )
    np.testing.assert_array_equal(ours.costs, theirs.costs)
    np.testing.assert_array_equal(ours.states, theirs.states)
    x = np.random.default_rng(1).standard_normal(2)
    for t in range(T):
        np.testing.assert_array_equal(
            feedback.act(x, blocks[0].ravel(), t), open_loop.act(x, blocks[0, :, 2:].ravel(), t)
        )


@pytest.mark.parametrize("shared_noise", [True, False])
def test_stepped_path_equals_the_fused_kernel(shared_noise: bool) -> None:
    model = CartPole()
    cost = QuadraticCost([0.01, 0.1, 1.0, 0.1], [0.001], np.zeros(4), angles=(2,))
    policy = LinearFeedbackPolicy(4, 1, T, angles=(2,))
    rng = np.random.default_rng(2)
    x0 = np.tile([0.0, 0.0, np.pi, 0.0], (5, 1)) + 0.2 * rng.standard_normal((5, 4))
    eta = rng.standard_normal((7, policy.dim))
    noise = rng.standard_normal((5, T, 1) if shared_noise else (7, 5, T, 1))
    params = np.tile(model.nominal_parameters, (5, 1)) * (1 + 0.1 * rng.random((5, 4)))
    fused = compile_rollout(model, cost, T, policy=policy)
    stepped = compile_rollout(model, cost, T, policy=policy, stepped=True)
    assert isinstance(stepped, SteppedRollout)
    a = fused.trajectories(x0, params, policy.blocks(eta), noise)
    b = stepped.trajectories(x0, params, policy.blocks(eta), noise)
    np.testing.assert_allclose(b.costs, a.costs, rtol=1e-9)
    np.testing.assert_allclose(b.states, a.states, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(b.controls, a.controls, rtol=1e-9, atol=1e-12)


def test_stepped_path_marks_diverged_rollouts_infinite() -> None:
    model = Pendulum()
    cost = QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,))
    policy = LinearFeedbackPolicy(2, 1, T)
    eta = np.zeros((2, policy.dim))
    x0 = np.array([[0.0, 0.0], [1e308, 1e308]])
    costs = compile_rollout(model, cost, T, policy=policy, stepped=True)(
        x0, None, policy.blocks(eta)
    )
    assert np.isfinite(costs[:, 0]).all()
    assert np.isposinf(costs[:, 1]).all()


def test_linear_feedback_wraps_angle_errors() -> None:
    policy = LinearFeedbackPolicy(2, 1, 1, angles=(0,))
    eta = np.array([-2.0, 0.0, 0.0])
    near_top = policy.act(np.array([2 * np.pi + 0.1, 0.0]), eta, 0)
    np.testing.assert_allclose(near_top, [-0.2], rtol=1e-12)


def test_default_distribution_separates_gains_and_feedforward() -> None:
    policy = LinearFeedbackPolicy(2, 1, 3)
    distribution = policy.initial_distribution(gain_variance=0.1, feedforward_variance=4.0)
    assert isinstance(distribution, TimeIndexedDistribution)
    samples = distribution.sample(20_000, rng=np.random.default_rng(0)).reshape(-1, 3, 3)
    np.testing.assert_allclose(samples.var(axis=0), np.tile([0.1, 0.1, 4.0], (3, 1)), rtol=0.05)


@pytest.mark.parametrize(
    "policy",
    [
        OpenLoopPolicy(2, 1, 4),
        OpenLoopPolicy(2, 1, 4, lower=[-1.0], upper=[1.0]),
        LinearFeedbackPolicy(2, 1, 4, angles=(0,)),
        LinearFeedbackPolicy(4, 2, 3, reference=[0.0, 0.0, np.pi, 0.0]),
    ],
    ids=repr,
)
def test_builtin_policies_pass_check_policy(policy: object) -> None:
    check_policy(policy, rng=np.random.default_rng(0))  # type: ignore[arg-type]


def test_check_policy_catches_a_batch_that_disagrees() -> None:
    class Broken(LinearFeedbackPolicy):
        def act_batch(self, x: np.ndarray, eta_t: np.ndarray) -> np.ndarray:
            return super().act_batch(x, eta_t) + 1.0

    with pytest.raises(AssertionError, match="differs"):
        check_policy(Broken(2, 1, 3), rng=np.random.default_rng(0))


# -- the neural policy --------------------------------------------------------


def _torch():
    return pytest.importorskip("torch")


def _network(torch, dtype=None):
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(2, 8), torch.nn.Tanh(), torch.nn.Linear(8, 1))
    return net if dtype is None else net.to(dtype)


def test_neural_flatten_unflatten_round_trip_is_exact() -> None:
    torch = _torch()
    from rs3kit.policies import NeuralPolicy

    policy = NeuralPolicy(_network(torch), 2, 1, 5)
    eta = np.random.default_rng(0).standard_normal(policy.dim)
    policy.load(eta)
    np.testing.assert_array_equal(policy.initial_parameters(), eta)
    vector = torch.nn.utils.parameters_to_vector(policy.module.parameters())
    np.testing.assert_array_equal(vector.detach().numpy(), eta)


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_neural_batched_action_equals_the_module_row_by_row(dtype: str) -> None:
    torch = _torch()
    from rs3kit.policies import NeuralPolicy

    net = _network(torch)
    policy = NeuralPolicy(net, 2, 1, 5, dtype=dtype)
    rng = np.random.default_rng(1)
    eta = policy.initial_parameters() + 0.3 * rng.standard_normal((4, policy.dim))
    x = rng.standard_normal((4, 6, 2))
    batch = policy.act_batch(x, eta)
    for n in range(4):
        policy.load(eta[n])
        with torch.no_grad():
            rows = net(torch.as_tensor(x[n], dtype=getattr(torch, dtype))).double().numpy()
        # vmap batches the matrix products: the same sums, rounded apart.
        tolerance = 1e-12 if dtype == "float64" else 1e-5
        np.testing.assert_allclose(batch[n], rows, rtol=tolerance, atol=tolerance)
    check_policy(policy, rng=rng, scale=0.3, rtol=1e-12 if dtype == "float64" else 1e-5)


def test_neural_rollout_runs_step_by_step() -> None:
    torch = _torch()
    from rs3kit.policies import NeuralPolicy

    model = Pendulum()
    cost = QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,))
    policy = NeuralPolicy(_network(torch), 2, 1, T)
    rollout = compile_rollout(model, cost, T, policy=policy)
    assert isinstance(rollout, SteppedRollout)
    rng = np.random.default_rng(3)
    eta = policy.initial_parameters() + 0.3 * rng.standard_normal((5, policy.dim))
    x0 = rng.standard_normal((4, 2))
    result = rollout.trajectories(x0, None, policy.blocks(eta))
    # The recorded trajectory is the network applied state by state.
    for n in range(5):
        policy.load(eta[n])
        x = x0[1].copy()
        for t in range(T):
            with torch.no_grad():
                u = policy.module(torch.as_tensor(x[None])).numpy()[0]
            applied = np.clip(u, -10.0, 10.0)
            np.testing.assert_allclose(result.controls[n, 1, t], applied, rtol=1e-12)
            x = model.step(x, applied)
        np.testing.assert_allclose(result.states[n, 1, -1], x, rtol=1e-9)


def test_neural_policy_without_torch_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    from rs3kit.policies import NeuralPolicy

    monkeypatch.setitem(sys.modules, "torch", None)
    with pytest.raises(ImportError, match=r"pip install torch==2\.13\.0"):
        NeuralPolicy(object(), 2, 1, 5)


def test_the_controller_runs_feedback_and_neural_policies() -> None:
    from rs3kit import CVaR, Exponential, RS3Config, RS3Controller
    from rs3kit.scenarios import ControlNoise

    model = Pendulum()
    cost = QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,))
    config = RS3Config(n_samples=32, n_scenarios=4, n_iterations=2, first_iterations=4)
    noise = ControlNoise(std=[1.0], params=model.nominal_parameters)
    feedback = LinearFeedbackPolicy(2, 1, 8, angles=(0,))
    policies = [
        (feedback, feedback.initial_distribution(gain_variance=0.1, feedforward_variance=4.0))
    ]
    torch = pytest.importorskip("torch")
    from rs3kit.policies import NeuralPolicy

    neural = NeuralPolicy(_network(torch), 2, 1, 8)
    policies.append((neural, neural.initial_distribution(variance=0.01)))
    for policy, distribution in policies:
        controller = RS3Controller(
            model, cost, policy, distribution, Exponential(1.0), CVaR(0.9), noise, config
        )
        controller.reset(0)
        x = np.array([np.pi, 0.0])
        for _ in range(3):
            u, info = controller.act(x)
            assert u.shape == (1,)
            assert np.isfinite(info.risk)
            x = model.step(x, u)
