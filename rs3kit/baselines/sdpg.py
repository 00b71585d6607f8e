"""Risk-sensitive Sample-based Distributional Policy Gradient (SDPG), the paper's RL baseline.

Singh, Zhang and Chen (2020, arXiv:2005.00585) learn a distributional
critic that *reparameterises* Gaussian noise samples ``z ~ N(0, 1)`` into
samples of the return of a state and action, ``Z(s, a; z)``, with a
sample-based distributional Bellman loss (the quantile Huber loss between
the sorted online samples and the sorted samples of ``r + gamma^n Z'(s',
mu'(s'))``), and a deterministic actor that ascends the CVaR of the sampled
returns: the mean of the lowest ``1 - level`` fraction of them (the worst
returns, the highest costs). Replay and soft-updated target networks are as
in DDPG/D4PG.

This is rs3kit's own implementation, written from the algorithm of the paper
and of its public TensorFlow 1 code (``qsh-zh/CVaR-SDPG``, built on
``msinto93/D4PG``). :class:`SDPGConfig` holds that code's hyperparameters,
each with the place it is set there; where rs3kit departs, the field says so.
torch is needed (``pip install torch==2.13.0``, the CPU build).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite, check_positive_int, check_real

__all__ = [
    "SDPG",
    "SDPGActor",
    "SDPGConfig",
    "SDPGCritic",
    "actor_controller",
    "cvar_of_returns",
    "episode_costs",
    "load_actor",
    "load_checkpoint",
    "packaged_actors",
    "quantile_huber_loss",
    "save_actor",
    "save_checkpoint",
]

FloatArray = NDArray[np.float64]
Tensor = Any  # torch.Tensor (torch is optional)


def _torch() -> Any:
    """Import torch, or say how to install it."""
    try:
        import torch
    except ImportError as error:
        message = (
            "rs3kit.baselines.sdpg needs torch: install the CPU build with "
            '`pip install torch==2.13.0` (or `pip install "rs3kit[torch]"`)'
        )
        raise ImportError(message) from error
    return torch


torch = _torch()


@dataclass(frozen=True)
class SDPGConfig:
    """SDPG's hyperparameters: the original work's unless a field says otherwise.

    The sources are ``params.py`` of ``qsh-zh/CVaR-SDPG`` (P, with its line)
    and its ``utils/network.py`` (N).

    Parameters
    ----------
    hidden : tuple of int, default (400, 300)
        The two hidden layers of the actor and the critic (P55-56 DENSE1/2).
    n_samples : int, default 51
        Return samples per state and action (P58 NUM_ATOMS).
    noise_dims : int, default 1
        Dimension of the critic's noise input ``z`` (P33).
    batch_size : int, default 256
        Transitions per gradient step (P32).
    actor_lr, critic_lr : float, default 1e-4
        Adam's learning rates (P49-50). The shipped actors
        (:func:`packaged_actors`) were trained with 1e-3 for both, ``tau =
        0.005`` and ``n_step = 1``: measured departures, see
        ``docs/experiments.md``.
    discount : float, default 0.99
        ``gamma`` (P44).
    n_step : int, default 5
        Steps of the returns ``r_t + ... + gamma^(n-1) r_(t+n-1)`` (P45).
    tau : float, default 0.001
        Soft target update ``theta' <- tau theta + (1 - tau) theta'`` after
        every gradient step (P61).
    replay_size : int, default 100000
        Replay capacity, oldest first out (P36).
    exploration : float, default 0.3
        Exploration noise ``N(0, 1) * exploration * u_max`` on the actor's
        action (P42), decayed by ``exploration_decay`` per episode (P43,
        0.9999).
    exploration_decay : float, default 0.9999
        See ``exploration``.
    level : float, default 0.9
        The CVaR level of the actor's objective: the mean of the lowest
        ``floor(n_samples * (1 - level))`` return samples. The original's
        ``CVaR_alpha`` is this level (P52); the RS3 paper's comparison uses
        0.9, its risk level.
    reward_scale : float, default 0.01
        Rewards are multiplied by this for training (the original divides
        them by 100, ``utils/env_wrapper.py``).
    batch_norm : bool, default True
        Batch normalisation in the actor (P63 USE_BATCH_NORM, N ``Actor_BN``).
    final_init : float, default 0.003
        Uniform range of the last layers' initial weights (P57).
    huber_kappa : float, default 1.0
        The quantile Huber loss's threshold (the TF default the original
        uses). Below it the loss is quadratic, so on returns that vary by
        less than ``kappa`` (the original scales rewards by 0.01) the
        samples approach expectiles rather than quantiles; a small value
        gives quantile regression.
    warmup : int, default 256
        Transitions in the replay before the first gradient step (the
        original's learner waits for more than a batch).
    updates_per_step : int, default 1
        Gradient steps per environment step. A departure: the original runs
        the actor and the learner in two threads, so the ratio is whatever
        their speeds give; here it is fixed, for reproducibility.
    bootstrap_truncated : bool, default False
        Whether a transition that ends at a time limit (gymnasium's
        ``truncated``) bootstraps from its last state, as one that runs on
        does; only ``terminated`` then stops the return. False is the
        original's target (the old gym's time limit reports ``done``, and
        nothing is bootstrapped at ``done``). True is the time-limit-correct
        target (Pardo et al., 2018): the observation holds no time, so with
        False a state gets the target of the episode's end near the limit
        and a bootstrapped one elsewhere.
    """

    hidden: tuple[int, int] = (400, 300)
    n_samples: int = 51
    noise_dims: int = 1
    batch_size: int = 256
    actor_lr: float = 1e-4
    critic_lr: float = 1e-4
    discount: float = 0.99
    n_step: int = 5
    tau: float = 0.001
    replay_size: int = 100_000
    exploration: float = 0.3
    exploration_decay: float = 0.9999
    level: float = 0.9
    reward_scale: float = 0.01
    batch_norm: bool = True
    final_init: float = 0.003
    huber_kappa: float = 1.0
    warmup: int = 256
    updates_per_step: int = 1
    bootstrap_truncated: bool = False

    def __post_init__(self) -> None:
        """Validate the settings."""
        if len(self.hidden) != 2:
            message = f"hidden must be two layer sizes, got {self.hidden!r}"
            raise ValueError(message)
        for size in self.hidden:
            check_positive_int(size, "hidden")
        for name in ("n_samples", "noise_dims", "batch_size", "n_step", "replay_size"):
            check_positive_int(getattr(self, name), name)
        check_positive_int(self.warmup, "warmup", minimum=0)
        check_positive_int(self.updates_per_step, "updates_per_step", minimum=0)
        for name in ("actor_lr", "critic_lr", "reward_scale", "final_init", "huber_kappa"):
            check_real(getattr(self, name), name, low=0.0, low_open=True)
        for name in ("discount", "tau", "exploration_decay"):
            check_real(getattr(self, name), name, low=0.0, high=1.0)
        check_real(self.exploration, "exploration", low=0.0)
        check_real(self.level, "level", low=0.0, high=1.0, high_open=True)
        if self.tail < 1:
            message = (
                f"level={self.level} keeps no sample of n_samples={self.n_samples}: "
                "floor(n_samples * (1 - level)) must be at least 1"
            )
            raise ValueError(message)
        for name in ("batch_norm", "bootstrap_truncated"):
            if not isinstance(getattr(self, name), bool):
                message = f"{name} must be True or False, got {getattr(self, name)!r}"
                raise TypeError(message)

    @property
    def tail(self) -> int:
        """The number of lowest return samples the actor's CVaR averages."""
        return math.floor(self.n_samples * (1.0 - self.level) + 1e-9)

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain JSON values.

        Returns
        -------
        dict
            Field name to value (``hidden`` as a list).
        """
        values = asdict(self)
        values["hidden"] = list(self.hidden)
        return values

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> SDPGConfig:
        """Settings from :meth:`to_dict`'s output.

        Parameters
        ----------
        values : dict
            Field name to value; unknown names are an error.

        Returns
        -------
        SDPGConfig
            The settings.

        Raises
        ------
        ValueError
            If a name is not a field.
        """
        known = {f.name for f in fields(cls)}
        unknown = set(values) - known
        if unknown:
            message = f"unknown SDPG settings {sorted(unknown)} (known: {sorted(known)})"
            raise ValueError(message)
        given = dict(values)
        if "hidden" in given:
            given["hidden"] = tuple(given["hidden"])
        return cls(**given)


def _features(x: Tensor, angles: Sequence[int]) -> Tensor:
    """States ``(B, nx)`` with each angle replaced by its cosine and sine (the networks' input)."""
    if not angles:
        return x
    parts = []
    for i in range(x.shape[-1]):
        column = x[..., i : i + 1]
        parts.extend([torch.cos(column), torch.sin(column)] if i in angles else [column])
    return torch.cat(parts, dim=-1)


def _uniform_(weight: Tensor, bound: float, generator: Any) -> None:
    """Fill a parameter uniformly in ``[-bound, bound]`` from ``generator``."""
    with torch.no_grad():
        weight.uniform_(-bound, bound, generator=generator)


def _linear(inputs: int, outputs: int, bound: float, generator: Any, *, bias: bool = True) -> Any:
    """A linear layer initialised uniformly in ``[-bound, bound]`` (global RNG untouched)."""
    with torch.random.fork_rng(devices=[]):  # nn.Linear's own init draws from the global RNG
        layer = torch.nn.Linear(inputs, outputs, bias=bias)
    _uniform_(layer.weight, bound, generator)
    if bias:
        _uniform_(layer.bias, bound, generator)
    return layer


class SDPGActor(torch.nn.Module):
    """The deterministic actor: states ``(B, nx)`` to controls ``(B, nu)`` inside the bounds.

    The original's ``Actor_BN``: batch norm of the input, two hidden layers
    with batch norm and ReLU, a tanh output scaled to ``[lower, upper]``.
    Angles enter as their cosine and sine. A ``torch.nn.Module``: wrap it in
    :class:`~rs3kit.policies.NeuralPolicy` (in ``eval()`` mode) to run it
    with rs3kit's simulators.

    Parameters
    ----------
    nx, nu : int
        State and control dimensions.
    lower, upper : array_like of shape (nu,)
        The control bounds (finite).
    angles : sequence of int, default ()
        The state entries that are angles.
    hidden : tuple of int, default (400, 300)
        The hidden layers.
    batch_norm : bool, default True
        Batch normalisation of the input and the hidden layers.
    final_init : float, default 0.003
        The last layer's initial weights are uniform in ``[-final_init, final_init]``.
    seed : int, default 0
        Seeds the initial weights (a generator of its own: torch's global
        random state is left as it was).
    """

    def __init__(
        self,
        nx: int,
        nu: int,
        lower: ArrayLike,
        upper: ArrayLike,
        *,
        angles: Sequence[int] = (),
        hidden: tuple[int, int] = (400, 300),
        batch_norm: bool = True,
        final_init: float = 0.003,
        seed: int = 0,
    ) -> None:
        super().__init__()
        nn = torch.nn
        low = as_array(lower, "lower", ndim=1, shape=(nu,))
        high = as_array(upper, "upper", ndim=1, shape=(nu,))
        check_finite(low, "lower")
        check_finite(high, "upper")
        if not (high > low).all():
            message = f"upper must exceed lower, got lower={low} and upper={high}"
            raise ValueError(message)
        generator = torch.Generator().manual_seed(seed)
        self.nx, self.nu, self.angles = nx, nu, tuple(int(a) for a in angles)
        width = nx + len(self.angles)
        norm = nn.BatchNorm1d if batch_norm else (lambda size: nn.Identity())
        self.input_norm = norm(width)
        self.first = _linear(width, hidden[0], 1.0 / math.sqrt(width), generator)
        self.first_norm = norm(hidden[0])
        self.second = _linear(hidden[0], hidden[1], 1.0 / math.sqrt(hidden[0]), generator)
        self.second_norm = norm(hidden[1])
        self.out = _linear(hidden[1], nu, final_init, generator)
        self.register_buffer("centre", torch.tensor((low + high) / 2, dtype=torch.float32))
        self.register_buffer("half_range", torch.tensor((high - low) / 2, dtype=torch.float32))

    def forward(self, x: Tensor) -> Tensor:
        """The controls of a batch of states.

        Parameters
        ----------
        x : torch.Tensor of shape (B, nx)
            States.

        Returns
        -------
        torch.Tensor of shape (B, nu)
            Controls inside the bounds.
        """
        h = self.input_norm(_features(x, self.angles))
        h = torch.relu(self.first_norm(self.first(h)))
        h = torch.relu(self.second_norm(self.second(h)))
        return self.centre + self.half_range * torch.tanh(self.out(h))


class SDPGCritic(torch.nn.Module):
    """The sample-based distributional critic: ``(s, a, z)`` to samples of the return.

    The original's ``Critic_BN`` (which has no batch norm): the state through
    a hidden layer; the sum of three linear maps (of that layer, of the
    action, of the noise ``z``) through ReLU; a linear output. Each noise
    sample ``z_k ~ N(0, 1)`` gives one return sample.

    Parameters
    ----------
    nx, nu : int
        State and control dimensions.
    angles : sequence of int, default ()
        The state entries that are angles.
    hidden : tuple of int, default (400, 300)
        The hidden layers.
    noise_dims : int, default 1
        Dimension of ``z``.
    final_init : float, default 0.003
        The output layer's initial weights are uniform in ``[-final_init, final_init]``.
    seed : int, default 0
        Seeds the initial weights (torch's global random state is left alone).
    """

    def __init__(
        self,
        nx: int,
        nu: int,
        *,
        angles: Sequence[int] = (),
        hidden: tuple[int, int] = (400, 300),
        noise_dims: int = 1,
        final_init: float = 0.003,
        seed: int = 0,
    ) -> None:
        super().__init__()
        generator = torch.Generator().manual_seed(seed)
        self.nx, self.nu, self.angles = nx, nu, tuple(int(a) for a in angles)
        self.noise_dims = noise_dims
        width = nx + len(self.angles)
        joint = 1.0 / math.sqrt(hidden[0] + nu)
        self.state = _linear(width, hidden[0], 1.0 / math.sqrt(width), generator)
        self.from_state = _linear(hidden[0], hidden[1], joint, generator)
        self.from_action = _linear(nu, hidden[1], joint, generator, bias=False)
        self.from_noise = _linear(
            noise_dims, hidden[1], 1.0 / math.sqrt(hidden[0] + 1), generator, bias=False
        )
        self.out = _linear(hidden[1], 1, final_init, generator)

    def forward(self, x: Tensor, u: Tensor, z: Tensor) -> Tensor:
        """Return samples of each state and action.

        Parameters
        ----------
        x : torch.Tensor of shape (B, nx)
            States.
        u : torch.Tensor of shape (B, nu)
            Actions.
        z : torch.Tensor of shape (B, K, noise_dims)
            Noise samples.

        Returns
        -------
        torch.Tensor of shape (B, K)
            One return sample per noise sample.
        """
        h = torch.relu(self.state(_features(x, self.angles)))
        joint = self.from_state(h) + self.from_action(u)  # (B, hidden)
        mixed = torch.relu(joint[:, None, :] + self.from_noise(z))  # (B, K, hidden)
        return self.out(mixed)[..., 0]


def quantile_huber_loss(online: Tensor, target: Tensor, kappa: float = 1.0) -> Tensor:
    r"""The sample-based distributional Bellman loss: quantile Huber between sorted samples.

    With the online samples sorted, :math:`\theta_1 \le \dots \le
    \theta_K`, sample :math:`j` is read as the quantile at :math:`\tau_j =
    (2j - 1) / (2K)`; for every target sample :math:`y_i`,
    :math:`u_{ij} = y_i - \theta_j` is penalised by :math:`|\tau_j -
    1\{u_{ij} < 0\}| \, H_\kappa(u_{ij}) / \kappa` (the Huber loss
    :math:`H_\kappa`), summed over :math:`j`, averaged over :math:`i` and
    the batch.

    Parameters
    ----------
    online : torch.Tensor of shape (B, K)
        The critic's samples (the gradient flows through them).
    target : torch.Tensor of shape (B, K')
        Samples of the Bellman target (treated as constants).
    kappa : float, default 1.0
        The Huber threshold.

    Returns
    -------
    torch.Tensor of shape ()
        The loss.
    """
    theta = torch.sort(online, dim=1).values
    y = target.detach()
    k = theta.shape[1]
    tau = (torch.arange(k, dtype=theta.dtype, device=theta.device) + 0.5) / k
    online_j, target_i = theta[:, None, :], y[:, :, None]
    shape = (theta.shape[0], y.shape[1], k)
    # The fused Huber of u_ij = y_i - theta_j; the weight |tau_j - 1{u_ij < 0}|.
    huber = torch.nn.functional.huber_loss(
        online_j.expand(shape), target_i.expand(shape), reduction="none", delta=kappa
    )
    weight = torch.where(target_i < online_j.detach(), 1.0 - tau, tau)
    return (weight * huber).sum(dim=2).mean() / kappa


def cvar_of_returns(samples: Tensor, tail: int) -> Tensor:
    """The CVaR of sampled returns: the mean of each row's ``tail`` lowest samples.

    Parameters
    ----------
    samples : torch.Tensor of shape (B, K)
        Return samples (higher is better).
    tail : int
        How many of the lowest to average (``1 <= tail <= K``).

    Returns
    -------
    torch.Tensor of shape (B,)
        The mean of the worst ``tail`` returns of each row (differentiable).

    Raises
    ------
    ValueError
        If ``tail`` is not in ``[1, K]``.

    Examples
    --------
    >>> import torch
    >>> samples = torch.tensor([[5.0, 1.0, 4.0, 2.0, 3.0], [0.0, -6.0, 6.0, 2.0, 2.0]])
    >>> cvar_of_returns(samples, 2)  # (1 + 2) / 2 and (-6 + 0) / 2
    tensor([ 1.5000, -3.0000])
    """
    if not 1 <= tail <= samples.shape[1]:
        message = f"tail must be in [1, {samples.shape[1]}], got {tail}"
        raise ValueError(message)
    return torch.sort(samples, dim=1).values[:, :tail].mean(dim=1)


class _Replay:
    """A ring buffer of n-step transitions ``(s, a, R, s', bootstrap)``.

    ``bootstrap`` is ``gamma^k`` for a transition whose ``k``-th successor
    state ``s'`` was reached (``k = n`` but at an episode's end), 0 where the
    episode ended first: at a time limit too, unless
    ``SDPGConfig.bootstrap_truncated`` (the original bootstraps nothing at an
    episode's end).
    """

    def __init__(self, capacity: int, nx: int, nu: int) -> None:
        self.capacity = capacity
        self.states = np.zeros((capacity, nx), dtype=np.float32)
        self.actions = np.zeros((capacity, nu), dtype=np.float32)
        self.returns = np.zeros(capacity, dtype=np.float32)
        self.next_states = np.zeros((capacity, nx), dtype=np.float32)
        self.bootstrap = np.zeros(capacity, dtype=np.float32)
        self.size = 0
        self.position = 0

    def add(
        self, state: FloatArray, action: FloatArray, ret: float, after: FloatArray, weight: float
    ) -> None:
        i = self.position
        self.states[i], self.actions[i], self.returns[i] = state, action, ret
        self.next_states[i], self.bootstrap[i] = after, weight
        self.position = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, n: int, rng: np.random.Generator) -> list[Tensor]:
        index = rng.integers(self.size, size=n)
        arrays = (self.states, self.actions, self.returns, self.next_states, self.bootstrap)
        return [torch.from_numpy(a[index]) for a in arrays]


