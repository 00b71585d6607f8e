"""The registered gymnasium environments and DynamicsEnv."""

import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from rs3kit.costs import QuadraticCost  # noqa: E402
from rs3kit.envs import ENV_IDS, DynamicsEnv  # noqa: E402
from rs3kit.experiments import TASKS, load_settings, make_controller  # noqa: E402
from rs3kit.sim import simulate, simulate_env  # noqa: E402
from rs3kit.systems import Pendulum  # noqa: E402


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_every_registered_environment_passes_gymnasiums_checker(env_id) -> None:
    env = gymnasium.make(env_id, control_noise=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # advice: normalised, bounded spaces
        check_env(env.unwrapped)
    assert env.unwrapped.steps == ENV_IDS[env_id]
    first, _ = env.reset(seed=3)
    for _ in range(3):
        env.step(env.action_space.sample())
    again, _ = env.reset(seed=3)
    np.testing.assert_array_equal(first, again)


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_a_seeded_episode_repeats_and_ends_at_its_length(env_id) -> None:
    env = gymnasium.make(env_id, control_noise=1.0)
    action = (env.action_space.low + env.action_space.high) / 2
    runs = []
    for _ in range(2):
        env.reset(seed=11)
        rewards, truncated = [], False
        while not truncated:
            _, reward, terminated, truncated, _info = env.step(action)
            assert not terminated
            rewards.append(reward)
        runs.append(rewards)
    assert len(runs[0]) == ENV_IDS[env_id]
    assert runs[0] == runs[1]
    env.reset(seed=12)
    assert [env.step(action)[1] for _ in range(5)] != runs[0][:5]  # the noise differs


def test_rewards_sum_to_minus_the_cost_simulate_reports_for_the_same_noise() -> None:
    setup = load_settings("hand").setup("pendulum", 1.5, noise_model="unclipped")
    controller = make_controller(setup)
    env = gymnasium.make("rs3kit/Pendulum-v0", control_noise=1.5, steps=12)
    on_env = simulate_env(env, controller, steps=50, seed=5)
    assert on_env.rewards.shape == (12,)
    reference = simulate(
        controller.dynamics,
        controller,
        setup.cost(),
        np.array(TASKS["pendulum"]["x0"]),
        12,
        rng=np.random.default_rng(5),
        control_noise=[1.5],
        seed=np.random.SeedSequence(5).spawn(2)[1],
        noise_model="unclipped",
    )
    np.testing.assert_array_equal(on_env.states, reference.states)
    assert on_env.total_cost == pytest.approx(reference.total_cost, rel=1e-12)
    np.testing.assert_allclose(-on_env.rewards[:-1], reference.running_costs[:-1], rtol=1e-12)


def test_dynamics_env_takes_a_start_sampler_and_checks_its_arguments() -> None:
    cost = QuadraticCost([1.0, 0.1], [0.01], [0.0, 0.0], angles=(0,))

    def start(rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(-np.pi, np.pi, 2)

    env = DynamicsEnv(Pendulum(), cost, initial_state=start, steps=4)
    a, _ = env.reset(seed=1)
    b, _ = env.reset(seed=1)
    c, _ = env.reset(seed=2)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    with pytest.raises(RuntimeError, match="reset"):
        DynamicsEnv(Pendulum(), cost, initial_state=[0.0, 0.0], steps=1).step([0.0])
    with pytest.raises(ValueError, match="action"):
        env.step([np.nan])
    with pytest.raises(ValueError, match="control_noise"):
        DynamicsEnv(Pendulum(), cost, initial_state=[0.0, 0.0], steps=1, control_noise=-1.0)
    with pytest.raises(ValueError, match="steps"):
        DynamicsEnv(Pendulum(), cost, initial_state=[0.0, 0.0], steps=0)
    with pytest.raises(TypeError, match="model"):
        DynamicsEnv("pendulum", cost, initial_state=[0.0, 0.0], steps=1)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="noise_model"):
        DynamicsEnv(Pendulum(), cost, initial_state=[0.0, 0.0], steps=1, noise_model="after")


def test_a_diverging_state_terminates_the_episode_with_minus_infinity() -> None:
    env = gymnasium.make("rs3kit/Quadcopter-v0", steps=1000)
    env.reset(seed=0)
    taken = 0
    terminated = False
    while not terminated and taken < 1000:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # the overflow itself
            observation, reward, terminated, _, _ = env.step(np.ones(4))
        taken += 1
    assert terminated, "the spinning quadcopter's rates should overflow"
    assert taken > 10
    assert reward == -np.inf
    assert not np.isfinite(observation).all()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.ones(4))


def test_a_longer_episode_still_pays_its_terminal_cost_on_the_last_step() -> None:
    env = gymnasium.make("rs3kit/Pendulum-v0", steps=150)
    previous, _ = env.reset(seed=0)
    truncated, rewards = False, []
    while not truncated:
        before = previous
        previous, reward, _, truncated, _ = env.step(np.zeros(1))
        rewards.append(reward)
    assert len(rewards) == 150
    cost = env.unwrapped.cost
    expected = float(cost.running(before, np.zeros(1))) + float(cost.terminal(previous))
    assert -rewards[-1] == pytest.approx(expected, rel=1e-12)
