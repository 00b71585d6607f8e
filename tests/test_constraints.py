"""Constraints with a risk level: violations in every rollout, the CVaR bound in the controller."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from rs3kit.compile import ConstrainedRollout, compile_rollout, kernel_iteration
from rs3kit.compile.stepped import SteppedRollout
from rs3kit.costs import ObstacleCost, QuadraticCost, SymbolicCost
from rs3kit.exceptions import ShapeError
from rs3kit.mpc import RS3Config, RS3Controller
from rs3kit.policies import OpenLoopPolicy
from rs3kit.risk import CVaR, Expectation, RiskConstraint
from rs3kit.sampling import TruncatedGaussian
from rs3kit.scenarios import ParameterScenarios
from rs3kit.shape import Exponential
from rs3kit.systems import Pendulum, Unicycle

OBSTACLES = [[1.5, 0.35, 0.3], [2.7, -0.35, 0.3]]


def _hand_depths(states: np.ndarray) -> np.ndarray:
    """Depth inside each obstacle of ``(..., 3)`` unicycle states, written out."""
    out = np.empty((*states.shape[:-1], len(OBSTACLES)))
    for k, (cx, cy, r) in enumerate(OBSTACLES):
        out[..., k] = r - np.sqrt((states[..., 0] - cx) ** 2 + (states[..., 1] - cy) ** 2)
    return out


class _Mixed(SymbolicCost):
    """A pendulum cost with a state constraint and a state-and-control one."""

    n_constraints = 2

    def symbolic_running(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return ca.sumsqr(x) + 0.01 * ca.sumsqr(u)

    def symbolic_terminal(self, x: ca.SX) -> ca.SX:
        return ca.sumsqr(x)

    def symbolic_constraints(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return ca.vertcat(x[1] - 2.0, u[0] * x[0])


def _unicycle_batch(seed: int = 0) -> tuple:
    rng = np.random.default_rng(seed)
    n, m, horizon = 6, 5, 25
    controls = rng.normal(size=(n, horizon, 2)) * [0.3, 1.0] + [0.9, 0.0]
    x0 = np.zeros((m, 3))
    params = Unicycle().nominal_parameters + rng.normal(size=(m, 4)) * [0.1, 0, 0, 0.2]
    noise = rng.normal(size=(m, horizon, 2)) * 0.05
    return controls, x0, params, noise


@pytest.mark.parametrize("backend", ["c", "numpy", "stepped"])
def test_rollout_violations_equal_hand_evaluation(backend: str) -> None:
    model = Unicycle()
    cost = ObstacleCost([4.0, 0.0], OBSTACLES, nx=3, nu=2)
    controls, x0, params, noise = _unicycle_batch()
    horizon = controls.shape[1]
    if backend == "stepped":
        rollout = SteppedRollout(model, cost, horizon, OpenLoopPolicy(3, 2, horizon))
    else:
        rollout = compile_rollout(model, cost, horizon, backend=backend)
    assert isinstance(rollout, ConstrainedRollout)
    assert rollout.n_constraints == 2
    record = rollout.trajectories(x0, params, controls, noise)
    hand = _hand_depths(record.states[:, :, 1:]).max(axis=2)  # the states reached
    costs, violations = rollout.costs_and_violations(x0, params, controls, noise)
    np.testing.assert_allclose(violations, hand, rtol=0, atol=1e-12)
    np.testing.assert_allclose(record.violations, hand, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(costs, record.costs)
    assert (hand > 0).any()
    assert (hand < 0).any()


def test_float32_violations_match_float64() -> None:
    model = Unicycle()
    cost = ObstacleCost([4.0, 0.0], OBSTACLES, nx=3, nu=2)
    controls, x0, params, noise = _unicycle_batch(1)
    horizon = controls.shape[1]
    double = compile_rollout(model, cost, horizon, backend="c")
    single = compile_rollout(model, cost, horizon, backend="c", dtype="float32")
    reference = double.costs_and_violations(x0, params, controls, noise)[1]
    np.testing.assert_allclose(
        single.costs_and_violations(x0, params, controls, noise)[1], reference, atol=1e-4
    )


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_control_constraints_pair_the_state_reached_with_its_control(backend: str) -> None:
    model = Pendulum()
    cost = _Mixed()
    rng = np.random.default_rng(3)
    horizon = 15
    controls = rng.normal(size=(4, horizon, 1)) * 3.0
    x0 = rng.normal(size=(3, 2))
    rollout = compile_rollout(model, cost, horizon, backend=backend)
    record = rollout.trajectories(x0, None, controls)
    reached, applied = record.states[:, :, 1:], record.controls
    hand = np.stack([reached[..., 1] - 2.0, applied[..., 0] * reached[..., 0]], axis=-1)
    np.testing.assert_allclose(record.violations, hand.max(axis=2), rtol=0, atol=1e-12)
    numeric = cost.constraints(reached, applied)  # the CasADi expressions, evaluated numerically
    np.testing.assert_allclose(numeric, hand, rtol=0, atol=1e-12)


def test_diverged_trajectories_violate_infinitely() -> None:
    class Blowup(_Mixed):
        def symbolic_running(self, x: ca.SX, u: ca.SX) -> ca.SX:
            return ca.exp(1000 * x[0])

    rollout = compile_rollout(Pendulum(), Blowup(), 5, backend="c")
    costs, violations = rollout.costs_and_violations(
        np.array([[1.0, 0.0], [-1.0, 0.0]]), None, np.zeros((1, 5, 1))
    )
    assert np.isinf(costs[0, 0])
    assert np.isinf(violations[0, 0]).all()
    assert np.isfinite(costs[0, 1])
    assert np.isfinite(violations[0, 1]).all()


def test_costs_without_constraints_report_none() -> None:
    cost = QuadraticCost([1.0, 0.1], [0.01], [0.0, 0.0])
    rollout = compile_rollout(Pendulum(), cost, 6, backend="c")
    assert rollout.n_constraints == 0
    _, violations = rollout.costs_and_violations(np.zeros((3, 2)), None, np.ones((2, 6, 1)))
    assert violations.shape == (2, 3, 0)
    assert cost.constraints(np.zeros((4, 2)), np.zeros((4, 1))).shape == (4, 0)


def test_kernel_iteration_reports_the_rollouts_violations() -> None:
    model = Unicycle()
    cost = ObstacleCost([4.0, 0.0], OBSTACLES, nx=3, nu=2)
    horizon = 20
    rollout = compile_rollout(model, cost, horizon, backend="c")
    distribution = TruncatedGaussian(
        np.tile([0.8, 0.0], horizon),
        np.tile([0.2, 1.0], horizon),
        np.tile(model.control_lower, horizon),
        np.tile(model.control_upper, horizon),
    )
    kernel = kernel_iteration(
        rollout, distribution, CVaR(0.9), np.array([0.05, 0.05]), per_candidate=False
    )
    assert kernel is not None
    _, x0, params, _ = _unicycle_batch()
    draw = kernel(
        distribution, 32, x0, params, None, include_mean=False, rng=np.random.default_rng(0)
    )
    blocks = draw.eta.reshape(32, horizon, 2)
    reference = rollout.costs_and_violations(x0, params, blocks, draw.noise)[1]
    np.testing.assert_allclose(draw.violations, reference, rtol=0, atol=1e-12)
    _risks, violations = kernel.evaluate(draw.eta[:3].copy(), x0, params, None, draw.noise.copy())
    np.testing.assert_allclose(violations, reference[:3], rtol=0, atol=1e-12)


def test_constraint_declared_with_the_wrong_shape_is_refused() -> None:
    class Wrong(_Mixed):
        n_constraints = 3

    with pytest.raises(ShapeError, match="n_constraints"):
        compile_rollout(Pendulum(), Wrong(), 5, backend="numpy")
    with pytest.raises(ShapeError, match="n_constraints"):
        Wrong().constraints(np.zeros((2, 2)), np.zeros((2, 1)))


# -- RiskConstraint: closed forms ------------------------------------------------------


def test_violation_risk_is_the_cvar_of_the_worst_constraint() -> None:
    rng = np.random.default_rng(4)
    violations = rng.normal(size=(7, 20, 3))
    worst = violations.max(axis=2)
    constraint = RiskConstraint(level=0.8)
    h = constraint.violation_risk(violations)
    # 20 scenarios at level 0.8: the mean of the worst 4, written out.
    np.testing.assert_allclose(h, np.sort(worst, axis=1)[:, -4:].mean(axis=1), rtol=1e-12)
    weights = rng.dirichlet(np.ones(20))
    np.testing.assert_allclose(
        constraint.violation_risk(violations, weights), CVaR(0.8)(worst, weights)
    )


def test_augmented_lagrangian_closed_form() -> None:
    constraint = RiskConstraint(penalty=4.0)
    h = np.array([-10.0, -0.5, 0.0, 0.25, 2.0, np.inf])
    lam = 2.0
    expected = np.where(lam + 4.0 * h > 0, ((lam + 4.0 * h) ** 2 - lam**2) / 8.0, -(lam**2) / 8.0)
    np.testing.assert_allclose(constraint.augmented(h, lam), expected)
    assert constraint.augmented(np.array([0.0]), 0.0)[0] == 0.0
    assert constraint.next_multiplier(2.0, 0.25) == 3.0
    assert constraint.next_multiplier(2.0, -1.0) == 0.0
    assert constraint.next_multiplier(2.0, np.inf) == 2.0
    assert RiskConstraint(adapt=False).next_multiplier(2.0, 5.0) == 2.0
    exact = RiskConstraint(penalty=4.0, kind="exact")
    np.testing.assert_allclose(exact.augmented(h, 2.0), 4.0 * np.maximum(0.0, h))
    assert exact.next_multiplier(2.0, 5.0) == 2.0


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"level": 1.0}, ValueError, "gamma"),
        ({"penalty": 0.0}, ValueError, "penalty"),
        ({"penalty": np.inf}, ValueError, "penalty"),
        ({"multiplier": -1.0}, ValueError, "multiplier"),
        ({"penalty": "1"}, TypeError, "penalty"),
        ({"adapt": 1}, TypeError, "adapt"),
        ({"kind": "barrier"}, ValueError, "kind"),
    ],
)
def test_risk_constraint_rejects_bad_settings(kwargs: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        RiskConstraint(**kwargs)


def test_violation_risk_rejects_bad_arrays() -> None:
    with pytest.raises(ShapeError, match="violations"):
        RiskConstraint().violation_risk(np.zeros((3, 4)))
    with pytest.raises(ShapeError, match="violations"):
        RiskConstraint().violation_risk(np.zeros((3, 4, 0)))
    with pytest.raises(ValueError, match="NaN"):
        RiskConstraint().violation_risk(np.full((1, 2, 1), np.nan))


# -- the controller ----------------------------------------------------------------------


def _controller(
    constraint: RiskConstraint | None, *, kernel: bool | str = True, horizon: int = 20
) -> RS3Controller:
    """The unicycle past the discs; ``kernel="torch"``: the iteration on the torch backend."""
    if kernel == "torch":
        pytest.importorskip("torch")
    backend = "torch" if kernel == "torch" else "auto"
    model = Unicycle()
    return RS3Controller(
        model,
        ObstacleCost([4.0, 0.0], OBSTACLES, nx=3, nu=2, collision_weight=200.0),
        OpenLoopPolicy(3, 2, horizon),
        TruncatedGaussian(
            np.tile([0.5, 0.0], horizon),
            np.tile([0.25, 1.0], horizon),
            np.tile(model.control_lower, horizon),
            np.tile(model.control_upper, horizon),
        ),
        Exponential(0.3),
        Expectation(),
        ParameterScenarios([0.05, 0.05], model.nominal_parameters, [0.1, 0.0, 0.0, 0.2]),
        RS3Config(
            n_samples=256,
            n_scenarios=16,
            first_iterations=25,
            kernel_sampling=bool(kernel),
            backend=backend,
        ),
        constraint=constraint,
    )


def _violation_rate(controller: RS3Controller, plan: np.ndarray, seed: int) -> float:
    """The plan's rate of trajectories that enter an obstacle, on fresh scenarios."""
    rng = np.random.default_rng(seed)
    m = 4000
    source = controller.scenarios
    x0, params, _ = source.sample_initial(np.array([0.8, 0.0, 0.0]), m, rng=rng)
    noise = rng.normal(size=(m, controller.horizon, 2)) * 0.05
    blocks = controller.policy.blocks(plan[None])
    _, violations = controller.rollout.costs_and_violations(x0, params, blocks, noise)
    return float((violations.max(axis=2) > 0).mean())


