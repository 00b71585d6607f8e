"""Closed-loop scenario prediction: every rollout path against a hand-written reference.

The reference below rolls each candidate's nominal trajectory out (from the
tube's start, nominal parameters, no noise), then every scenario with
``u = clip(eta_t + K_t (x - xbar_t) + w)`` one sample and one step at a time,
with the model's single-sample ``step`` and the cost's ``running`` and
``terminal``. The fused C kernel, its numpy translation, the stepped rollout,
the torch backend and the in-kernel iteration (``rs3_evaluate`` and
``rs3_iteration``, whose nominal pass runs inside the C call) must all give
its costs, states and constraint values.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from rs3kit.compile import KernelIteration, Tube, compile_rollout
from rs3kit.costs import QuadraticCost
from rs3kit.exceptions import ShapeError
from rs3kit.risk import CVaR, Expectation
from rs3kit.sampling import TruncatedGaussian
from rs3kit.systems import CartPole, Pendulum

T, N, M = 9, 5, 6


class SpeedLimit(QuadraticCost):
    """The pendulum's quadratic cost with one constraint: ``theta_dot <= 2``."""

    n_constraints = 1

    def symbolic_constraints(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return ca.vertcat(x[1] - 2.0)

    def _constraints(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return x[:, 1:2] - 2.0


def _problem(seed: int = 0, model=None):
    model = Pendulum() if model is None else model
    rng = np.random.default_rng(seed)
    nx, nu = model.nx, model.nu
    start = np.zeros(nx)
    start[0] = np.pi if isinstance(model, Pendulum) else 0.0
    x0 = start + 0.2 * rng.standard_normal((M, nx))
    params = np.tile(model.nominal_parameters, (M, 1))
    params[:, 0] *= 1.0 + 0.1 * rng.standard_normal(M)
    blocks = 3.0 * rng.standard_normal((N, T, nu))
    noise = 1.5 * rng.standard_normal((M, T, nu))
    gains = rng.normal(size=(T, nu, nx))
    tube = Tube(gains, start + 0.05, model.nominal_parameters * 1.02)
    return model, x0, params, blocks, noise, tube


def _cost(model):
    if isinstance(model, Pendulum):
        return SpeedLimit([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,))
    return QuadraticCost(np.ones(model.nx), np.full(model.nu, 0.01), np.zeros(model.nx))


def reference(model, cost, x0, params, blocks, noise, tube, *, unclipped=False):
    """Costs (N, M), states (N, M, T + 1, nx) and worst constraints (N, M, n_c), one by one.

    ``blocks`` are open-loop controls ``(N, T, nu)``.
    """
    lower, upper = model.control_lower, model.control_upper
    n_c = cost.n_constraints
    (n_all, horizon, _), m_all = blocks.shape, x0.shape[0]
    costs = np.empty((n_all, m_all))
    states = np.empty((n_all, m_all, horizon + 1, model.nx))
    worst = np.full((n_all, m_all, n_c), -np.inf)
    for n in range(n_all):
        nominal = [tube.x0]
        for t in range(horizon):
            nominal.append(model.step(nominal[-1], blocks[n, t], tube.params))
        for m in range(m_all):
            x, total = x0[m], 0.0
            states[n, m, 0] = x
            for t in range(horizon):
                planned = blocks[n, t] + tube.gains[t] @ (x - nominal[t])
                w = noise[n, m, t] if noise.ndim == 4 else noise[m, t]
                if unclipped:
                    u = np.clip(planned, lower, upper) + w
                else:
                    u = np.clip(planned + w, lower, upper)
                total += float(cost.running(x, u))
                x = model.step(x, u, params[m], clip=False)
                if n_c:
                    worst[n, m] = np.maximum(worst[n, m], cost.constraints(x, u))
                states[n, m, t + 1] = x
            costs[n, m] = total + float(cost.terminal(x))
    return costs, states, worst


BACKENDS = {"c": {"backend": "c"}, "numpy": {"backend": "numpy"}, "stepped": {"stepped": True}}


@pytest.mark.parametrize("noise_model", ["clipped", "unclipped"])
@pytest.mark.parametrize("name", list(BACKENDS))
def test_each_backend_predicts_the_scenarios_in_closed_loop(name: str, noise_model: str) -> None:
    model, x0, params, blocks, noise, tube = _problem()
    cost = _cost(model)
    rollout = compile_rollout(model, cost, T, noise_model=noise_model, **BACKENDS[name])
    expected, states, worst = reference(
        model, cost, x0, params, blocks, noise, tube, unclipped=noise_model == "unclipped"
    )
    result = rollout.trajectories(x0, params, blocks, noise, tube=tube)
    np.testing.assert_allclose(result.costs, expected, rtol=1e-11)
    np.testing.assert_allclose(result.states, states, rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(result.violations, worst, rtol=1e-11, atol=1e-11)
    costs, violations = rollout.costs_and_violations(x0, params, blocks, noise, tube=tube)
    np.testing.assert_allclose(costs, expected, rtol=1e-11)
    np.testing.assert_allclose(violations, worst, rtol=1e-11, atol=1e-11)
    # Without the tube the same rollout is open loop: other costs.
    assert not np.allclose(rollout(x0, params, blocks, noise), expected)


@pytest.mark.parametrize("name", list(BACKENDS))
def test_per_candidate_noise_and_a_four_state_model(name: str) -> None:
    model, x0, params, blocks, _, tube = _problem(1, CartPole())
    cost = _cost(model)
    noise = np.random.default_rng(2).standard_normal((N, M, T, model.nu))
    expected = reference(model, cost, x0, params, blocks, noise, tube)[0]
    rollout = compile_rollout(model, cost, T, **BACKENDS[name])
    np.testing.assert_allclose(rollout(x0, params, blocks, noise, tube=tube), expected, rtol=1e-10)


def test_the_torch_backend_predicts_the_scenarios_in_closed_loop() -> None:
    pytest.importorskip("torch")
    model, x0, params, blocks, noise, tube = _problem()
    cost = _cost(model)
    expected, states, worst = reference(model, cost, x0, params, blocks, noise, tube)
    rollout = compile_rollout(model, cost, T, backend="torch")
    result = rollout.trajectories(x0, params, blocks, noise, tube=tube)
    np.testing.assert_allclose(result.costs, expected, rtol=1e-11)
    np.testing.assert_allclose(result.states, states, rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(result.violations, worst, rtol=1e-11, atol=1e-11)


def test_zero_gains_are_the_open_loop_rollout() -> None:
    model, x0, params, blocks, noise, tube = _problem()
    cost = _cost(model)
    zero = Tube(np.zeros_like(tube.gains), tube.x0, tube.params)
    for settings in BACKENDS.values():
        rollout = compile_rollout(model, cost, T, **settings)
        np.testing.assert_allclose(
            rollout(x0, params, blocks, noise, tube=zero),
            rollout(x0, params, blocks, noise),
            rtol=1e-13,
        )


def test_the_nominal_states_are_the_scenario_free_rollout() -> None:
    model, _, _, blocks, _, tube = _problem()
    rollout = compile_rollout(model, _cost(model), T)
    nominal = rollout.nominal_states(blocks, tube)
    plain = rollout.trajectories(tube.x0[None], tube.params[None], blocks).states[:, 0]
    assert nominal.shape == (N, T + 1, model.nx)
    np.testing.assert_array_equal(nominal, plain)


@pytest.mark.parametrize("risk", [CVaR(0.5), Expectation()], ids=["cvar", "mean"])
def test_the_kernel_iteration_evaluates_in_closed_loop(risk) -> None:
    model, x0, params, blocks, noise, tube = _problem()
    cost = _cost(model)
    rollout = compile_rollout(model, cost, T, backend="c")
    iteration = KernelIteration(rollout, risk, np.array([1.5]), per_candidate=False, tube=True)
    costs, _, worst = reference(model, cost, x0, params, blocks, noise, tube)
    risks, violations = iteration.evaluate(blocks.reshape(N, -1), x0, params, None, noise, tube)
    np.testing.assert_allclose(risks, risk(costs), rtol=1e-11)
    np.testing.assert_allclose(violations, worst, rtol=1e-11, atol=1e-11)
    with pytest.raises(ValueError, match="give a tube"):
        iteration.evaluate(blocks.reshape(N, -1), x0, params, None, noise)


def test_the_in_kernel_draws_are_scored_in_closed_loop() -> None:
    model, x0, params, _, _, tube = _problem()
    cost = _cost(model)
    rollout = compile_rollout(model, cost, T, backend="c")
    iteration = KernelIteration(rollout, CVaR(0.5), np.array([1.5]), per_candidate=False, tube=True)
    distribution = TruncatedGaussian(
        np.zeros(T), np.full(T, 3.0), np.full(T, -10.0), np.full(T, 10.0)
    )
    draw = iteration(
        distribution,
        N,
        x0,
        params,
        None,
        include_mean=True,
        rng=np.random.default_rng(4),
        tube=tube,
    )
    blocks = draw.eta.reshape(N, T, 1)
    expected = reference(model, cost, x0, params, blocks, draw.noise, tube)[0]
    np.testing.assert_allclose(draw.costs, expected, rtol=1e-11)
    np.testing.assert_allclose(draw.risks, CVaR(0.5)(expected), rtol=1e-11)


def test_a_plain_kernel_iteration_refuses_a_tube() -> None:
    model, x0, params, blocks, noise, tube = _problem()
    rollout = compile_rollout(model, _cost(model), T, backend="c")
    iteration = KernelIteration(rollout, CVaR(0.5), np.array([1.5]), per_candidate=False)
    with pytest.raises(ValueError, match="tube=False"):
        iteration.evaluate(blocks.reshape(N, -1), x0, params, None, noise, tube)


def test_a_tube_of_other_dimensions_is_refused() -> None:
    model, x0, params, blocks, noise, tube = _problem()
    rollout = compile_rollout(model, _cost(model), T)
    short = Tube(tube.gains[:-1], tube.x0, tube.params)
    with pytest.raises(ShapeError, match=r"\(T, nu, nx\) = \(9, 1, 2\)"):
        rollout(x0, params, blocks, noise, tube=short)
    with pytest.raises(TypeError, match="tube must be a Tube"):
        rollout(x0, params, blocks, noise, tube=tube.gains)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="gains must be finite"):
        Tube(np.full((T, 1, 2), np.nan), tube.x0, tube.params)
    with pytest.raises(ShapeError, match="x0"):
        Tube(tube.gains, np.zeros(3), tube.params)


def test_a_tube_is_read_only() -> None:
    gains = np.ones((2, 1, 2))
    tube = Tube(gains, [0.0, 0.0], [1.0])
    gains[:] = 5.0  # the caller's array: copied
    assert tube.gains.max() == 1.0
    with pytest.raises(ValueError, match="read-only"):
        tube.gains[0, 0, 0] = 2.0
