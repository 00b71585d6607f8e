"""``ActInfo.risk``: the risk of a fresh rollout of the plan, out of sample or in sample.

:class:`~rs3kit.ActInfo` documents ``risk`` as the risk of the plan on
``evaluation_scenarios`` fresh scenarios drawn after the search, or, with
``evaluation_scenarios=0``, on the last iteration's. The plan is the controller's ``plan_`` (the
Polyak-averaged mean, whose first block is the control it returns). Here a
scenario source records the initial states, parameters and weights it draws
(and, on the numpy path, the noise), a spy records the noise the compiled
kernel draws, and the test rolls the plan out again with the pendulum's
equations and the appendix cost written out in Python, then applies the risk
measure by a sorted scan (``tests/test_statistics_reference.py``): a constant,
the best candidate's risk, another iteration's scenarios or another
candidate's costs would not match.
"""

from __future__ import annotations

import math
import statistics
import time

import casadi as ca
import numpy as np
import pytest

from rs3kit import (
    CVaR,
    Expectation,
    Exponential,
    OpenLoopPolicy,
    RiskConstraint,
    RS3Config,
    RS3Controller,
    TruncatedGaussian,
    WorstCase,
)
from rs3kit.costs import QuadraticCost
from rs3kit.scenarios import GaussianNoiseScenarios, Scenarios
from rs3kit.systems import Pendulum
from tests.test_statistics_reference import (
    reference_cvar,
    reference_mean,
    reference_wrap,
)

HORIZON, SCENARIOS, Q, R = 8, 20, (3.0, 0.01), 0.01


class RecordingScenarios(GaussianNoiseScenarios):
    """Scenarios near the state, with uncertain masses and (optionally) unequal weights.

    Every draw is recorded, so that a test can score a plan on the same scenarios.
    """

    def __init__(self, std: float, *, weighted: bool) -> None:
        self.std = np.array([std])
        self.noise_model = "clipped"
        self.weighted = weighted
        self.initial: list[tuple[np.ndarray, np.ndarray, np.ndarray | None]] = []
        self.noise: list[np.ndarray] = []

    def sample_initial(self, state, n_scenarios, *, rng):
        x0 = np.asarray(state)[None, :] + 0.05 * rng.standard_normal((n_scenarios, 2))
        params = np.tile([10.0, 1.0, 1.0], (n_scenarios, 1))
        params[:, 1] = rng.uniform(0.6, 1.4, n_scenarios)  # the mass
        weights = rng.dirichlet(np.ones(n_scenarios)) if self.weighted else None
        self.initial.append((x0.copy(), params.copy(), None if weights is None else weights.copy()))
        return x0, params, weights

    def sample(self, state, n_scenarios, horizon, *, rng, n_candidates=None) -> Scenarios:
        drawn = super().sample(state, n_scenarios, horizon, rng=rng, n_candidates=n_candidates)
        self.noise.append(np.array(drawn.noise, copy=True))
        return drawn


class KernelSpy:
    """Stands in for the controller's compiled iteration and keeps the noise of each draw."""

    def __init__(self, kernel) -> None:
        self.kernel = kernel
        self.noise: list[np.ndarray] = []

    def __call__(self, *args, **kwargs):
        result = self.kernel(*args, **kwargs)
        noise = result.noise if result.noise.ndim == 3 else result.noise[0]
        self.noise.append(np.array(noise, copy=True))
        return result

    def __getattr__(self, name: str):
        return getattr(self.kernel, name)


class SpeedAndTorqueLimit(QuadraticCost):
    """The appendix cost with two constraints: ``theta_dot <= 1.5`` and ``u <= 3``."""

    n_constraints = 2

    def symbolic_constraints(self, x: ca.SX, u: ca.SX) -> ca.SX:
        return ca.vertcat(x[1] - 1.5, u[0] - 3.0)


def _controller(risk, source, *, constraint=None, **settings) -> RS3Controller:
    model = Pendulum()
    kind = QuadraticCost if constraint is None else SpeedAndTorqueLimit
    config = RS3Config(
        n_samples=32,
        n_scenarios=SCENARIOS,
        n_iterations=3,
        first_iterations=5,
        seed=3,
        **settings,
    )
    return RS3Controller(
        model,
        kind(list(Q), [R], [0.0, 0.0], angles=(0,)),
        OpenLoopPolicy(2, 1, HORIZON),
        TruncatedGaussian(
            np.zeros(HORIZON),
            np.full(HORIZON, 4.0),
            np.full(HORIZON, -10.0),
            np.full(HORIZON, 10.0),
        ),
        Exponential(1.0),
        risk,
        source,
        config,
        constraint=constraint,
    )