class SDPG:
    """The SDPG agent: actor, distributional critic, their targets, replay and training.

    Parameters
    ----------
    nx, nu : int
        State and control dimensions of the task.
    lower, upper : array_like of shape (nu,)
        The control bounds.
    angles : sequence of int, default ()
        The state entries that are angles (the networks read their cosine and sine).
    config : SDPGConfig, optional
        The hyperparameters (the original work's by default).
    seed : int, default 0
        Seeds the networks' initial weights and the agent's torch generator
        (the critic's noise). Sampling the replay and the exploration noise
        take the ``rng`` of :meth:`train`.

    Attributes
    ----------
    actor, critic : SDPGActor, SDPGCritic
        The trained networks.
    steps : int
        Environment steps taken in training.
    episodes : int
        Episodes finished in training.
    updates : int
        Gradient steps taken.
    """

    def __init__(
        self,
        nx: int,
        nu: int,
        lower: ArrayLike,
        upper: ArrayLike,
        *,
        angles: Sequence[int] = (),
        config: SDPGConfig | None = None,
        seed: int = 0,
    ) -> None:
        self.config = SDPGConfig() if config is None else config
        if not isinstance(self.config, SDPGConfig):
            message = f"config must be an SDPGConfig, got {type(self.config).__name__}"
            raise TypeError(message)
        c = self.config
        self.nx = check_positive_int(nx, "nx")
        self.nu = check_positive_int(nu, "nu")
        self.angles = tuple(int(a) for a in angles)
        if any(not 0 <= a < nx for a in self.angles):
            message = f"angles must index the {nx} states, got {self.angles}"
            raise ValueError(message)
        seed = check_positive_int(seed, "seed", minimum=0)
        shared = {"angles": self.angles, "hidden": c.hidden, "final_init": c.final_init}
        self.actor = SDPGActor(nx, nu, lower, upper, batch_norm=c.batch_norm, seed=seed, **shared)
        self.critic = SDPGCritic(nx, nu, noise_dims=c.noise_dims, seed=seed + 1, **shared)
        self.target_actor = SDPGActor(
            nx, nu, lower, upper, batch_norm=c.batch_norm, seed=seed, **shared
        )
        self.target_critic = SDPGCritic(nx, nu, noise_dims=c.noise_dims, seed=seed + 1, **shared)
        self.target_actor.load_state_dict(self.actor.state_dict())
        self.target_critic.load_state_dict(self.critic.state_dict())
        for target in (self.target_actor, self.target_critic):
            target.eval()
            target.requires_grad_(False)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=c.actor_lr)
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=c.critic_lr)
        self.generator = torch.Generator().manual_seed(seed + 2)
        self.replay = _Replay(c.replay_size, nx, nu)
        self.upper_magnitude = float(
            np.max(np.abs(np.concatenate([np.ravel(lower), np.ravel(upper)])))
        )
        self.steps = 0
        self.episodes = 0
        self.updates = 0

    def act(self, state: ArrayLike) -> FloatArray:
        """The actor's control at a state (no exploration noise; eval-mode batch norm).

        Parameters
        ----------
        state : array_like of shape (nx,)
            The state.

        Returns
        -------
        ndarray of shape (nu,)
            The control, inside the bounds.
        """
        x = as_array(state, "state", ndim=1, shape=(self.nx,))
        check_finite(x, "state")
        self.actor.eval()
        return _control(self.actor, x)

    def _noise(self, batch: int) -> Tensor:
        """Critic noise ``z ~ N(0, 1)`` of shape ``(batch, K, noise_dims)``."""
        c = self.config
        return torch.randn((batch, c.n_samples, c.noise_dims), generator=self.generator)

    def update(self, rng: np.random.Generator) -> tuple[float, float]:
        """One gradient step of the critic, then of the actor, then the soft target update.

        Parameters
        ----------
        rng : numpy.random.Generator
            Draws the minibatch.

        Returns
        -------
        critic_loss : float
            The quantile Huber loss before the step.
        actor_objective : float
            The batch mean of the CVaR of the sampled returns before the step.
        """
        c = self.config
        states, actions, returns, after, bootstrap = self.replay.sample(c.batch_size, rng)
        with torch.no_grad():
            following = self.target_actor(after)
            future = self.target_critic(after, following, self._noise(c.batch_size))
            target = returns[:, None] + bootstrap[:, None] * future
        self.critic.train()
        critic_loss = quantile_huber_loss(
            self.critic(states, actions, self._noise(c.batch_size)), target, c.huber_kappa
        )
        self.critic_optimizer.zero_grad()
        critic_loss.backward()
        self.critic_optimizer.step()
        self.actor.train()
        samples = self.critic(states, self.actor(states), self._noise(c.batch_size))
        objective = cvar_of_returns(samples, c.tail).mean()
        self.actor_optimizer.zero_grad()
        (-objective).backward()
        self.actor_optimizer.step()
        self.critic_optimizer.zero_grad()  # the actor's step left gradients in the critic
        self._soft_update()
        self.updates += 1
        return float(critic_loss.detach()), float(objective.detach())

    def _soft_update(self) -> None:
        """``target <- tau online + (1 - tau) target``, parameters and batch-norm statistics."""
        tau = self.config.tau
        with torch.no_grad():
            for online, target in (
                (self.actor, self.target_actor),
                (self.critic, self.target_critic),
            ):
                for mine, theirs in zip(
                    online.state_dict().values(), target.state_dict().values(), strict=True
                ):
                    if theirs.dtype.is_floating_point:
                        theirs.lerp_(mine, tau)
                    else:
                        theirs.copy_(mine)

    def train(
        self,
        env: Any,
        steps: int,
        *,
        rng: np.random.Generator,
        on_episode: Any = None,
    ) -> list[float]:
        """Train on a gymnasium environment for ``steps`` more environment steps.

        Each step applies the actor's control plus the exploration noise,
        stores the n-step transitions and, once the replay holds
        ``config.warmup`` of them, takes ``config.updates_per_step``
        gradient steps. An episode ends when the environment terminates or
        truncates; it is reset with a seed drawn from ``rng``.

        Parameters
        ----------
        env : gymnasium.Env
            The task (observations are the states ``(nx,)``, actions ``(nu,)``).
        steps : int
            Environment steps to take (an unfinished episode is dropped at the end).
        rng : numpy.random.Generator
            Episode seeds, exploration noise and minibatches.
        on_episode : callable, optional
            Called with ``(agent, episode_return)`` after every episode
            (the undiscounted, unscaled return).

        Returns
        -------
        list of float
            The return of every finished episode.
        """
        steps = check_positive_int(steps, "steps")
        c = self.config
        returns: list[float] = []
        taken = 0
        while taken < steps:
            state, _ = env.reset(seed=int(rng.integers(2**31)))
            scale = c.exploration * self.upper_magnitude * c.exploration_decay**self.episodes
            window: list[tuple[FloatArray, FloatArray, float]] = []
            total, done = 0.0, False
            while not done and taken < steps:
                action = self.act(state) + scale * rng.standard_normal(self.nu)
                after, reward, terminated, truncated, _ = env.step(action)
                done = bool(terminated or truncated)
                if not np.isfinite(reward):
                    message = (
                        f"the environment returned the reward {reward} (a diverged state?): "
                        "SDPG needs finite rewards"
                    )
                    raise ValueError(message)
                total += float(reward)
                window.append(
                    (np.asarray(state), np.asarray(action), c.reward_scale * float(reward))
                )
                if done:  # every window that holds the episode's last step
                    keep = truncated and not terminated and c.bootstrap_truncated
                    while window:
                        self._store(window, after, bootstrap=keep)
                        window.pop(0)
                elif len(window) == c.n_step:
                    self._store(window, after, bootstrap=True)
                    window.pop(0)
                state = after
                taken += 1
                self.steps += 1
                if self.replay.size >= max(c.warmup, 1):
                    for _ in range(c.updates_per_step):
                        self.update(rng)
            if done:
                self.episodes += 1
                returns.append(total)
                if on_episode is not None:
                    on_episode(self, total)
        return returns

    def _store(
        self,
        window: list[tuple[FloatArray, FloatArray, float]],
        after: FloatArray,
        *,
        bootstrap: bool,
    ) -> None:
        """Store the n-step transition that starts the window (``after`` follows its end)."""
        gamma = self.config.discount
        ret = sum(gamma**k * r for k, (_, _, r) in enumerate(window))
        first_state, first_action, _ = window[0]
        self.replay.add(
            first_state,
            first_action,
            ret,
            np.asarray(after),
            gamma ** len(window) if bootstrap else 0.0,
        )


