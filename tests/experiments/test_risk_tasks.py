"""The tasks where risk matters: seeded plants, violation and success counts, the five methods."""

import json
from dataclasses import replace

import numpy as np
import pytest

from rs3kit.experiments.risk_tasks import (
    BELIEF_METHODS,
    RISK_METHODS,
    RISK_TASKS,
    equal_budget_start,
    load_risk_result,
    plant_parameters,
    recommended_scenarios,
    risk_controller,
    run_risk_method,
    run_risk_task,
    save_risk_result,
    summarise_risk_result,
)
from rs3kit.policies import OpenLoopPolicy, SplinePolicy
from rs3kit.risk import CVaR, Expectation
from rs3kit.sampling import AdaptiveGaussian, ColoredGaussian, TruncatedGaussian
from rs3kit.scenarios import BeliefScenarios
from rs3kit.shape import Elite, Exponential

FIELD = RISK_TASKS["field"]
TINY = replace(FIELD, steps=12, horizon=8, n_samples=32, n_scenarios=4, first_iterations=4)


def test_the_plant_parameters_are_a_seeded_draw_from_the_prior() -> None:
    a, b, c = plant_parameters(FIELD, 7), plant_parameters(FIELD, 7), plant_parameters(FIELD, 8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    np.testing.assert_array_equal(a[[1, 2]], [1.0, 0.0])  # no spread on these
    draws = np.array([plant_parameters(FIELD, s) for s in range(4000)])
    np.testing.assert_allclose(draws.std(axis=0), FIELD.parameter_std, atol=0.01)
    np.testing.assert_allclose(draws.mean(axis=0), [1.0, 1.0, 0.0, 0.0], atol=0.01)
    # Positive parameters keep 5 % of their nominal value at least.
    heavy = replace(RISK_TASKS["track"], parameter_std=(0.0, 0.0, 1.0, 0.0))
    masses = np.array([plant_parameters(heavy, s)[2] for s in range(200)])
    assert masses.min() == pytest.approx(0.005)


def test_episodes_repeat_from_their_seeds_and_count_violations() -> None:
    first = run_risk_task(TINY, "RS3", episodes=2, seed=11)
    again = run_risk_task(TINY, "RS3", episodes=2, seed=11)
    np.testing.assert_array_equal(first.costs, again.costs)
    assert first.costs.shape == first.violated.shape == first.smoothness.shape == (2,)
    assert (first.smoothness >= 0).all()
    assert (first.step_time > 0).all()
    # A disc over the start: every episode violates; none: no episode does.
    trapped = run_risk_task(replace(TINY, discs=((0.0, 0.0, 0.5),)), "MPPI", episodes=2)
    assert trapped.violation_rate == 1.0
    free = run_risk_task(replace(TINY, discs=()), "MPPI", episodes=2)
    assert free.violation_rate == 0.0
    assert free.success_rate == 0.0  # 12 steps at 1 m/s cannot cover 4 m
    with pytest.raises(ValueError, match="method must be one of"):
        run_risk_task(TINY, "PPO")


def test_the_track_task_counts_a_wall_hit() -> None:
    track = RISK_TASKS["track"]
    cost = track.cost()
    assert cost.n_constraints == 2
    inside = np.zeros((3, 4))
    outside = inside.copy()
    outside[1, 0] = 1.7
    assert not cost.violated(inside)
    assert cost.violated(outside)
    upright = np.array([0.3, 0.0, 2 * np.pi + 0.1, 0.0])
    assert track.succeeded(upright)
    assert not track.succeeded(np.array([0.0, 0.0, np.pi, 0.0]))


@pytest.mark.parametrize("name", sorted(RISK_TASKS))
def test_every_method_is_the_composition_it_names(name: str) -> None:
    task = RISK_TASKS[name]
    budgets = {}
    for method in RISK_METHODS:
        controller = risk_controller(task, method)
        search = controller.config.search
        m = controller.config.n_scenarios
        budgets[method] = sum(search.sample_counts) * m * task.horizon
        kinds = (type(controller.risk), type(controller.shape), type(controller.distribution_))
        belief = isinstance(controller.scenarios, BeliefScenarios)
        assert belief == (method in BELIEF_METHODS), method
        expected = recommended_scenarios(task) if method in ("RS3", "RS3-A") else task.n_scenarios
        assert m == expected, method
        if method in ("RS3", "RS3-P", "RS3-C", "RS3-S", "RS3-A"):
            assert kinds == (CVaR, Exponential, TruncatedGaussian)
            assert controller.risk.gamma == task.gamma
            assert (controller.constraint is not None) == (method in ("RS3", "RS3-C"))
            policy = SplinePolicy if method == "RS3-S" else OpenLoopPolicy
            assert type(controller.policy) is policy
        elif method in ("MPPI", "MPPI-A"):
            assert kinds == (Expectation, Exponential, TruncatedGaussian)
        else:
            family = AdaptiveGaussian if method == "CEM" else ColoredGaussian
            assert kinds == (Expectation, Elite, family)
            assert search.update == "refit"
    assert risk_controller(task, "RS3-C").constraint.level == task.constraint_level
    recommended = risk_controller(task, "RS3").constraint
    assert recommended.level == task.recommended_level
    assert not recommended.adapt
    # An equal budget N x M x K x T: iCEM's decaying counts add up to N K (to one
    # sample), the recommended RS3's N M is the task's (to one candidate's M).
    reference = budgets["MPPI"]
    exact = [m for m in budgets if m not in ("iCEM", "RS3", "RS3-A")]
    assert all(budgets[m] == reference for m in exact)
    assert abs(budgets["iCEM"] - reference) <= task.n_scenarios * task.horizon
    for method in ("RS3", "RS3-A"):
        n, m = (
            getattr(risk_controller(task, method).config, k) for k in ("n_samples", "n_scenarios")
        )
        assert n * m <= task.n_samples * task.n_scenarios < (n + 1) * m, method


def test_the_recommended_scenarios_leave_five_candidates_per_plan_dimension() -> None:
    assert [recommended_scenarios(RISK_TASKS[n]) for n in ("field", "track", "quadrotor")] == [
        20,
        10,
        20,
    ]
    for task in RISK_TASKS.values():
        m = recommended_scenarios(task)
        n = task.n_samples * task.n_scenarios // m
        assert n >= 5 * task.horizon * task.model().nu


def test_the_belief_methods_learn_the_parameters_and_see_the_same_plants() -> None:
    quadrotor = RISK_TASKS["quadrotor"]
    tiny = replace(quadrotor, steps=15, n_samples=32, n_scenarios=8, first_iterations=4)
    result = run_risk_task(tiny, "MPPI-A", episodes=2, seed=31, record=True)
    assert result.belief_std.shape == (2, tiny.steps + 1, len(tiny.uncertain()))
    prior = np.asarray(tiny.parameter_std)[list(tiny.uncertain())]
    np.testing.assert_allclose(result.belief_std[:, 0], np.tile(prior, (2, 1)), rtol=0.15)
    assert (result.belief_std[:, -1] < 0.3 * prior).all()  # the mass and the wind, learned
    plain = run_risk_task(tiny, "MPPI", episodes=2, seed=31, record=True)
    assert plain.belief_std.shape == (0,)
    # The same plant noise: measured or not, the first applied control differs by the plan only.
    assert result.states.shape == plain.states.shape


def test_equal_budget_start_matches_the_sum() -> None:
    start = equal_budget_start(256, 4, 1.25, 52)
    counts = [max(int(np.ceil(start / 1.25**k - 1e-9)), 52) for k in range(4)]
    assert abs(sum(counts) - 1024) <= 1
    assert equal_budget_start(100, 3, 1.0, 2) == 100


def test_parallel_chunks_equal_one_process_and_the_store_round_trips(tmp_path) -> None:
    one = run_risk_method(TINY, "MPPI", episodes=3, seed=20, workers=1)
    two = run_risk_method(TINY, "MPPI", episodes=3, seed=20, workers=2)
    np.testing.assert_array_equal(one.costs, two.costs)
    np.testing.assert_array_equal(one.states, two.states)
    assert one.states.shape == (3, TINY.steps + 1, 3)
    path = save_risk_result(tmp_path / "MPPI.npz", one, TINY, seed=20)
    loaded = load_risk_result(path, TINY, episodes=3, seed=20)
    assert loaded is not None
    np.testing.assert_array_equal(loaded.costs, one.costs)
    assert load_risk_result(path, TINY, episodes=4, seed=20) is None  # other settings
    assert load_risk_result(path, replace(TINY, kappa=0.5), episodes=3, seed=20) is None
    summary = summarise_risk_result(one)
    assert summary["mean"] == pytest.approx(one.costs.mean())
    assert summary["cvar"] == pytest.approx(float(CVaR(0.9)(one.costs[None])[0]))
    low, high = summary["mean_ci"]
    assert low <= summary["mean"] <= high
    json.dumps(summary)  # plain values
