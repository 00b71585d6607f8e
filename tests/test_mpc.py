"""The RS3 controller: LQR on a linear system, the pendulum swing-up, determinism."""

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from rs3kit import (
    CVaR,
    Expectation,
    Exponential,
    Gaussian,
    OpenLoopPolicy,
    RS3Config,
    RS3Controller,
    SamplingDistribution,
    ShapeError,
    TruncatedGaussian,
)
from rs3kit.compile import compile_rollout
from rs3kit.costs import QuadraticCost
from rs3kit.experiments import make_controller, pendulum_setup, run_episode
from rs3kit.scenarios import ControlNoise
from rs3kit.sim import simulate
from rs3kit.systems import DoubleIntegrator, Pendulum


def test_closed_loop_cost_is_within_five_percent_of_lqr() -> None:
    model = DoubleIntegrator(dim=1, dt=0.1)
    a, b = model.linear_matrices()
    q, r = np.diag([1.0, 0.1]), np.array([[0.05]])
    p = solve_discrete_are(a, b, q, r)
    x0 = np.array([2.0, -1.0])
    lqr_cost = float(x0 @ p @ x0)
    horizon = 20
    # The terminal weight is the LQR cost-to-go, so the best plan is LQR's.
    cost = QuadraticCost(q, r, np.zeros(2), Qf=p)
    controller = RS3Controller(
        model,
        cost,
        OpenLoopPolicy(2, 1, horizon),
        Gaussian(np.zeros(horizon), np.full(horizon, 0.25)),
        Exponential(20.0),
        Expectation(),
        ControlNoise(std=[0.0], params=model.nominal_parameters),
        RS3Config(n_samples=512, n_scenarios=1, n_iterations=8, first_iterations=60),
    )
    trajectory = simulate(model, controller, cost, x0, 60, rng=np.random.default_rng(0))
    # Beyond 60 steps the LQR cost-to-go of the remaining state is counted by g.
    assert trajectory.total_cost == pytest.approx(lqr_cost, rel=0.05)
    assert trajectory.total_cost >= lqr_cost * (1 - 1e-9)  # nothing beats LQR
    assert np.abs(trajectory.states[-1]).max() < 0.05


def test_pendulum_swings_up_under_control_noise() -> None:
    setup = pendulum_setup(noise=1.0, settings="hand")
    small = RS3Config(n_samples=128, n_scenarios=4, n_iterations=2, first_iterations=20)
    from dataclasses import replace

    setup = replace(setup, controller=small)
    controller = make_controller(setup)
    finals = []
    for seed in range(5):
        trajectory = run_episode(setup, controller, 100 + seed)
        theta = trajectory.states[-1, 0]
        finals.append(abs((theta + np.pi) % (2 * np.pi) - np.pi))
    assert sum(final < 0.1 for final in finals) >= 4, finals


def test_fixed_seed_gives_bit_identical_runs() -> None:
    setup = pendulum_setup(noise=1.0, settings="hand")
    from dataclasses import replace

    setup = replace(
        setup, steps=20, horizon=8, controller=RS3Config(n_samples=64, first_iterations=5)
    )
    first = run_episode(setup, make_controller(setup), 7)
    second = run_episode(setup, make_controller(setup), 7)
    np.testing.assert_array_equal(first.states, second.states)
    np.testing.assert_array_equal(first.controls, second.controls)
    third = run_episode(setup, make_controller(setup), 8)
    assert not np.array_equal(first.states, third.states)


def test_act_diagnostics_shift_and_warm_start() -> None:
    model = Pendulum()
    horizon = 6
    config = RS3Config(n_samples=32, n_iterations=2, first_iterations=3, steps_per_solve=2)
    controller = RS3Controller(
        model,
        QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,)),
        OpenLoopPolicy(2, 1, horizon),
        TruncatedGaussian(
            np.zeros(horizon),
            np.full(horizon, 4.0),
            np.full(horizon, -10.0),
            np.full(horizon, 10.0),
        ),
        Exponential(1.0),
        CVaR(0.9),
        ControlNoise(std=[1.0], params=model.nominal_parameters),
        config,
    )
    x = np.array([np.pi, 0.0])
    u0, info0 = controller.act(x)
    plan = controller.plan_.copy()
    u1, info1 = controller.act(x)
    assert info0.solved
    assert info0.iterations == 3
    assert np.isfinite(info0.risk)
    assert not info1.solved
    assert info1.iterations == 0
    np.testing.assert_array_equal(u0, plan[:1])
    np.testing.assert_array_equal(u1, plan[1:2])
    solved_from = controller.distribution_
    seen = []
    original = controller._solve

    def spy(state):
        seen.append(controller.distribution_)
        return original(state)

    controller._solve = spy
    _, info2 = controller.act(x)
    assert info2.solved
    assert info2.iterations == 2
    # The warm start is the previous distribution shifted by tau = 2, its tail
    # re-initialised to the initial location (0).
    np.testing.assert_array_equal(seen[0].loc, np.concatenate([solved_from.loc[2:], [0.0, 0.0]]))


