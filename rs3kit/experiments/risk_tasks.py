"""Tasks where risk matters: a bad tail is a collision, under uncertain parameters.

The paper's swing-ups under additive control noise leave little to trade
(``rs3kit reproduce risk``: RS3 and MPPI tie). Here the model's parameters
are uncertain: the controller's scenarios draw them from a prior
(:class:`~rs3kit.scenarios.ParameterScenarios`) and the plant's true ones are
drawn from the same prior in every episode, so a plan that is good on
average can be bad for the parameters the episode happens to have.

:data:`GAP` is the first task: a unicycle drives 4 m to a goal past two
discs with a 0.3 m gap between them on the straight line, under an uncertain
lateral drift and speed gain. Through the gap is shortest; around the discs
is safer. :func:`run_risk_task` runs a controller (RS3 with CVaR, or MPPI)
on seeded episodes and counts collisions and arrivals.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from rs3kit._validation import check_positive_int
from rs3kit.costs import ObstacleCost
from rs3kit.mpc import RS3Config, RS3Controller
from rs3kit.policies import OpenLoopPolicy
from rs3kit.risk import CVaR, Expectation, RiskMeasure
from rs3kit.sampling import TruncatedGaussian
from rs3kit.scenarios import ParameterScenarios
from rs3kit.shape import Exponential
from rs3kit.sim import episode_streams, simulate, smoothness
from rs3kit.systems import Unicycle

__all__ = ["GAP", "RiskTask", "RiskTaskResult", "plant_parameters", "run_risk_task"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class RiskTask:
    """A goal-reaching task among obstacles under uncertain parameters.

    Parameters
    ----------
    name : str
        The task's name.
    goal : tuple of float
        The goal position ``(2,)``.
    obstacles : tuple of tuple of float
        Discs ``(c_x, c_y, r)``.
    parameter_std : tuple of float
        The prior's spread of the unicycle's ``[speed_gain, turn_gain,
        drift_x, drift_y]`` around the nominal ``[1, 1, 0, 0]``; the plant's
        parameters are drawn from it in every episode.
    control_noise : tuple of float
        Standard deviation of the additive noise on speed and turn rate.
    steps : int
        Episode length (``dt = 0.1``).
    horizon, n_samples, n_scenarios, n_iterations, first_iterations : int
        The controller's ``T``, ``N``, ``M``, ``K`` and first solve's ``K``.
    kappa : float
        Inverse temperature of the exponential shape.
    sampling_variance : tuple of float
        Variance of each planned speed and turn rate.
    collision_weight : float
        The cost's weight on the squared depth inside an obstacle.
    arrival_radius : float
        An episode *arrives* if it ends within this distance of the goal.
    """

    name: str
    goal: tuple[float, float] = (4.0, 0.0)
    obstacles: tuple[tuple[float, float, float], ...] = ()
    parameter_std: tuple[float, float, float, float] = (0.1, 0.0, 0.0, 0.2)
    control_noise: tuple[float, float] = (0.05, 0.05)
    steps: int = 80
    horizon: int = 20
    n_samples: int = 256
    n_scenarios: int = 16
    n_iterations: int = 4
    first_iterations: int = 30
    kappa: float = 0.3
    sampling_variance: tuple[float, float] = (0.25, 1.0)
    collision_weight: float = 200.0
    arrival_radius: float = 0.3

    def cost(self) -> ObstacleCost:
        """The task's cost.

        Returns
        -------
        ObstacleCost
            Goal distance, control effort and the obstacle penalty.
        """
        return ObstacleCost(
            list(self.goal),
            [list(o) for o in self.obstacles],
            nx=3,
            nu=2,
            collision_weight=self.collision_weight,
        )

    def controller(self, risk: RiskMeasure) -> RS3Controller:
        """The controller of the task with a risk measure.

        Parameters
        ----------
        risk : RiskMeasure
            ``CVaR(0.9)`` for RS3, ``Expectation()`` for MPPI.

        Returns
        -------
        RS3Controller
            Open-loop plans, a truncated Gaussian inside the bounds, the
            exponential shape, scenarios from the parameter prior.
        """
        model = Unicycle()
        horizon = self.horizon
        return RS3Controller(
            model,
            self.cost(),
            OpenLoopPolicy(model.nx, model.nu, horizon),
            TruncatedGaussian(
                np.tile([0.5, 0.0], horizon),
                np.tile(self.sampling_variance, horizon),
                np.tile(model.control_lower, horizon),
                np.tile(model.control_upper, horizon),
            ),
            Exponential(self.kappa),
            risk,
            ParameterScenarios(
                list(self.control_noise), model.nominal_parameters, list(self.parameter_std)
            ),
            RS3Config(
                n_samples=self.n_samples,
                n_scenarios=self.n_scenarios,
                n_iterations=self.n_iterations,
                first_iterations=self.first_iterations,
            ),
        )


#: A unicycle past two discs with a 0.3 m gap on the straight line to the goal.
GAP = RiskTask(name="gap", obstacles=((2.0, 0.45, 0.3), (2.0, -0.45, 0.3)))


@dataclass(frozen=True)
class RiskTaskResult:
    """Seeded episodes of a task with one controller.

    Parameters
    ----------
    task : str
        The task's name.
    method : str
        ``"RS3"`` (CVaR(0.9)) or ``"MPPI"`` (the mean).
    costs : ndarray of shape (E,)
        The episode costs.
    collided, arrived : ndarray of shape (E,)
        Whether each episode entered an obstacle, and ended at the goal.
    smoothness : ndarray of shape (E,)
        Mean ``|u_t - u_(t-1)|`` of the planned controls.
    seconds : float
        Wall time of all the episodes.
    seeds : ndarray of shape (E,)
        The episode seeds.
    """

    task: str
    method: str
    costs: FloatArray
    collided: NDArray[np.bool_]
    arrived: NDArray[np.bool_]
    smoothness: FloatArray
    seconds: float
    seeds: NDArray[np.int64] = field(repr=False)

    @property
    def collision_rate(self) -> float:
        """The fraction of episodes that entered an obstacle."""
        return float(self.collided.mean())

    @property
    def arrival_rate(self) -> float:
        """The fraction of episodes that ended at the goal."""
        return float(self.arrived.mean())


def plant_parameters(task: RiskTask, seed: int) -> FloatArray:
    """The plant's true parameters in episode ``seed``: a draw from the task's prior.

    Parameters
    ----------
    task : RiskTask
        The task.
    seed : int
        The episode seed (its own stream, apart from the noise and the controller).

    Returns
    -------
    ndarray of shape (4,)
        ``[speed_gain, turn_gain, drift_x, drift_y]``.
    """
    draw = np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[2]).standard_normal(4)
    return Unicycle().nominal_parameters + np.asarray(task.parameter_std) * draw


def run_risk_task(
    task: RiskTask, method: str = "RS3", *, episodes: int = 20, seed: int = 5000
) -> RiskTaskResult:
    """Run a task with RS3 (CVaR(0.9)) or MPPI (the mean) on seeded episodes.

    Parameters
    ----------
    task : RiskTask
        The task.
    method : {"RS3", "MPPI"}, default "RS3"
        The controller's risk measure over its scenarios.
    episodes : int, default 20
        Episodes ``seed, seed + 1, ...``.
    seed : int, default 5000
        The first seed.

    Returns
    -------
    RiskTaskResult
        Costs, collisions, arrivals and smoothness of every episode.

    Raises
    ------
    ValueError
        If ``method`` is unknown or ``episodes`` is not positive.
    """
    risks = {"RS3": CVaR(0.9), "MPPI": Expectation()}
    if method not in risks:
        message = f"method must be 'RS3' or 'MPPI', got {method!r}"
        raise ValueError(message)
    episodes = check_positive_int(episodes, "episodes")
    controller = task.controller(risks[method])
    cost = task.cost()
    seeds = np.arange(seed, seed + episodes, dtype=np.int64)
    costs, collided, arrived, smooth = [], [], [], []
    start = time.perf_counter()
    for s in seeds:
        plant_rng, controller_seed = episode_streams(int(s))
        trajectory = simulate(
            controller.dynamics,
            controller,
            cost,
            np.zeros(3),
            task.steps,
            rng=plant_rng,
            control_noise=list(task.control_noise),
            params=plant_parameters(task, int(s)),
            seed=controller_seed,
        )
        costs.append(trajectory.total_cost)
        collided.append(cost.collided(trajectory.states))
        arrived.append(
            bool(np.hypot(*(trajectory.states[-1, :2] - task.goal)) < task.arrival_radius)
        )
        smooth.append(smoothness(trajectory))
    return RiskTaskResult(
        task=task.name,
        method=method,
        costs=np.array(costs),
        collided=np.array(collided),
        arrived=np.array(arrived),
        smoothness=np.array(smooth),
        seconds=time.perf_counter() - start,
        seeds=seeds,
    )
