"""The tasks where risk matters: seeded plants from the prior, collision and arrival counts."""

from dataclasses import replace

import numpy as np
import pytest

from rs3kit.experiments.risk_tasks import GAP, plant_parameters, run_risk_task

TINY = replace(GAP, steps=12, horizon=8, n_samples=32, n_scenarios=4, first_iterations=4)


def test_the_plant_parameters_are_a_seeded_draw_from_the_prior() -> None:
    a, b, c = plant_parameters(GAP, 7), plant_parameters(GAP, 7), plant_parameters(GAP, 8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    np.testing.assert_array_equal(a[[1, 2]], [1.0, 0.0])  # no spread on these
    draws = np.array([plant_parameters(GAP, s) for s in range(4000)])
    np.testing.assert_allclose(draws.std(axis=0), GAP.parameter_std, atol=0.01)
    np.testing.assert_allclose(draws.mean(axis=0), [1.0, 1.0, 0.0, 0.0], atol=0.01)


def test_episodes_repeat_from_their_seeds_and_count_collisions() -> None:
    first = run_risk_task(TINY, "RS3", episodes=2, seed=11)
    again = run_risk_task(TINY, "RS3", episodes=2, seed=11)
    np.testing.assert_array_equal(first.costs, again.costs)
    assert first.costs.shape == first.collided.shape == first.smoothness.shape == (2,)
    assert (first.smoothness >= 0).all()
    # An obstacle over the start: every episode collides; none: no episode does.
    trapped = run_risk_task(replace(TINY, obstacles=((0.0, 0.0, 0.5),)), "MPPI", episodes=2)
    assert trapped.collision_rate == 1.0
    free = run_risk_task(replace(TINY, obstacles=()), "MPPI", episodes=2)
    assert free.collision_rate == 0.0
    assert free.arrival_rate == 0.0  # 12 steps at 1 m/s cannot cover 4 m
    with pytest.raises(ValueError, match="method must be"):
        run_risk_task(TINY, "CEM")
