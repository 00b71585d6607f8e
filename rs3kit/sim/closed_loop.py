"""Closed-loop simulation of a controller on a plant, and Monte-Carlo evaluation."""

from __future__ import annotations

import json
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._progress import Progress
from rs3kit._validation import (
    as_array,
    check_cost_dimensions,
    check_finite,
    check_noise_model,
    check_positive_int,
    check_real,
    check_rng,
    check_std,
    real_array,
)
from rs3kit.costs.base import Cost
from rs3kit.dynamics.base import Dynamics
from rs3kit.estimation.base import Estimator
from rs3kit.estimation.measurement import MeasurementModel
from rs3kit.exceptions import ShapeError
from rs3kit.risk import CVaR, VaR

__all__ = [
    "Controller",
    "Evaluation",
    "Trajectory",
    "ends_upright",
    "episode_streams",
    "evaluate",
    "simulate",
    "smoothness",
    "warm_step_time",
]


def episode_streams(seed: int) -> tuple[np.random.Generator, np.random.SeedSequence]:
    """Independent random streams for an episode's plant and controller.

    Parameters
    ----------
    seed : int
        The episode seed.

    Returns
    -------
    plant : numpy.random.Generator
        For the plant's noise (``simulate(rng=...)``).
    controller : numpy.random.SeedSequence
        For the controller (``simulate(seed=...)``).
    """
    plant, controller = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(plant), controller


FloatArray = NDArray[np.float64]


class Controller(Protocol):
    """What :func:`simulate` needs of a controller (``RS3Controller`` is one).

    Parameters
    ----------
    *args, **kwargs
        Protocols take no construction arguments of their own.
    """

    def reset(self, seed: int | np.random.SeedSequence | None = None) -> None:
        """Start an episode.

        Parameters
        ----------
        seed : int or numpy.random.SeedSequence, optional
            Seed of the controller's randomness.
        """

    def act(self, state: ArrayLike) -> tuple[FloatArray, object]:
        """Return the control for a state, and diagnostics.

        Parameters
        ----------
        state : array_like of shape (nx,)
            The current state.

        Returns
        -------
        control : ndarray of shape (nu,)
            The control.
        info : object
            Diagnostics (``solve_time`` is recorded when present).
        """


