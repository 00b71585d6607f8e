"""The spline policy: exact interpolation, the rollout of its expanded plan, the warm start."""

import numpy as np
import pytest

from rs3kit import RS3Config, RS3Controller
from rs3kit.compile import compile_rollout
from rs3kit.costs import QuadraticCost
from rs3kit.policies import OpenLoopPolicy, SplinePolicy
from rs3kit.risk import CVaR
from rs3kit.sampling import AdaptiveGaussian, Gaussian, TruncatedGaussian
from rs3kit.scenarios import ControlNoise
from rs3kit.shape import Exponential
from rs3kit.sim import smoothness
from rs3kit.systems import Pendulum, Unicycle


def test_linear_knots_interpolate_piecewise_linearly() -> None:
    policy = SplinePolicy(3, 2, horizon=9, knots=5, degree=1)  # knots at steps 0, 2, 4, 6, 8
    knots = np.random.default_rng(0).normal(size=(5, 2))
    plan = policy.blocks(knots.reshape(1, -1))[0]
    times = np.arange(9)
    for j in range(2):
        np.testing.assert_allclose(plan[:, j], np.interp(times, [0, 2, 4, 6, 8], knots[:, j]))
    assert policy.dim == 10
    assert policy.block_size == 2
    assert not policy.time_indexed
    assert not policy.blocks_are_parameters


def test_cubic_knots_reproduce_a_cubic_exactly_and_shift_along_it() -> None:
    horizon = 20
    policy = SplinePolicy(2, 1, horizon=horizon, knots=6, degree=3)

    def cubic(t: np.ndarray) -> np.ndarray:
        return 0.5 - 0.3 * t + 0.04 * t**2 - 0.001 * t**3

    knots = cubic(policy.knot_times)
    plan = policy.blocks(knots[None])[0, :, 0]
    np.testing.assert_allclose(plan, cubic(np.arange(horizon)), atol=1e-12)
    # Three steps later the knots sit on the same cubic, three steps on; past the end the
    # last control holds.
    moved = policy.shift_parameters(knots, 3)
    later = np.minimum(policy.knot_times + 3, horizon - 1)
    np.testing.assert_allclose(moved, cubic(later), atol=1e-12)
    np.testing.assert_allclose(policy.shift_parameters(knots, 0), knots, atol=1e-12)


def test_the_compiled_rollout_of_a_spline_is_the_open_loop_rollout_of_its_plan() -> None:
    model, horizon = Unicycle(), 15
    cost = QuadraticCost([1.0, 1.0, 0.0], [0.01, 0.01], [3.0, 0.0, 0.0])
    spline = SplinePolicy(3, 2, horizon, knots=4)
    knots = np.random.default_rng(1).uniform(-0.5, 1.0, size=(5, spline.dim))
    x0 = np.zeros((2, 3))
    noise = np.random.default_rng(2).normal(size=(2, horizon, 2)) * 0.05
    through_spline = compile_rollout(model, cost, horizon, policy=spline)
    open_loop = compile_rollout(model, cost, horizon, policy=OpenLoopPolicy(3, 2, horizon))
    blocks = spline.blocks(knots)
    np.testing.assert_array_equal(
        through_spline(x0, None, blocks, noise), open_loop(x0, None, blocks, noise)
    )
    for n in range(2):
        np.testing.assert_allclose(spline.act(np.zeros(3), knots[n], 7), blocks[n, 7])


def test_spline_arguments_are_checked() -> None:
    with pytest.raises(ValueError, match="degree"):
        SplinePolicy(2, 1, 10, knots=4, degree=2)
    with pytest.raises(ValueError, match="knots"):
        SplinePolicy(2, 1, 10, knots=3, degree=3)
    with pytest.raises(ValueError, match="knots"):
        SplinePolicy(2, 1, 5, knots=6, degree=1)


def _controller(policy, distribution) -> RS3Controller:
    model = Pendulum()
    return RS3Controller(
        model,
        QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,)),
        policy,
        distribution,
        Exponential(0.1),
        CVaR(0.9),
        ControlNoise(std=[1.0], params=model.nominal_parameters),
        RS3Config(n_samples=128, n_scenarios=8, first_iterations=15),
    )


@pytest.mark.parametrize("family", ["truncated", "gaussian", "adaptive"])
def test_the_controller_warm_starts_a_spline_by_moving_its_knots(family: str) -> None:
    horizon, knots = 20, 5
    policy = SplinePolicy(2, 1, horizon, knots=knots)
    mean, variance = np.zeros(knots), np.full(knots, 4.0)
    distribution = {
        "truncated": TruncatedGaussian(mean, variance, np.full(knots, -2.0), np.full(knots, 2.0)),
        "gaussian": Gaussian(mean, variance),
        "adaptive": AdaptiveGaussian(mean, variance),
    }[family]
    controller = _controller(policy, distribution)
    assert controller._kernel is None  # the kernel samples per-step blocks, not knots
    controller.reset(seed=0)
    state = np.array([np.pi, 0.0])
    controller.act(state)
    solved = controller.distribution_
    shifted = policy.shift_parameters(solved.location, 1)
    assert not np.allclose(shifted, solved.location)
    starts = []
    real = controller._warm_start

    def spy(steps: int) -> None:
        real(steps)
        starts.append(controller.distribution_)

    controller._warm_start = spy
    control, _ = controller.act(state)  # warm start, then the second solve
    assert control.shape == (1,)
    assert len(starts) == 1
    np.testing.assert_allclose(starts[0].location, solved.recentred(shifted).location)
    if family == "adaptive":  # the spread stays; only the centre moves
        np.testing.assert_array_equal(starts[0].variance, solved.variance)


def test_spline_plans_are_smoother_than_per_step_plans() -> None:
    horizon = 20
    rng = np.random.default_rng(3)
    spline = SplinePolicy(2, 1, horizon, knots=5)
    per_step = rng.normal(size=(200, horizon, 1))
    knotted = spline.blocks(rng.normal(size=(200, 5)))

    class Plans:
        def __init__(self, planned):
            self.planned_controls = planned

    rough = np.mean([smoothness(Plans(p)) for p in per_step])
    smooth = np.mean([smoothness(Plans(p)) for p in knotted])
    assert smooth < rough / 3
