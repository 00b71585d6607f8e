"""The planar quadrotor against closed-form motions; ConstrainedCost against hand sums."""

import numpy as np
import pytest

from rs3kit.compile import compile_rollout
from rs3kit.costs import ConstrainedCost, QuadraticCost
from rs3kit.systems import PlanarQuadrotor
from rs3kit.testing import check_dynamics


def test_the_planar_quadrotor_keeps_the_dynamics_contract() -> None:
    check_dynamics(PlanarQuadrotor(), rng=np.random.default_rng(0))
    check_dynamics(PlanarQuadrotor(mass=1.3, wind=0.4), rng=np.random.default_rng(1))


def test_level_flight_under_constant_thrust_and_wind_is_a_parabola() -> None:
    # theta stays 0 with equal thrusts: x'' = w / m, z'' = (f1 + f2) / m - g exactly.
    mass, wind, thrust = 1.2, 0.3, 6.5
    model = PlanarQuadrotor(mass=mass, wind=wind)
    state = np.array([0.0, 1.0, 0.0, 0.5, 0.0, 0.0])
    steps = 20
    for _ in range(steps):
        state = model.step(state, np.array([thrust, thrust]))
    t = steps * model.dt
    ax, az = wind / mass, 2 * thrust / mass - 9.81
    exact = [0.5 * t + 0.5 * ax * t**2, 1.0 + 0.5 * az * t**2, 0.0, 0.5 + ax * t, az * t, 0.0]
    np.testing.assert_allclose(state, exact, atol=1e-12)


def test_a_thrust_difference_spins_it_at_the_closed_form_rate() -> None:
    # In free fall (zero gravity) with a thrust difference the roll rate grows as a (f1 - f2) / J.
    model = PlanarQuadrotor(gravity=0.0, inertia=0.05, arm=0.2)
    state = model.step(np.zeros(6), np.array([0.5, 0.0]))
    assert state[5] == pytest.approx(0.2 * 0.5 / 0.05 * model.dt, rel=1e-12)
    assert model.uncertain_parameters == ("mass", "wind")
    np.testing.assert_array_equal(model.control_lower, [0.0, 0.0])
    with pytest.raises(ValueError, match="mass"):
        PlanarQuadrotor(mass=0.0)


def _hand(cost: ConstrainedCost, x: np.ndarray) -> np.ndarray:
    values = [r - np.hypot(x[0] - c1, x[1] - c2) for c1, c2, r in cost.discs]
    values += [x[0] - 1.0, -1.0 - x[0], x[3] - 2.0]  # bounds {0: (-1, 1), 3: (-inf, 2)}
    return np.array(values)


def test_constrained_cost_declares_penalises_and_rolls_out_its_constraints() -> None:
    base = QuadraticCost([1.0, 1.0, 0.1, 0.1, 0.1, 0.01], [0.01, 0.01], [3.0, 1.0, 0, 0, 0, 0])
    cost = ConstrainedCost(
        base,
        discs=[[1.5, 1.0, 0.3], [1.5, 0.2, 0.2]],
        bounds={0: (-1.0, 1.0), 3: (-np.inf, 2.0)},
        weight=50.0,
        margin=0.05,
    )
    assert cost.n_constraints == 5
    rng = np.random.default_rng(2)
    x = rng.normal(size=(7, 6)) + np.array([1.0, 0.8, 0, 1.5, 0, 0])
    u = rng.uniform(0, 8, size=(7, 2))
    hand = np.stack([_hand(cost, row) for row in x])
    np.testing.assert_allclose(cost.constraints(x, u), hand, atol=1e-12)
    penalty = 50.0 * (np.maximum(0.0, hand + 0.05) ** 2).sum(axis=1)
    np.testing.assert_allclose(cost.running(x, u), base.running(x, u) + penalty, rtol=1e-12)
    np.testing.assert_allclose(cost.terminal(x), base.terminal(x), rtol=1e-12)
    model, horizon = PlanarQuadrotor(), 12
    rollout = compile_rollout(model, cost, horizon)
    plans = rng.uniform(3.0, 7.0, size=(3, horizon, 2))
    x0 = np.array([[0.0, 1.0, 0.0, 1.5, 0.0, 0.0], [0.5, 0.6, 0.1, 1.0, 0.2, 0.0]])
    record = rollout.trajectories(x0, None, plans)
    worst = np.array(
        [
            [
                np.stack([_hand(cost, s) for s in record.states[n, m, 1:]]).max(axis=0)
                for m in range(2)
            ]
            for n in range(3)
        ]
    )
    np.testing.assert_allclose(record.violations, worst, atol=1e-12)
    assert cost.violated(np.array([[0.0, 1.0, 0, 0, 0, 0], [1.5, 1.0, 0, 0, 0, 0]]))
    assert not cost.violated(np.array([[0.0, 2.0, 0, 0, 0, 0]]))


def test_constrained_cost_arguments_are_checked() -> None:
    base = QuadraticCost([1.0, 1.0], [0.1], [0.0, 0.0])
    with pytest.raises(TypeError, match="base"):
        ConstrainedCost("cost")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="radii"):
        ConstrainedCost(base, discs=[[0.0, 0.0, -1.0]])
    with pytest.raises(ValueError, match="lower < upper"):
        ConstrainedCost(base, bounds={0: (1.0, -1.0)})
    with pytest.raises(ValueError, match="margin"):
        ConstrainedCost(base, margin=-0.1)
    assert ConstrainedCost(base).n_constraints == 0
