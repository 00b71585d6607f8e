"""What the feedback policies buy (issue: linear-feedback and neural policies)."""

from __future__ import annotations

import numpy as np
import pytest

from rs3kit.experiments import compare_feedback, pendulum_setup


def test_linear_feedback_lowers_the_cvar_on_the_noisy_pendulum() -> None:
    """Pendulum, N(0, 2^2) control noise, the same budget and seeds (10 episodes).

    Documented margin (docs/experiments.md): feedback's CVaR(0.9) is at
    least 5 below open loop's; measured 178.6 against 193.8.
    """
    comparison = compare_feedback(pendulum_setup(2.0, settings="hand"), episodes=10, seed=1000)
    assert comparison.feedback.cvar < comparison.open_loop.cvar - 5.0
    assert comparison.feedback.mean < comparison.open_loop.mean


def test_a_network_trained_offline_swings_up_without_online_optimisation() -> None:
    pytest.importorskip("torch")
    from rs3kit.experiments import NeuralTraining, swing_up_rate, train_neural_pendulum
    from rs3kit.mpc import PolicyController
    from rs3kit.sim import simulate
    from rs3kit.systems import Pendulum

    trained = train_neural_pendulum(NeuralTraining(iterations=60), seed=0)
    # The search lowered the CVaR: the last iterations' best candidates
    # against the first iteration's typical one (measured 168 against 1100).
    history = trained.risk_history
    assert history[-10:].min(axis=1).mean() < 0.5 * np.median(history[0])
    rate, costs = swing_up_rate(trained.policy, trained.weights, starts=100, seed=1)
    assert rate >= 0.9  # measured 1.0: all 100 random starts end within 0.1 rad
    assert np.isfinite(costs).all()
    # The closed loop on the plant, the network alone choosing each torque.
    model = Pendulum()
    setup = pendulum_setup(0.0, settings="hand")
    episode = simulate(
        model,
        PolicyController(trained.policy, trained.weights),
        setup.cost(),
        np.array([np.pi, 0.0]),
        100,
        rng=np.random.default_rng(0),
    )
    final = (episode.states[-1, 0] + np.pi) % (2 * np.pi) - np.pi
    assert abs(final) < 0.1
    assert np.isnan(episode.solve_times).sum() == 0