def _plan_costs(plan: np.ndarray, x0: np.ndarray, params: np.ndarray, noise: np.ndarray) -> list:
    """The plan rolled out in every scenario, in plain Python: ``sum_t l(x_t, u_t) + g(x_T)``."""
    return _rollout(plan, x0, params, noise)[0]


def _rollout(plan: np.ndarray, x0: np.ndarray, params: np.ndarray, noise: np.ndarray) -> tuple:
    """Costs, and the worst of ``theta_dot - 1.5`` and ``u - 3`` along each trajectory.

    A constraint pairs the state reached with the control that reached it.
    """
    costs, worst = [], []
    for m in range(x0.shape[0]):
        g, mass, length = params[m].tolist()
        theta, speed = x0[m].tolist()
        parts, violations = [], []
        for t in range(HORIZON):
            u = min(max(float(plan[t]) + float(noise[m, t, 0]), -10.0), 10.0)  # clip(u + w)
            parts.append(Q[0] * reference_wrap(theta) ** 2 + Q[1] * speed**2 + R * u * u)
            accel = 3 * g / (2 * length) * math.sin(theta) + 3.0 / (mass * length**2) * u
            speed += accel * 0.05  # semi-implicit Euler: the speed first,
            theta += speed * 0.05  # then the angle with the new speed
            violations.append(max(speed - 1.5, u - 3.0))
        parts.append(Q[0] * reference_wrap(theta) ** 2 + Q[1] * speed**2)
        costs.append(math.fsum(parts))
        worst.append(max(violations))
    return costs, worst


def _risk(name: str, costs: list, weights) -> float:
    if name == "cvar":
        return reference_cvar(costs, 0.8, weights)
    if name == "mean":
        return reference_mean(costs, weights)
    support = (
        costs if weights is None else [c for c, w in zip(costs, weights, strict=True) if w > 0]
    )
    return max(support)


MEASURES = {"cvar": CVaR(0.8), "mean": Expectation(), "worst": WorstCase()}


@pytest.mark.parametrize("kernel", [True, False], ids=["kernel", "numpy"])
@pytest.mark.parametrize("weighted", [False, True], ids=["uniform", "weighted"])
@pytest.mark.parametrize("measure", list(MEASURES))
def test_in_sample_the_risk_is_the_measure_of_the_plan_rolled_out_on_the_last_scenarios(
    kernel: bool, weighted: bool, measure: str
) -> None:
    source = RecordingScenarios(1.5, weighted=weighted)
    seen: list = []
    controller = _controller(
        MEASURES[measure], source, kernel_sampling=kernel, polyak_from=0.4, evaluation_scenarios=0
    )
    controller.callback = seen.append
    assert (controller._kernel is not None) == kernel
    spy = None
    if kernel:
        spy = controller._kernel = KernelSpy(controller._kernel)
    state = np.array([np.pi, 0.0])
    for solve, iterations in enumerate((5, 3)):  # the cold first solve, then a warm one
        before = len(source.initial)
        seen.clear()
        control, info = controller.act(state)
        assert info.solved
        assert info.iterations == iterations == len(source.initial) - before == len(seen)
        plan = controller.plan_.copy()
        assert control.tolist() == plan[:1].tolist()  # the plan is what is applied
        x0, params, weights = source.initial[-1]  # the last iteration's scenarios
        noise = spy.noise[-1] if spy is not None else source.noise[-1]
        assert noise.shape == (SCENARIOS, HORIZON, 1)
        expected = _risk(measure, _plan_costs(plan, x0, params, noise), weights)
        assert info.risk == pytest.approx(expected, rel=1e-9), solve
        # It is the averaged plan's: the last iterate's mean scores otherwise.
        last = seen[-1].distribution.mean
        other = _risk(measure, _plan_costs(last, x0, params, noise), weights)
        assert not np.allclose(last, plan)
        assert other != pytest.approx(info.risk, rel=1e-9)
        # And these scenarios' risk: the first iteration's scenarios score the plan otherwise.
        first_x0, first_params, first_weights = source.initial[before]
        first_noise = spy.noise[before] if spy is not None else source.noise[before]
        earlier = _risk(
            measure, _plan_costs(plan, first_x0, first_params, first_noise), first_weights
        )
        assert earlier != pytest.approx(info.risk, rel=1e-9)
        state = np.array([np.pi - 0.3 * (solve + 1), 0.5])