@pytest.mark.parametrize("kernel", [True, False, "torch"])
def test_an_active_risk_constraint_changes_the_plan_and_lowers_violations(kernel) -> None:
    start = np.array([0.8, 0.0, 0.0])  # 0.4 m before the first disc's edge
    free = _controller(None, kernel=kernel)
    free.reset(seed=11)
    free.act(start)
    bounded = _controller(RiskConstraint(level=0.9, penalty=1e4), kernel=kernel)
    if kernel == "torch":
        assert type(bounded._kernel).__name__ == "TorchIteration"
    bounded.reset(seed=11)
    _, info = bounded.act(start)
    assert np.isfinite(info.violation_risk)
    assert info.multiplier >= 0.0
    assert np.abs(free.plan_ - bounded.plan_).max() > 0.05
    free_rate = _violation_rate(free, free.plan_, 99)
    bounded_rate = _violation_rate(bounded, bounded.plan_, 99)
    assert free_rate > 0.2  # the risk-neutral plan hugs the disc
    assert bounded_rate < 0.5 * free_rate


def test_the_multiplier_grows_while_violated_and_resets_per_episode() -> None:
    controller = _controller(RiskConstraint(level=0.9, penalty=100.0))
    controller.reset(seed=0)
    multipliers = []
    state = np.array([1.25, 0.3, 0.0])  # inside the first disc: infeasible
    for _ in range(3):
        _, info = controller.act(state)
        multipliers.append(info.multiplier)
    assert info.violation_risk > 0
    assert multipliers[0] > 0
    assert multipliers[2] > multipliers[0]
    controller.reset(seed=0)
    assert controller.multiplier_ == 0.0


def test_the_controller_refuses_a_constraint_it_cannot_evaluate() -> None:
    model, horizon = Pendulum(), 5
    arguments = (
        model,
        QuadraticCost([1.0, 0.1], [0.01], [0.0, 0.0]),
        OpenLoopPolicy(2, 1, horizon),
        TruncatedGaussian(np.zeros(5), np.ones(5), np.full(5, -2.0), np.full(5, 2.0)),
        Exponential(1.0),
        CVaR(0.9),
        ParameterScenarios([0.1], model.nominal_parameters, [0.0] * model.n_params),
    )
    with pytest.raises(ValueError, match="declares no constraints"):
        RS3Controller(*arguments, constraint=RiskConstraint())
    with pytest.raises(TypeError, match="RiskConstraint"):
        RS3Controller(*arguments, constraint=0.9)  # type: ignore[arg-type]