def test_bad_configurations() -> None:
    model = Pendulum()
    pieces = {
        "dynamics": model,
        "cost": QuadraticCost([1.0, 1.0], [1.0], [0.0, 0.0]),
        "policy": OpenLoopPolicy(2, 1, 5),
        "distribution": Gaussian(np.zeros(5), np.ones(5)),
        "shape": Exponential(1.0),
        "risk": CVaR(0.9),
        "scenarios": ControlNoise(std=[1.0], params=model.nominal_parameters),
    }
    with pytest.raises(ShapeError, match="dimension"):
        RS3Controller(**{**pieces, "distribution": Gaussian(np.zeros(4), np.ones(4))})
    with pytest.raises(TypeError, match="TimeIndexedDistribution"):
        RS3Controller(**{**pieces, "distribution": UnitNormal(np.zeros(5))})
    with pytest.raises(TypeError, match="risk must be"):
        RS3Controller(**{**pieces, "risk": Exponential(1.0)})
    with pytest.raises(TypeError, match="dynamics must be"):
        RS3Controller(**{**pieces, "dynamics": object()})
    with pytest.raises(ShapeError, match="policy is for nx=3"):
        RS3Controller(**{**pieces, "policy": OpenLoopPolicy(3, 1, 5)})
    with pytest.raises(ValueError, match="steps_per_solve=6 exceeds the policy's horizon 5"):
        RS3Controller(**pieces, config=RS3Config(steps_per_solve=6))
    with pytest.raises(ValueError, match="polyak_from"):
        RS3Config(polyak_from=1.0)
    with pytest.raises(ValueError, match="n_iterations"):
        RS3Config(n_iterations=0)
    wrong = compile_rollout(model, pieces["cost"], 4, policy=OpenLoopPolicy(2, 1, 4))
    with pytest.raises(ValueError, match="rollout's horizon 4"):
        RS3Controller(**pieces, rollout=wrong)
    with pytest.raises(TypeError, match="Rollout protocol"):
        RS3Controller(**pieces, rollout=lambda *args: None)


class UnitNormal(SamplingDistribution):
    """A family without a shift (not time-indexed)."""

    def __init__(self, mean):
        super().__init__(len(mean), natural_parameters=mean)

    mean_statistics = property(lambda self: self.natural_parameters)
    fisher_information = property(lambda self: np.ones(self.dim))

    def _sample(self, n, rng):
        return self.natural_parameters + rng.standard_normal((n, self.dim))

    def _sufficient_statistics(self, eta):
        return eta


def test_plant_noise_is_not_the_controllers_exploration_noise(monkeypatch) -> None:
    import rs3kit.experiments.comparison as comparison

    seen = {}

    def capture(*args, rng, seed, **kwargs):
        seen["plant"], seen["controller"] = rng, seed
        return "trajectory"

    monkeypatch.setattr(comparison, "simulate", capture)
    setup = pendulum_setup(noise=1.0, settings="hand")
    assert run_episode(setup, make_controller(setup), 1000) == "trajectory"
    plant = seen["plant"].standard_normal(200)
    controller = np.random.default_rng(seen["controller"]).standard_normal(200)
    assert not np.allclose(plant, controller)
    assert abs(np.corrcoef(plant, controller)[0, 1]) < 0.3


def test_a_policy_controller_applies_its_blocks_in_turn_and_reports_no_solve() -> None:
    import time

    from rs3kit import PolicyController

    parameters = np.array([0.5, -1.0, 2.0, 0.25])
    controller = PolicyController(OpenLoopPolicy(2, 1, 4), parameters)
    for episode in range(2):
        controller.reset(seed=episode)
        for step in range(4):
            start = time.perf_counter()
            control, info = controller.act(np.array([np.pi, 0.0]))
            around = time.perf_counter() - start
            assert control.tolist() == [parameters[step]]  # block t at step t
            assert (info.solved, info.iterations) == (False, 0)
            assert np.isnan(info.risk)
            assert np.isnan(info.violation_risk)
            assert 0.0 < info.solve_time <= around