def _replay_state(replay: _Replay) -> dict[str, Any]:
    """The filled part of the replay, in storage order, as tensors."""
    arrays = {
        "states": replay.states,
        "actions": replay.actions,
        "returns": replay.returns,
        "next_states": replay.next_states,
        "bootstrap": replay.bootstrap,
    }
    state: dict[str, Any] = {
        k: torch.from_numpy(v[: replay.size].copy()) for k, v in arrays.items()
    }
    state["position"] = replay.position
    return state


def _load_replay(replay: _Replay, state: dict[str, Any]) -> None:
    """Refill a replay from :func:`_replay_state`'s output."""
    size = state["states"].shape[0]
    if size > replay.capacity:
        message = f"the checkpoint's replay holds {size} transitions, more than {replay.capacity}"
        raise ValueError(message)
    for name in ("states", "actions", "returns", "next_states", "bootstrap"):
        getattr(replay, name)[:size] = state[name].numpy()
    replay.size, replay.position = size, int(state["position"])


def save_checkpoint(
    agent: SDPG, path: str | Path, rng: np.random.Generator, **metadata: Any
) -> Path:
    """Write everything training needs to go on: networks, optimisers, replay, generators.

    Resuming from a checkpoint taken between episodes (``on_episode`` of
    :meth:`SDPG.train`) continues exactly as the uninterrupted run would.

    Parameters
    ----------
    agent : SDPG
        The agent.
    path : str or Path
        The file (``.pt``).
    rng : numpy.random.Generator
        The training generator (its state is stored).
    **metadata
        JSON values stored beside it.

    Returns
    -------
    Path
        The file written.
    """
    target = Path(path)
    payload = {
        "config": agent.config.to_dict(),
        "spec": {"nx": agent.nx, "nu": agent.nu, "angles": list(agent.angles)},
        "networks": {
            name: getattr(agent, name).state_dict()
            for name in ("actor", "critic", "target_actor", "target_critic")
        },
        "optimisers": {
            "actor": agent.actor_optimizer.state_dict(),
            "critic": agent.critic_optimizer.state_dict(),
        },
        "replay": _replay_state(agent.replay),
        "counters": {"steps": agent.steps, "episodes": agent.episodes, "updates": agent.updates},
        "generator": agent.generator.get_state(),
        "rng": json.dumps(rng.bit_generator.state),
        "metadata": json.loads(json.dumps(metadata)),
    }
    temporary = target.with_suffix(target.suffix + ".tmp")
    torch.save(payload, temporary)
    temporary.replace(target)  # a crash mid-write leaves the last checkpoint whole
    return target


