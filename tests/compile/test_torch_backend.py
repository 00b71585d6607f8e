"""The torch backend of compile_rollout against the C kernel and the stepped rollout."""

import numpy as np
import pytest

from rs3kit.compile import SteppedRollout, compile_rollout
from rs3kit.costs import ConstrainedCost, QuadraticCost
from rs3kit.policies import LinearFeedbackPolicy, OpenLoopPolicy, Policy
from rs3kit.systems import (
    CartPole,
    DoubleIntegrator,
    Pendulum,
    PlanarQuadrotor,
    Quadcopter,
    Unicycle,
)

torch = pytest.importorskip("torch")
from rs3kit.compile import TorchRollout  # noqa: E402
from rs3kit.compile.torch_backend import TorchProgram  # noqa: E402

SYSTEMS = [Pendulum, CartPole, Quadcopter, DoubleIntegrator, Unicycle, PlanarQuadrotor]


def _case(system, seed: int, *, per_candidate: bool, horizon: int = 12):
    """A model, a constrained cost and random plans, scenarios and noise."""
    model = system()
    rng = np.random.default_rng(seed)
    nx, nu = model.nx, model.nu
    base = QuadraticCost(
        np.linspace(0.1, 1.0, nx), np.full(nu, 0.01), np.zeros(nx), angles=model.angle_states
    )
    cost = ConstrainedCost(base, bounds={0: (-0.5, 0.5)}, weight=10.0)
    n, m = 5, 4
    lower, upper = model.control_lower, model.control_upper
    bounded = np.isfinite(lower) & np.isfinite(upper)
    middle = np.where(bounded, (np.where(bounded, lower, 0) + np.where(bounded, upper, 0)) / 2, 0)
    scale = np.where(bounded, (np.where(bounded, upper, 1) - np.where(bounded, lower, 0)) / 4, 1)
    controls = middle + scale * rng.normal(size=(n, horizon, nu))
    x0 = 0.1 * rng.normal(size=(m, nx))
    # Parameters per scenario: each row its own.
    params = model.nominal_parameters * (1 + 0.05 * rng.normal(size=(m, model.n_params)))
    shape = (n, m, horizon, nu) if per_candidate else (m, horizon, nu)
    noise = 0.1 * rng.normal(size=shape)
    return model, cost, horizon, controls, x0, params, noise


@pytest.mark.parametrize("per_candidate", [False, True], ids=["shared", "per_candidate"])
@pytest.mark.parametrize("system", SYSTEMS, ids=lambda s: s.__name__)
def test_torch_float64_agrees_with_the_c_kernel(system, per_candidate: bool) -> None:
    model, cost, horizon, controls, x0, params, noise = _case(
        system, 0, per_candidate=per_candidate
    )
    reference = compile_rollout(model, cost, horizon, backend="c")
    rollout = compile_rollout(model, cost, horizon, backend="torch")
    assert isinstance(rollout, TorchRollout)
    costs, violations = reference.costs_and_violations(x0, params, controls, noise)
    t_costs, t_violations = rollout.costs_and_violations(x0, params, controls, noise)
    assert np.isfinite(costs).all()
    assert t_costs.dtype == np.float64
    assert t_violations.shape == violations.shape
    np.testing.assert_allclose(t_costs, costs, rtol=1e-10, atol=0)
    np.testing.assert_allclose(t_violations, violations, rtol=1e-10, atol=1e-12)
    # The recorded states and applied controls too (absolute near zero: the C
    # kernel contracts to FMA, so cancellations round apart by ~1e-12).
    expected = reference.trajectories(x0, params, controls, noise)
    result = rollout.trajectories(x0, params, controls, noise)
    np.testing.assert_allclose(result.states, expected.states, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(result.controls, expected.controls, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("system", SYSTEMS, ids=lambda s: s.__name__)
def test_torch_float32_is_within_its_rounding(system) -> None:
    model, cost, horizon, controls, x0, params, noise = _case(system, 1, per_candidate=False)
    costs = compile_rollout(model, cost, horizon, backend="c")(x0, params, controls, noise)
    rollout = compile_rollout(model, cost, horizon, backend="torch", dtype="float32")
    # float32 rounding through 12 steps of random (far-flying) plans: 1e-3 relative.
    np.testing.assert_allclose(rollout(x0, params, controls, noise), costs, rtol=1e-3)


def test_torch_without_noise_and_with_nominal_parameters_matches_c() -> None:
    model, cost, horizon, controls, x0, _, _ = _case(CartPole, 2, per_candidate=False)
    reference = compile_rollout(model, cost, horizon, backend="c")
    rollout = compile_rollout(model, cost, horizon, backend="torch")
    np.testing.assert_allclose(
        rollout(x0, None, controls), reference(x0, None, controls), rtol=1e-10
    )


def test_a_symbolic_feedback_policy_is_fused_and_agrees_with_c() -> None:
    model = Pendulum()
    cost = QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,))
    policy = LinearFeedbackPolicy(2, 1, 8)
    rng = np.random.default_rng(4)
    eta = rng.normal(size=(6, policy.dim))
    x0 = rng.normal(size=(3, 2))
    noise = 0.2 * rng.normal(size=(3, 8, 1))
    reference = compile_rollout(model, cost, 8, policy=policy, backend="c")
    rollout = compile_rollout(model, cost, 8, policy=policy, backend="torch")
    assert rollout.fused
    blocks = policy.blocks(eta)
    np.testing.assert_allclose(
        rollout(x0, None, blocks, noise), reference(x0, None, blocks, noise), rtol=1e-10
    )


