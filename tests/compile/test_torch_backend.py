"""The torch translation of the compile layer's programs against the C kernel."""

import numpy as np
import pytest

from rs3kit.compile import compile_rollout
from rs3kit.compile.graph import rollout_programs
from rs3kit.costs import ConstrainedCost, QuadraticCost
from rs3kit.systems import (
    CartPole,
    DoubleIntegrator,
    Pendulum,
    PlanarQuadrotor,
    Quadcopter,
    Unicycle,
)

torch = pytest.importorskip("torch")
from rs3kit.compile.torch_backend import torch_rollout  # noqa: E402

SYSTEMS = [Pendulum, CartPole, Quadcopter, DoubleIntegrator, Unicycle, PlanarQuadrotor]


def _case(system, seed: int, *, per_candidate: bool):
    model = system()
    rng = np.random.default_rng(seed)
    nx, nu = model.nx, model.nu
    base = QuadraticCost(
        np.linspace(0.1, 1.0, nx), np.full(nu, 0.01), np.zeros(nx), angles=model.angle_states
    )
    cost = ConstrainedCost(base, bounds={0: (-0.5, 0.5)}, weight=10.0)
    horizon, n, m = 12, 5, 4
    lower, upper = model.control_lower, model.control_upper
    bounded = np.isfinite(lower) & np.isfinite(upper)
    middle = np.where(bounded, (np.where(bounded, lower, 0) + np.where(bounded, upper, 0)) / 2, 0)
    scale = np.where(bounded, (np.where(bounded, upper, 1) - np.where(bounded, lower, 0)) / 4, 1)
    controls = middle + scale * rng.normal(size=(n, horizon, nu))
    x0 = 0.1 * rng.normal(size=(m, nx))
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
    costs, violations = reference.costs_and_violations(x0, params, controls, noise)
    stage, terminal = rollout_programs(model, cost)
    as_tensor = lambda a: torch.as_tensor(np.ascontiguousarray(a), dtype=torch.float64)  # noqa: E731
    t_costs, t_violations = torch_rollout(
        stage, terminal, as_tensor(x0), as_tensor(params), as_tensor(controls), as_tensor(noise)
    )
    assert np.isfinite(costs).all()
    np.testing.assert_allclose(t_costs.numpy(), costs, rtol=1e-10, atol=0)
    np.testing.assert_allclose(t_violations.numpy(), violations, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("system", SYSTEMS, ids=lambda s: s.__name__)
def test_torch_float32_is_within_its_rounding(system) -> None:
    model, cost, horizon, controls, x0, params, noise = _case(system, 1, per_candidate=False)
    costs = compile_rollout(model, cost, horizon, backend="c")(x0, params, controls, noise)
    stage, terminal = rollout_programs(model, cost)
    as_tensor = lambda a: torch.as_tensor(np.ascontiguousarray(a), dtype=torch.float32)  # noqa: E731
    t_costs, _ = torch_rollout(
        stage, terminal, as_tensor(x0), as_tensor(params), as_tensor(controls), as_tensor(noise)
    )
    # float32 rounding through 12 steps of random (far-flying) plans: 1e-3 relative.
    np.testing.assert_allclose(t_costs.numpy(), costs, rtol=1e-3)


def test_a_diverged_trajectory_costs_infinity_in_torch() -> None:
    model = Pendulum()
    cost = QuadraticCost([1.0, 1.0], [0.0], [0.0, 0.0])
    stage, terminal = rollout_programs(model, cost)
    x0 = torch.tensor([[0.0, 0.0], [0.0, 1e300]], dtype=torch.float64)
    params = torch.as_tensor(np.tile(model.nominal_parameters, (2, 1)))
    costs, violations = torch_rollout(
        stage,
        terminal,
        x0,
        params,
        torch.zeros(1, 3, 1, dtype=torch.float64),
        torch.zeros(2, 3, 1, dtype=torch.float64),
    )
    assert np.isfinite(costs[0, 0].item())
    assert costs[0, 1].item() == np.inf
    assert violations.shape == (1, 2, 0)
