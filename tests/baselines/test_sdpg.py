"""SDPG: the distributional critic's loss, the CVaR objective, training, saving."""

import copy

import numpy as np
import pytest
from scipy import stats

torch = pytest.importorskip("torch")
from rs3kit.baselines.sdpg import (  # noqa: E402
    SDPG,
    SDPGActor,
    SDPGConfig,
    SDPGCritic,
    cvar_of_returns,
    load_actor,
    quantile_huber_loss,
    save_actor,
)

TAUS = np.linspace(0.1, 0.9, 9)


def _critic_quantiles(critic, state: float, draws: int = 4000) -> np.ndarray:
    """The critic's return quantiles at TAUS for one state (the action does not matter)."""
    z = torch.randn((1, draws, 1), generator=torch.Generator().manual_seed(7))
    with torch.no_grad():
        samples = critic(torch.tensor([[state]]), torch.tensor([[0.3]]), z)[0].numpy()
    return np.quantile(samples, TAUS)


def _train_on_chain(critic, gamma: float, steps: int, kappa: float) -> None:
    """A two-state chain: s0 -> s1 -> end, r0 ~ mixture, r1 ~ N(-1, 0.3^2)."""
    rng = np.random.default_rng(0)
    target = copy.deepcopy(critic).requires_grad_(False)
    optimiser = torch.optim.Adam(critic.parameters(), lr=3e-3)
    generator = torch.Generator().manual_seed(1)
    batch, k = 64, 51
    for step in range(steps):
        first = torch.as_tensor(rng.random(batch) < 0.5)
        states = torch.where(first, 0.0, 1.0)[:, None].float()
        actions = torch.as_tensor(rng.uniform(-1, 1, (batch, 1)), dtype=torch.float32)
        # r0: 0.5 N(2, 0.2^2) + 0.5 N(0, 0.2^2), bimodal; r1: N(-1, 0.3^2).
        mode = rng.random(batch) < 0.5
        r0 = np.where(mode, 2.0, 0.0) + 0.2 * rng.standard_normal(batch)
        r1 = -1.0 + 0.3 * rng.standard_normal(batch)
        rewards = torch.as_tensor(np.where(first.numpy(), r0, r1), dtype=torch.float32)
        with torch.no_grad():
            z = torch.randn((batch, k, 1), generator=generator)
            future = target(torch.ones((batch, 1)), actions, z)
            bootstrap = torch.where(first, gamma, 0.0)[:, None]
            y = rewards[:, None] + bootstrap * future
        z = torch.randn((batch, k, 1), generator=generator)
        loss = quantile_huber_loss(critic(states, actions, z), y, kappa)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        if step % 50 == 0:
            target.load_state_dict(critic.state_dict())


