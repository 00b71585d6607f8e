"""SymbolicDynamics: discretisation orders, shapes and validation."""

import casadi as ca
import numpy as np
import pytest

from rs3kit import ShapeError
from rs3kit.dynamics import SymbolicDynamics
from rs3kit.systems import Pendulum


class Oscillator(SymbolicDynamics):
    """x'' = -k x + u: a linear test model."""

    def __init__(self, integrator="rk4", substeps=1, dt=0.5):
        super().__init__(
            state_names=("q", "v"),
            control_names=("u",),
            parameters={"k": 4.0},
            dt=dt,
            integrator=integrator,
            substeps=substeps,
            velocity_states=(1,),
        )

    def equations(self, x, u, p):
        return ca.vertcat(x[1], -p[0] * x[0] + u[0])


def _exact(x0: np.ndarray, t: float, k: float = 4.0) -> np.ndarray:
    w = np.sqrt(k)
    q = x0[0] * np.cos(w * t) + x0[1] / w * np.sin(w * t)
    v = -x0[0] * w * np.sin(w * t) + x0[1] * np.cos(w * t)
    return np.array([q, v])


@pytest.mark.parametrize(
    ("integrator", "order"), [("euler", 1), ("semi_implicit_euler", 1), ("rk4", 4)]
)
def test_convergence_order(integrator: str, order: int) -> None:
    x0 = np.array([1.0, 0.5])
    errors = []
    for substeps in (8, 16, 32, 64):
        model = Oscillator(integrator, substeps)
        errors.append(np.abs(model.step(x0, np.zeros(1)) - _exact(x0, 0.5)).max())
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(rates, order, atol=0.15)


def test_rk4_on_the_pendulum_against_a_fine_reference() -> None:
    x0 = np.array([[2.5, -1.0], [0.3, 4.0]])
    u = np.array([[1.5], [-3.0]])
    reference = Pendulum(integrator="rk4", substeps=512).step(x0, u)
    errors = [
        np.abs(Pendulum(integrator="rk4", substeps=s).step(x0, u) - reference).max()
        for s in (2, 4, 8)
    ]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(rates, 4.0, atol=0.3)


def test_step_broadcasts_and_validates() -> None:
    model = Oscillator()
    x = np.random.default_rng(0).normal(size=(3, 5, 2))
    assert model.step(x, np.zeros(1)).shape == (3, 5, 2)
    assert model.step(x[0, 0], np.zeros((4, 1))).shape == (4, 2)
    assert model.step(x, np.zeros(1), np.full((3, 1, 1), 2.0)).shape == (3, 5, 2)
    with pytest.raises(ShapeError, match="do not broadcast"):
        model.step(x, np.zeros((4, 1)))
    with pytest.raises(ShapeError, match=r"\(\.\.\., 2\)"):
        model.step(np.zeros(3), np.zeros(1))
    with pytest.raises(ShapeError, match=r"\(\.\.\., 1\)"):
        model.step(np.zeros(2), 0.0)
    with pytest.raises(ValueError, match="finite"):
        model.step(np.array([np.inf, 0.0]), np.zeros(1))


def test_bad_models_are_rejected() -> None:
    class WrongSize(Oscillator):
        def equations(self, x, u, p):
            return x[0]

    with pytest.raises(ShapeError, match="SX column of 2"):
        WrongSize().step(np.zeros(2), np.zeros(1))
    with pytest.raises(ValueError, match="velocity_states"):
        SymbolicDynamics.__init__(
            Oscillator.__new__(Oscillator),
            state_names=("q", "v"),
            control_names=("u",),
            parameters={},
            dt=0.1,
            integrator="semi_implicit_euler",
        )
    with pytest.raises(ValueError, match="integrator"):
        Oscillator(integrator="midpoint")
    with pytest.raises(ValueError, match="dt"):
        Oscillator(dt=0.0)
    with pytest.raises(ValueError, match="unique"):
        SymbolicDynamics.__init__(
            Oscillator.__new__(Oscillator),
            state_names=("q", "q"),
            control_names=("u",),
            parameters={},
            dt=0.1,
        )


def test_parameter_lookup() -> None:
    model = Pendulum()
    assert model.parameter_names == ("g", "m", "l")
    assert model.parameter_index("m") == 1
    with pytest.raises(KeyError, match="no parameter 'mass'"):
        model.parameter_index("mass")


class _ListEquations(SymbolicDynamics):
    """x1' = x2, x2' = u, written as a list of expressions."""

    def __init__(self) -> None:
        super().__init__(
            state_names=("q", "v"), control_names=("u",), parameters={}, dt=0.1, time="discrete"
        )

    def equations(self, x, u, p):
        return [x[0] + 0.1 * x[1], x[1] + 0.1 * u[0]]


def test_equations_may_return_a_list_of_expressions() -> None:
    np.testing.assert_allclose(
        _ListEquations().step(np.array([1.0, 2.0]), np.array([3.0])), [1.2, 2.3]
    )