class _Saturated(Policy):
    """A numeric law, u = 2 tanh(k x_0 + b): through act_batch on numpy arrays."""

    parameter_shape = property(lambda self: (2,))
    time_indexed = property(lambda self: False)

    def act_batch(self, x, eta_t):
        return 2.0 * np.tanh(eta_t[:, None, :1] * x[..., :1] + eta_t[:, None, 1:])


def test_a_numeric_policy_runs_through_act_tensor_like_the_stepped_rollout() -> None:
    model = Pendulum()
    cost = QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,))
    policy = _Saturated(2, 1, 10)
    rng = np.random.default_rng(5)
    blocks = policy.blocks(rng.normal(size=(4, 2)))
    x0 = rng.normal(size=(3, 2))
    noise = 0.2 * rng.normal(size=(3, 10, 1))
    reference = compile_rollout(model, cost, 10, policy=policy)
    assert isinstance(reference, SteppedRollout)
    rollout = compile_rollout(model, cost, 10, policy=policy, backend="torch")
    assert not rollout.fused
    expected = reference.trajectories(x0, None, blocks, noise)
    result = rollout.trajectories(x0, None, blocks, noise)
    np.testing.assert_allclose(result.costs, expected.costs, rtol=1e-10)
    np.testing.assert_allclose(result.states, expected.states, rtol=1e-10, atol=1e-12)


def test_a_neural_policy_stays_in_torch_and_agrees_with_the_stepped_rollout() -> None:
    from rs3kit.policies import NeuralPolicy

    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(2, 8), torch.nn.Tanh(), torch.nn.Linear(8, 1))
    policy = NeuralPolicy(net, 2, 1, 10)
    model = Pendulum()
    cost = QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,))
    rng = np.random.default_rng(6)
    eta = policy.initial_parameters() + 0.3 * rng.normal(size=(4, policy.dim))
    x0 = rng.normal(size=(3, 2))
    noise = 0.2 * rng.normal(size=(3, 10, 1))
    expected = compile_rollout(model, cost, 10, policy=policy)(x0, None, policy.blocks(eta), noise)
    rollout = compile_rollout(model, cost, 10, policy=policy, backend="torch")
    # act_tensor is the network on tensors: the numpy round trip is never taken.
    policy.act_batch = None  # type: ignore[method-assign]
    costs = rollout(x0, None, policy.blocks(eta), noise)
    np.testing.assert_allclose(costs, expected, rtol=1e-9)


def test_a_policy_returning_the_wrong_shape_is_named() -> None:
    class Wrong(_Saturated):
        def act_batch(self, x, eta_t):
            return np.zeros((x.shape[0], x.shape[1], 2))

    from rs3kit.exceptions import ShapeError

    rollout = compile_rollout(
        Pendulum(),
        QuadraticCost([1.0, 1.0], [0.0], [0.0, 0.0]),
        3,
        policy=Wrong(2, 1, 3),
        backend="torch",
    )
    with pytest.raises(ShapeError, match=r"Wrong.act_tensor returned shape \(2, 1, 2\)"):
        rollout(np.zeros((1, 2)), None, np.zeros((2, 3, 2)))


def test_a_diverged_trajectory_costs_infinity_in_torch() -> None:
    model = Pendulum()
    cost = QuadraticCost([1.0, 1.0], [0.0], [0.0, 0.0])
    rollout = compile_rollout(model, cost, 3, backend="torch")
    costs = rollout(np.array([[0.0, 0.0], [0.0, 1e300]]), None, np.zeros((1, 3, 1)))
    assert np.isfinite(costs[0, 0])
    assert costs[0, 1] == np.inf


