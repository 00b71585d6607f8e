"""simulate_env: an rs3kit controller on gymnasium's own Pendulum-v1."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from rs3kit.experiments import gym_pendulum  # noqa: E402
from rs3kit.experiments.gym_pendulum import PENDULUM_V1_COST  # noqa: E402
from rs3kit.mpc import RS3Controller  # noqa: E402
from rs3kit.sim import simulate_env  # noqa: E402
from rs3kit.systems import Pendulum  # noqa: E402

GYM_COST = PENDULUM_V1_COST


def pendulum_v1_controller() -> RS3Controller:
    return gym_pendulum.pendulum_v1_controller(horizon=15, n_samples=64, n_iterations=2)


def test_a_controller_on_pendulum_v1_returns_gymnasiums_own_rewards() -> None:
    env = gymnasium.make("Pendulum-v1")
    trajectory = simulate_env(env, pendulum_v1_controller(), steps=40, seed=4)
    assert trajectory.states.shape == (41, 2)
    assert trajectory.controls.shape == (40, 1)
    # Replaying the same actions on a fresh environment gives the same rewards.
    replay = gymnasium.make("Pendulum-v1")
    replay.reset(seed=4)
    rewards = [replay.step(u.astype(np.float32))[1] for u in trajectory.controls]
    np.testing.assert_array_equal(trajectory.rewards, rewards)
    np.testing.assert_array_equal(trajectory.running_costs, -trajectory.rewards)
    assert trajectory.total_cost == pytest.approx(-sum(rewards))
    # The rewards are the cost of the observed states (the action cast to float32).
    actions = trajectory.controls.astype(np.float32).astype(float)
    cost = GYM_COST.running(trajectory.states[:-1], actions)
    np.testing.assert_allclose(-cost, trajectory.rewards, rtol=1e-5, atol=1e-6)
    # The controller's model predicts the environment's next states.
    model = Pendulum.gym()
    pairs = zip(trajectory.states[:-1], actions, strict=True)
    predicted = np.array([model.step(x, u) for x, u in pairs])
    np.testing.assert_allclose(predicted, trajectory.states[1:], atol=1e-5)


def test_an_episode_stops_at_truncation_and_repeats_from_its_seed() -> None:
    env = gymnasium.make("Pendulum-v1", max_episode_steps=7)
    controller = pendulum_v1_controller()
    first = simulate_env(env, controller, steps=50, seed=2)
    again = simulate_env(env, controller, steps=50, seed=2)
    assert first.rewards.shape == (7,)
    np.testing.assert_array_equal(first.states, again.states)


class Stateless(gymnasium.Env):
    """An environment that keeps no `state` attribute."""

    action_space = gymnasium.spaces.Box(-2.0, 2.0, (1,))
    observation_space = gymnasium.spaces.Box(-1.0, 1.0, (3,))

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(3, dtype=np.float32), {}


def test_bad_seeds_and_stateless_environments_are_clear_errors() -> None:
    env = gymnasium.make("Pendulum-v1")
    with pytest.raises(TypeError, match="seed must be an integer"):
        simulate_env(env, pendulum_v1_controller(), steps=3, seed=np.random.default_rng(0))
    with pytest.raises(AttributeError, match="observe="):
        simulate_env(Stateless(), pendulum_v1_controller(), steps=3, seed=0)
    seen = simulate_env(
        env, pendulum_v1_controller(), steps=3, seed=0, observe=lambda e, o: e.unwrapped.state
    )
    assert seen.states.shape == (4, 2)


def test_rs3_swings_pendulum_v1_up_from_random_starts() -> None:
    result = gym_pendulum.run_pendulum_v1(episodes=3, seed=0)
    assert result.returns.shape == (3,)
    # The three starts' returns, measured: -127.4, -1.0, -116.9. A controller
    # that does not swing up scores below -600 from a hanging start.
    assert result.mean > -200


class Broken:
    def __init__(self, answer):
        self.answer = answer

    def reset(self, seed=None) -> None:
        pass

    def act(self, state):
        return self.answer


def test_bad_controls_and_seeds_name_what_is_wrong() -> None:
    env = gymnasium.make("Pendulum-v1")
    with pytest.raises(ValueError, match="not finite"):
        simulate_env(env, Broken((np.array([np.nan]), None)), steps=2, seed=0)
    with pytest.raises(TypeError, match=r"\(control, info\)"):
        simulate_env(env, Broken(np.zeros(1)), steps=2, seed=0)
    with pytest.raises(ValueError, match="seed must be a non-negative"):
        simulate_env(env, Broken((np.zeros(1), None)), steps=2, seed=-1)
