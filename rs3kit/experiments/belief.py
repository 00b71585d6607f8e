"""The paper's belief-space experiments: RS3 on a particle filter's belief, estimation or not.

Three cases per system (section 5.2 and the appendices):

- ``"parameter"``: a model parameter is unknown (pendulum mass, cart-pole
  pole mass, quadcopter drag). With estimation the particle filter runs on
  the augmented state ``[x, phi]`` and learns it; without, the filter and
  the controller use the prior mean of the parameter, with the appendix's
  larger artificial process noise.
- ``"initial"``: the initial state is drawn from a Gaussian; the sensor is
  noisy. With estimation a particle filter tracks the state; without, the
  controller takes the raw measurement as the state.
- ``"noise"``: the same, with additive control noise (stochastic dynamics).

Every choice the paper leaves open (cost, horizon, budget, particle count,
episode length, sampling variances) is written in the setup, and
``docs/experiments.md`` lists them.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rs3kit._progress import Progress
from rs3kit.costs import QuadraticCost
from rs3kit.dynamics.symbolic import SymbolicDynamics
from rs3kit.estimation import (
    Estimator,
    FullStateMeasurement,
    ParticleFilter,
    StateFeedback,
    gaussian_prior,
)
from rs3kit.mpc import RS3Config, RS3Controller
from rs3kit.policies import OpenLoopPolicy
from rs3kit.risk import CVaR, VaR
from rs3kit.sampling import TruncatedGaussian
from rs3kit.scenarios import BeliefScenarios
from rs3kit.shape import Exponential
from rs3kit.sim import Trajectory, simulate
from rs3kit.systems import CartPole, Pendulum, Quadcopter

__all__ = [
    "BELIEF_SETUPS",
    "BeliefRun",
    "BeliefSetup",
    "belief_streams",
    "make_belief_loop",
    "run_belief",
    "run_belief_episode",
    "write_runs",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class BeliefSetup:
    """One belief-space experiment, every open choice written down.

    Parameters
    ----------
    name : str
        The experiment's name (``rs3kit reproduce belief NAME``).
    system : {"pendulum", "cartpole", "quadcopter"}
        The plant.
    case : {"parameter", "initial", "noise"}
        Unknown parameter, uncertain initial state, or stochastic dynamics.
    steps : int
        Episode length.
    x0_mean, x0_variance : tuple of float
        The initial state's distribution (the plant draws its start from it;
        it is also the filter's prior over the state).
    target : tuple of float
        The goal state of the quadratic cost.
    q, r : tuple of float
        Diagonal state and control weights.
    angles : tuple of int
        Angular states, wrapped in the cost.
    sensor_variance : tuple of float
        The full-state sensor's noise variances.
    control_noise : tuple of float
        Standard deviation of the additive control noise (zeros: none).
    true_parameters : mapping of str to float
        The plant's parameters that differ from the model's nominal ones.
    prior : mapping of str to (float, float)
        ``name -> (mean, variance)`` of each unknown parameter.
    parameter_lower : mapping of str to float
        Lower bounds on the unknown parameters (masses stay positive).
    process_noise_est, process_noise_no_est : tuple of float
        Artificial process noise variances of the parameter case, with and
        without estimation (state entries first). The appendix's values,
        except where ``docs/experiments.md`` says otherwise and why.
    process_noise_tracking : tuple of float
        Artificial process noise of the filter in the initial-state and
        control-noise cases. (The appendix uses its no-estimation values
        there; on this library's models they swamp the dynamics, see
        ``docs/experiments.md``.)
    n_particles : int
        Particles of the filter.
    horizon : int
        The planning horizon ``T`` in steps (the policy's).
    controller : RS3Config
        The controller's settings.
    sampling_variance : tuple of float
        Variance of the truncated Gaussian over each control component.
    initial_control : tuple of float
        Mean of the initial plan (for instance the hover thrust).
    kappa : float
        Inverse temperature of the exponential shape.
    gamma : float
        The CVaR level (0.9).
    error_states : tuple of int
        The states whose final distance from the target is reported (all by
        default; the quadcopter's position).
    """

    name: str
    system: str
    case: str
    steps: int
    x0_mean: tuple[float, ...]
    x0_variance: tuple[float, ...]
    target: tuple[float, ...]
    q: tuple[float, ...]
    r: tuple[float, ...]
    angles: tuple[int, ...]
    sensor_variance: tuple[float, ...]
    control_noise: tuple[float, ...]
    true_parameters: Mapping[str, float] = field(default_factory=dict)
    prior: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    parameter_lower: Mapping[str, float] = field(default_factory=dict)
    process_noise_est: tuple[float, ...] = ()
    process_noise_no_est: tuple[float, ...] = ()
    process_noise_tracking: tuple[float, ...] = ()
    n_particles: int = 1000
    horizon: int = 10
    controller: RS3Config = field(default_factory=RS3Config)
    sampling_variance: tuple[float, ...] = (4.0,)
    initial_control: tuple[float, ...] = (0.0,)
    kappa: float = 1.0
    gamma: float = 0.9
    error_states: tuple[int, ...] = ()

    def model(self) -> SymbolicDynamics:
        """The controller's and filter's model (nominal parameters).

        Returns
        -------
        SymbolicDynamics
            ``Pendulum()``, ``CartPole()`` or ``Quadcopter()``.
        """
        models = {"pendulum": Pendulum, "cartpole": CartPole, "quadcopter": Quadcopter}
        if self.system not in models:
            message = f"unknown system {self.system!r}: choose one of {sorted(models)}"
            raise ValueError(message)
        return models[self.system]()

    def cost(self) -> QuadraticCost:
        """The quadratic cost to the target.

        Returns
        -------
        QuadraticCost
            Running ``(x - target)'Q(x - target) + u'Ru``, the same terminal.
        """
        return QuadraticCost(list(self.q), list(self.r), list(self.target), angles=self.angles)

    def plant_parameters(self, model: SymbolicDynamics) -> FloatArray:
        """The plant's true parameter vector.

        Parameters
        ----------
        model : SymbolicDynamics
            The model (its nominal parameters and names).

        Returns
        -------
        ndarray of shape (n_params,)
            Nominal parameters with ``true_parameters`` substituted.
        """
        params = model.nominal_parameters.copy()
        for name, value in self.true_parameters.items():
            params[model.parameter_index(name)] = value
        return params


def _pendulum(case: str) -> BeliefSetup:
    common = {
        "system": "pendulum",
        "steps": 100,
        "target": (0.0, 0.0),
        "q": (3.0, 0.01),
        "r": (0.01,),
        "angles": (0,),
        "horizon": 6,
        "controller": RS3Config(n_samples=128, n_scenarios=16, n_iterations=4, first_iterations=40),
        "sampling_variance": (4.0,),
        "initial_control": (0.0,),
        # The appendix's (1e-5, 1e-5, 1e-9) impoverishes 1000 particles until
        # the filter loses the pendulum; 5000 particles and 1e-3 on the state
        # track it (docs/experiments.md).
        "process_noise_est": (1e-3, 1e-3, 1e-6),
        "process_noise_no_est": (0.2, 0.2),
        "process_noise_tracking": (1e-3, 1e-3),
        "n_particles": 5000,
    }
    if case == "parameter":
        return BeliefSetup(
            name="pendulum-mass",
            case=case,
            x0_mean=(np.pi, 0.0),
            x0_variance=(0.1, 0.1),
            sensor_variance=(1.0, 1.0),
            control_noise=(0.0,),
            true_parameters={"m": 2.0},
            prior={"m": (5.0, 4.0)},
            parameter_lower={"m": 0.1},
            **common,  # type: ignore[arg-type]
        )
    return BeliefSetup(
        name=f"pendulum-{case}",
        case=case,
        x0_mean=(np.pi, 0.0),
        x0_variance=(0.5, 0.5) if case == "initial" else (0.0, 0.0),
        sensor_variance=(0.7, 0.3),
        control_noise=(3.0,) if case == "noise" else (0.0,),
        **common,  # type: ignore[arg-type]
    )


def _cartpole(case: str) -> BeliefSetup:
    common = {
        "system": "cartpole",
        "steps": 150,
        "target": (0.0, 0.0, 0.0, 0.0),
        "q": (0.01, 0.1, 1.0, 0.1),
        "r": (0.001,),
        "angles": (2,),
        "sensor_variance": (1.0, 1.0, 0.25, 0.25),
        "horizon": 40,
        "controller": RS3Config(n_samples=256, n_scenarios=8, n_iterations=4, first_iterations=40),
        "sampling_variance": (25.0,),
        "initial_control": (0.0,),
        "process_noise_est": (0.001, 0.001, 0.001, 0.001, 1e-6),
        "process_noise_no_est": (0.1, 0.3, 0.3, 0.2),
        "process_noise_tracking": (1e-3, 1e-3, 1e-3, 1e-3),
    }
    if case == "parameter":
        return BeliefSetup(
            name="cartpole-pole-mass",
            case=case,
            x0_mean=(0.0, 0.0, np.pi, 0.0),
            x0_variance=(0.0, 0.0, 0.0, 0.0),
            control_noise=(0.0,),
            true_parameters={"masspole": 0.1},
            prior={"masspole": (5.0, 5.0)},
            parameter_lower={"masspole": 0.01},
            **common,  # type: ignore[arg-type]
        )
    return BeliefSetup(
        name=f"cartpole-{case}",
        case=case,
        x0_mean=(0.0, 0.0, np.pi, 0.0),
        x0_variance=(0.5, 0.5, 0.08, 0.05) if case == "initial" else (0.0, 0.0, 0.0, 0.0),
        control_noise=(1.0,) if case == "noise" else (0.0,),
        **common,  # type: ignore[arg-type]
    )


_HOVER = 0.468 * 9.81
# The appendix's artificial process noise of the quadcopter without estimation.
_QUADCOPTER_NO_EST = (0.05,) * 3 + (0.03, 0.03, 0.003) + (0.04,) * 6


def _quadcopter(case: str) -> BeliefSetup:
    common = {
        "system": "quadcopter",
        "steps": 100,
        "target": (2.0, 2.0, 2.0, *([0.0] * 9)),
        "q": (1.0, 1.0, 1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.01, 0.01, 0.01),
        "r": (0.01, 1.0, 1.0, 1.0),
        "angles": (),
        "sensor_variance": (0.1, 0.1, 0.1, 0.01, 0.01, 0.01, 0.08, 0.08, 0.08, 0.01, 0.1, 0.01),
        "horizon": 20,
        "controller": RS3Config(n_samples=256, n_scenarios=8, n_iterations=4, first_iterations=40),
        "sampling_variance": (4.0, 0.01, 0.01, 0.01),
        "initial_control": (_HOVER, 0.0, 0.0, 0.0),
        # The appendix's (0.02 x3, 0.03 x3, 0.04 x6, 0.001) lets the drag
        # random-walk (std 0.03 a step): its estimate ends near 0.27. 1e-3 per state and 1e-6 on
        # the drag learn it (0.08-0.13) and halve the cost gap
        # (docs/experiments.md).
        "process_noise_est": (1e-3,) * 12 + (1e-6,),
        "process_noise_no_est": _QUADCOPTER_NO_EST,
        "process_noise_tracking": (1e-3,) * 12,
        "n_particles": 5000,
        "error_states": (0, 1, 2),
    }
    if case == "parameter":
        return BeliefSetup(
            name="quadcopter-drag",
            case=case,
            x0_mean=(0.0,) * 12,
            x0_variance=(0.0,) * 12,
            control_noise=(0.0,) * 4,
            true_parameters={"drag": 0.1},
            prior={"drag": (0.5, 0.5)},
            parameter_lower={"drag": 0.0},
            **common,  # type: ignore[arg-type]
        )
    return BeliefSetup(
        name=f"quadcopter-{case}",
        case=case,
        x0_mean=(0.0,) * 12,
        x0_variance=(0.3, 0.3, 0.3, *([0.2] * 9)) if case == "initial" else (0.0,) * 12,
        control_noise=(1.0, 1.0, 1.0, float(np.sqrt(0.1))) if case == "noise" else (0.0,) * 4,
        **common,  # type: ignore[arg-type]
    )


BELIEF_SETUPS: dict[str, BeliefSetup] = {
    setup.name: setup
    for make in (_pendulum, _cartpole, _quadcopter)
    for setup in (make("parameter"), make("initial"), make("noise"))
}
"""The nine experiments by name: ``{system}-{parameter name}``, ``-initial``, ``-noise``."""


def belief_streams(
    seed: int,
) -> tuple[np.random.Generator, np.random.SeedSequence, np.random.Generator]:
    """Independent random streams for an episode's plant, controller and estimator.

    Parameters
    ----------
    seed : int
        The episode seed.

    Returns
    -------
    plant : numpy.random.Generator
        Draws the initial state, the control noise and the sensor noise.
    controller : numpy.random.SeedSequence
        Seeds the controller.
    estimator : numpy.random.Generator
        Drives the particle filter.
    """
    plant, controller, estimator = np.random.SeedSequence(seed).spawn(3)
    return np.random.default_rng(plant), controller, np.random.default_rng(estimator)


def make_belief_loop(
    setup: BeliefSetup, *, estimate: bool
) -> tuple[SymbolicDynamics, RS3Controller, Estimator]:
    """Build the model, the controller and the estimator of an experiment.

    Parameters
    ----------
    setup : BeliefSetup
        The experiment.
    estimate : bool
        With estimation (the particle filter; over ``[x, phi]`` in the
        parameter case) or without (the prior mean of the parameter, or the
        raw measurement as the state).

    Returns
    -------
    model : SymbolicDynamics
        The model (nominal parameters; the plant's differ).
    controller : RS3Controller
        RS3 (CVaR) on the estimator's belief.
    estimator : Estimator
        The estimator it reads.
    """
    model = setup.model()
    nx = model.nx
    sensor = FullStateMeasurement(list(setup.sensor_variance))
    noise = np.array(setup.control_noise)
    estimator: Estimator
    if setup.case == "parameter":
        if estimate:
            prior = gaussian_prior(
                model,
                setup.x0_mean,
                setup.x0_variance,
                setup.prior,
                parameter_lower=setup.parameter_lower,
            )
            process_noise = setup.process_noise_est
        else:
            believed = model.nominal_parameters.copy()
            for name, (mean, _) in setup.prior.items():
                believed[model.parameter_index(name)] = mean
            prior = gaussian_prior(model, setup.x0_mean, setup.x0_variance, params=believed)
            process_noise = setup.process_noise_no_est[:nx]
        estimator = ParticleFilter(
            model,
            sensor,
            prior,
            setup.n_particles,
            process_noise=list(process_noise),
            control_noise=noise,
        )
    elif estimate:
        prior = gaussian_prior(model, setup.x0_mean, setup.x0_variance)
        estimator = ParticleFilter(
            model,
            sensor,
            prior,
            setup.n_particles,
            process_noise=list(setup.process_noise_tracking),
            control_noise=noise,
        )
    else:
        estimator = StateFeedback(nx, model.nu, model.nominal_parameters)
    horizon = setup.horizon
    distribution = TruncatedGaussian(
        np.tile(setup.initial_control, horizon),
        np.tile(setup.sampling_variance, horizon),
        np.tile(model.control_lower, horizon),
        np.tile(model.control_upper, horizon),
    )
    controller = RS3Controller(
        model,
        setup.cost(),
        OpenLoopPolicy(nx, model.nu, horizon),
        distribution,
        Exponential(setup.kappa),
        CVaR(setup.gamma),
        BeliefScenarios(estimator, noise),
        setup.controller,
    )
    return model, controller, estimator


def run_belief_episode(
    setup: BeliefSetup, *, estimate: bool, seed: int, loop: tuple | None = None
) -> Trajectory:
    """One seeded episode of an experiment.

    Parameters
    ----------
    setup : BeliefSetup
        The experiment.
    estimate : bool
        With or without estimation (see :func:`make_belief_loop`).
    seed : int
        Seeds the plant, the controller and the estimator (independent
        streams, :func:`belief_streams`).
    loop : tuple, optional
        A ``(model, controller, estimator)`` from :func:`make_belief_loop`
        to reuse (saves compiling again).

    Returns
    -------
    Trajectory
        The episode, with the measurements and the belief's mean and spread.
    """
    model, controller, estimator = (
        make_belief_loop(setup, estimate=estimate) if loop is None else loop
    )
    plant_rng, controller_seed, estimator_rng = belief_streams(seed)
    x0 = np.array(setup.x0_mean) + np.sqrt(np.array(setup.x0_variance)) * plant_rng.standard_normal(
        model.nx
    )
    return simulate(
        model,
        controller,
        setup.cost(),
        x0,
        setup.steps,
        rng=plant_rng,
        control_noise=np.array(setup.control_noise),
        params=setup.plant_parameters(model),
        seed=controller_seed,
        estimator=estimator,
        estimator_rng=estimator_rng,
        sensor=FullStateMeasurement(list(setup.sensor_variance)),
    )


@dataclass(frozen=True)
class BeliefRun:
    """The episodes of one experiment, with or without estimation.

    Parameters
    ----------
    name : str
        The experiment.
    estimate : bool
        With or without estimation.
    costs : ndarray of shape (E,)
        Episode costs.
    seeds : ndarray of shape (E,)
        Their seeds.
    mean, var, cvar : float
        Mean, VaR(0.9) and CVaR(0.9) of the costs.
    final_error : ndarray of shape (E,)
        Distance of each episode's final state from the target (wrapped
        angles; the setup's ``error_states``).
    parameter_estimate : ndarray of shape (E, n_estimated)
        The belief's final mean of the unknown parameters (empty columns
        without estimation).
    wall_time_s : float
        Wall time of all episodes.
    """

    name: str
    estimate: bool
    costs: FloatArray
    seeds: NDArray[np.int64]
    mean: float
    var: float
    cvar: float
    final_error: FloatArray
    parameter_estimate: FloatArray
    wall_time_s: float

    def to_dict(self) -> dict[str, object]:
        """The run as JSON-ready data.

        Returns
        -------
        dict
            Every field, arrays as lists.
        """
        return {key: np.asarray(value).tolist() for key, value in asdict(self).items()}


def _final_error(setup: BeliefSetup, state: FloatArray) -> float:
    error = state - np.array(setup.target)
    for i in setup.angles:
        error[i] = (error[i] + np.pi) % (2 * np.pi) - np.pi
    chosen = list(setup.error_states) if setup.error_states else slice(None)
    return float(np.linalg.norm(error[chosen]))


def run_belief(
    setup: BeliefSetup,
    episodes: int,
    *,
    estimate: bool,
    seed: int = 2000,
    progress: bool = False,
) -> tuple[BeliefRun, list[Trajectory]]:
    """Run seeded episodes of an experiment and summarise them.

    Parameters
    ----------
    setup : BeliefSetup
        The experiment.
    episodes : int
        Number of episodes (seeds ``seed, seed + 1, ...``).
    estimate : bool
        With or without estimation.
    seed : int, default 2000
        The first seed.
    progress : bool, default False
        Show the progress on stderr (a bar on a terminal, else a line every few
        seconds).

    Returns
    -------
    run : BeliefRun
        Costs, their statistics, final errors and parameter estimates.
    trajectories : list of Trajectory
        The episodes.
    """
    loop = make_belief_loop(setup, estimate=estimate)
    seeds = np.arange(seed, seed + episodes, dtype=np.int64)
    label = f"{setup.name} ({'with' if estimate else 'without'} estimation) episodes"
    start = time.perf_counter()
    trajectories = []
    with Progress(episodes, label, enabled=progress) as shown:
        for s in seeds:
            trajectories.append(
                run_belief_episode(setup, estimate=estimate, seed=int(s), loop=loop)
            )
            shown.update()
    wall = time.perf_counter() - start
    costs = np.array([t.total_cost for t in trajectories])
    nx = loop[0].nx
    estimates = np.array(
        [t.belief_mean[-1, nx:] if t.belief_mean is not None else [] for t in trajectories]
    )
    run = BeliefRun(
        name=setup.name,
        estimate=estimate,
        costs=costs,
        seeds=seeds,
        mean=float(costs.mean()),
        var=float(VaR(setup.gamma)(costs[None])[0]),
        cvar=float(CVaR(setup.gamma)(costs[None])[0]),
        final_error=np.array([_final_error(setup, t.states[-1]) for t in trajectories]),
        parameter_estimate=estimates.reshape(len(trajectories), -1),
        wall_time_s=wall,
    )
    return run, trajectories


def write_runs(runs: list[BeliefRun], path: Path) -> None:
    """Write runs as JSON.

    Parameters
    ----------
    runs : list of BeliefRun
        The runs.
    path : pathlib.Path
        The file.
    """
    path.write_text(json.dumps([run.to_dict() for run in runs], indent=1))
