"""The unicycle against its closed-form arcs, and the obstacle cost against hand sums."""

import numpy as np
import pytest

from rs3kit.compile import compile_rollout
from rs3kit.costs import ObstacleCost
from rs3kit.policies import OpenLoopPolicy
from rs3kit.systems import Unicycle
from rs3kit.testing import check_dynamics


def test_the_unicycle_keeps_the_dynamics_contract() -> None:
    check_dynamics(Unicycle(), rng=np.random.default_rng(0))
    check_dynamics(Unicycle(speed_gain=0.8, drift_y=0.2), rng=np.random.default_rng(1))


@pytest.mark.parametrize(
    ("speed", "turn", "gains", "drift"),
    [
        (1.0, 0.0, (1.0, 1.0), (0.0, 0.0)),
        (0.8, 1.5, (1.0, 1.0), (0.0, 0.0)),
        (0.6, -1.0, (0.7, 1.3), (0.1, -0.2)),
    ],
)
def test_constant_controls_follow_the_closed_form_arc(speed, turn, gains, drift) -> None:
    model = Unicycle(speed_gain=gains[0], turn_gain=gains[1], drift_x=drift[0], drift_y=drift[1])
    state = np.array([0.3, -0.2, 0.4])
    steps = 30
    for _ in range(steps):
        state = model.step(state, np.array([speed, turn]))
    t = steps * model.dt
    v, w, heading = gains[0] * speed, gains[1] * turn, 0.4
    if w == 0.0:
        dx, dy = v * t * np.cos(heading), v * t * np.sin(heading)
    else:
        dx = v / w * (np.sin(heading + w * t) - np.sin(heading))
        dy = v / w * (np.cos(heading) - np.cos(heading + w * t))
    exact = np.array([0.3 + dx + drift[0] * t, -0.2 + dy + drift[1] * t, heading + w * t])
    np.testing.assert_allclose(state, exact, atol=1e-6)  # RK4 at dt = 0.1


def test_bounds_and_uncertain_parameters() -> None:
    model = Unicycle(max_speed=2.0, max_turn_rate=1.0)
    np.testing.assert_array_equal(model.control_lower, [-1.0, -1.0])
    np.testing.assert_array_equal(model.control_upper, [2.0, 1.0])
    assert model.uncertain_parameters == ("speed_gain", "drift_y")
    with pytest.raises(ValueError, match="speed_gain"):
        Unicycle(speed_gain=0.0)


def _hand_running(cost: ObstacleCost, x: np.ndarray, u: np.ndarray) -> float:
    p = x[:2]
    total = cost.goal_weight * float(np.sum((p - cost.goal) ** 2)) + float(
        np.sum(cost.control_weights * u**2)
    )
    for cx, cy, r in cost.obstacles:
        depth = max(0.0, r + cost.margin - float(np.hypot(p[0] - cx, p[1] - cy)))
        total += cost.collision_weight * depth**2
    return total


def test_the_compiled_rollout_sums_the_obstacle_cost_as_by_hand() -> None:
    model = Unicycle()
    cost = ObstacleCost([3.0, 0.0], [[1.5, 0.0, 0.5], [2.2, 0.8, 0.3]], nx=3, nu=2, margin=0.1)
    horizon = 25
    policy = OpenLoopPolicy(3, 2, horizon)
    plans = np.random.default_rng(0).uniform(-0.5, 1.0, (4, horizon * 2))
    plans[:, 1::2] *= 0.5  # gentle turns
    rollout = compile_rollout(model, cost, horizon, policy=policy)
    x0 = np.zeros(3)
    costs = rollout(x0[None], None, policy.blocks(plans), None)
    for n, plan in enumerate(plans):
        state, total = x0.copy(), 0.0
        for t in range(horizon):
            u = np.clip(plan[2 * t : 2 * t + 2], model.control_lower, model.control_upper)
            total += _hand_running(cost, state, u)
            state = model.step(state, u)
        total += cost.terminal_weight * float(np.sum((state[:2] - cost.goal) ** 2))
        assert costs[n, 0] == pytest.approx(total, rel=1e-9)
    # The collision test: straight through the first obstacle, and around it.
    through = np.column_stack([np.linspace(0, 3, 31), np.zeros(31), np.zeros(31)])
    around = np.column_stack([np.linspace(0, 3, 31), np.full(31, 1.5), np.zeros(31)])
    assert cost.collided(through)
    assert not cost.collided(around)
    np.testing.assert_allclose(cost.violation(through[15]), [0.5, 0.3 - np.hypot(0.7, 0.8)])


def test_obstacle_cost_arguments_are_checked() -> None:
    with pytest.raises(ValueError, match="radii must be positive"):
        ObstacleCost([0.0, 0.0], [[1.0, 1.0, 0.0]], nx=3, nu=2)
    with pytest.raises(ValueError, match="position"):
        ObstacleCost([0.0, 0.0], [], nx=3, nu=2, position=(0, 5))
    with pytest.raises(ValueError, match="margin"):
        ObstacleCost([0.0, 0.0], [], nx=3, nu=2, margin=-1.0)
    free = ObstacleCost([0.0, 0.0], [], nx=3, nu=2)
    assert not free.collided(np.zeros((3, 3)))