@dataclass(frozen=True)
class Trajectory:
    """One closed-loop episode.

    Parameters
    ----------
    states : ndarray of shape (K + 1, nx)
        The plant's states, the initial one first.
    controls : ndarray of shape (K, nu)
        The controls the plant received (planned plus noise, clipped as the
        noise model says).
    running_costs : ndarray of shape (K,)
        ``l(x_k, u_k)`` of each step.
    terminal_cost : float
        ``g(x_K)``.
    total_cost : float
        ``sum_k l(x_k, u_k) + g(x_K)``.
    solve_times : ndarray of shape (K,)
        Wall time of each control call, in seconds.
    measurements : ndarray of shape (K + 1, nz) or None
        With an estimator: the measurement of each state.
    belief_mean, belief_std : ndarray of shape (K + 1, d) or None
        With an estimator: the mean and marginal standard deviations of its
        belief over ``y = [x, phi]`` after each measurement.
    rewards : ndarray of shape (K,) or None
        On a gymnasium environment (:func:`~rs3kit.sim.simulate_env`): the
        environment's rewards (``running_costs`` holds their negatives).
    planned_controls : ndarray of shape (K, nu) or None
        The controller's controls, before the plant's noise and bounds
        (:func:`simulate` and :func:`~rs3kit.sim.simulate_env` record them).
    """

    states: FloatArray
    controls: FloatArray
    running_costs: FloatArray
    terminal_cost: float
    total_cost: float
    solve_times: FloatArray
    measurements: FloatArray | None = None
    belief_mean: FloatArray | None = None
    belief_std: FloatArray | None = None
    rewards: FloatArray | None = None
    planned_controls: FloatArray | None = None

    def save(self, path: str | Path) -> None:
        """Write the trajectory to a ``.npz`` file.

        Parameters
        ----------
        path : str or pathlib.Path
            The file.
        """
        arrays = {
            key: np.asarray(value) for key, value in asdict(self).items() if value is not None
        }
        np.savez(Path(path), **arrays)

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a trajectory written by :meth:`save`.

        Parameters
        ----------
        path : str or pathlib.Path
            The file.

        Returns
        -------
        Trajectory
            The trajectory.

        Raises
        ------
        FileNotFoundError
            If there is no such file.
        ValueError
            If the file is not an episode :meth:`save` wrote: not an ``.npz``
            archive, without the arrays of an episode, or with arrays that are
            not numbers (the message names the file and what is missing).
        """
        source = Path(path)
        what = f"{source} is not an episode (a Trajectory.save file)"
        try:
            archive = np.load(source)
        except (ValueError, EOFError, zipfile.BadZipFile) as error:
            kind = "it is empty" if source.stat().st_size == 0 else "not an .npz archive"
            message = f"{what}: {kind}"
            raise ValueError(message) from error
        if not isinstance(archive, np.lib.npyio.NpzFile):
            message = f"{what}: it holds a single array, not an .npz archive of arrays"
            raise ValueError(message)
        with archive as data:
            missing = [key for key in _REQUIRED if key not in data.files]
            if missing:
                message = f"{what}: it lacks {missing} (it holds {sorted(data.files)})"
                raise ValueError(message)
            arrays = {}
            for key in (*_REQUIRED, *(k for k in _OPTIONAL if k in data.files)):
                try:
                    arrays[key] = data[key]
                except (ValueError, EOFError, zipfile.BadZipFile) as error:
                    if "pickle" in str(error):  # object arrays need pickle, which is refused
                        message = f"{what}: its array {key!r} holds Python objects, not numbers"
                    else:
                        message = f"{what}: its array {key!r} cannot be read (truncated?)"
                    raise ValueError(message) from error
                if arrays[key].dtype.kind not in "biuf":
                    dtype = arrays[key].dtype
                    message = f"{what}: its array {key!r} must hold numbers, got dtype {dtype}"
                    raise ValueError(message)
        try:
            terminal, total = float(arrays.pop("terminal_cost")), float(arrays.pop("total_cost"))
        except (TypeError, ValueError) as error:  # a cost that is not one number
            message = f"{what}: terminal_cost and total_cost must be single numbers ({error})"
            raise ValueError(message) from error
        return cls(**arrays, terminal_cost=terminal, total_cost=total)


_REQUIRED = (
    "states",
    "controls",
    "running_costs",
    "terminal_cost",
    "total_cost",
    "solve_times",
)
_OPTIONAL = ("measurements", "belief_mean", "belief_std", "rewards", "planned_controls")


def simulate(
    plant: Dynamics,
    controller: Controller,
    cost: Cost,
    x0: ArrayLike,
    steps: int,
    *,
    rng: np.random.Generator,
    control_noise: ArrayLike | None = None,
    params: ArrayLike | None = None,
    seed: int | np.random.SeedSequence | None = None,
    estimator: Estimator | None = None,
    estimator_rng: np.random.Generator | None = None,
    sensor: MeasurementModel | None = None,
    noise_model: str = "clipped",
    sensor_rng: np.random.Generator | None = None,
) -> Trajectory:
    """Run a controller on a plant for ``steps`` steps.

    Without an estimator the controller sees the true state. With one, the
    loop is the paper's adaptive one: measure the state, update the
    estimator, act on its belief (the controller's scenario source should be
    a :class:`~rs3kit.scenarios.BeliefScenarios` of the same estimator),
    apply the control to the plant, predict, measure again.

    Parameters
    ----------
    plant : Dynamics
        The true system (its own model, separate from the controller's).
    controller : Controller
        The controller; it is reset (with ``seed``) first.
    cost : Cost
        The episode cost: ``sum_k l(x_k, u_k) + g(x_K)`` on the applied
        controls.
    x0 : array_like of shape (nx,)
        The initial state.
    steps : int
        Episode length ``K``.
    rng : numpy.random.Generator
        Draws the plant's control noise.
    control_noise : array_like of shape (nu,), optional
        Standard deviation of the additive Gaussian control noise ``w``
        (zero by default); the plant applies ``clip(u + w)``, or
        ``clip(u) + w`` with ``noise_model="unclipped"``.
    params : array_like of shape (n_params,), optional
        The plant's true parameters (its nominal ones by default).
    seed : int or numpy.random.SeedSequence, optional
        Passed to ``controller.reset``. It must not make the controller's
        generator a copy of ``rng``, or the plant's noise would repeat the
        controller's exploration noise: derive both from one
        ``SeedSequence(seed).spawn(2)`` (as :func:`episode_streams` does).
    estimator : Estimator, optional
        The state (and parameter) estimator; it is reset first.
    estimator_rng : numpy.random.Generator, optional
        The estimator's randomness (required with an estimator; keep it
        apart from ``rng`` and the controller's stream).
    sensor : MeasurementModel, optional
        The plant's real sensor, which draws the measurements from ``rng``
        (the estimator's own model by default).
    noise_model : {"clipped", "unclipped"}, default "clipped"
        Where the noise enters: ``"clipped"`` applies ``clip(u + w)`` (an
        actuator that saturates after the disturbance); ``"unclipped"``
        applies ``clip(u) + w`` (a disturbance added to the bounded control,
        which may carry it past the bounds). The controller's scenario source
        should model the same (``ControlNoise(..., noise_model=...)``).
    sensor_rng : numpy.random.Generator, optional
        Draws the measurements instead of ``rng``, so that the plant's
        control noise is the same sequence with and without a sensor (the
        same episode for a controller with an estimator and one without).

    Returns
    -------
    Trajectory
        States, applied controls, costs and solve times; with an estimator
        also the measurements and the belief's mean and spread.

    Raises
    ------
    ValueError
        If an estimator comes without ``estimator_rng``, the sensor does
        not measure the plant's state, ``control_noise`` is negative or not
        finite, ``x0`` or ``params`` is not finite, or ``noise_model`` is
        unknown.
    ShapeError
        If an array has the wrong shape, or ``controller.act`` returns one.
    TypeError
        If ``plant`` is no Dynamics, ``rng`` no Generator, ``controller``
        has no ``act``/``reset`` (or ``act`` returns no pair), ``cost`` is
        no Cost or ``estimator`` no Estimator.
    """
    if not isinstance(plant, Dynamics):
        message = f"plant must be a Dynamics model, got {type(plant).__name__}"
        raise TypeError(message)
    check_rng(rng)
    if estimator is not None and not isinstance(estimator, Estimator):
        message = f"estimator must be an Estimator, got {type(estimator).__name__}"
        raise TypeError(message)
    steps = check_positive_int(steps, "steps")
    state = as_array(x0, "x0", ndim=1, shape=(plant.nx,)).copy()
    check_finite(state, "x0")
    std = check_std(control_noise, plant.nu, "control_noise")
    unclipped = check_noise_model(noise_model) == "unclipped"
    true_params = (
        plant.nominal_parameters
        if params is None
        else as_array(params, "params", ndim=1, shape=(plant.n_params,), min_size=0)
    )
    plant.check_parameters(true_params)
    for name, method in (("act", "act"), ("reset", "reset")):
        if not callable(getattr(controller, method, None)):
            message = f"controller must have an {name}() method, got {type(controller).__name__}"
            raise TypeError(message)
    if not isinstance(cost, Cost):
        message = f"cost must be a Cost, got {type(cost).__name__}"
        raise TypeError(message)
    check_cost_dimensions(cost, plant)
    if estimator_rng is not None:
        check_rng(estimator_rng, "estimator_rng")
    if sensor_rng is not None:
        check_rng(sensor_rng, "sensor_rng")
    measuring = rng if sensor_rng is None else sensor_rng
    tracker = None if estimator is None else _Tracker(plant, estimator, estimator_rng, sensor)
    controller.reset(seed)
    states = np.empty((steps + 1, plant.nx))
    controls = np.empty((steps, plant.nu))
    planned = np.empty((steps, plant.nu))
    running = np.empty(steps)
    times = np.empty(steps)
    states[0] = state
    estimate = state if tracker is None else tracker.start(state, measuring)
    for k in range(steps):
        answer = controller.act(estimate)
        if not (isinstance(answer, tuple) and len(answer) == 2):
            message = f"controller.act must return (control, info), got {type(answer).__name__}"
            raise TypeError(message)
        control, info = answer
        control = real_array(control, "the control of controller.act")
        if control.ndim == 0 and plant.nu == 1:
            control = control.reshape(1)
        if control.shape != (plant.nu,):
            message = (
                f"controller.act must return {plant.nu} controls (shape ({plant.nu},)), "
                f"got shape {control.shape}"
            )
            raise ShapeError(message)
        if not np.isfinite(control).all():
            message = f"controller.act returned a control that is not finite: {control}"
            raise ValueError(message)
        times[k] = getattr(info, "solve_time", np.nan)
        planned[k] = control
        w = std * rng.standard_normal(plant.nu)
        bounds = plant.control_lower, plant.control_upper
        applied = np.clip(control, *bounds) + w if unclipped else np.clip(control + w, *bounds)
        controls[k] = applied
        running[k] = float(cost.running(state, applied))
        state = plant.step(state, applied, true_params, clip=False)
        states[k + 1] = state
        estimate = state if tracker is None else tracker.step(control, state, measuring)
    terminal = float(cost.terminal(state))
    return Trajectory(
        states=states,
        controls=controls,
        running_costs=running,
        terminal_cost=terminal,
        total_cost=float(running.sum() + terminal),
        solve_times=times,
        planned_controls=planned,
        **({} if tracker is None else tracker.record()),
    )


def ends_upright(
    trajectory: Trajectory, angle: int, *, tolerance: float = 0.5, hold: int = 10
) -> bool:
    """Whether a swing-up episode ends balancing: its last ``hold`` states near upright.

    Parameters
    ----------
    trajectory : Trajectory
        The episode.
    angle : int
        Index of the angle state (0 = upright, wrapped to ``(-pi, pi]``).
    tolerance : float, default 0.5
        ``|wrap(theta)| < tolerance`` in radians (about 29 degrees: under
        control noise a balancing pole wanders by tenths of a radian).
    hold : int, default 10
        How many of the last states (the final one included) must all be
        within ``tolerance``; at most the episode's ``K + 1``.

    Returns
    -------
    bool
        True if the episode ends upright and stays there.

    Raises
    ------
    ValueError
        If ``angle`` is no state index, ``tolerance`` is not positive, or
        ``hold`` is not in ``1..K + 1``.

    Examples
    --------
    >>> import numpy as np
    >>> states = np.array([[np.pi, 0.0], [0.05, 0.0], [2 * np.pi, 0.0]])
    >>> t = Trajectory(states, np.zeros((2, 1)), np.zeros(2), 0.0, 0.0, np.zeros(2))
    >>> ends_upright(t, 0, hold=2), ends_upright(t, 0, hold=3)
    (True, False)
    """
    states = trajectory.states
    check_positive_int(angle, "angle", minimum=0)
    if angle >= states.shape[1]:
        message = f"angle must index one of the {states.shape[1]} states, got {angle}"
        raise ValueError(message)
    check_real(tolerance, "tolerance", low=0.0, low_open=True)
    check_positive_int(hold, "hold")
    if hold > states.shape[0]:
        message = f"hold must be at most the episode's {states.shape[0]} states, got {hold}"
        raise ValueError(message)
    theta = states[-hold:, angle]
    wrapped = np.pi - np.mod(np.pi - theta, 2 * np.pi)
    return bool(np.all(np.abs(wrapped) < tolerance))


def smoothness(trajectory: Trajectory) -> float:
    r"""How much the controls change per step: the mean of :math:`|u_t - u_{t-1}|`.

    Over the controller's planned controls where the trajectory holds them
    (the plant's noise, white, would otherwise dominate), else the applied
    ones; averaged over the ``K - 1`` steps and the ``nu`` controls.

    Parameters
    ----------
    trajectory : Trajectory
        The episode.

    Returns
    -------
    float
        The metric (0 for an episode of one step: there is no change).

    Examples
    --------
    >>> import numpy as np
    >>> controls = np.array([[0.0], [1.0], [3.0]])
    >>> t = Trajectory(np.zeros((4, 1)), controls, np.zeros(3), 0.0, 0.0, np.zeros(3))
    >>> smoothness(t)
    1.5
    """
    controls = (
        trajectory.controls if trajectory.planned_controls is None else trajectory.planned_controls
    )
    if controls.shape[0] < 2:
        return 0.0
    return float(np.abs(np.diff(controls, axis=0)).mean())


def warm_step_time(
    trajectories: Trajectory | Sequence[Trajectory],
    statistic: Callable[[FloatArray], float] = np.mean,
) -> float:
    """The warm step: a statistic of the solve times, each episode's first left out.

    An episode's first solve is cold (kernel builds, the cold start's
    ``first_iterations``); every later one is warm-started from the previous
    plan, which is what a controller costs in a running loop. The solve
    times are the wall time of the controller's ``act`` (its solve, as
    ``Trajectory.solve_times`` records it); the plant and the cost are
    not in them. ``rs3kit run`` (``warm ms``, ``warm_step_ms``) and the risk
    tasks (``RiskTaskResult.step_time``) report it.

    Parameters
    ----------
    trajectories : Trajectory or sequence of Trajectory
        One episode, or ``E`` episodes of ``K_e`` steps each (the lengths
        may differ).
    statistic : callable, default numpy.mean
        Reduces the pooled warm solve times, an ndarray of shape
        ``(sum_e (K_e - 1),)`` in seconds (episode by episode, in order), to
        a number: ``numpy.median`` gives the median warm step.

    Returns
    -------
    float
        The statistic, in seconds: for several episodes, of all their warm
        solves pooled (an episode weighs by its number of steps). NaN if no
        episode has more than one step (there is no warm step), or where the
        controller reported no ``solve_time``.

    Raises
    ------
    TypeError
        If ``trajectories`` holds something else than a Trajectory, or
        ``statistic`` is not callable.
    ValueError
        If ``trajectories`` is empty.

    Examples
    --------
    >>> import numpy as np
    >>> def episode(times):
    ...     k = len(times)
    ...     return Trajectory(np.zeros((k + 1, 1)), np.zeros((k, 1)), np.zeros(k), 0.0, 0.0,
    ...                       np.array(times))
    >>> first, second = episode([0.5, 0.25, 0.75]), episode([0.5, 1.0])
    >>> warm_step_time(first)
    0.5
    >>> warm_step_time([first, second]), warm_step_time([first, second], np.max)
    (0.6666666666666666, 1.0)
    """
    if isinstance(trajectories, Trajectory):
        episodes = [trajectories]
    elif isinstance(trajectories, Sequence):
        episodes = list(trajectories)
    else:
        message = (
            f"trajectories must be a Trajectory or a sequence of them, "
            f"got {type(trajectories).__name__}"
        )
        raise TypeError(message)
    if not episodes:
        message = "trajectories must hold at least one episode, got none"
        raise ValueError(message)
    for index, trajectory in enumerate(episodes):
        if not isinstance(trajectory, Trajectory):
            message = (
                f"trajectories must be a Trajectory or a sequence of them, "
                f"got {type(trajectory).__name__} at index {index}"
            )
            raise TypeError(message)
    if not callable(statistic):
        message = f"statistic must be callable, got {type(statistic).__name__}"
        raise TypeError(message)
    warm = np.concatenate([np.asarray(t.solve_times, dtype=float)[1:] for t in episodes])
    return float(statistic(warm)) if warm.size else float("nan")


def _total_cost(trajectory: object) -> float:
    """The episode cost of what ``run_episode`` returned (a Trajectory)."""
    if not isinstance(trajectory, Trajectory):
        message = f"run_episode must return a Trajectory, got {type(trajectory).__name__}"
        raise TypeError(message)
    return trajectory.total_cost


class _Tracker:
    """The estimator's side of the closed loop: measure, update, predict, record."""

    def __init__(
        self,
        plant: Dynamics,
        estimator: Estimator,
        rng: np.random.Generator | None,
        sensor: MeasurementModel | None,
    ) -> None:
        if rng is None:
            message = "an estimator needs its own estimator_rng"
            raise ValueError(message)
        self.sensor = estimator.measurement if sensor is None else sensor
        if self.sensor.nx != plant.nx or estimator.nx != plant.nx:
            message = f"the sensor and the estimator must measure the plant's {plant.nx} states"
            raise ValueError(message)
        self.estimator = estimator
        self.rng = rng
        self.measurements: list[FloatArray] = []
        self.means: list[FloatArray] = []
        self.stds: list[FloatArray] = []

    def _observe(self, state: FloatArray, plant_rng: np.random.Generator) -> FloatArray:
        z = self.sensor.sample(state, rng=plant_rng)
        self.estimator.update(z, rng=self.rng)
        belief = self.estimator.belief
        self.measurements.append(z)
        self.means.append(belief.mean)
        self.stds.append(belief.std)
        return belief.mean[: self.estimator.nx].copy()

    def start(self, state: FloatArray, plant_rng: np.random.Generator) -> FloatArray:
        self.estimator.reset(rng=self.rng)
        return self._observe(state, plant_rng)

    def step(
        self, control: FloatArray, state: FloatArray, plant_rng: np.random.Generator
    ) -> FloatArray:
        self.estimator.predict(control, rng=self.rng)
        return self._observe(state, plant_rng)

    def record(self) -> dict[str, FloatArray]:
        return {
            "measurements": np.array(self.measurements),
            "belief_mean": np.array(self.means),
            "belief_std": np.array(self.stds),
        }


@dataclass(frozen=True)
class Evaluation:
    """Episode costs of a Monte-Carlo evaluation and their statistics.

    Parameters
    ----------
    costs : ndarray of shape (E,)
        Total cost of each episode.
    seeds : ndarray of shape (E,)
        The seed of each episode.
    mean, var, cvar : float
        Mean, VaR(gamma) and CVaR(gamma) of the costs.
    gamma : float
        The risk level of ``var`` and ``cvar``.
    """

    costs: FloatArray
    seeds: NDArray[np.int64]
    mean: float
    var: float
    cvar: float
    gamma: float

    def to_json(self) -> str:
        """The figures as JSON.

        Returns
        -------
        str
            ``costs``, ``seeds``, ``mean``, ``var``, ``cvar`` and ``gamma``.
        """
        data = {key: np.asarray(value).tolist() for key, value in asdict(self).items()}
        return json.dumps(data)


def evaluate(
    run_episode: Callable[[int], Trajectory],
    episodes: int,
    *,
    seed: int = 0,
    gamma: float = 0.9,
    progress: bool = False,
) -> Evaluation:
    """Run seeded episodes and summarise their costs.

    Parameters
    ----------
    run_episode : callable
        ``run_episode(seed) -> Trajectory``, for instance a
        :func:`simulate` call with ``rng=np.random.default_rng(seed)``.
    episodes : int
        Number of episodes ``E``; episode ``e`` uses seed ``seed + e``.
    seed : int, default 0
        The first seed.
    gamma : float, default 0.9
        The risk level of the VaR and CVaR.
    progress : bool, default False
        Show the progress on stderr: a tqdm bar on a terminal, else a line
        every few seconds.

    Returns
    -------
    Evaluation
        The costs, their mean, VaR and CVaR.
    """
    episodes = check_positive_int(episodes, "episodes")
    seeds = np.arange(seed, seed + episodes, dtype=np.int64)
    costs = np.empty(episodes)
    with Progress(episodes, "episodes", enabled=progress) as shown:
        for index, s in enumerate(seeds):
            costs[index] = _total_cost(run_episode(int(s)))
            shown.update()
    row = costs[None, :]
    return Evaluation(
        costs=costs,
        seeds=seeds,
        mean=float(costs.mean()),
        var=float(VaR(gamma)(row)[0]),
        cvar=float(CVaR(gamma)(row)[0]),
        gamma=gamma,
    )