def _chain_reference(gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """Quantiles at TAUS of the returns from s0 and s1 (by sampling the closed form)."""
    rng = np.random.default_rng(3)
    n = 400_000
    r0 = np.where(rng.random(n) < 0.5, 2.0, 0.0) + 0.2 * rng.standard_normal(n)
    r1 = -1.0 + 0.3 * rng.standard_normal(n)
    return np.quantile(r0 + gamma * r1, TAUS), stats.norm(-1.0, 0.3).ppf(TAUS)


def test_the_critic_loss_drives_its_samples_to_the_return_distribution() -> None:
    gamma = 0.9
    critic = SDPGCritic(1, 1, hidden=(32, 32), seed=0)
    start = _critic_quantiles(critic, 0.0), _critic_quantiles(critic, 1.0)
    _train_on_chain(critic, gamma, 2500, kappa=0.01)
    expected = _chain_reference(gamma)
    spread = [np.ptp(q) for q in expected]  # the 10-90 % ranges: 2.3 and 0.77
    for state, reference, width, before in zip((0.0, 1.0), expected, spread, start, strict=True):
        quantiles = _critic_quantiles(critic, state)
        # Each learned quantile within 12 % of the 10-90 % range; untrained, far off.
        assert np.max(np.abs(quantiles - reference)) < 0.12 * width, (state, quantiles, reference)
        assert np.max(np.abs(before - reference)) > 0.4 * width
    # The bimodal return from s0: its median lies between the modes, where
    # little mass is; the learned 30 % and 70 % quantiles straddle it.
    low, high = _critic_quantiles(critic, 0.0)[[2, 6]]
    assert low < 0.3 < high


def test_the_original_huber_threshold_learns_expectiles_on_small_returns() -> None:
    """kappa = 1 on returns of spread < 1: the loss is quadratic, the samples shrink."""
    critic = SDPGCritic(1, 1, hidden=(32, 32), seed=0)
    _train_on_chain(critic, 0.0, 1500, kappa=1.0)
    quantiles = _critic_quantiles(critic, 1.0)
    reference = stats.norm(-1.0, 0.3).ppf(TAUS)
    assert abs(quantiles[4] - reference[4]) < 0.1  # the centre is right
    assert np.ptp(quantiles) < 0.8 * np.ptp(reference)  # the spread is not


def test_quantile_huber_loss_is_zero_only_at_matching_samples() -> None:
    samples = torch.tensor([[0.0, 1.0, 2.0, 3.0]])
    assert quantile_huber_loss(samples, samples).item() > 0  # quantile pinball of spread
    shifted = quantile_huber_loss(samples + 5.0, samples).item()
    assert shifted > quantile_huber_loss(samples, samples).item()
    # Its gradient moves each online sample towards the target quantiles.
    online = torch.zeros((1, 4), requires_grad=True)
    quantile_huber_loss(online, samples).backward()
    assert (online.grad < 0).all()


def test_cvar_of_returns_is_the_mean_of_the_lowest() -> None:
    samples = torch.tensor([[5.0, 1.0, 4.0, 2.0, 3.0]], requires_grad=True)
    value = cvar_of_returns(samples, 2)
    assert value.item() == pytest.approx(1.5)
    value.sum().backward()
    np.testing.assert_allclose(samples.grad.numpy(), [[0.0, 0.5, 0.0, 0.5, 0.0]])
    with pytest.raises(ValueError, match="tail must be in"):
        cvar_of_returns(samples, 0)
    # The config's level 0.9 of 51 samples: the mean of the worst 5.
    assert SDPGConfig().tail == 5
    assert SDPGConfig(level=0.0).tail == 51


def test_a_saved_actor_reloads_bit_for_bit(tmp_path) -> None:
    agent = SDPG(2, 1, [-10.0], [10.0], angles=(0,), config=SDPGConfig(hidden=(16, 8)), seed=3)
    # Move the batch-norm statistics and the weights away from their initial values.
    agent.actor.train()
    with torch.no_grad():
        agent.actor(torch.randn(32, 2, generator=torch.Generator().manual_seed(0)))
        agent.actor.out.weight.add_(0.1)
    path = save_actor(agent.actor, tmp_path / "actor.pt", command="test", seed=3)
    actor, metadata = load_actor(path)
    assert metadata == {"command": "test", "seed": 3}
    saved = agent.actor.state_dict()
    for name, tensor in actor.state_dict().items():
        assert torch.equal(tensor, saved[name]), name
    agent.actor.eval()
    states = torch.randn(64, 2, generator=torch.Generator().manual_seed(1))
    assert torch.equal(actor(states), agent.actor(states))
    assert (actor(states).abs() <= 10.0).all()


def test_networks_are_seeded_without_touching_torchs_global_state() -> None:
    state = torch.random.get_rng_state()
    first = SDPGActor(2, 1, [-1.0], [1.0], hidden=(8, 8), seed=5)
    assert torch.equal(torch.random.get_rng_state(), state)
    again = SDPGActor(2, 1, [-1.0], [1.0], hidden=(8, 8), seed=5)
    other = SDPGActor(2, 1, [-1.0], [1.0], hidden=(8, 8), seed=6)
    assert torch.equal(first.first.weight, again.first.weight)
    assert not torch.equal(first.first.weight, other.first.weight)


@pytest.mark.parametrize(
    ("settings", "match"),
    [
        ({"level": 0.99}, "keeps no sample"),
        ({"hidden": (4,)}, "two layer sizes"),
        ({"discount": 1.5}, "discount"),
        ({"batch_norm": 1}, "batch_norm"),
        ({"bootstrap_truncated": "yes"}, "bootstrap_truncated"),
    ],
)
def test_bad_settings_are_named(settings, match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        SDPGConfig(**settings)


def test_config_round_trips_through_a_dict() -> None:
    config = SDPGConfig(hidden=(64, 32), level=0.5)
    assert SDPGConfig.from_dict(config.to_dict()) == config
    with pytest.raises(ValueError, match="unknown SDPG settings"):
        SDPGConfig.from_dict({"hiden": [1, 2]})


def _pendulum():
    gymnasium = pytest.importorskip("gymnasium")
    import rs3kit.envs  # noqa: F401  (registers the environments)

    return gymnasium.make("rs3kit/Pendulum-v0", control_noise=1.0)


def _episode_return(env, agent, seed: int) -> float:
    state, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        state, reward, terminated, truncated, _ = env.step(agent.act(state))
        total += reward
        done = terminated or truncated
    return total


def test_a_short_training_run_improves_the_pendulum_return() -> None:
    env = _pendulum()
    config = SDPGConfig(
        hidden=(32, 32), batch_size=64, actor_lr=1e-3, critic_lr=1e-3, tau=0.005, warmup=500
    )
    agent = SDPG(2, 1, [-10.0], [10.0], angles=(0,), config=config, seed=0)
    before = np.mean([_episode_return(env, agent, 100 + k) for k in range(3)])
    seen: list[float] = []
    returns = agent.train(
        env, 2000, rng=np.random.default_rng(0), on_episode=lambda _, r: seen.append(r)
    )
    assert len(returns) == 20
    assert seen == returns
    assert agent.steps == 2000
    assert agent.updates == 2000 - 500 + 1  # one per step once the replay holds the warm-up
    after = np.mean([_episode_return(env, agent, 100 + k) for k in range(3)])
    # Hanging down costs about 2750; 20 episodes of training reach about 950.
    assert after > before + 800, (before, after)


@pytest.mark.parametrize(
    ("bootstrap_truncated", "terminates", "bootstraps"),
    [(False, False, False), (True, False, True), (True, True, False)],
)
def test_an_episodes_end_bootstraps_only_a_time_limit_and_only_when_asked(
    bootstrap_truncated: bool, terminates: bool, bootstraps: bool
) -> None:
    """Five 10-step episodes of 3-step returns: three windows of each hold the last step."""
    gymnasium = pytest.importorskip("gymnasium")
    from rs3kit.envs import pendulum_env

    class Terminates(gymnasium.Wrapper):
        """The time limit reported as a terminal state."""

        def step(self, action):
            state, reward, terminated, truncated, info = self.env.step(action)
            return state, reward, terminated or truncated, False, info

    env = pendulum_env(control_noise=0.0, steps=10)
    env = Terminates(env) if terminates else env
    config = SDPGConfig(
        hidden=(4, 4), n_step=3, discount=0.9, warmup=10**6, bootstrap_truncated=bootstrap_truncated
    )
    agent = SDPG(2, 1, [-10.0], [10.0], angles=(0,), config=config, seed=0)
    agent.train(env, 50, rng=np.random.default_rng(0))
    weights = agent.replay.bootstrap[: agent.replay.size].reshape(5, 10)
    inside = np.full(7, 0.9**3)  # the n-step windows that end before the last step
    end = [0.9**3, 0.9**2, 0.9] if bootstraps else [0.0, 0.0, 0.0]  # the three that hold it
    np.testing.assert_allclose(weights, np.tile(np.r_[inside, end], (5, 1)), rtol=1e-6)


def test_episode_costs_are_the_negated_returns_of_the_actors_episodes() -> None:
    from rs3kit.baselines.sdpg import episode_costs

    env = _pendulum()
    agent = SDPG(2, 1, [-10.0], [10.0], angles=(0,), config=SDPGConfig(hidden=(8, 8)), seed=3)
    costs = episode_costs(agent.actor, env, 3, seed=40)
    assert costs.shape == (3,)
    expected = [-_episode_return(env, agent, 40 + k) for k in range(3)]
    np.testing.assert_array_equal(costs, expected)
    assert len(set(costs)) == 3  # the seeds give the environment's noise
    with pytest.raises(ValueError, match="episodes"):
        episode_costs(agent.actor, env, 0, seed=0)
    with pytest.raises(TypeError, match="SDPGActor"):
        episode_costs(agent, env, 1, seed=0)


def test_training_is_reproducible_from_the_seeds() -> None:
    env = _pendulum()
    config = SDPGConfig(hidden=(8, 8), batch_size=16, warmup=50)
    weights = []
    for _ in range(2):
        agent = SDPG(2, 1, [-10.0], [10.0], angles=(0,), config=config, seed=4)
        agent.train(env, 150, rng=np.random.default_rng(9))
        weights.append(torch.nn.utils.parameters_to_vector(agent.actor.parameters()))
    assert torch.equal(weights[0], weights[1])


def test_training_resumed_from_a_checkpoint_is_the_uninterrupted_run(tmp_path) -> None:
    from rs3kit.baselines.sdpg import load_checkpoint, save_checkpoint

    env = _pendulum()
    config = SDPGConfig(hidden=(8, 8), batch_size=16, warmup=50, replay_size=250)

    def agent() -> SDPG:
        return SDPG(2, 1, [-10.0], [10.0], angles=(0,), config=config, seed=2)

    straight = agent()
    straight_returns = straight.train(env, 300, rng=np.random.default_rng(1))
    first = agent()
    rng = np.random.default_rng(1)
    path = tmp_path / "checkpoint.pt"
    # Interrupted after two episodes (the replay has wrapped round by then: 250 < 300).
    early = first.train(
        env, 200, rng=rng, on_episode=lambda a, _: save_checkpoint(a, path, rng, note="x")
    )
    resumed = agent()
    rng_back, metadata = load_checkpoint(resumed, path)
    assert metadata == {"note": "x"}
    assert resumed.steps == 200
    later = resumed.train(env, 100, rng=rng_back)
    assert early + later == straight_returns
    for name in ("actor", "critic", "target_actor", "target_critic"):
        mine = getattr(resumed, name).state_dict()
        for key, value in getattr(straight, name).state_dict().items():
            assert torch.equal(mine[key], value), (name, key)
    with pytest.raises(ValueError, match="other settings"):
        load_checkpoint(SDPG(2, 1, [-10.0], [10.0], angles=(0,), seed=2), path)


def test_a_trained_actor_is_evaluated_on_table_1s_plant_and_seeds() -> None:
    from rs3kit.baselines.sdpg import actor_controller
    from rs3kit.experiments import load_settings, run_setup

    setup = load_settings("tuned").setup("pendulum", 1.0)
    actor = SDPGActor(2, 1, [-10.0], [10.0], angles=(0,), hidden=(8, 8), seed=1)
    evaluation, trajectories = run_setup(setup, 2, controller=actor_controller(actor))
    assert evaluation.costs.shape == (2,)
    assert list(evaluation.seeds) == [1000, 1001]  # RS3's evaluation seeds
    for trajectory in trajectories:
        # Every planned control is the actor's at the state the plant was in.
        with torch.no_grad():
            expected = actor(torch.as_tensor(trajectory.states[:-1], dtype=torch.float32))
        np.testing.assert_allclose(trajectory.planned_controls, expected.numpy(), rtol=1e-6)
        assert trajectory.states.shape == (setup.steps + 1, 2)
    # The same seeds give the same plant noise: a second evaluation repeats the first.
    again, _ = run_setup(setup, 2, controller=actor_controller(actor))
    np.testing.assert_array_equal(again.costs, evaluation.costs)
    with pytest.raises(TypeError, match="PolicyController"):
        run_setup(setup, 1, controller=actor)