# torch's inductor warns about its own deprecated internals while it compiles.
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.parametrize("mode", ["step", "rollout"])
def test_compiled_rollouts_agree_with_eager(mode: str) -> None:
    model, cost, _, controls, x0, params, noise = _case(Pendulum, 7, per_candidate=False)
    horizon = 12 if mode == "step" else 3  # "rollout" compiles every step: keep it short
    controls, noise = controls[:, :horizon], noise[:, :horizon]
    eager = compile_rollout(model, cost, horizon, backend="torch")
    compiled = compile_rollout(model, cost, horizon, backend="torch", torch_compile=mode)
    np.testing.assert_allclose(
        compiled(x0, params, controls, noise), eager(x0, params, controls, noise), rtol=1e-12
    )
    # Other inputs of the same shapes, through the compiled code again.
    moved = (x0 + 0.1, params * 1.01, controls - 0.2, -noise)
    np.testing.assert_allclose(compiled(*moved), eager(*moved), rtol=1e-12)


@pytest.mark.parametrize("system", [Pendulum, CartPole], ids=lambda s: s.__name__)
def test_unclipped_noise_agrees_with_the_c_kernel(system) -> None:
    model, cost, horizon, controls, x0, params, noise = _case(system, 8, per_candidate=False)
    settings = {"noise_model": "unclipped"}
    reference = compile_rollout(model, cost, horizon, backend="c", **settings)
    rollout = compile_rollout(model, cost, horizon, backend="torch", **settings)
    assert rollout.noise_model == "unclipped"
    expected = reference.trajectories(x0, params, 3 * controls, 5 * noise)
    result = rollout.trajectories(x0, params, 3 * controls, 5 * noise)
    np.testing.assert_allclose(result.costs, expected.costs, rtol=1e-10)
    # Applied controls leave the bounds by the noise, as the C kernel's do.
    np.testing.assert_allclose(result.controls, expected.controls, rtol=1e-10, atol=1e-10)
    assert (np.abs(result.controls) > model.control_upper).any()


def test_the_generated_source_reads_one_line_per_node() -> None:
    from rs3kit.compile.graph import rollout_programs

    stage, _ = rollout_programs(Pendulum(), QuadraticCost([1.0, 1.0], [0.0], [0.0, 0.0]))
    program = TorchProgram(stage, fixed=(3,))
    assert "def prelude(a3_0, a3_1, a3_2):" in program.source
    assert "_sin(a0_0)" in program.source
    # Parameter-only nodes are computed once, in the prelude: the body reads them.
    assert program.n_hoisted > 0


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"backend": "torch", "device": "tpu"}, ValueError, "device must be 'cpu', 'cuda'"),
        ({"backend": "torch", "device": "cuda:x"}, ValueError, "device must be 'cpu', 'cuda'"),
        ({"backend": "c", "device": "cuda"}, ValueError, "apply to backend='torch' only"),
        ({"backend": "torch", "torch_compile": "yes"}, ValueError, "torch_compile must be"),
        ({"backend": "torch", "strict": True}, ValueError, "strict and stepped"),
        ({"backend": "torch", "torch_compile": "graph"}, ValueError, "needs device='cuda'"),
        ({"backend": "gpu"}, ValueError, "backend must be 'auto', 'c', 'numpy' or 'torch'"),
    ],
)
def test_bad_torch_arguments_are_named(kwargs, error, match) -> None:
    with pytest.raises(error, match=match):
        compile_rollout(Pendulum(), QuadraticCost([1.0, 1.0], [0.0], [0.0, 0.0]), 3, **kwargs)


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the message without CUDA")
def test_cuda_without_a_gpu_says_so() -> None:
    with pytest.raises(ValueError, match="torch finds no CUDA GPU"):
        compile_rollout(
            Pendulum(),
            QuadraticCost([1.0, 1.0], [0.0], [0.0, 0.0]),
            3,
            backend="torch",
            device="cuda",
        )


def test_float32_for_a_stepped_rollout_is_refused() -> None:
    with pytest.raises(ValueError, match="dtype='float32' needs the fused C kernel"):
        compile_rollout(
            Pendulum(),
            QuadraticCost([1.0, 1.0], [0.0], [0.0, 0.0]),
            4,
            policy=_Saturated(2, 1, 4),
            dtype="float32",
        )


def test_a_numeric_model_is_refused_by_the_torch_backend() -> None:
    from rs3kit.dynamics import Dynamics

    class Drift(Dynamics):
        def __init__(self) -> None:
            super().__init__(
                state_names=("x",), control_names=("u",), parameters={"k": 1.0}, dt=0.1
            )

        def _step(self, x, u, p):
            return x + self.dt * p[:, :1] * u

    with pytest.raises(TypeError, match="needs a SymbolicDynamics and a SymbolicCost"):
        compile_rollout(
            Drift(),
            QuadraticCost([1.0], [0.0], [0.0]),
            3,
            policy=OpenLoopPolicy(1, 1, 3),
            backend="torch",
        )
