"""Ancillary LQR feedback: gains, Jacobians, and the controller that predicts in closed loop.

Independent references: scipy's discrete algebraic Riccati solver (a long
horizon's first gain is the infinite-horizon one), the closed-form one-step
gain, the exact Jacobians of a linear model, and the hand-written tube
rollout of ``tests/compile/test_tube.py``.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from rs3kit import CVaR, Exponential, OpenLoopPolicy, RS3Config, RS3Controller, TruncatedGaussian
from rs3kit.compile import Tube
from rs3kit.costs import ConstrainedCost, QuadraticCost
from rs3kit.costs.base import Cost
from rs3kit.dynamics import Dynamics
from rs3kit.exceptions import ShapeError, TailWarning
from rs3kit.feedback import AncillaryLQR, lqr_gains
from rs3kit.risk import RiskConstraint
from rs3kit.scenarios import ControlNoise, ParameterScenarios, Scenarios, ScenarioSource
from rs3kit.systems import Pendulum
from tests.compile.test_tube import reference
from tests.test_statistics_reference import reference_cvar

DT = 0.1


class NumpyDoubleIntegrator(Dynamics):
    """``p' = p + dt v``, ``v' = v + dt u / mass``: a numeric model with known Jacobians."""

    def __init__(self) -> None:
        super().__init__(
            state_names=("p", "v"),
            control_names=("f",),
            parameters={"mass": 1.5},
            dt=DT,
            control_lower=[-4.0],
            control_upper=[4.0],
        )

    def _step(self, x, u, params):
        return np.stack([x[:, 0] + DT * x[:, 1], x[:, 1] + DT * u[:, 0] / params[:, 0]], axis=1)


class QuadraticNumpyCost(Cost):
    """``|x|^2 + 0.1 u^2``, numeric (not a QuadraticCost)."""

    nx, nu = 2, 1

    def _running(self, x, u):
        return (x**2).sum(axis=1) + 0.1 * u[:, 0] ** 2

    def _terminal(self, x):
        return (x**2).sum(axis=1)


def test_a_long_horizons_first_gain_is_the_infinite_horizon_lqr() -> None:
    a = np.array([[1.0, DT], [0.0, 1.0]])
    b = np.array([[0.0], [DT]])
    q, r = np.diag([1.0, 0.2]), np.array([[0.05]])
    p = scipy.linalg.solve_discrete_are(a, b, q, r)
    infinite = -np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
    gains = lqr_gains(np.tile(a, (400, 1, 1)), np.tile(b, (400, 1, 1)), q, r)
    assert gains.shape == (400, 1, 2)
    np.testing.assert_allclose(gains[0], infinite, rtol=1e-9)
    assert not np.allclose(gains[-1], infinite, rtol=1e-3)  # the last step sees only Qf


def test_the_last_gain_is_the_one_step_closed_form() -> None:
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(3, 3, 3)), rng.normal(size=(3, 3, 2))
    q, r, qf = np.eye(3), np.diag([0.5, 2.0]), np.diag([4.0, 1.0, 2.0])
    gains = lqr_gains(a, b, q, r, qf)
    expected = -np.linalg.solve(r + b[2].T @ qf @ b[2], b[2].T @ qf @ a[2])
    np.testing.assert_allclose(gains[2], expected, rtol=1e-12)


def test_lqr_gains_refuses_bad_input() -> None:
    a, b = np.ones((4, 2, 2)), np.ones((4, 2, 1))
    with pytest.raises(ShapeError, match="b"):
        lqr_gains(a, np.ones((3, 2, 1)), np.eye(2), np.eye(1))
    with pytest.raises(ShapeError, match="r"):
        lqr_gains(a, b, np.eye(2), np.eye(2))
    with pytest.raises(ValueError, match="singular"):
        lqr_gains(a, np.zeros((4, 2, 1)), np.eye(2), np.zeros((1, 1)))
    with pytest.raises(ValueError, match="finite"):
        lqr_gains(a, b, np.full((2, 2), np.nan), np.eye(1))


def test_a_numeric_models_jacobians_by_central_differences() -> None:
    model = NumpyDoubleIntegrator()
    rng = np.random.default_rng(1)
    x, u = rng.normal(size=(7, 2)), rng.normal(size=(7, 1))
    a, b = model.jacobians(x, u, [2.0])
    np.testing.assert_allclose(a, np.tile([[1.0, DT], [0.0, 1.0]], (7, 1, 1)), atol=1e-9)
    np.testing.assert_allclose(b, np.tile([[0.0], [DT / 2.0]], (7, 1, 1)), atol=1e-9)
    with pytest.raises(ShapeError, match="params"):
        model.jacobians(x, u, np.ones((3, 1)))


def test_a_models_own_jacobians_are_used() -> None:
    class Exact(NumpyDoubleIntegrator):
        def _jacobians(self, x, u, params):
            size = x.shape[0]
            return np.tile(np.eye(2), (size, 1, 1)) * 3.0, np.zeros((size, 2, 1))

    a, b = Exact().jacobians(np.zeros((2, 2)), np.zeros((2, 1)))
    assert a[0, 0, 0] == 3.0
    assert not b.any()

    class Wrong(NumpyDoubleIntegrator):
        def _jacobians(self, x, u, params):
            return np.zeros((1, 2, 2)), np.zeros((1, 2, 1))

    with pytest.raises(ShapeError, match="_jacobians"):
        Wrong().jacobians(np.zeros((2, 2)), np.zeros((2, 1)))


def test_the_symbolic_jacobians_are_exact() -> None:
    model = Pendulum()
    x, u = np.array([[0.3, -0.2], [2.0, 1.0]]), np.array([[1.0], [-3.0]])
    a, b = model.jacobians(x, u)
    fd = Dynamics._jacobians(model, x, u, np.tile(model.nominal_parameters, (2, 1)))
    np.testing.assert_allclose(a, fd[0], atol=1e-8)
    np.testing.assert_allclose(b, fd[1], atol=1e-8)


def test_the_weights_come_from_a_quadratic_cost_or_are_given() -> None:
    model = Pendulum()
    base = QuadraticCost([3.0, 0.1], [0.02], [0.0, 0.0], Qf=[5.0, 1.0])
    q, r, qf = AncillaryLQR().weights(model, base)
    np.testing.assert_array_equal(np.diag(q), [3.0, 0.1])
    np.testing.assert_array_equal(r, [[0.02]])
    np.testing.assert_array_equal(np.diag(qf), [5.0, 1.0])
    wrapped = ConstrainedCost(base, discs=[[1.0, 0.0, 0.2]], weight=10.0)
    assert np.array_equal(AncillaryLQR().weights(model, wrapped)[1], [[0.02]])
    q, r, qf = AncillaryLQR([1.0, 2.0], [[0.5]]).weights(model, base)
    np.testing.assert_array_equal(np.diag(qf), [1.0, 2.0])  # the given Q, not the cost's Qf
    with pytest.raises(ValueError, match="state_weights and control_weights"):
        AncillaryLQR().weights(NumpyDoubleIntegrator(), QuadraticNumpyCost())
    with pytest.raises(ValueError, match="symmetric"):
        AncillaryLQR([[1.0, 1.0], [0.0, 1.0]], [1.0]).weights(model, base)


class RecordingLQR(AncillaryLQR):
    """Keeps every tube it makes (in a class attribute: the dataclass is frozen)."""

    made: list = []  # noqa: RUF012

    def tube(self, dynamics, weights, states, controls, params):
        made = super().tube(dynamics, weights, states, controls, params)
        self.made.append((np.array(states), np.array(controls), made))
        return made


class Recorded(ParameterScenarios):
    """Records every draw of a parameter prior over the pendulum's mass."""

    def __init__(self) -> None:
        super().__init__([1.0], Pendulum().nominal_parameters, [0.0, 0.2, 0.0])
        self.drawn: list[Scenarios] = []

    def sample(self, state, n_scenarios, horizon, *, rng, n_candidates=None):
        drawn = super().sample(state, n_scenarios, horizon, rng=rng, n_candidates=n_candidates)
        self.drawn.append(drawn)
        return drawn