def load_checkpoint(agent: SDPG, path: str | Path) -> tuple[np.random.Generator, dict[str, Any]]:
    """Restore an agent from :func:`save_checkpoint`'s file.

    Parameters
    ----------
    agent : SDPG
        An agent made with the same dimensions and config.
    path : str or Path
        The file.

    Returns
    -------
    rng : numpy.random.Generator
        The training generator, in its saved state.
    metadata : dict
        What was stored beside it.

    Raises
    ------
    ValueError
        If the file is not a checkpoint or was made with other settings.
    """
    source = Path(path)
    try:
        payload = torch.load(source, weights_only=True)
        config = SDPGConfig.from_dict(payload["config"])
        spec = payload["spec"]
    except (OSError, KeyError, TypeError, RuntimeError) as error:
        message = f"{source} is not an SDPG checkpoint: {error}"
        raise ValueError(message) from error
    expected = {"nx": agent.nx, "nu": agent.nu, "angles": list(agent.angles)}
    if config != agent.config or spec != expected:
        message = (
            f"{source} was trained with other settings ({spec}, {config}); "
            f"this agent has {expected}, {agent.config}"
        )
        raise ValueError(message)
    for name, state in payload["networks"].items():
        getattr(agent, name).load_state_dict(state)
    agent.actor_optimizer.load_state_dict(payload["optimisers"]["actor"])
    agent.critic_optimizer.load_state_dict(payload["optimisers"]["critic"])
    _load_replay(agent.replay, payload["replay"])
    counters = payload["counters"]
    agent.steps, agent.episodes, agent.updates = (
        int(counters["steps"]),
        int(counters["episodes"]),
        int(counters["updates"]),
    )
    agent.generator.set_state(payload["generator"])
    rng = np.random.default_rng()
    rng.bit_generator.state = json.loads(payload["rng"])
    return rng, payload.get("metadata", {})


