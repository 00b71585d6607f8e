"""The torch backend on a CUDA GPU (marked ``gpu``; skipped without CUDA).

Run on a GPU machine: ``pytest -m gpu tests/compile/test_torch_gpu.py``
(``benchmarks/gpu_device.sh`` does, with the benchmark).
"""

import numpy as np
import pytest

from rs3kit import CVaR, Exponential, RS3Config, RS3Controller, TruncatedGaussian
from rs3kit.compile import compile_rollout
from rs3kit.costs import ConstrainedCost, QuadraticCost
from rs3kit.policies import OpenLoopPolicy
from rs3kit.scenarios import ControlNoise
from rs3kit.systems import (
    CartPole,
    DoubleIntegrator,
    Pendulum,
    PlanarQuadrotor,
    Quadcopter,
    Unicycle,
)

torch = pytest.importorskip("torch")

pytestmark = [
    pytest.mark.gpu,
    pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU"),
]

SYSTEMS = [Pendulum, CartPole, Quadcopter, DoubleIntegrator, Unicycle, PlanarQuadrotor]


def _case(system, per_candidate: bool):
    model = system()
    rng = np.random.default_rng(0)
    base = QuadraticCost(
        np.linspace(0.1, 1.0, model.nx),
        np.full(model.nu, 0.01),
        np.zeros(model.nx),
        angles=model.angle_states,
    )
    cost = ConstrainedCost(base, bounds={0: (-0.5, 0.5)}, weight=10.0)
    n, m, horizon = 64, 8, 20
    lower, upper = model.control_lower, model.control_upper
    bounded = np.isfinite(lower) & np.isfinite(upper)
    middle = np.where(bounded, (np.where(bounded, lower, 0) + np.where(bounded, upper, 0)) / 2, 0)
    controls = middle + rng.normal(size=(n, horizon, model.nu))
    x0 = 0.1 * rng.normal(size=(m, model.nx))
    params = model.nominal_parameters * (1 + 0.05 * rng.normal(size=(m, model.n_params)))
    noise = 0.1 * rng.normal(
        size=(n, m, horizon, model.nu) if per_candidate else (m, horizon, model.nu)
    )
    return model, cost, horizon, controls, x0, params, noise


@pytest.mark.parametrize("per_candidate", [False, True], ids=["shared", "per_candidate"])
@pytest.mark.parametrize("system", SYSTEMS, ids=lambda s: s.__name__)
def test_cuda_float64_agrees_with_the_c_kernel(system, per_candidate: bool) -> None:
    model, cost, horizon, controls, x0, params, noise = _case(system, per_candidate)
    costs, violations = compile_rollout(model, cost, horizon, backend="c").costs_and_violations(
        x0, params, controls, noise
    )
    rollout = compile_rollout(model, cost, horizon, backend="torch", device="cuda")
    t_costs, t_violations = rollout.costs_and_violations(x0, params, controls, noise)
    # CUDA's libdevice sin/cos/exp are not glibc's: a few ulp per call.
    np.testing.assert_allclose(t_costs, costs, rtol=1e-10)
    np.testing.assert_allclose(t_violations, violations, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("system", SYSTEMS, ids=lambda s: s.__name__)
def test_cuda_float32_is_within_its_rounding(system) -> None:
    model, cost, horizon, controls, x0, params, noise = _case(system, False)
    costs = compile_rollout(model, cost, horizon, backend="c")(x0, params, controls, noise)
    rollout = compile_rollout(model, cost, horizon, backend="torch", device="cuda", dtype="float32")
    np.testing.assert_allclose(rollout(x0, params, controls, noise), costs, rtol=1e-3)


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.parametrize("mode", ["step", "graph"])
def test_cuda_compiled_rollouts_agree_with_eager(mode: str) -> None:
    model, cost, horizon, controls, x0, params, noise = _case(CartPole, False)
    eager = compile_rollout(model, cost, horizon, backend="torch", device="cuda")
    compiled = compile_rollout(
        model, cost, horizon, backend="torch", device="cuda", torch_compile=mode
    )
    expected = eager(x0, params, controls, noise)
    first = compiled(x0, params, controls, noise)
    np.testing.assert_allclose(first, expected, rtol=1e-9)
    # Every input changed, same shapes: a replay must read them all.
    moved = (x0 + 0.1, params * 1.01, controls - 0.2, -noise)
    np.testing.assert_allclose(compiled(*moved), eager(*moved), rtol=1e-9)
    # The first result is a copy: later replays do not overwrite it.
    np.testing.assert_array_equal(first, compiled(x0, params, controls, noise))
    np.testing.assert_allclose(first, expected, rtol=1e-9)


def test_the_graphed_iteration_matches_the_eager_one() -> None:
    from rs3kit.compile import kernel_iteration

    model, cost, horizon, _, x0, params, _ = _case(Pendulum, False)
    search = TruncatedGaussian(
        np.zeros(horizon), np.full(horizon, 2.0), np.full(horizon, -5.0), np.full(horizon, 5.0)
    )
    risks = []
    for mode in ("none", "graph"):
        rollout = compile_rollout(
            model, cost, horizon, backend="torch", device="cuda", torch_compile=mode
        )
        iteration = kernel_iteration(
            rollout, search, CVaR(0.9), np.array([0.5]), per_candidate=False, shape=Exponential(0.1)
        )
        draws = [
            iteration(
                search, 128, x0, params, None, include_mean=True, rng=np.random.default_rng(k)
            )
            for k in range(3)
        ]
        risks.append(np.stack([d.risks for d in draws]))
    np.testing.assert_allclose(risks[1], risks[0], rtol=1e-9)


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.parametrize("mode", ["none", "graph"])
def test_the_controller_on_cuda_is_reproducible_and_swings_up(mode: str) -> None:
    model, horizon = Pendulum(), 20
    cost = QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,))

    def controller() -> RS3Controller:
        return RS3Controller(
            model,
            cost,
            OpenLoopPolicy(2, 1, horizon),
            TruncatedGaussian(
                np.zeros(horizon),
                np.full(horizon, 4.0),
                np.full(horizon, -10.0),
                np.full(horizon, 10.0),
            ),
            Exponential(0.1),
            CVaR(0.9),
            ControlNoise(std=[0.5], params=model.nominal_parameters),
            RS3Config(
                n_samples=256,
                first_iterations=20,
                backend="torch",
                device="cuda",
                dtype="float32",
                torch_compile=mode,
            ),
        )

    runs = []
    for _ in range(2):
        control, x = controller(), np.array([np.pi, 0.0])
        for _ in range(60):
            u, _ = control.act(x)
            x = model.step(x, u, model.nominal_parameters)
        runs.append(x)
    np.testing.assert_array_equal(runs[0], runs[1])
    assert abs((runs[0][0] + np.pi) % (2 * np.pi) - np.pi) < 0.5
