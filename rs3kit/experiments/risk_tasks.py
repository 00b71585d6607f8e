"""Tasks where risk matters: a bad tail is a collision or a broken limit, uncertain parameters.

The paper's swing-ups under additive control noise leave little to trade
(``rs3kit reproduce risk``: RS3 and MPPI tie). Here the model's parameters
are uncertain: the controller's scenarios draw them from a prior
(:class:`~rs3kit.scenarios.ParameterScenarios`) and the plant's true ones are
drawn from the same prior in every episode, so a plan that is good on
average can be bad for the parameters the episode happens to have. Each
task's cost is a :class:`~rs3kit.costs.ConstrainedCost`: its constraints
(discs to avoid, a track to stay on) are penalised softly for every method
and declared, so that a :class:`~rs3kit.risk.RiskConstraint` can bound the
CVaR of their worst violation and every episode has a violation indicator.

:data:`RISK_TASKS` holds three: ``field`` (a unicycle past two discs that flank
the straight line to the goal, under an uncertain speed gain and lateral
drift), ``track`` (the cart-pole swing-up on a finite track, under an
uncertain pole mass) and ``quadrotor`` (a planar quadrotor through a gap
between two discs, under an uncertain mass and wind). :data:`RISK_METHODS` are
six compositions of the same interfaces at an equal budget ``N x M x K x
T`` (:func:`risk_controller`): RS3 with CVaR(0.9), the same with the risk
constraint, the same with spline plans, the risk-neutral MPPI, CEM and
iCEM, and RS3 and MPPI on a particle filter's belief over the uncertain
parameters (:data:`BELIEF_METHODS`). :func:`run_risk_task`
runs one on seeded episodes.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rs3kit._validation import check_positive_int
from rs3kit.costs import ConstrainedCost, QuadraticCost, wrap_angle
from rs3kit.dynamics.symbolic import SymbolicDynamics
from rs3kit.estimation import FullStateMeasurement, ParticleFilter, gaussian_prior
from rs3kit.mpc import RS3Config, RS3Controller
from rs3kit.policies import OpenLoopPolicy, SplinePolicy
from rs3kit.risk import CVaR, Expectation, RiskConstraint
from rs3kit.sampling import AdaptiveGaussian, ColoredGaussian, TruncatedGaussian
from rs3kit.scenarios import BeliefScenarios, ParameterScenarios
from rs3kit.search import ConstantSchedule
from rs3kit.shape import Elite, Exponential
from rs3kit.sim import episode_streams, simulate, smoothness
from rs3kit.sim.closed_loop import warm_step_time
from rs3kit.systems import CartPole, PlanarQuadrotor, Unicycle

__all__ = [
    "BELIEF_METHODS",
    "RISK_METHODS",
    "RISK_TASKS",
    "RiskTask",
    "RiskTaskResult",
    "equal_budget_start",
    "load_risk_result",
    "plant_parameters",
    "recommended_scenarios",
    "risk_controller",
    "risk_estimator",
    "risk_sensor",
    "run_risk_method",
    "run_risk_task",
    "save_risk_result",
    "summarise_risk_result",
    "task_settings",
    "worst_constraints",
]

FloatArray = NDArray[np.float64]

#: The methods compared on every task, at an equal budget.
RISK_METHODS: tuple[str, ...] = (
    "RS3",
    "RS3-P",
    "RS3-C",
    "RS3-S",
    "MPPI",
    "CEM",
    "iCEM",
    "RS3-A",
    "MPPI-A",
)

#: The methods whose scenarios come from a particle filter's belief (the paper's adaptive
#: RS3): the recommended ``RS3``, and ``RS3-A`` and ``MPPI-A``.
BELIEF_METHODS: tuple[str, ...] = ("RS3", "RS3-A", "MPPI-A")

_SYSTEMS = {"unicycle": Unicycle, "cartpole": CartPole, "quadrotor": PlanarQuadrotor}


@dataclass(frozen=True)
class RiskTask:
    """A control task with constraints under uncertain parameters, and its controllers' settings.

    Parameters
    ----------
    name : str
        The task's name.
    system : {"unicycle", "cartpole", "quadrotor"}
        The model: :class:`~rs3kit.systems.Unicycle`,
        :class:`~rs3kit.systems.CartPole`,
        :class:`~rs3kit.systems.PlanarQuadrotor` (default settings).
    x0 : tuple of float
        The initial state ``(nx,)``.
    target : tuple of float
        The quadratic cost's target state ``(nx,)``.
    q, r, qf : tuple of float
        The diagonals of the stage, control and terminal weights.
    angles : tuple of int
        States whose error is wrapped.
    discs : tuple of tuple of float
        Discs ``(c_1, c_2, r)`` in the states ``position``.
    position : tuple of int
        The two states of the discs' plane.
    bounds : tuple of tuple of float
        ``(state, lower, upper)`` limits.
    penalty_weight : float
        The soft penalty on the squared violation (every method's cost).
    parameter_std : tuple of float
        The prior's spread of each model parameter around the nominal one;
        the plant's parameters are drawn from it in every episode.
    control_noise : tuple of float
        Standard deviation of the additive noise on each control.
    steps : int
        Episode length.
    horizon, n_samples, n_scenarios, n_iterations, first_iterations : int
        The controllers' ``T``, ``N``, ``M``, ``K`` and first solve's ``K``.
    kappa : float
        Inverse temperature of RS3's and MPPI's exponential shape.
    plan_mean : tuple of float
        The initial plan's control at every step ``(nu,)``.
    sampling_variance : tuple of float
        The sampling variance of each control ``(nu,)``.
    success_states : tuple of int
        The states whose final error (wrapped for angles) must be small.
    success_radius : float
        An episode succeeds if the norm of that error is below this.
    constraint_level, constraint_penalty : float
        RS3-C's :class:`~rs3kit.risk.RiskConstraint` (``level``, ``penalty``).
    constraint_adapt : bool
        Whether RS3-C updates its multiplier across solves.
    beta : float
        iCEM's colored-noise exponent.
    sensor_std : float
        The belief methods' sensor: every state measured with this standard
        deviation (their plant is measured, the others see the state).
    n_particles : int
        The belief methods' particle filter size.
    gamma : float
        The level of the CVaR that the RS3 methods minimise.
    recommended_level : float
        The level of the recommended ``RS3``'s :class:`~rs3kit.risk.RiskConstraint`.
    recommended_scenarios : int
        The recommended ``RS3``'s (and ``RS3-A``'s) ``M`` where the budget
        allows (:func:`recommended_scenarios`): enough for two scenarios in
        the CVaR's tail; ``N`` shrinks so that ``N M`` stays the task's.
    """

    name: str
    system: str
    x0: tuple[float, ...]
    target: tuple[float, ...]
    q: tuple[float, ...]
    r: tuple[float, ...]
    qf: tuple[float, ...]
    angles: tuple[int, ...] = ()
    discs: tuple[tuple[float, float, float], ...] = ()
    position: tuple[int, int] = (0, 1)
    bounds: tuple[tuple[int, float, float], ...] = ()
    penalty_weight: float = 200.0
    parameter_std: tuple[float, ...] = ()
    control_noise: tuple[float, ...] = ()
    steps: int = 80
    horizon: int = 20
    n_samples: int = 256
    n_scenarios: int = 16
    n_iterations: int = 4
    first_iterations: int = 30
    kappa: float = 0.3
    plan_mean: tuple[float, ...] = ()
    sampling_variance: tuple[float, ...] = ()
    success_states: tuple[int, ...] = (0, 1)
    success_radius: float = 0.3
    constraint_level: float = 0.9
    constraint_penalty: float = 1e4
    constraint_adapt: bool = True
    beta: float = 2.0
    sensor_std: float = 0.01
    n_particles: int = 300
    gamma: float = 0.9
    recommended_level: float = 0.9
    recommended_scenarios: int = 20

    def model(self) -> SymbolicDynamics:
        """The task's model (the controller's; the plant's parameters differ).

        Returns
        -------
        SymbolicDynamics
            A new model of the task's system.
        """
        return _SYSTEMS[self.system]()

    def uncertain(self) -> tuple[int, ...]:
        """The indices of the parameters with a spread in the prior (those a filter learns).

        Returns
        -------
        tuple of int
            Indices into the model's parameter vector.
        """
        return tuple(i for i, std in enumerate(self.parameter_std) if std > 0)

    def cost(self) -> ConstrainedCost:
        """The task's cost: the quadratic one plus the declared, penalised constraints.

        Returns
        -------
        ConstrainedCost
            Its constraints give every episode's violation indicator.
        """
        base = QuadraticCost(
            list(self.q), list(self.r), list(self.target), Qf=list(self.qf), angles=self.angles
        )
        return ConstrainedCost(
            base,
            discs=[list(d) for d in self.discs] or None,
            position=self.position,
            bounds={int(i): (lo, hi) for i, lo, hi in self.bounds},
            weight=self.penalty_weight,
        )

    def succeeded(self, final_state: FloatArray) -> bool:
        """Whether an episode that ended in ``final_state`` reached the target.

        Parameters
        ----------
        final_state : ndarray of shape (nx,)
            The last state.

        Returns
        -------
        bool
            The norm of the (wrapped) error of ``success_states`` is below
            ``success_radius``.
        """
        error = np.asarray(final_state, dtype=float) - np.asarray(self.target)
        error[list(self.angles)] = wrap_angle(error[list(self.angles)])
        return bool(np.linalg.norm(error[list(self.success_states)]) < self.success_radius)


#: A unicycle to a goal 4 m ahead, past two discs that flank the straight line.
FIELD = RiskTask(
    name="field",
    system="unicycle",
    x0=(0.0, 0.0, 0.0),
    target=(4.0, 0.0, 0.0),
    q=(1.0, 1.0, 0.0),
    r=(0.01, 0.01),
    qf=(10.0, 10.0, 0.0),
    angles=(2,),
    discs=((1.5, 0.35, 0.3), (2.7, -0.35, 0.3)),
    parameter_std=(0.1, 0.0, 0.0, 0.2),
    control_noise=(0.05, 0.05),
    plan_mean=(0.5, 0.0),
    sampling_variance=(0.25, 1.0),
    constraint_level=0.5,
)

#: The cart-pole swing-up with walls at |x| = 1.6 m, under an uncertain pole mass.
TRACK = RiskTask(
    name="track",
    system="cartpole",
    x0=(0.0, 0.0, -math.pi, 0.0),
    target=(0.0, 0.0, 0.0, 0.0),
    q=(0.01, 0.1, 1.0, 0.1),
    r=(0.001,),
    qf=(0.01, 0.1, 1.0, 0.1),
    angles=(2,),
    bounds=((0, -1.6, 1.6),),
    penalty_weight=3000.0,
    parameter_std=(0.0, 0.0, 0.03, 0.0),
    control_noise=(0.3,),
    steps=150,
    horizon=40,
    n_samples=256,
    n_scenarios=8,
    n_iterations=4,
    first_iterations=40,
    kappa=1.0,
    plan_mean=(0.0,),
    sampling_variance=(9.0,),
    success_states=(2,),
    success_radius=0.3,
)

#: A planar quadrotor 4 m across, through a 0.3 m gap between two discs, under wind.
QUADROTOR = RiskTask(
    name="quadrotor",
    system="quadrotor",
    x0=(0.0, 1.0, 0.0, 0.0, 0.0, 0.0),
    target=(4.0, 1.0, 0.0, 0.0, 0.0, 0.0),
    q=(1.0, 1.0, 0.1, 0.05, 0.05, 0.01),
    r=(0.001, 0.001),
    qf=(10.0, 10.0, 1.0, 0.5, 0.5, 0.1),
    angles=(2,),
    discs=((2.0, 1.7, 0.55), (2.0, 0.3, 0.55)),
    penalty_weight=200.0,
    parameter_std=(0.1, 0.0, 0.0, 0.0, 0.5),
    control_noise=(0.2, 0.2),
    steps=100,
    horizon=10,
    plan_mean=(4.905, 4.905),
    sampling_variance=(4.0, 4.0),
    constraint_level=0.5,
    constraint_penalty=3e3,
    constraint_adapt=False,
)

#: The tasks of ``rs3kit reproduce risk``, by name.
RISK_TASKS: dict[str, RiskTask] = {task.name: task for task in (FIELD, TRACK, QUADROTOR)}


def equal_budget_start(n_samples: int, n_iterations: int, decay: float, floor: int) -> int:
    """The first sample count whose decaying counts add up to ``n_samples * n_iterations``.

    Parameters
    ----------
    n_samples, n_iterations : int
        The constant-count budget ``N`` per iteration over ``K`` iterations.
    decay : float
        iCEM's ``gamma >= 1``.
    floor : int
        The counts' floor.

    Returns
    -------
    int
        ``N_0`` with ``sum_k max(ceil(N_0 / gamma^k), floor)`` closest to ``N K``
        (from below on ties).

    Examples
    --------
    >>> equal_budget_start(256, 4, 1.25, 52)  # 346 + 277 + 222 + 178 = 1023
    346
    """
    budget = n_samples * n_iterations

    def total(start: int) -> int:
        return sum(max(math.ceil(start / decay**k - 1e-9), floor) for k in range(n_iterations))

    return min(range(1, budget + 1), key=lambda s: (abs(total(s) - budget), total(s) > budget))


def recommended_scenarios(task: RiskTask) -> int:
    """The recommended RS3's ``M``: up to ``task.recommended_scenarios``, leaving ``N >= 5 D``.

    Two scenarios in CVaR(0.9)'s tail need ``M = 20``; but the search needs
    candidates too: with fewer than five per dimension of the plan (``D = T
    nu``) it ran the track's cart through the wall in 7 of 200 episodes (``N
    = 102``, ``D = 40``); with five (``N = 204``, ``M = 10``) those seven
    kept off it (others did not: the track's tail is open work).
    The budget ``N M`` is the task's.

    Parameters
    ----------
    task : RiskTask
        The task.

    Returns
    -------
    int
        ``min(recommended_scenarios, N M // (5 D))``, at least 1.
    """
    model = task.model()
    dimension = task.horizon * model.nu
    budget = task.n_samples * task.n_scenarios
    return max(1, min(task.recommended_scenarios, budget // (5 * dimension)))


def risk_controller(task: RiskTask, method: str) -> RS3Controller:
    """A task's controller for one method, every one at the same ``N x M x K x T``.

    ``RS3`` is the recommended risk-sensitive configuration (see the getting
    started guide): CVaR(0.9) of the scenario costs over ``M = 20`` scenarios
    where the budget leaves five candidates per plan dimension, fewer where it
    does not (:func:`recommended_scenarios`; ``N`` reduced to keep ``N M``), drawn from
    a particle filter's belief over the state and the uncertain parameters
    (:func:`risk_estimator`, :class:`~rs3kit.scenarios.BeliefScenarios`), a
    :class:`~rs3kit.risk.RiskConstraint` at level 0.9
    (``task.recommended_level``) with a fixed multiplier (``adapt=False``:
    the quadratic penalty on its CVaR's excess) on the declared constraints,
    the plan's risk measured on 64 fresh scenarios.
    ``RS3-P``: the paper's RS3 on the prior: CVaR(0.9) of the costs over the
    task's ``M`` scenarios drawn from the parameters' prior, the exponential
    shape and a truncated Gaussian inside the bounds (RS3's natural-gradient
    step).
    ``RS3-C``: RS3-P with the task's :class:`~rs3kit.risk.RiskConstraint`.
    ``RS3-S``: RS3-P with a cubic :class:`~rs3kit.policies.SplinePolicy`
    through ``max(4, T // 4)`` knots per control (the truncated Gaussian
    over the knot values).
    ``MPPI``: the mean instead of the CVaR (the risk-neutral baseline).
    ``CEM``: the mean, the hard elite fraction 0.1 and the moment refit of
    an :class:`~rs3kit.sampling.AdaptiveGaussian` (variances reset at every
    shift, samples clipped by the rollout). ``RS3-A``: the recommended RS3
    without its constraint (the paper's adaptive RS3, whose hedge shrinks as
    the belief narrows); ``MPPI-A``: MPPI on the same belief, at the task's
    ``N x M``. ``iCEM``: CEM with the
    :class:`~rs3kit.sampling.ColoredGaussian` (``beta`` of the task), a
    decaying sample count (``gamma = 1.25``, starting where the counts add
    up to the same budget, floored at twice the elites of ``N``), 30 % of the
    elites carried over and a refit step
    of 0.9 (iCEM's momentum 0.1).

    Parameters
    ----------
    task : RiskTask
        The task.
    method : str
        One of :data:`RISK_METHODS`.

    Returns
    -------
    RS3Controller
        The controller.

    Raises
    ------
    ValueError
        If ``method`` is unknown.
    """
    if method not in RISK_METHODS:
        message = f"method must be one of {', '.join(RISK_METHODS)}, got {method!r}"
        raise ValueError(message)
    model = task.model()
    horizon = task.horizon
    mean = np.tile(task.plan_mean, horizon)
    variance = np.tile(task.sampling_variance, horizon)
    config = RS3Config(
        n_samples=task.n_samples,
        n_scenarios=task.n_scenarios,
        n_iterations=task.n_iterations,
        first_iterations=task.first_iterations,
    )
    scenarios = ParameterScenarios(
        list(task.control_noise), model.nominal_parameters, list(task.parameter_std)
    )
    cost = task.cost()
    policy = OpenLoopPolicy(model.nx, model.nu, horizon)
    if method in BELIEF_METHODS:
        scenarios = BeliefScenarios(risk_estimator(task), list(task.control_noise))
    if method in ("RS3", "RS3-A"):
        m = recommended_scenarios(task)
        config = replace(
            config, n_scenarios=m, n_samples=max(2, task.n_samples * task.n_scenarios // m)
        )
    if method in ("RS3-P", "RS3-C", "RS3-S", "MPPI", *BELIEF_METHODS):
        blocks = horizon
        if method == "RS3-S":
            blocks = max(4, horizon // 4)
            policy = SplinePolicy(model.nx, model.nu, horizon, blocks)
        distribution = TruncatedGaussian(
            np.tile(task.plan_mean, blocks),
            np.tile(task.sampling_variance, blocks),
            np.tile(model.control_lower, blocks),
            np.tile(model.control_upper, blocks),
        )
        constraint = None
        if method == "RS3-C":
            constraint = RiskConstraint(
                task.constraint_level, task.constraint_penalty, adapt=task.constraint_adapt
            )
        elif method == "RS3":
            # A fixed multiplier: where a constraint cannot hold (a cart already at
            # the wall) an adapted one grows without bound (track, seed 1118: from
            # 86 to 574 881 in 70 steps) and the search follows it into the wall.
            constraint = RiskConstraint(
                task.recommended_level, task.constraint_penalty, adapt=False
            )
        risk = Expectation() if method.startswith("MPPI") else CVaR(task.gamma)
        return RS3Controller(
            model,
            cost,
            policy,
            distribution,
            Exponential(task.kappa),
            risk,
            scenarios,
            config,
            constraint=constraint,
        )
    elites = max(2, round(0.1 * task.n_samples))
    if method == "CEM":
        distribution = AdaptiveGaussian(mean, variance, reset_variance=True)
        config = replace(config, update="refit", polyak_from=None)
        step = 1.0
    else:
        distribution = ColoredGaussian(
            mean, variance, horizon=horizon, beta=task.beta, reset_variance=True
        )
        floor = 2 * elites
        start = equal_budget_start(task.n_samples, task.n_iterations, 1.25, floor)
        config = replace(
            config,
            n_samples=start,
            update="refit",
            polyak_from=None,
            sample_decay=1.25,
            min_samples=floor,
            keep_elites=max(1, round(0.3 * elites)),
        )
        step = 0.9
    config = replace(config, step_size=ConstantSchedule(step))
    return RS3Controller(
        model,
        cost,
        policy,
        distribution,
        Elite(0.1),
        Expectation(),
        scenarios,
        config,
    )


def risk_estimator(task: RiskTask) -> ParticleFilter:
    """The belief methods' particle filter: the state and the task's uncertain parameters.

    The prior is the task's: the initial state (measured, with the sensor's
    variance) and a Gaussian over each parameter with a spread (positive ones
    kept at 5 % of their nominal value or more, as the plant's are). The
    filter models the plant's control noise. A sensor this precise makes a
    bootstrap filter degenerate (a few particles take the weight and lose
    the state), so the filter's own sensor model is three times wider than
    the plant's (:func:`risk_sensor`), and an artificial process noise (the
    sensor's spread on the states, 2 % of the prior's on the parameters, per
    step) keeps its particles apart.

    Parameters
    ----------
    task : RiskTask
        The task.

    Returns
    -------
    ParticleFilter
        ``task.n_particles`` particles over ``[x, phi]``.
    """
    model = task.model()
    variance = task.sensor_std**2
    nominal = model.nominal_parameters
    estimated = task.uncertain()
    names = [model.parameter_names[i] for i in estimated]
    spread = {
        name: (float(nominal[i]), float(task.parameter_std[i]) ** 2)
        for name, i in zip(names, estimated, strict=True)
    }
    lower = {
        name: 0.05 * float(nominal[i])
        for name, i in zip(names, estimated, strict=True)
        if name in model.positive_parameters
    }
    prior = gaussian_prior(
        model, list(task.x0), [variance] * model.nx, spread, parameter_lower=lower
    )
    process = [variance] * model.nx + [
        (0.02 * float(task.parameter_std[i])) ** 2 for i in estimated
    ]
    return ParticleFilter(
        model,
        FullStateMeasurement([9.0 * variance] * model.nx),
        prior,
        task.n_particles,
        process_noise=process,
        control_noise=list(task.control_noise),
    )


def risk_sensor(task: RiskTask) -> FullStateMeasurement:
    """The belief methods' plant sensor: every state, with ``task.sensor_std``.

    Parameters
    ----------
    task : RiskTask
        The task.

    Returns
    -------
    FullStateMeasurement
        Variance ``sensor_std ** 2`` on each state.
    """
    return FullStateMeasurement([task.sensor_std**2] * task.model().nx)


@dataclass(frozen=True)
class RiskTaskResult:
    """Seeded episodes of a task with one method.

    Parameters
    ----------
    task : str
        The task's name.
    method : str
        One of :data:`RISK_METHODS`.
    costs : ndarray of shape (E,)
        The episode costs.
    violated, succeeded : ndarray of shape (E,)
        Whether each episode broke a constraint, and reached the target.
    smoothness : ndarray of shape (E,)
        Mean ``|u_t - u_(t-1)|`` of the planned controls.
    step_time : ndarray of shape (E,)
        The mean warm step of each episode, seconds: the wall time of the
        controller's ``act`` (its solve) at every step but the episode's
        first (the cold solve, with ``first_iterations``), as
        ``rs3kit run`` reports it (:func:`rs3kit.sim.warm_step_time`);
        the plant, the cost and the first solve are left out. NaN for an
        episode of one step.
    seeds : ndarray of shape (E,)
        The episode seeds.
    states : ndarray of shape (E, K + 1, nx), optional
        Every episode's states, when recorded (``(0,)`` otherwise).
    belief_std : ndarray of shape (E, K + 1, n_estimated), optional
        For a belief method, the standard deviation of the belief over each
        uncertain parameter at every step, when recorded (``(0,)`` otherwise).
    """

    task: str
    method: str
    costs: FloatArray
    violated: NDArray[np.bool_]
    succeeded: NDArray[np.bool_]
    smoothness: FloatArray
    step_time: FloatArray
    seeds: NDArray[np.int64] = field(repr=False)
    states: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    belief_std: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)

    @property
    def violation_rate(self) -> float:
        """The fraction of episodes that broke a constraint."""
        return float(self.violated.mean())

    @property
    def success_rate(self) -> float:
        """The fraction of episodes that reached the target."""
        return float(self.succeeded.mean())


def plant_parameters(task: RiskTask, seed: int) -> FloatArray:
    """The plant's true parameters in episode ``seed``: a draw from the task's prior.

    Positive parameters (masses, gains) are kept at 5 % of their nominal value
    or more (the prior's tail below is cut).

    Parameters
    ----------
    task : RiskTask
        The task.
    seed : int
        The episode seed (its own stream, apart from the noise and the controller).

    Returns
    -------
    ndarray of shape (n_params,)
        The parameters, in the model's order.
    """
    model = task.model()
    nominal = model.nominal_parameters
    draw = np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[2]).standard_normal(
        nominal.shape[0]
    )
    params = nominal + np.asarray(task.parameter_std) * draw
    for name in model.positive_parameters:
        index = model.parameter_names.index(name)
        params[index] = max(params[index], 0.05 * nominal[index])
    return params


def run_risk_task(
    task: RiskTask,
    method: str = "RS3",
    *,
    episodes: int = 20,
    seed: int = 5000,
    record: bool = False,
    controller_task: RiskTask | None = None,
) -> RiskTaskResult:
    """Run a task with one method on seeded episodes.

    Parameters
    ----------
    task : RiskTask
        The task.
    method : str, default "RS3"
        One of :data:`RISK_METHODS` (see :func:`risk_controller`).
    episodes : int, default 20
        Episodes ``seed, seed + 1, ...``.
    seed : int, default 5000
        The first seed.
    record : bool, default False
        Keep every episode's states.
    controller_task : RiskTask, optional
        Build the controller from this task's settings instead (another soft
        penalty weight, CVaR level or constraint level: a point of a front,
        :mod:`rs3kit.experiments.risk_front`); the plant, the episode cost
        and the violations stay ``task``'s.

    Returns
    -------
    RiskTaskResult
        Costs, violations, successes, smoothness and step times of every episode.

    Raises
    ------
    ValueError
        If ``method`` is unknown or ``episodes`` is not positive.
    """
    controller = risk_controller(task if controller_task is None else controller_task, method)
    episodes = check_positive_int(episodes, "episodes")
    cost = task.cost()
    seeds = np.arange(seed, seed + episodes, dtype=np.int64)
    costs, violated, succeeded, smooth, times, paths, spreads = [], [], [], [], [], [], []
    belief = method in BELIEF_METHODS
    for s in seeds:
        plant_rng, controller_seed = episode_streams(int(s))
        filtering: dict[str, object] = {}
        if belief:
            source: BeliefScenarios = controller.scenarios  # type: ignore[assignment]
            estimator_seed, sensor_seed = np.random.SeedSequence(int(s)).spawn(5)[3:]
            filtering = {
                "estimator": source.estimator,
                "estimator_rng": np.random.default_rng(estimator_seed),
                "sensor": risk_sensor(task),
                "sensor_rng": np.random.default_rng(sensor_seed),
            }
        trajectory = simulate(
            controller.dynamics,
            controller,
            cost,
            np.array(task.x0),
            task.steps,
            rng=plant_rng,
            control_noise=list(task.control_noise),
            params=plant_parameters(task, int(s)),
            seed=controller_seed,
            **filtering,  # type: ignore[arg-type]
        )
        if belief and trajectory.belief_std is not None:
            spreads.append(trajectory.belief_std[:, controller.dynamics.nx :])
        times.append(warm_step_time(trajectory))
        costs.append(trajectory.total_cost)
        violated.append(cost.violated(trajectory.states))  # type: ignore[attr-defined]
        succeeded.append(task.succeeded(trajectory.states[-1]))
        smooth.append(smoothness(trajectory))
        if record:
            paths.append(trajectory.states)
    return RiskTaskResult(
        task=task.name,
        method=method,
        costs=np.array(costs),
        violated=np.array(violated),
        succeeded=np.array(succeeded),
        smoothness=np.array(smooth),
        step_time=np.array(times),
        seeds=seeds,
        states=np.stack(paths) if record else np.zeros(0),
        belief_std=np.stack(spreads) if record and spreads else np.zeros(0),
    )


def _episodes_chunk(
    task: RiskTask, method: str, episodes: int, seed: int, controller_task: RiskTask | None
) -> RiskTaskResult:
    """A pool worker's share: ``episodes`` from ``seed`` on one thread (workers share the cores)."""
    import os

    os.environ["RS3KIT_NUM_THREADS"] = "1"  # in the worker process only
    return run_risk_task(
        task, method, episodes=episodes, seed=seed, record=True, controller_task=controller_task
    )


def run_risk_method(
    task: RiskTask,
    method: str,
    *,
    episodes: int,
    seed: int,
    workers: int | None = None,
    progress: bool = False,
    controller_task: RiskTask | None = None,
    label: str | None = None,
) -> RiskTaskResult:
    """:func:`run_risk_task` with every episode's states, spread over processes.

    The episodes are split into consecutive chunks of seeds; the result is
    the one of a single process (each episode depends only on its seed).

    Parameters
    ----------
    task : RiskTask
        The task.
    method : str
        One of :data:`RISK_METHODS`.
    episodes : int
        Episodes ``seed, seed + 1, ...``.
    seed : int
        The first seed.
    workers : int, optional
        Processes (the cores by default; 1 runs here).
    progress : bool, default False
        Print a progress bar to stderr.
    controller_task : RiskTask, optional
        The controller's settings, if not ``task``'s (see :func:`run_risk_task`).
    label : str, optional
        The progress bar's name (the method's by default).

    Returns
    -------
    RiskTaskResult
        Every episode, in seed order, with its states.
    """
    import os

    from rs3kit._progress import Progress
    from rs3kit.experiments.sweep import _process_pool

    episodes = check_positive_int(episodes, "episodes")
    workers = workers or os.cpu_count() or 1
    size = max(1, math.ceil(episodes / (4 * workers)))
    starts = list(range(seed, seed + episodes, size))
    chunks = [(s, min(size, seed + episodes - s)) for s in starts]
    parts: list[RiskTaskResult] = []
    name = f"{task.name} {method if label is None else label}"
    with Progress(episodes, name, enabled=progress) as bar:
        if workers == 1:
            for first, count in chunks:
                part = run_risk_task(
                    task,
                    method,
                    episodes=count,
                    seed=first,
                    record=True,
                    controller_task=controller_task,
                )
                parts.append(part)
                bar.update(count)
        else:
            with _process_pool(workers) as pool:
                futures = [
                    pool.submit(_episodes_chunk, task, method, c, f, controller_task)
                    for f, c in chunks
                ]
                for future, (_, count) in zip(futures, chunks, strict=True):
                    parts.append(future.result())
                    bar.update(count)
    return RiskTaskResult(
        task=task.name,
        method=method,
        costs=np.concatenate([p.costs for p in parts]),
        violated=np.concatenate([p.violated for p in parts]),
        succeeded=np.concatenate([p.succeeded for p in parts]),
        smoothness=np.concatenate([p.smoothness for p in parts]),
        step_time=np.concatenate([p.step_time for p in parts]),
        seeds=np.concatenate([p.seeds for p in parts]),
        states=np.concatenate([p.states for p in parts]),
        belief_std=np.concatenate([p.belief_std for p in parts]),
    )


def summarise_risk_result(result: RiskTaskResult, *, gamma: float = 0.9) -> dict[str, object]:
    """The statistics of one method on one task, with 90 % bootstrap intervals.

    Parameters
    ----------
    result : RiskTaskResult
        The episodes.
    gamma : float, default 0.9
        The level of the VaR and CVaR of the episode costs.

    Returns
    -------
    dict
        ``episodes``, ``violation_rate``, ``success_rate``, ``mean``, ``var``,
        ``cvar``, ``smoothness``, ``warm_step_ms`` (the mean over episodes of
        :attr:`RiskTaskResult.step_time`, milliseconds), each statistic with its
        ``[low, high]`` interval under ``<name>_ci`` (a percentile bootstrap
        over episodes, 2000 resamples, seed 0).
    """
    from rs3kit.experiments.sweep import bootstrap_interval
    from rs3kit.risk import VaR

    costs = result.costs

    def var(c: FloatArray) -> float:
        return float(VaR(gamma)(c[None])[0])

    def cvar(c: FloatArray) -> float:
        return float(CVaR(gamma)(c[None])[0])

    columns: dict[str, tuple[FloatArray, object]] = {
        "violation_rate": (result.violated.astype(float), np.mean),
        "success_rate": (result.succeeded.astype(float), np.mean),
        "mean": (costs, np.mean),
        "var": (costs, var),
        "cvar": (costs, cvar),
        "smoothness": (result.smoothness, np.mean),
        "warm_step_ms": (1e3 * result.step_time, np.mean),
    }
    summary: dict[str, object] = {"method": result.method, "episodes": int(costs.shape[0])}
    for key, (values, statistic) in columns.items():
        finite = np.isfinite(values).all()
        summary[key] = float(statistic(values))  # type: ignore[operator]
        interval = bootstrap_interval(values, statistic) if finite else (np.inf, np.inf)  # type: ignore[arg-type]
        summary[f"{key}_ci"] = [float(interval[0]), float(interval[1])]
    return summary


def worst_constraints(task: RiskTask, result: RiskTaskResult) -> FloatArray:
    """The worst value of each of the task's constraints in each recorded episode.

    Parameters
    ----------
    task : RiskTask
        The task (its constraints depend on the state only).
    result : RiskTaskResult
        Recorded episodes (``states`` of shape ``(E, K + 1, nx)``).

    Returns
    -------
    ndarray of shape (E, n_constraints)
        ``max_t g_c(x_t)`` over the states reached (``t >= 1``); positive
        where the episode broke constraint ``c``.
    """
    cost = task.cost()
    reached = np.asarray(result.states, dtype=np.float64)[:, 1:]
    controls = np.zeros((*reached.shape[:2], task.model().nu))
    return cost.constraints(reached, controls).max(axis=1)


def task_settings(task: RiskTask) -> dict[str, object]:
    """A task's settings as plain JSON values.

    Parameters
    ----------
    task : RiskTask
        The task.

    Returns
    -------
    dict
        Every field, tuples as lists.
    """
    from dataclasses import asdict

    return json.loads(json.dumps(asdict(task)))


def _fingerprint(task: RiskTask, episodes: int, seed: int) -> str:
    """What a stored result must have been run with: the task, the episodes, the version."""
    from rs3kit import __version__

    text = json.dumps([task_settings(task), episodes, seed, __version__], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def save_risk_result(
    path: str | Path, result: RiskTaskResult, task: RiskTask, *, seed: int
) -> Path:
    """Store a method's episodes (``.npz``) with the fingerprint of their run.

    Parameters
    ----------
    path : str or pathlib.Path
        The file (its folder is created).
    result : RiskTaskResult
        The episodes, recorded.
    task : RiskTask
        The task they ran.
    seed : int
        Their first seed.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_name(target.stem + ".partial.npz")
    np.savez_compressed(
        partial,
        fingerprint=np.array(_fingerprint(task, result.costs.shape[0], seed)),
        method=np.array(result.method),
        costs=result.costs,
        violated=result.violated,
        succeeded=result.succeeded,
        smoothness=result.smoothness,
        step_time=result.step_time,
        seeds=result.seeds,
        states=result.states.astype(np.float32),
        belief_std=result.belief_std.astype(np.float32),
    )
    partial.replace(target)
    return target


def load_risk_result(
    path: str | Path, task: RiskTask, *, episodes: int, seed: int
) -> RiskTaskResult | None:
    """A stored method's episodes, or ``None`` if missing or run with other settings.

    Parameters
    ----------
    path : str or pathlib.Path
        The file :func:`save_risk_result` wrote.
    task : RiskTask
        The task the episodes must have run.
    episodes, seed : int
        Their count and first seed.

    Returns
    -------
    RiskTaskResult or None
        The episodes (states as float32), when the file's fingerprint matches.
    """
    source = Path(path)
    if not source.is_file():
        return None
    try:
        with np.load(source) as data:
            if str(data["fingerprint"]) != _fingerprint(task, episodes, seed):
                return None
            return RiskTaskResult(
                task=task.name,
                method=str(data["method"]),
                costs=data["costs"],
                violated=data["violated"],
                succeeded=data["succeeded"],
                smoothness=data["smoothness"],
                step_time=data["step_time"],
                seeds=data["seeds"],
                states=data["states"].astype(np.float64),
                belief_std=data["belief_std"].astype(np.float64),
            )
    except (OSError, KeyError, ValueError):
        return None
