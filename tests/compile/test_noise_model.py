"""Where the control noise enters: clip(u + w) against clip(u) + w, on every path."""

import casadi as ca
import numpy as np
import pytest

from rs3kit import CVaR, Exponential, RS3Config, RS3Controller, TruncatedGaussian
from rs3kit.compile import compile_rollout, compile_step
from rs3kit.costs import QuadraticCost
from rs3kit.policies import OpenLoopPolicy
from rs3kit.scenarios import BeliefScenarios, ControlNoise
from rs3kit.sim import simulate
from rs3kit.systems import CartPole, Pendulum
from tests.test_composable_core import NumpyPendulum

COST = QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,))


def _inputs(rng, n=4, m=5, horizon=9):
    x0 = 0.5 * rng.normal(size=(m, 2))
    params = np.tile(Pendulum().nominal_parameters, (m, 1))
    controls = rng.uniform(-14.0, 14.0, (n, horizon, 1))  # some beyond |u| <= 10
    noise = 3.0 * rng.normal(size=(m, horizon, 1))
    return x0, params, controls, noise


def _reference(model, x0, params, controls, noise, noise_model):
    """Per sample, with CasADi's own evaluation of the model's symbolic step."""
    x = ca.SX.sym("x", model.nx)
    u = ca.SX.sym("u", model.nu)
    p = ca.SX.sym("p", model.n_params)
    step = ca.Function("F", [x, u, p], [model.symbolic_step(x, u, p)])
    lower, upper = model.control_lower, model.control_upper
    n, horizon, _ = controls.shape
    m = x0.shape[0]
    total = np.zeros((n, m))
    for i in range(n):
        for j in range(m):
            state = x0[j].copy()
            for t in range(horizon):
                if noise_model == "clipped":
                    applied = np.clip(controls[i, t] + noise[j, t], lower, upper)
                else:
                    applied = np.clip(controls[i, t], lower, upper) + noise[j, t]
                total[i, j] += float(COST.running(state, applied))
                state = np.asarray(step(state, applied, params[j])).ravel()
            total[i, j] += float(COST.terminal(state))
    return total


@pytest.mark.parametrize("noise_model", ["clipped", "unclipped"])
@pytest.mark.parametrize("path", ["c", "numpy", "stepped", "numeric"])
def test_every_rollout_applies_its_noise_model(path: str, noise_model: str) -> None:
    x0, params, controls, noise = _inputs(np.random.default_rng(3))
    model = NumpyPendulum() if path == "numeric" else Pendulum()
    rollout = compile_rollout(
        model,
        COST,
        controls.shape[1],
        backend="c" if path in ("c", "stepped") else "numpy",
        stepped=path == "stepped",
        noise_model=noise_model,
    )
    assert rollout.noise_model == noise_model
    expected = _reference(Pendulum(), x0, params, controls, noise, noise_model)
    np.testing.assert_allclose(rollout(x0, params, controls, noise), expected, rtol=1e-9)
    applied = rollout.trajectories(x0, params, controls, noise).controls
    bounded = np.clip(controls[:, None], -10.0, 10.0)
    if noise_model == "unclipped":
        np.testing.assert_allclose(applied, bounded + noise[None], rtol=1e-12)
        assert np.abs(applied).max() > 10.0  # the noise carries some past the bound
    else:
        np.testing.assert_allclose(applied, np.clip(controls[:, None] + noise[None], -10.0, 10.0))


def test_the_two_models_differ_only_where_a_bound_is_active() -> None:
    x0, params, controls, noise = _inputs(np.random.default_rng(4))
    inside = np.clip(controls, -2.0, 2.0)
    small = np.clip(noise, -1.0, 1.0)  # |u + w| <= 3: no bound is ever reached
    rollouts = {
        name: compile_rollout(Pendulum(), COST, controls.shape[1], noise_model=name)
        for name in ("clipped", "unclipped")
    }
    np.testing.assert_array_equal(
        rollouts["clipped"](x0, params, inside, small),
        rollouts["unclipped"](x0, params, inside, small),
    )
    assert not np.allclose(
        rollouts["clipped"](x0, params, controls, noise),
        rollouts["unclipped"](x0, params, controls, noise),
    )