def actor_controller(actor: SDPGActor) -> Any:
    """A trained actor as a fixed-policy controller for rs3kit's simulators.

    Parameters
    ----------
    actor : SDPGActor
        The actor (switched to ``eval()``: batch norm uses its statistics).

    Returns
    -------
    PolicyController
        ``act(state (nx,)) -> control (nu,)`` through a
        :class:`~rs3kit.policies.NeuralPolicy` (float32, the actor's dtype);
        ``run_setup(setup, episodes, controller=...)`` evaluates it on Table
        1's plant and seeds.
    """
    from rs3kit.mpc import PolicyController
    from rs3kit.policies import NeuralPolicy

    if not isinstance(actor, SDPGActor):
        message = f"actor must be an SDPGActor, got {type(actor).__name__}"
        raise TypeError(message)
    actor.eval()
    policy = NeuralPolicy(actor, actor.nx, actor.nu, 1, dtype="float32")
    return PolicyController(policy, policy.initial_parameters())


def _control(actor: SDPGActor, state: ArrayLike) -> FloatArray:
    """The actor's control (nu,) at one state (nx,), in float64."""
    with torch.no_grad():
        x = torch.as_tensor(np.asarray(state), dtype=torch.float32)[None]
        return actor(x)[0].double().numpy()


def episode_costs(actor: SDPGActor, env: Any, episodes: int, *, seed: int) -> FloatArray:
    """The costs (negated returns) of an actor's episodes in an environment.

    The actor acts alone (no exploration noise; it is switched to ``eval()``,
    so batch norm uses its statistics, and left there); the environment's
    own noise is what varies between episodes.

    Parameters
    ----------
    actor : SDPGActor
        The actor.
    env : gymnasium.Env
        The task (``rs3kit/Pendulum-v0``, ``rs3kit/CartPole-v0``, ...), run
        until it terminates or truncates.
    episodes : int
        The number of episodes.
    seed : int
        Episode ``k`` starts with ``env.reset(seed=seed + k)``; at least 0.

    Returns
    -------
    ndarray of shape (episodes,)
        The cost of each episode, ``-sum(rewards)``.

    Raises
    ------
    TypeError
        If ``actor`` is not an :class:`SDPGActor`.
    ValueError
        If ``episodes`` is not a positive integer or ``seed`` is negative.
    """
    if not isinstance(actor, SDPGActor):
        message = f"actor must be an SDPGActor, got {type(actor).__name__}"
        raise TypeError(message)
    episodes = check_positive_int(episodes, "episodes")
    seed = check_positive_int(seed, "seed", minimum=0)
    actor.eval()
    costs = np.empty(episodes)
    for k in range(episodes):
        state, _ = env.reset(seed=seed + k)
        total, done = 0.0, False
        while not done:
            state, reward, terminated, truncated, _ = env.step(_control(actor, state))
            total += float(reward)
            done = bool(terminated or truncated)
        costs[k] = -total
    return costs