def _controller(source, feedback, *, kernel=True, **settings) -> RS3Controller:
    model, horizon = Pendulum(), 9
    return RS3Controller(
        model,
        QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,)),
        OpenLoopPolicy(2, 1, horizon),
        TruncatedGaussian(
            np.zeros(horizon),
            np.full(horizon, 4.0),
            np.full(horizon, -10.0),
            np.full(horizon, 10.0),
        ),
        Exponential(0.5),
        CVaR(0.5),
        source,
        RS3Config(
            n_samples=32,
            n_scenarios=6,
            first_iterations=4,
            n_iterations=2,
            kernel_sampling=kernel,
            evaluation_scenarios=24,
            **settings,
        ),
        feedback=feedback,
    )


@pytest.mark.parametrize("kernel", [True, False], ids=["kernel", "numpy"])
def test_the_controller_scores_the_plan_in_closed_loop_on_fresh_scenarios(kernel: bool) -> None:
    source, lqr = Recorded(), RecordingLQR()
    lqr.made.clear()
    controller = _controller(source, lqr, kernel=kernel)
    assert (controller._kernel is not None) == kernel
    model = controller.dynamics
    state = np.array([np.pi - 0.2, 0.3])
    for solve in range(2):
        # The plan the tube follows: the last one shifted by the step applied (tail: 0).
        before = np.append(controller.plan_[1:], 0.0) if solve else None
        _, info = controller.act(state)
        states, controls, tube = lqr.made[-1]
        # The tube starts at the state, with the prior's mean, along the plan before the solve.
        np.testing.assert_array_equal(tube.x0, state)
        np.testing.assert_array_equal(tube.params, model.nominal_parameters)
        if before is not None:
            open_loop = Tube(np.zeros_like(tube.gains), state, model.nominal_parameters)
            zero_noise = np.zeros((1, 9, 1))
            expected = reference(
                model,
                controller.cost,
                state[None],
                model.nominal_parameters[None],
                before[None, :, None],
                zero_noise,
                open_loop,
            )[1]
            np.testing.assert_allclose(states, expected[0, 0], rtol=1e-12)
        a, b = model.jacobians(states[:-1], controls)
        q, r, qf = AncillaryLQR().weights(model, controller.cost)
        np.testing.assert_allclose(tube.gains, lqr_gains(a, b, q, r, qf), rtol=1e-12)
        # The plan's risk: the hand-written tube rollout on the fresh draw.
        fresh = source.drawn[-1]
        assert fresh.x0.shape == (24, 2)
        costs = reference(
            model,
            controller.cost,
            fresh.x0,
            fresh.params,
            controller.plan_[None, :, None],
            fresh.noise,
            tube,
        )[0]
        assert info.risk == pytest.approx(reference_cvar(costs[0].tolist(), 0.5, None), rel=1e-10)
        state = model.step(state, controller.plan_[:1])