@pytest.mark.parametrize("kernel", [True, False], ids=["kernel", "numpy"])
@pytest.mark.parametrize("weighted", [False, True], ids=["uniform", "weighted"])
def test_the_risk_is_measured_on_fresh_scenarios_drawn_after_the_search(
    kernel: bool, weighted: bool
) -> None:
    source = RecordingScenarios(1.5, weighted=weighted)
    controller = _controller(CVaR(0.8), source, kernel_sampling=kernel, evaluation_scenarios=40)
    state = np.array([np.pi, 0.0])
    for iterations in (5, 3):
        before = len(source.initial)
        _, info = controller.act(state)
        assert info.iterations == iterations
        assert len(source.initial) - before == iterations + 1  # the search's, then the fresh
        x0, params, weights = source.initial[-1]
        noise = source.noise[-1]
        assert x0.shape == (40, 2)
        assert noise.shape == (40, HORIZON, 1)
        plan = controller.plan_
        expected = reference_cvar(_plan_costs(plan, x0, params, noise), 0.8, weights)
        assert info.risk == pytest.approx(expected, rel=1e-9)
        last_x0, _last_params, _last_weights = source.initial[-2]  # the last iteration's
        assert last_x0.shape == (SCENARIOS, 2)
        state = np.array([np.pi - 0.3, 0.5])


@pytest.mark.parametrize("kernel", [True, False], ids=["kernel", "numpy"])
def test_the_fresh_scenarios_leave_the_search_as_it_was(kernel: bool) -> None:
    plans = []
    for count in (0, 64):
        source = RecordingScenarios(1.5, weighted=False)
        controller = _controller(
            CVaR(0.8), source, kernel_sampling=kernel, evaluation_scenarios=count
        )
        state, plan = np.array([np.pi, 0.0]), []
        for _ in range(3):
            control, _ = controller.act(state)
            plan.append(controller.plan_.copy())
            state = Pendulum().step(state, control)
        plans.append(np.array(plan))
    assert np.array_equal(plans[0], plans[1])  # their own generator: the same search


def test_without_common_random_numbers_the_plan_is_scored_on_the_first_candidates_noise() -> None:
    source = RecordingScenarios(1.5, weighted=True)
    controller = _controller(
        CVaR(0.8),
        source,
        kernel_sampling=False,
        common_random_numbers=False,
        evaluation_scenarios=0,
    )
    _, info = controller.act(np.array([np.pi, 0.0]))
    x0, params, weights = source.initial[-1]
    noise = source.noise[-1]
    assert noise.shape == (32, SCENARIOS, HORIZON, 1)  # one per candidate
    expected = reference_cvar(_plan_costs(controller.plan_, x0, params, noise[0]), 0.8, weights)
    assert info.risk == pytest.approx(expected, rel=1e-9)
    other = reference_cvar(_plan_costs(controller.plan_, x0, params, noise[1]), 0.8, weights)
    assert other != pytest.approx(expected, rel=1e-9)


def test_a_stored_plan_step_reports_no_risk() -> None:
    source = RecordingScenarios(1.0, weighted=False)
    controller = _controller(CVaR(0.8), source, steps_per_solve=2)
    _, first = controller.act(np.array([np.pi, 0.0]))
    _, second = controller.act(np.array([np.pi, 0.0]))
    assert first.solved
    assert np.isfinite(first.risk)
    assert not second.solved
    assert math.isnan(second.risk)
    assert second.iterations == 0


class RolloutSpy:
    """Stands in for the controller's rollout and keeps every batch of costs it returns."""

    def __init__(self, rollout) -> None:
        self.rollout = rollout
        self.costs: list[np.ndarray] = []

    def __call__(self, *args, **kwargs):
        costs = self.rollout(*args, **kwargs)
        self.costs.append(np.array(costs, copy=True))
        return costs

    def __getattr__(self, name: str):
        return getattr(self.rollout, name)