def packaged_actors() -> Path:
    """The folder of the trained actors shipped with rs3kit.

    Returns
    -------
    pathlib.Path
        ``SYSTEM-sS/`` for each Table 1 setting trained, each with the
        ``actor.pt`` (its training command, seed and wall time in its
        metadata), ``settings.json`` and ``training.json`` that ``rs3kit
        train sdpg`` wrote; ``rs3kit reproduce table1 --sdpg`` evaluates them.
    """
    return Path(__file__).parent / "data" / "sdpg"


def save_actor(actor: SDPGActor, path: str | Path, **metadata: Any) -> Path:
    """Write an actor (its architecture, bounds and weights) to a file.

    Parameters
    ----------
    actor : SDPGActor
        The actor.
    path : str or Path
        The file (``.pt``).
    **metadata
        JSON values stored beside it (the training command, seed, wall time).

    Returns
    -------
    Path
        The file written.
    """
    if not isinstance(actor, SDPGActor):
        message = f"actor must be an SDPGActor, got {type(actor).__name__}"
        raise TypeError(message)
    target = Path(path)
    spec = {
        "nx": actor.nx,
        "nu": actor.nu,
        "lower": (actor.centre - actor.half_range).tolist(),
        "upper": (actor.centre + actor.half_range).tolist(),
        "angles": list(actor.angles),
        "hidden": [actor.first.out_features, actor.second.out_features],
        "batch_norm": isinstance(actor.first_norm, torch.nn.BatchNorm1d),
    }
    payload = {
        "spec": spec,
        "metadata": json.loads(json.dumps(metadata)),
        "state_dict": {k: v.detach().clone() for k, v in actor.state_dict().items()},
    }
    torch.save(payload, target)
    return target


def load_actor(path: str | Path) -> tuple[SDPGActor, dict[str, Any]]:
    """Read an actor written by :func:`save_actor`, in ``eval()`` mode.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    actor : SDPGActor
        The actor, with the saved weights exactly.
    metadata : dict
        What was stored beside it.

    Raises
    ------
    ValueError
        If the file is not an SDPG actor.
    """
    source = Path(path)
    if not source.is_file():
        message = f"no actor file at {source}"
        raise ValueError(message)
    try:
        payload = torch.load(source, weights_only=True)
        spec = payload["spec"]
        actor = SDPGActor(
            spec["nx"],
            spec["nu"],
            spec["lower"],
            spec["upper"],
            angles=spec["angles"],
            hidden=tuple(spec["hidden"]),
            batch_norm=spec["batch_norm"],
        )
        actor.load_state_dict(payload["state_dict"])
    except (KeyError, TypeError, RuntimeError) as error:
        message = f"{source} is not an SDPG actor file: {error}"
        raise ValueError(message) from error
    actor.eval()
    return actor, payload.get("metadata", {})