def test_feedback_changes_the_plan_and_without_it_nothing_changes() -> None:
    plans = {}
    for name, feedback in (("open", None), ("tube", AncillaryLQR())):
        controller = _controller(Recorded(), feedback)
        controller.act(np.array([np.pi, 0.0]))
        plans[name] = controller.plan_
    assert not np.allclose(plans["open"], plans["tube"])


def test_feedback_needs_an_ancillary_lqr_a_tube_rollout_and_a_nominal() -> None:
    with pytest.raises(TypeError, match="feedback must be an AncillaryLQR"):
        _controller(Recorded(), "lqr")  # type: ignore[arg-type]

    class PlainRollout:
        horizon, nx, nu, noise_model = 9, 2, 1, "clipped"

        def __call__(self, x0, params, blocks, noise=None):
            return np.zeros((blocks.shape[0], x0.shape[0]))

    model = Pendulum()
    with pytest.raises(TypeError, match="predicts in closed loop"):
        RS3Controller(
            model,
            QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0]),
            OpenLoopPolicy(2, 1, 9),
            TruncatedGaussian(np.zeros(9), np.ones(9), -np.ones(9), np.ones(9)),
            Exponential(0.5),
            CVaR(0.5),
            ControlNoise([1.0], model.nominal_parameters),
            rollout=PlainRollout(),
            feedback=AncillaryLQR(),
        )

    class NoNominal(ScenarioSource):
        def sample(self, state, n_scenarios, horizon, *, rng, n_candidates=None):
            return Scenarios(
                np.tile(state, (n_scenarios, 1)),
                np.tile(model.nominal_parameters, (n_scenarios, 1)),
                np.zeros((n_scenarios, horizon, 1)),
            )

    controller = _controller(NoNominal(), AncillaryLQR())
    with pytest.raises(NotImplementedError, match="nominal"):
        controller.act(np.array([np.pi, 0.0]))


def test_a_tail_of_fewer_than_two_scenarios_warns() -> None:
    model = Pendulum()

    def build(m: int, level: float | None = None) -> None:
        quadratic = QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0])
        cost = ConstrainedCost(quadratic, discs=[[1.0, 0.0, 0.2]], weight=1.0)
        RS3Controller(
            model,
            quadratic if level is None else cost,
            OpenLoopPolicy(2, 1, 4),
            TruncatedGaussian(np.zeros(4), np.ones(4), -np.ones(4), np.ones(4)),
            Exponential(0.5),
            CVaR(0.9) if level is None else CVaR(0.5),
            ControlNoise([1.0], model.nominal_parameters),
            RS3Config(n_scenarios=m),
            constraint=None if level is None else RiskConstraint(level=level),
        )

    with pytest.warns(TailWarning, match=r"CVaR\(0.9\) over n_scenarios=8 .* n_scenarios >= 20"):
        build(8)
    with pytest.warns(TailWarning, match=r"constraint's CVaR\(0.95\) over n_scenarios=16"):
        build(16, 0.95)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", TailWarning)
        build(20)
        build(64, 0.9)
