"""The paper's comparison setups (Table 1): pendulum and cart-pole under control noise.

The tasks (:data:`TASKS`: episode length, start, appendix cost) are written
here; the controllers (horizon, ``N``, ``M``, ``K``, the shape's ``kappa``,
step sizes, sampling variances) come from a settings file
(:mod:`rs3kit.experiments.settings`), chosen on tuning seeds (5000 and up),
apart from the evaluation seeds (1000 and up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rs3kit._validation import check_noise_model, check_positive_int, check_real
from rs3kit.costs import QuadraticCost
from rs3kit.dynamics.base import Dynamics
from rs3kit.dynamics.symbolic import SymbolicDynamics
from rs3kit.mpc import PolicyController, RS3Config, RS3Controller
from rs3kit.policies import LinearFeedbackPolicy, OpenLoopPolicy, Policy
from rs3kit.risk import CVaR, Expectation, RiskMeasure, WorstCase
from rs3kit.sampling import (
    Gaussian,
    SamplingDistribution,
    TruncatedGaussian,
    colored_noise_gaussian,
)
from rs3kit.scenarios import ControlNoise
from rs3kit.shape import Exponential
from rs3kit.sim import Evaluation, Trajectory, episode_streams, evaluate, simulate
from rs3kit.systems import CartPole, Pendulum

__all__ = [
    "PAPER_TABLE1",
    "RISKS",
    "TASKS",
    "ComparisonSetup",
    "cartpole_setup",
    "make_controller",
    "make_model",
    "pendulum_setup",
    "run_episode",
    "run_setup",
    "task_setup",
]

#: The paper's Table 1: ``(mean, VaR, CVaR)`` of the final costs, by system, method and noise.
PAPER_TABLE1: dict[str, dict[str, dict[float, tuple[float, float, float]]]] = {
    "pendulum": {
        "RS3": {
            0.3: (169.2, 170.3, 170.7),
            1.0: (172.0, 175.9, 177.6),
            2.0: (177.0, 185.1, 189.3),
            3.0: (183.1, 196.1, 203.7),
        },
        "SDPG": {
            0.3: (171.1, 172.4, 172.9),
            1.0: (173.4, 177.9, 179.5),
            2.0: (178.4, 188.3, 191.6),
            3.0: (185.2, 201.1, 206.8),
        },
    },
    "cartpole": {
        "RS3": {0.3: (291.0, 291.9, 292.3), 1.0: (299.3, 302.5, 304.2), 2.0: (311.9, 320.1, 326.9)},
        "SDPG": {
            0.3: (302.1, 302.6, 302.8),
            1.0: (430.4, 607.9, 617.8),
            2.0: (591.3, 650.8, 659.6),
        },
    },
}

#: The risk measures of ``rs3kit run --risk``, by name.
RISKS: dict[str, RiskMeasure] = {"cvar": CVaR(0.9), "mean": Expectation(), "worst": WorstCase()}


@dataclass(frozen=True)
class ComparisonSetup:
    """One setting of the paper's comparison, with every open choice written down.

    Parameters
    ----------
    system : {"pendulum", "cartpole"}
        The plant (gymnasium's equations, the paper's control bounds).
    noise : float
        Standard deviation ``s`` of the additive control noise ``N(0, s^2)``.
    steps : int
        Episode length.
    x0 : tuple of float
        The initial state (hanging down).
    q, r : tuple of float
        Diagonal state and control weights of the appendix cost.
    angles : tuple of int
        Angular states, wrapped in the cost.
    gamma : float
        The risk level (the paper's 0.9).
    horizon : int
        The planning horizon ``T`` in steps (the policy's).
    controller : RS3Config
        N, M, K, tau, step sizes, averaging, seed.
    sampling_variance : float
        Variance of the truncated Gaussian over each planned control.
    kappa : float
        Inverse temperature of the exponential shape.
    sampling : {"truncated", "clipped"}
        ``"truncated"``: the paper's truncated Gaussian inside the bounds;
        ``"clipped"``: an untruncated Gaussian whose samples the open-loop
        policy clips to the bounds (every planned control stays admissible).
        Ignored for linear feedback.
    policy : {"open_loop", "linear_feedback"}
        The paper's open-loop plans, or ``u_t = K_t (x_t - x_ref) + v_t``
        around the upright state (:class:`~rs3kit.policies.LinearFeedbackPolicy`).
    gain_variance : float
        For linear feedback: the sampling variance of each gain entry (the
        feed-forward gets ``sampling_variance``).
    noise_model : {"clipped", "unclipped"}
        Where the plant's noise enters, and the controller's scenarios model
        it: ``clip(u + w)`` or ``clip(u) + w`` (see
        :func:`~rs3kit.sim.simulate` and ``docs/experiments.md``).
    sampling_beta : float
        The color of the sampled plans (open loop, ``sampling="clipped"``):
        0 draws each step apart (white); ``beta > 0`` draws the plans'
        deviations as ``1/f^beta`` noise over the horizon
        (:func:`~rs3kit.sampling.colored_noise_gaussian`), smoother plans.
    """

    system: str
    noise: float
    steps: int
    x0: tuple[float, ...]
    q: tuple[float, ...]
    r: tuple[float, ...]
    angles: tuple[int, ...]
    gamma: float = 0.9
    horizon: int = 10
    controller: RS3Config = field(default_factory=RS3Config)
    sampling_variance: float = 4.0
    kappa: float = 1.0
    sampling: str = "truncated"
    policy: str = "open_loop"
    gain_variance: float = 1.0
    noise_model: str = "clipped"
    sampling_beta: float = 0.0

    def __post_init__(self) -> None:
        """Check the fields a typo could make meaningless.

        Raises
        ------
        ValueError
            If ``system``, ``sampling`` or ``policy`` is unknown, ``noise``
            is negative or not finite, ``steps``/``horizon`` are not
            positive, ``gamma`` is outside ``[0, 1)``, a variance or
            ``kappa`` is not positive, ``x0``, ``q`` or ``r`` has the wrong
            length or a value that is not finite (or a negative weight), or
            ``angles`` names no state of the system.
        """
        choices = {
            "system": ("pendulum", "cartpole"),
            "sampling": ("truncated", "clipped"),
            "policy": ("open_loop", "linear_feedback"),
        }
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                message = f"{name} must be one of {allowed}, got {getattr(self, name)!r}"
                raise ValueError(message)
        check_real(self.noise, "noise", low=0.0)
        check_positive_int(self.steps, "steps")
        check_positive_int(self.horizon, "horizon")
        check_real(self.gamma, "gamma", low=0.0, high=1.0, high_open=True)
        for name in ("sampling_variance", "kappa", "gain_variance"):
            check_real(getattr(self, name), name, low=0.0, low_open=True)
        check_noise_model(self.noise_model)
        if check_real(self.sampling_beta, "sampling_beta", low=0.0) > 0 and (
            self.sampling != "clipped" or self.policy != "open_loop"
        ):
            message = (
                "sampling_beta > 0 (colored plans) needs an open-loop policy with "
                f"sampling='clipped', got policy={self.policy!r}, sampling={self.sampling!r}"
            )
            raise ValueError(message)
        nx, nu = _DIMENSIONS[self.system]
        for name, size in (("x0", nx), ("q", nx), ("r", nu)):
            values = getattr(self, name)
            if len(values) != size or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in values
            ):
                message = (
                    f"{name} must be {size} finite numbers for the {self.system}, got {values!r}"
                )
                raise ValueError(message)
        if any(v < 0 for v in (*self.q, *self.r)):
            message = f"the cost weights q and r must be non-negative, got {self.q!r}, {self.r!r}"
            raise ValueError(message)
        angles = self.angles
        if (
            not angles
            or len(set(angles)) != len(angles)
            or not all(
                isinstance(i, int) and not isinstance(i, bool) and 0 <= i < nx for i in angles
            )
        ):
            message = (
                f"angles must name the {self.system}'s angle among its {nx} states "
                f"(distinct integers, the swing-up angle first), got {angles!r}"
            )
            raise ValueError(message)

    def cost(self) -> QuadraticCost:
        """The appendix cost: running ``x'Qx + u'Ru``, terminal ``x'Qx``.

        Returns
        -------
        QuadraticCost
            The cost, target the origin (upright).
        """
        return QuadraticCost(list(self.q), list(self.r), np.zeros(len(self.q)), angles=self.angles)


# State and control dimensions of the two systems.
_DIMENSIONS = {"pendulum": (2, 1), "cartpole": (4, 1)}

#: The paper's two tasks: episode length, start, appendix cost weights, wrapped angles.
TASKS: dict[str, dict[str, object]] = {
    "pendulum": {
        "steps": 100,
        "x0": (-np.pi, 0.0),
        "q": (3.0, 0.01),
        "r": (0.01,),
        "angles": (0,),
    },
    "cartpole": {
        "steps": 150,
        "x0": (0.0, 0.0, -np.pi, 0.0),
        "q": (0.01, 0.1, 1.0, 0.1),
        "r": (0.001,),
        "angles": (2,),
    },
}


def task_setup(
    system: str,
    noise: float,
    *,
    horizon: int,
    controller: RS3Config,
    sampling_variance: float,
    kappa: float,
    sampling: str = "truncated",
    policy: str = "open_loop",
    gain_variance: float = 1.0,
    noise_model: str = "clipped",
    sampling_beta: float = 0.0,
) -> ComparisonSetup:
    """One of the paper's tasks with the given controller.

    Parameters
    ----------
    system : {"pendulum", "cartpole"}
        The task (:data:`TASKS`): gymnasium's pendulum, ``|u| <= 10``,
        ``dt = 0.05``, start ``[-pi, 0]``, ``Q = diag(3, 0.01)``, ``R =
        0.01``, 100 steps; or gymnasium's cart-pole (explicit Euler, ``tau =
        0.02``), ``|u| <= 15``, start ``[0, 0, -pi, 0]``, ``Q = diag(0.01,
        0.1, 1, 0.1)``, ``R = 0.001``, 150 steps.
    noise : float
        The control-noise standard deviation ``s``.
    horizon : int
        The planning horizon in steps.
    controller : RS3Config
        N, M, K, the step schedule, averaging.
    sampling_variance : float
        Sampling variance of each planned control.
    kappa : float
        Inverse temperature of the exponential shape.
    sampling : {"truncated", "clipped"}, default "truncated"
        As for :class:`ComparisonSetup`.
    policy : {"open_loop", "linear_feedback"}, default "open_loop"
        The policy class.
    gain_variance : float, default 1.0
        Sampling variance of each feedback gain.
    noise_model : {"clipped", "unclipped"}, default "clipped"
        Where the plant's noise enters (see :class:`ComparisonSetup`).
    sampling_beta : float, default 0.0
        The color of the sampled plans (see :class:`ComparisonSetup`).

    Returns
    -------
    ComparisonSetup
        The setting.

    Raises
    ------
    ValueError
        If the system is unknown or a value is out of range.
    """
    if system not in TASKS:
        message = f"system must be one of {tuple(TASKS)}, got {system!r}"
        raise ValueError(message)
    return ComparisonSetup(
        system=system,
        noise=check_real(noise, "noise", low=0.0),
        **TASKS[system],  # type: ignore[arg-type]
        horizon=horizon,
        controller=controller,
        sampling_variance=sampling_variance,
        kappa=kappa,
        sampling=sampling,
        policy=policy,
        gain_variance=gain_variance,
        noise_model=noise_model,
        sampling_beta=sampling_beta,
    )


def pendulum_setup(
    noise: float = 1.0,
    *,
    policy: str = "open_loop",
    settings: str | Path | None = None,
    noise_model: str | None = None,
) -> ComparisonSetup:
    """The pendulum swing-up of the paper's Table 1, with a settings file's controller.

    Gymnasium's pendulum, ``|u| <= 10``, ``dt = 0.05``, start ``[-pi, 0]``,
    ``Q = diag(3, 0.01)``, ``R = 0.01``, 100 steps. The controller (horizon,
    ``N``, ``M``, ``K``, ...) is the settings file's for the nearest noise
    level (:func:`~rs3kit.experiments.load_settings`).

    Parameters
    ----------
    noise : float, default 1.0
        The control-noise standard deviation ``s``.
    policy : {"open_loop", "linear_feedback"}, default "open_loop"
        The policy class.
    settings : str or pathlib.Path, optional
        ``"hand"``, ``"tuned"`` or a settings file
        (:data:`~rs3kit.experiments.DEFAULT_SETTINGS` by default).
    noise_model : {"clipped", "unclipped"}, optional
        The plant's noise model (the settings file's by default).

    Returns
    -------
    ComparisonSetup
        The setting.
    """
    return _from_settings("pendulum", noise, policy, settings, noise_model)


def cartpole_setup(
    noise: float = 1.0,
    *,
    policy: str = "open_loop",
    settings: str | Path | None = None,
    noise_model: str | None = None,
) -> ComparisonSetup:
    """The cart-pole swing-up of the paper's Table 1, with a settings file's controller.

    Gymnasium's cart-pole (explicit Euler, ``tau = 0.02``), ``|u| <= 15``,
    start ``[0, 0, -pi, 0]``, ``Q = diag(0.01, 0.1, 1, 0.1)``, ``R =
    0.001``, 150 steps; the controller as for :func:`pendulum_setup`.

    Parameters
    ----------
    noise : float, default 1.0
        The control-noise standard deviation ``s``.
    policy : {"open_loop", "linear_feedback"}, default "open_loop"
        The policy class.
    settings : str or pathlib.Path, optional
        As for :func:`pendulum_setup`.
    noise_model : {"clipped", "unclipped"}, optional
        As for :func:`pendulum_setup`.

    Returns
    -------
    ComparisonSetup
        The setting.
    """
    return _from_settings("cartpole", noise, policy, settings, noise_model)


def _from_settings(
    system: str,
    noise: float,
    policy: str,
    settings: str | Path | None,
    noise_model: str | None,
) -> ComparisonSetup:
    from rs3kit.experiments.settings import DEFAULT_SETTINGS, load_settings

    noise = check_real(noise, "noise", low=0.0)
    chosen = load_settings(DEFAULT_SETTINGS if settings is None else settings)
    return chosen.setup(system, noise, policy, noise_model=noise_model)


def make_model(setup: ComparisonSetup) -> SymbolicDynamics:
    """The plant (and the controller's model) of a setting.

    Parameters
    ----------
    setup : ComparisonSetup
        The setting.

    Returns
    -------
    SymbolicDynamics
        ``Pendulum()`` or ``CartPole()`` with the paper's bounds.
    """
    if setup.system == "pendulum":
        return Pendulum()
    if setup.system == "cartpole":
        return CartPole()
    message = f"unknown system {setup.system!r}: choose 'pendulum' or 'cartpole'"
    raise ValueError(message)


def make_controller(setup: ComparisonSetup, risk: RiskMeasure | None = None) -> RS3Controller:
    """The RS3 controller of a setting.

    Parameters
    ----------
    setup : ComparisonSetup
        The setting.
    risk : RiskMeasure, optional
        The risk measure; ``CVaR(setup.gamma)`` by default (``Expectation``
        with the exponential shape is MPPI, the risk-neutral baseline).

    Returns
    -------
    RS3Controller
        Open-loop policy, truncated Gaussian inside the bounds, exponential
        shape, known state and nominal model with the setting's noise.
    """
    model = make_model(setup)
    horizon = setup.horizon
    size = horizon * model.nu
    policy: Policy
    if setup.policy == "linear_feedback":
        policy = LinearFeedbackPolicy(model.nx, model.nu, horizon, angles=setup.angles)
        distribution: SamplingDistribution = policy.initial_distribution(
            gain_variance=setup.gain_variance, feedforward_variance=setup.sampling_variance
        )
    elif setup.policy != "open_loop":
        message = f"policy must be 'open_loop' or 'linear_feedback', got {setup.policy!r}"
        raise ValueError(message)
    elif setup.sampling == "truncated":
        distribution = TruncatedGaussian(
            np.zeros(size),
            np.full(size, setup.sampling_variance),
            np.tile(model.control_lower, horizon),
            np.tile(model.control_upper, horizon),
        )
    elif setup.sampling == "clipped" and setup.sampling_beta > 0:
        distribution = colored_noise_gaussian(
            np.zeros(size), setup.sampling_variance, horizon=horizon, beta=setup.sampling_beta
        )
    elif setup.sampling == "clipped":
        distribution = Gaussian(np.zeros(size), np.full(size, setup.sampling_variance))
    else:
        message = f"sampling must be 'truncated' or 'clipped', got {setup.sampling!r}"
        raise ValueError(message)
    if setup.policy == "open_loop":
        policy = OpenLoopPolicy(
            model.nx,
            model.nu,
            horizon,
            lower=model.control_lower if setup.sampling == "clipped" else None,
            upper=model.control_upper if setup.sampling == "clipped" else None,
        )
    return RS3Controller(
        model,
        setup.cost(),
        policy,
        distribution,
        Exponential(setup.kappa),
        CVaR(setup.gamma) if risk is None else risk,
        ControlNoise(
            std=np.full(model.nu, max(setup.noise, 1e-12)),
            params=model.nominal_parameters,
            noise_model=setup.noise_model,
        ),
        setup.controller,
    )


def run_episode(
    setup: ComparisonSetup,
    controller: RS3Controller | PolicyController,
    seed: int,
    *,
    model: Dynamics | None = None,
) -> Trajectory:
    """One seeded episode of a setting.

    Parameters
    ----------
    setup : ComparisonSetup
        The setting.
    controller : RS3Controller or PolicyController
        The controller (reset with ``seed``): anything with ``act`` and
        ``reset``, an RS3 controller or a trained policy (SDPG's actor).
    seed : int
        Seeds the plant's noise and the controller, as independent streams.
    model : Dynamics, optional
        The plant: the RS3 controller's model by default, else the setting's
        (:func:`make_model`).

    Returns
    -------
    Trajectory
        The episode.
    """
    if model is None:
        model = controller.dynamics if isinstance(controller, RS3Controller) else make_model(setup)
    plant_rng, controller_seed = episode_streams(seed)
    return simulate(
        model,
        controller,
        setup.cost(),
        np.array(setup.x0),
        setup.steps,
        rng=plant_rng,
        control_noise=np.full(model.nu, setup.noise),
        seed=controller_seed,
        noise_model=setup.noise_model,
    )


def run_setup(
    setup: ComparisonSetup,
    episodes: int,
    *,
    risk: RiskMeasure | None = None,
    seed: int = 1000,
    progress: bool = False,
    controller: PolicyController | None = None,
) -> tuple[Evaluation, list[Trajectory]]:
    """Evaluate a setting over seeded episodes.

    Parameters
    ----------
    setup : ComparisonSetup
        The setting.
    episodes : int
        Number of episodes (seeds ``seed, seed + 1, ...``).
    risk : RiskMeasure, optional
        The controller's risk measure (CVaR by default).
    seed : int, default 1000
        The first seed (tuning used other seeds).
    progress : bool, default False
        Show the progress on stderr (a bar on a terminal, else a line every few
        seconds).
    controller : PolicyController, optional
        Evaluate this fixed policy (a trained SDPG actor,
        :func:`rs3kit.baselines.sdpg.actor_controller`) on the same plant,
        seeds and cost instead of the setting's RS3 controller (``risk`` is
        then unused).

    Returns
    -------
    evaluation : Evaluation
        Episode costs with mean, VaR and CVaR at ``setup.gamma``.
    trajectories : list of Trajectory
        The episodes.
    """
    model = None
    if controller is None:
        used: RS3Controller | PolicyController = make_controller(setup, risk)
    else:
        if not isinstance(controller, PolicyController):
            message = f"controller must be a PolicyController, got {type(controller).__name__}"
            raise TypeError(message)
        used, model = controller, make_model(setup)
    trajectories: list[Trajectory] = []

    def episode(s: int) -> Trajectory:
        trajectory = run_episode(setup, used, s, model=model)
        trajectories.append(trajectory)
        return trajectory

    evaluation = evaluate(episode, episodes, seed=seed, gamma=setup.gamma, progress=progress)
    return evaluation, trajectories
