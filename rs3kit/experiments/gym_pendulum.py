"""RS3 on gymnasium's own ``Pendulum-v1``: the environment as the plant.

Gymnasium's pendulum (torque in ``[-2, 2]``, speed clipped to 8, random
starts ``theta ~ U(-pi, pi)``, ``theta_dot ~ U(-1, 1)``, 200 steps, reward
``-(theta^2 + 0.1 theta_dot^2 + 0.001 u^2)``) is run by
:func:`~rs3kit.sim.simulate_env`; the controller plans on
:meth:`Pendulum.gym() <rs3kit.systems.Pendulum.gym>`, which follows the
environment's equations, with the reward's cost. There is no noise, so one
scenario suffices and the risk measure is the expectation (RS3 is then
MPPI with a truncated Gaussian). ``benchmarks/gym_pendulum.py`` compares it
with pytorch_mppi on the same environment and seeds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rs3kit._validation import check_positive_int
from rs3kit.costs import QuadraticCost
from rs3kit.mpc import RS3Config, RS3Controller
from rs3kit.policies import OpenLoopPolicy
from rs3kit.risk import Expectation
from rs3kit.sampling import TruncatedGaussian
from rs3kit.scenarios import ControlNoise
from rs3kit.search import ConstantSchedule
from rs3kit.shape import Exponential
from rs3kit.systems import Pendulum

__all__ = [
    "PENDULUM_V1_COST",
    "PendulumV1Result",
    "pendulum_v1_controller",
    "run_pendulum_v1",
]

#: ``Pendulum-v1``'s cost (minus its reward): ``theta^2 + 0.1 theta_dot^2 + 0.001 u^2``, wrapped.
PENDULUM_V1_COST = QuadraticCost([1.0, 0.1], [0.001], [0.0, 0.0], angles=(0,))


def pendulum_v1_controller(
    *,
    horizon: int = 20,
    n_samples: int = 256,
    n_iterations: int = 4,
    kappa: float = 1.0,
    variance: float = 1.0,
) -> RS3Controller:
    """An RS3 controller for gymnasium's ``Pendulum-v1``.

    Parameters
    ----------
    horizon : int, default 20
        Planning horizon (1 s).
    n_samples : int, default 256
        Candidates ``N``.
    n_iterations : int, default 4
        Search iterations per step (four times as many at an episode's start).
    kappa : float, default 1.0
        Inverse temperature of the exponential shape.
    variance : float, default 1.0
        Sampling variance of each planned torque (truncated to ``[-2, 2]``).

    Returns
    -------
    RS3Controller
        Open-loop plans on ``Pendulum.gym()``, one noise-free scenario.
    """
    model = Pendulum.gym()
    bound = np.full(horizon, 2.0)
    return RS3Controller(
        model,
        PENDULUM_V1_COST,
        OpenLoopPolicy(model.nx, model.nu, horizon),
        TruncatedGaussian(np.zeros(horizon), np.full(horizon, variance), -bound, bound),
        Exponential(kappa),
        Expectation(),
        ControlNoise(std=[1e-12], params=model.nominal_parameters),
        RS3Config(
            n_samples=n_samples,
            n_scenarios=1,
            n_iterations=n_iterations,
            first_iterations=4 * n_iterations,
            step_size=ConstantSchedule(1.0),
        ),
    )


@dataclass(frozen=True)
class PendulumV1Result:
    """Episode returns of a controller on ``Pendulum-v1``.

    Parameters
    ----------
    returns : ndarray of shape (E,)
        The sum of the environment's rewards of each episode.
    seeds : ndarray of shape (E,)
        The ``reset(seed=...)`` of each episode.
    ms_per_step : float
        Mean wall time of a control step.
    """

    returns: NDArray[np.float64]
    seeds: NDArray[np.int64]
    ms_per_step: float

    @property
    def mean(self) -> float:
        """The mean return."""
        return float(self.returns.mean())


def run_pendulum_v1(
    controller: RS3Controller | None = None, *, episodes: int = 20, seed: int = 0
) -> PendulumV1Result:
    """Run a controller on ``Pendulum-v1`` from seeded random starts.

    Parameters
    ----------
    controller : RS3Controller, optional
        The controller (:func:`pendulum_v1_controller` by default).
    episodes : int, default 20
        Episodes of 200 steps; episode ``e`` resets with seed ``seed + e``.
    seed : int, default 0
        The first seed.

    Returns
    -------
    PendulumV1Result
        The returns.

    Raises
    ------
    ImportError
        Without gymnasium (``pip install 'rs3kit[envs]'``).
    ValueError
        If ``episodes`` is not positive or ``seed`` is negative.
    """
    try:
        import gymnasium
    except ImportError as error:
        message = "running on Pendulum-v1 needs gymnasium: pip install 'rs3kit[envs]'"
        raise ImportError(message) from error
    from rs3kit.sim import simulate_env

    episodes = check_positive_int(episodes, "episodes")
    seed = check_positive_int(seed, "seed", minimum=0)
    chosen = pendulum_v1_controller() if controller is None else controller
    env = gymnasium.make("Pendulum-v1")
    seeds = np.arange(seed, seed + episodes, dtype=np.int64)
    returns, times = [], []
    for s in seeds:
        trajectory = simulate_env(env, chosen, steps=200, seed=int(s))
        returns.append(trajectory.rewards.sum())
        times.append(trajectory.solve_times)
    return PendulumV1Result(
        returns=np.array(returns),
        seeds=seeds,
        ms_per_step=1e3 * float(np.concatenate(times).mean()),
    )