@pytest.mark.parametrize("kernel", [True, False], ids=["kernel", "numpy"])
def test_the_search_weighs_each_candidate_by_the_measure_of_its_costs(kernel: bool) -> None:
    source = RecordingScenarios(1.5, weighted=True)
    seen: list = []
    controller = _controller(CVaR(0.8), source, kernel_sampling=kernel)
    controller.callback = seen.append
    candidates: list[np.ndarray] = []  # (N, M) costs of every iteration
    if kernel:

        class Costs(KernelSpy):
            def __call__(self, *args, **kwargs):
                result = super().__call__(*args, **kwargs)
                candidates.append(np.array(result.costs, copy=True))
                return result

        controller._kernel = Costs(controller._kernel)
    else:
        spy = controller.rollout = RolloutSpy(controller.rollout)
    controller.act(np.array([np.pi, 0.0]))
    if not kernel:
        candidates = spy.costs[:-1]  # the last call scores the plan, on fresh scenarios
        assert spy.costs[-1].shape == (1, controller.config.evaluation_scenarios)
    assert len(candidates) == len(seen) == 5
    searched = source.initial[:-1]  # the last draw: the fresh scenarios of the plan's risk
    for costs, (_, _, weights), iteration in zip(candidates, searched, seen, strict=True):
        assert costs.shape == (32, SCENARIOS)
        risks = [reference_cvar(row.tolist(), 0.8, weights) for row in costs]
        assert iteration.best_risk == pytest.approx(min(risks), rel=1e-12)
        assert iteration.worst_risk == pytest.approx(max(risks), rel=1e-12)
        assert iteration.median_risk == pytest.approx(statistics.median(risks), rel=1e-12)


def test_the_solve_time_is_the_wall_time_of_the_call() -> None:
    controller = _controller(CVaR(0.8), RecordingScenarios(1.0, weighted=False))
    for _ in range(3):
        start = time.perf_counter()
        _, info = controller.act(np.array([np.pi, 0.0]))
        around = time.perf_counter() - start
        assert 0.0 < info.solve_time <= around


@pytest.mark.parametrize("evaluation", [0, 48], ids=["in-sample", "fresh"])
@pytest.mark.parametrize("kernel", [True, False], ids=["kernel", "numpy"])
@pytest.mark.parametrize("weighted", [False, True], ids=["uniform", "weighted"])
def test_the_violation_risk_and_multiplier_are_the_plans_on_the_scored_scenarios(
    kernel: bool, weighted: bool, evaluation: int
) -> None:
    source = RecordingScenarios(1.5, weighted=weighted)
    constraint = RiskConstraint(level=0.7, penalty=50.0, multiplier=0.5)
    controller = _controller(
        CVaR(0.8),
        source,
        constraint=constraint,
        kernel_sampling=kernel,
        evaluation_scenarios=evaluation,
    )
    assert (controller._kernel is not None) == kernel
    spy = None
    if kernel:
        spy = controller._kernel = KernelSpy(controller._kernel)
    # Spinning at 4 rad/s: no torque brings the speed under 1.5 in one step (violated).
    multiplier, state, grew = 0.5, np.array([np.pi, 4.0]), False
    for solve in range(3):
        _, info = controller.act(state)
        x0, params, weights = source.initial[-1]
        noise = spy.noise[-1] if spy is not None and not evaluation else source.noise[-1]
        assert x0.shape[0] == noise.shape[0] == (evaluation or SCENARIOS)
        costs, worst = _rollout(controller.plan_, x0, params, noise)
        h = reference_cvar(worst, 0.7, weights)
        assert info.violation_risk == pytest.approx(h, rel=1e-9, abs=1e-12), solve
        assert info.risk == pytest.approx(reference_cvar(costs, 0.8, weights), rel=1e-9)
        multiplier = max(0.0, multiplier + 50.0 * h)  # the augmented Lagrangian's update
        assert info.multiplier == pytest.approx(multiplier, rel=1e-9, abs=1e-12), solve
        grew |= h > 0
        state = np.array([np.pi - 0.4 * (solve + 1), 4.0])
    assert grew  # the constraint was active: the update's sign mattered
