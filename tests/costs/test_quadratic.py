"""QuadraticCost: values against numpy, angle wrapping, validation."""

import casadi as ca
import numpy as np
import pytest

from rs3kit import ShapeError
from rs3kit.costs import QuadraticCost, wrap_angle


def _evaluate(cost: QuadraticCost, x: np.ndarray, u: np.ndarray) -> tuple[float, float]:
    xs, us = ca.SX.sym("x", x.size), ca.SX.sym("u", u.size)
    running = ca.Function("l", [xs, us], [cost.symbolic_running(xs, us)])
    terminal = ca.Function("g", [xs], [cost.symbolic_terminal(xs)])
    return float(running(x, u)), float(terminal(x))


def test_values_with_wrapping() -> None:
    q = np.array([[3.0, 0.5], [0.5, 1.0]])
    cost = QuadraticCost(q, [0.2], [0.1, -1.0], Qf=[10.0, 1.0], angles=(0,))
    x, u = np.array([0.1 + 2 * np.pi + 0.3, 0.5]), np.array([2.0])
    error = np.array([0.3, 1.5])  # the angle error wraps from 2 pi + 0.3 to 0.3
    running, terminal = _evaluate(cost, x, u)
    assert running == pytest.approx(error @ q @ error + 0.2 * 4.0, rel=1e-12)
    assert terminal == pytest.approx(10 * 0.3**2 + 1.5**2, rel=1e-12)


@pytest.mark.parametrize("angle", [-7.0, -np.pi, -3.0, 0.0, 3.0, np.pi - 1e-9, 4.0, 100.0])
def test_wrap_angle(angle: float) -> None:
    a = ca.SX.sym("a")
    wrapped = float(ca.Function("w", [a], [wrap_angle(a)])(angle))
    assert -np.pi - 1e-12 <= wrapped < np.pi + 1e-12
    assert np.cos(wrapped) == pytest.approx(np.cos(angle), abs=1e-12)
    assert np.sin(wrapped) == pytest.approx(np.sin(angle), abs=1e-12)


def test_validation() -> None:
    with pytest.raises(ValueError, match="positive semi-definite"):
        QuadraticCost([1.0, -1.0], [1.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="symmetric"):
        QuadraticCost([[1.0, 1.0], [0.0, 1.0]], [1.0], [0.0, 0.0])
    with pytest.raises(ShapeError):
        QuadraticCost([1.0, 1.0, 1.0], [1.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="angles"):
        QuadraticCost([1.0, 1.0], [1.0], [0.0, 0.0], angles=(2,))
    cost = QuadraticCost([1.0, 1.0], [1.0], [0.0, 0.0])
    with pytest.raises(ShapeError, match="SX column of 2"):
        cost.symbolic_running(ca.SX.sym("x", 3), ca.SX.sym("u", 1))


def test_the_numeric_evaluation_is_the_symbolic_one() -> None:
    rng = np.random.default_rng(0)
    q = np.array([[3.0, 0.5, 0.0], [0.5, 1.0, 0.2], [0.0, 0.2, 2.0]])
    r = [[0.2, 0.05], [0.05, 0.1]]
    cost = QuadraticCost(q, r, [0.1, -1.0, 2.0], Qf=[10.0, 1.0, 0.5], angles=(0, 2))
    x = rng.normal(0.0, 6.0, size=(4, 5, 3))
    u = rng.normal(size=(4, 5, 2))
    running, terminal = cost.running(x, u), cost.terminal(x)
    assert running.shape == terminal.shape == (4, 5)
    for i in range(4):
        for j in range(5):
            reference = _evaluate(cost, x[i, j], u[i, j])
            assert running[i, j] == pytest.approx(reference[0], rel=1e-12)
            assert terminal[i, j] == pytest.approx(reference[1], rel=1e-12)
    # One state gives a 0-d array; the error is wrapped like wrap_angle.
    assert cost.running(x[0, 0], u[0, 0]).shape == ()
    error = cost.error(np.array([2 * np.pi + 0.4, 0.0, -2.0]))
    np.testing.assert_allclose(error, [0.3, 1.0, 2 * np.pi - 4.0], rtol=1e-12)


def test_a_symbolic_cost_is_evaluated_numerically_through_casadi() -> None:
    from rs3kit.costs import SymbolicCost

    class Cubic(SymbolicCost):
        def symbolic_running(self, x, u):
            return x[0] ** 3 + ca.sin(x[1]) * u[1]

        def symbolic_terminal(self, x):
            return ca.sumsqr(x)

    rng = np.random.default_rng(1)
    x, u = rng.normal(size=(6, 2)), rng.normal(size=(6, 2))
    cost = Cubic()
    expected = x[:, 0] ** 3 + np.sin(x[:, 1]) * u[:, 1]
    np.testing.assert_allclose(cost.running(x, u), expected, rtol=1e-12)
    np.testing.assert_allclose(cost.terminal(x), (x**2).sum(1), rtol=1e-12)
    assert cost.running(x[:0], u[:0]).shape == (0,)

    class Vector(Cubic):
        def symbolic_terminal(self, x):
            return x

    with pytest.raises(ShapeError, match=r"Vector\.symbolic_terminal must return a scalar"):
        Vector().terminal(x)


def test_a_numeric_cost_checks_its_shapes() -> None:
    from rs3kit.costs import Cost

    class PerRow(Cost):
        def _running(self, x, u):
            return (x**2).sum(1) + (u**2).sum(1)

        def _terminal(self, x):
            return x  # wrong: (B, nx)

    cost = PerRow()
    assert cost.running(np.ones((3, 2)), np.ones((3, 1))).tolist() == [3.0, 3.0, 3.0]
    with pytest.raises(ShapeError, match="same leading axes"):
        cost.running(np.ones((3, 2)), np.ones((4, 1)))
    with pytest.raises(ShapeError, match=r"PerRow._terminal returned shape \(3, 2\)"):
        cost.terminal(np.ones((3, 2)))
    with pytest.raises(ShapeError, match="scalar"):
        cost.running(1.0, np.ones(1))
    with pytest.raises(ShapeError, match="3 entries per row"):
        QuadraticCost([1.0, 1.0, 1.0], [1.0], [0.0, 0.0, 0.0]).running(np.ones(2), np.ones(1))
