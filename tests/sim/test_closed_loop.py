"""Closed-loop simulation records and Monte-Carlo evaluation."""

import numpy as np
import pytest

from rs3kit.costs import QuadraticCost
from rs3kit.risk import CVaR, VaR
from rs3kit.sim import Trajectory, evaluate, simulate
from rs3kit.systems import DoubleIntegrator


class Constant:
    """A controller that always returns the same control."""

    def __init__(self, u):
        self.u = np.asarray(u, dtype=float)
        self.resets = []

    def reset(self, seed=None):
        self.resets.append(seed)

    def act(self, state):
        return self.u, None


def test_simulate_records_the_episode_and_its_cost(tmp_path) -> None:
    model = DoubleIntegrator(dim=1, dt=0.5, max_force=1.0)
    cost = QuadraticCost([1.0, 0.0], [2.0], [0.0, 0.0], Qf=[3.0, 0.0])
    controller = Constant([5.0])  # clipped to 1 by the plant
    trajectory = simulate(
        model, controller, cost, np.array([0.0, 0.0]), 3, rng=np.random.default_rng(0), seed=4
    )
    assert controller.resets == [4]
    np.testing.assert_array_equal(trajectory.controls, np.ones((3, 1)))
    positions = np.array([0.0, 0.125, 0.5, 1.125])  # p = t^2 / 2 under unit force
    np.testing.assert_allclose(trajectory.states[:, 0], positions)
    running = positions[:3] ** 2 + 2.0
    np.testing.assert_allclose(trajectory.running_costs, running)
    assert trajectory.total_cost == pytest.approx(running.sum() + 3 * positions[3] ** 2)
    trajectory.save(tmp_path / "episode.npz")
    loaded = Trajectory.load(tmp_path / "episode.npz")
    np.testing.assert_array_equal(loaded.states, trajectory.states)
    assert loaded.total_cost == trajectory.total_cost


def test_control_noise_is_seeded() -> None:
    model = DoubleIntegrator(dim=1)
    cost = QuadraticCost([1.0, 1.0], [1.0], [0.0, 0.0])

    def run(seed):
        return simulate(
            model,
            Constant([0.0]),
            cost,
            np.zeros(2),
            5,
            rng=np.random.default_rng(seed),
            control_noise=[0.5],
        )

    np.testing.assert_array_equal(run(1).controls, run(1).controls)
    assert not np.array_equal(run(1).controls, run(2).controls)
    assert np.abs(run(1).controls).max() > 0


def test_evaluate_summarises_with_the_risk_measures() -> None:
    model = DoubleIntegrator(dim=1)
    cost = QuadraticCost([1.0, 1.0], [1.0], [0.0, 0.0])

    def episode(seed: int):
        return simulate(
            model,
            Constant([0.0]),
            cost,
            np.array([1.0, 0.0]),
            4,
            rng=np.random.default_rng(seed),
            control_noise=[1.0],
        )

    result = evaluate(episode, 12, seed=5)
    np.testing.assert_array_equal(result.seeds, np.arange(5, 17))
    costs = np.array([episode(s).total_cost for s in range(5, 17)])
    np.testing.assert_array_equal(result.costs, costs)
    assert result.mean == pytest.approx(costs.mean())
    assert result.var == VaR(0.9)(costs[None])[0]
    assert result.cvar == CVaR(0.9)(costs[None])[0]
    assert '"cvar"' in result.to_json()


def test_the_episode_cost_is_the_numeric_cost_of_the_trajectory() -> None:
    cost = QuadraticCost([1.0, 2.0], [3.0], [0.0, 0.0])
    assert float(cost.running([1.0, 2.0], [3.0])) == 1.0 + 8.0 + 27.0


class Timed:
    """A controller whose info reports a known solve time per call (none on every third)."""

    def __init__(self):
        self.calls = 0

    def reset(self, seed=None):
        self.calls = 0

    def act(self, state):
        self.calls += 1
        if self.calls % 3 == 0:
            return np.zeros(1), None
        return np.array([0.1 * self.calls]), type("Info", (), {"solve_time": 1e-3 * self.calls})()


def test_the_solve_times_and_planned_controls_are_the_controllers() -> None:
    model = DoubleIntegrator(dim=1)
    cost = QuadraticCost([1.0, 1.0], [1.0], [0.0, 0.0])
    trajectory = simulate(
        model, Timed(), cost, np.zeros(2), 7, rng=np.random.default_rng(0), control_noise=[0.5]
    )
    expected = [1e-3 * k if k % 3 else np.nan for k in range(1, 8)]
    np.testing.assert_array_equal(trajectory.solve_times, expected)
    planned = [0.1 * k if k % 3 else 0.0 for k in range(1, 8)]
    np.testing.assert_array_equal(trajectory.planned_controls[:, 0], planned)
    # The plant's noise is on top of the plan: the applied controls differ from it.
    assert np.abs(trajectory.controls[:, 0] - planned).min() > 0
