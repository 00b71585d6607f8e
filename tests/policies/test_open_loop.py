"""OpenLoopPolicy: layout, act, the symbolic law in the compiled rollout, clipping."""

import casadi as ca
import numpy as np
import pytest

from rs3kit import ShapeError
from rs3kit.compile import compile_rollout
from rs3kit.costs import QuadraticCost
from rs3kit.policies import OpenLoopPolicy
from rs3kit.systems import DoubleIntegrator


def test_layout_and_act() -> None:
    policy = OpenLoopPolicy(nx=4, nu=2, horizon=3)
    assert policy.parameter_shape == (3, 2)
    assert policy.dim == 6
    assert policy.block_size == 2
    assert policy.time_indexed
    eta = np.arange(6.0)
    np.testing.assert_array_equal(policy.act(np.zeros(4), eta, 2), [4.0, 5.0])
    np.testing.assert_array_equal(policy.blocks(eta[None]), eta.reshape(1, 3, 2))
    with pytest.raises(ValueError, match="horizon"):
        policy.act(np.zeros(4), eta, 3)
    with pytest.raises(ShapeError):
        policy.act(np.zeros(3), eta, 0)


def test_bounds_clip_the_plan_in_act_and_in_the_symbolic_law() -> None:
    policy = OpenLoopPolicy(nx=2, nu=1, horizon=2, lower=[-1.0], upper=[0.5])
    np.testing.assert_array_equal(policy.act(np.zeros(2), np.array([3.0, -4.0]), 0), [0.5])
    np.testing.assert_array_equal(policy.act(np.zeros(2), np.array([3.0, -4.0]), 1), [-1.0])
    x, e = ca.SX.sym("x", 2), ca.SX.sym("e", 1)
    law = ca.Function("law", [x, e], [policy.symbolic_control(x, e)])
    assert float(law([0.0, 0.0], 2.0)) == 0.5
    # In the rollout, the noise is added to the clipped plan, then clipped to the model's bounds.
    model = DoubleIntegrator(max_force=10.0)
    rollout = compile_rollout(model, QuadraticCost([1.0, 1.0], [1.0], [0.0, 0.0]), 2, policy=policy)
    result = rollout.trajectories(
        np.zeros((1, 2)), None, np.array([[[3.0], [-4.0]]]), np.array([[[0.25], [0.0]]])
    )
    np.testing.assert_array_equal(result.controls[0, 0, :, 0], [0.75, -1.0])
    with pytest.raises(ValueError, match="below upper"):
        OpenLoopPolicy(2, 1, 2, lower=[1.0], upper=[0.0])


def test_a_policy_for_another_model_is_rejected() -> None:
    with pytest.raises(ShapeError, match="policy"):
        compile_rollout(
            DoubleIntegrator(),
            QuadraticCost([1.0, 1.0], [1.0], [0.0, 0.0]),
            2,
            policy=OpenLoopPolicy(3, 1, 2),
        )


def test_the_default_numeric_law_is_the_symbolic_one() -> None:
    from rs3kit.policies import SymbolicPolicy

    class Affine(SymbolicPolicy):
        """u = 2 x0 + eta_t (a time-indexed affine law)."""

        parameter_shape = property(lambda self: (self.horizon, 1))
        time_indexed = property(lambda self: True)

        def symbolic_control(self, x, eta_t):
            return 2 * x[0] + eta_t

    policy = Affine(nx=2, nu=1, horizon=3)
    eta = np.array([0.5, -1.0, 2.0])
    for t in range(3):
        np.testing.assert_allclose(policy.act(np.array([1.5, 0.0]), eta, t), [3.0 + eta[t]])
