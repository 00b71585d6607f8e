"""What feedback buys: linear feedback in the MPC, and a neural policy trained offline.

- :func:`compare_feedback`: RS3 with linear feedback against open-loop plans
  on a Table 1 setting, the same budget and seeds.
- :func:`train_neural_pendulum`: risk-sensitive policy search (RS3 over a
  network's weights, CVaR(0.9) over random initial states) for a pendulum
  swing-up policy, which then runs with no online optimisation
  (:class:`~rs3kit.mpc.PolicyController`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rs3kit.compile import compile_rollout
from rs3kit.experiments.comparison import ComparisonSetup, pendulum_setup, run_setup
from rs3kit.experiments.settings import load_settings
from rs3kit.policies import NeuralPolicy
from rs3kit.risk import CVaR
from rs3kit.sampling import AdaptiveGaussian
from rs3kit.search import ConstantSchedule, SearchConfig, StochasticSearch
from rs3kit.shape import Exponential
from rs3kit.sim import Evaluation

__all__ = [
    "FeedbackComparison",
    "NeuralTraining",
    "NeuralTrainingResult",
    "compare_feedback",
    "pendulum_network",
    "swing_up_rate",
    "train_neural_pendulum",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class FeedbackComparison:
    """Open-loop against linear-feedback RS3 on one setting.

    Parameters
    ----------
    setup : ComparisonSetup
        The open-loop setting (the feedback run changes only the policy).
    open_loop, feedback : Evaluation
        Episode costs and their mean, VaR and CVaR.
    """

    setup: ComparisonSetup
    open_loop: Evaluation
    feedback: Evaluation


def compare_feedback(
    setup: ComparisonSetup | None = None, *, episodes: int = 50, seed: int = 1000
) -> FeedbackComparison:
    """Run a setting with open-loop plans and with linear feedback, same budget and seeds.

    The feedback run is the same setting with ``policy="linear_feedback"``
    and the hand settings' gain variance (0.1 for the pendulum, 1 for the
    cart-pole).

    Parameters
    ----------
    setup : ComparisonSetup, optional
        The setting (the pendulum with N(0, 2^2) control noise by default).
    episodes : int, default 50
        Episodes per policy.
    seed : int, default 1000
        The first seed.

    Returns
    -------
    FeedbackComparison
        Both evaluations.
    """
    base = pendulum_setup(2.0) if setup is None else setup
    gain = load_settings("hand").cell(base.system, base.noise, "linear_feedback").gain_variance
    open_loop, _ = run_setup(base, episodes, seed=seed)
    feedback, _ = run_setup(
        replace(base, policy="linear_feedback", gain_variance=gain), episodes, seed=seed
    )
    return FeedbackComparison(base, open_loop, feedback)


def pendulum_network(hidden: int = 16, *, seed: int = 0) -> Any:
    """A small swing-up network: ``[cos theta, sin theta, theta_dot / 8] -> 10 tanh(.)``.

    Parameters
    ----------
    hidden : int, default 16
        Hidden units (one tanh layer).
    seed : int, default 0
        Seeds a local ``torch.Generator`` that draws the initial weights
        (torch's default initialisation of ``torch.nn.Linear``, the same
        weights as ``torch.manual_seed(seed)`` before building the layers);
        no global random state, CPU or GPU, is read or changed.

    Returns
    -------
    torch.nn.Module
        Maps states ``(..., 2)`` to torques ``(..., 1)`` inside ``|u| <= 10``.

    Raises
    ------
    ImportError
        Without torch.
    """
    from rs3kit.policies.neural import _torch

    torch = _torch()
    generator = torch.Generator().manual_seed(int(seed))

    def layer(inputs: int, outputs: int) -> Any:
        """``torch.nn.Linear(inputs, outputs)`` initialised as torch does, from ``generator``."""
        linear = torch.nn.utils.skip_init(torch.nn.Linear, inputs, outputs)  # draws nothing
        bound = 1.0 / math.sqrt(inputs)  # kaiming_uniform_(a=sqrt(5)) is U(-bound, bound)
        with torch.no_grad():
            torch.nn.init.kaiming_uniform_(linear.weight, a=math.sqrt(5), generator=generator)
            torch.nn.init.uniform_(linear.bias, -bound, bound, generator=generator)
        return linear

    class SwingUp(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.hidden = layer(3, hidden)
            self.out = layer(hidden, 1)

        def forward(self, x: Any) -> Any:
            features = torch.stack(
                [torch.cos(x[..., 0]), torch.sin(x[..., 0]), x[..., 1] / 8.0], dim=-1
            )
            return 10.0 * torch.tanh(self.out(torch.tanh(self.hidden(features))))

    return SwingUp().double()


@dataclass(frozen=True)
class NeuralTraining:
    """Settings of the offline policy search.

    Parameters
    ----------
    hidden : int, default 16
        Hidden units.
    horizon : int, default 60
        Steps of a training rollout (3 s at dt = 0.05).
    n_samples : int, default 64
        Candidate weight vectors per iteration.
    n_scenarios : int, default 16
        Initial states per iteration: ``theta ~ U(-pi, pi)``,
        ``theta_dot ~ U(-1, 1)`` (gymnasium's reset), fresh every iteration
        and shared by all candidates.
    iterations : int, default 200
        Search iterations (Polyak averaging over the later half).
    variance : float, default 0.1
        Initial sampling variance of every weight (``AdaptiveGaussian``).
    kappa : float, default 0.02
        Inverse temperature of the exponential shape (episode costs are in
        the hundreds).
    step_size : float, default 0.5
        Constant step of the search.
    gamma : float, default 0.9
        The CVaR level over the initial states.
    """

    hidden: int = 16
    horizon: int = 60
    n_samples: int = 64
    n_scenarios: int = 16
    iterations: int = 200
    variance: float = 0.1
    kappa: float = 0.02
    step_size: float = 0.5
    gamma: float = 0.9


@dataclass(frozen=True)
class NeuralTrainingResult:
    """A trained network policy.

    Parameters
    ----------
    policy : NeuralPolicy
        The policy (its module holds the trained weights).
    weights : ndarray of shape (D,)
        The trained weights (the Polyak-averaged mean).
    risk_history : ndarray of shape (K, N)
        CVaR of every candidate at every iteration.
    wall_time_s : float
        Training time.
    """

    policy: NeuralPolicy
    weights: FloatArray
    risk_history: FloatArray
    wall_time_s: float


def train_neural_pendulum(
    config: NeuralTraining | None = None, *, seed: int = 0
) -> NeuralTrainingResult:
    """Train a swing-up network offline by RS3 over its weights.

    Parameters
    ----------
    config : NeuralTraining, optional
        The settings (defaults as documented there).
    seed : int, default 0
        Seeds the network's initialisation, the search and the initial
        states (independent streams).

    Returns
    -------
    NeuralTrainingResult
        The policy with its trained weights loaded.
    """
    from rs3kit.systems import Pendulum

    settings = NeuralTraining() if config is None else config
    setup = pendulum_setup(0.0)
    model, cost = Pendulum(), setup.cost()
    policy = NeuralPolicy(pendulum_network(settings.hidden, seed=seed), 2, 1, settings.horizon)
    rollout = compile_rollout(model, cost, settings.horizon, policy=policy)
    search_stream, state_stream = np.random.SeedSequence(seed).spawn(2)
    states = np.random.default_rng(state_stream)

    def evaluate(eta: FloatArray) -> FloatArray:
        m = settings.n_scenarios
        x0 = np.column_stack([states.uniform(-np.pi, np.pi, m), states.uniform(-1.0, 1.0, m)])
        return rollout(x0, None, policy.blocks(eta))

    search = StochasticSearch(
        AdaptiveGaussian(policy.initial_parameters(), np.full(policy.dim, settings.variance)),
        CVaR(settings.gamma),
        Exponential(settings.kappa),
        SearchConfig(
            n_samples=settings.n_samples,
            n_iterations=settings.iterations,
            step_size=ConstantSchedule(settings.step_size),
            polyak_from=0.5,
            include_mean=True,
        ),
    )
    start = time.perf_counter()
    result = search.minimize(evaluate, rng=np.random.default_rng(search_stream))
    wall = time.perf_counter() - start
    weights = result.averaged.mean.copy()
    policy.load(weights)
    return NeuralTrainingResult(policy, weights, result.risk_history, wall)


def swing_up_rate(
    policy: NeuralPolicy,
    weights: FloatArray,
    *,
    starts: int = 100,
    steps: int = 100,
    tolerance: float = 0.1,
    seed: int = 1,
) -> tuple[float, FloatArray]:
    """Run a trained policy from random starts, with no optimisation: how often it ends upright.

    Parameters
    ----------
    policy : NeuralPolicy
        The policy.
    weights : ndarray of shape (D,)
        Its weights.
    starts : int, default 100
        Initial states, drawn as in training (other seeds).
    steps : int, default 100
        Episode length (5 s).
    tolerance : float, default 0.1
        Upright means a final ``|theta| < tolerance`` (wrapped).
    seed : int, default 1
        Seeds the initial states.

    Returns
    -------
    rate : float
        The fraction of starts that end upright.
    costs : ndarray of shape (starts,)
        The episode costs.
    """
    from rs3kit.systems import Pendulum

    rng = np.random.default_rng(seed)
    x0 = np.column_stack([rng.uniform(-np.pi, np.pi, starts), rng.uniform(-1.0, 1.0, starts)])
    runner = _with_horizon(policy, steps)
    rollout = compile_rollout(Pendulum(), pendulum_setup(0.0).cost(), steps, policy=runner)
    result = rollout.trajectories(x0, None, runner.blocks(weights[None]))
    theta = result.states[0, :, -1, 0]
    wrapped = (theta + np.pi) % (2 * np.pi) - np.pi
    return float(np.mean(np.abs(wrapped) < tolerance)), result.costs[0]


def _with_horizon(policy: NeuralPolicy, horizon: int) -> NeuralPolicy:
    """The same network (shared module) over another horizon."""
    return NeuralPolicy(policy.module, policy.nx, policy.nu, horizon, dtype=policy.dtype)