def test_an_unclipped_step_kernel_passes_controls_past_the_bounds() -> None:
    model = CartPole()
    x = np.zeros((2, 4))
    u = np.array([[30.0], [-30.0]])  # beyond |u| <= 15
    params = np.tile(model.nominal_parameters, (2, 1))
    clipped = compile_step(model)(x, u, params)
    free = compile_step(model, clip=False)(x, u, params)
    np.testing.assert_allclose(
        clipped, compile_step(model, clip=False)(x, np.clip(u, -15, 15), params)
    )
    np.testing.assert_allclose(free, model.step(x, u, params, clip=False))
    np.testing.assert_allclose(clipped, model.step(x, u, params))
    assert not np.allclose(free, clipped)


class Constant:
    """Always the same control."""

    def __init__(self, control):
        self.control = np.asarray(control, dtype=float)

    def reset(self, seed=None):
        pass

    def act(self, state):
        return self.control.copy(), None


@pytest.mark.parametrize("noise_model", ["clipped", "unclipped"])
def test_the_plant_applies_its_noise_model(noise_model: str) -> None:
    model = Pendulum()
    plan = np.array([9.5])  # near the bound, so clip(u + w) and clip(u) + w differ
    controller = Constant(plan)
    steps, std = 30, 2.0
    trajectory = simulate(
        model,
        controller,
        COST,
        [np.pi, 0.0],
        steps,
        rng=np.random.default_rng(5),
        control_noise=[std],
        noise_model=noise_model,
    )
    w = std * np.random.default_rng(5).standard_normal((steps, 1))  # the plant's draws, in order
    expected = plan + w if noise_model == "unclipped" else np.clip(plan + w, -10.0, 10.0)
    np.testing.assert_allclose(trajectory.controls, expected, rtol=1e-12)
    state = np.array([np.pi, 0.0])
    for k in range(steps):
        state = model.step(state, trajectory.controls[k], clip=False)
        np.testing.assert_allclose(trajectory.states[k + 1], state, rtol=1e-12)


def test_the_controller_compiles_the_scenario_sources_noise_model() -> None:
    model, horizon = Pendulum(), 6
    parts = (
        model,
        COST,
        OpenLoopPolicy(2, 1, horizon),
        TruncatedGaussian(
            np.zeros(horizon),
            np.full(horizon, 4.0),
            np.full(horizon, -10.0),
            np.full(horizon, 10.0),
        ),
        Exponential(1.0),
        CVaR(0.9),
    )
    config = RS3Config(n_samples=16, n_scenarios=4, first_iterations=2)
    source = ControlNoise([1.0], model.nominal_parameters, noise_model="unclipped")
    controller = RS3Controller(*parts, source, config)
    assert controller.rollout.noise_model == "unclipped"
    clipped = compile_rollout(model, COST, horizon)
    with pytest.raises(ValueError, match="noise_model 'clipped' is not the scenario source's"):
        RS3Controller(*parts, source, config, rollout=clipped)


def test_scenario_sources_refuse_an_unknown_noise_model() -> None:
    with pytest.raises(ValueError, match=r"noise_model must be 'clipped'.*got 'after'"):
        ControlNoise([1.0], [10.0, 1.0, 1.0], noise_model="after")
    with pytest.raises(ValueError, match="noise_model"):
        BeliefScenarios(object(), [1.0], noise_model="")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="noise_model"):
        compile_rollout(Pendulum(), COST, 3, noise_model="clip")
    with pytest.raises(ValueError, match="noise_model"):
        simulate(
            Pendulum(),
            Constant([0.0]),
            COST,
            [0.0, 0.0],
            2,
            rng=np.random.default_rng(0),
            noise_model=None,  # type: ignore[arg-type]
        )
