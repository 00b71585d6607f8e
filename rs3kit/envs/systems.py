"""The paper's tasks as gymnasium environments, and their registration."""

from __future__ import annotations

import gymnasium
import numpy as np
from numpy.typing import ArrayLike

from rs3kit.envs.dynamics_env import DynamicsEnv, InitialState

__all__ = ["ENV_IDS", "cartpole_env", "pendulum_env", "quadcopter_env", "register_envs"]

#: The registered environment ids and their default episode lengths (``steps=`` changes one).
ENV_IDS: dict[str, int] = {
    "rs3kit/Pendulum-v0": 100,
    "rs3kit/CartPole-v0": 150,
    "rs3kit/Quadcopter-v0": 100,
}


def _swing_up(
    system: str,
    control_noise: float | ArrayLike,
    noise_model: str,
    initial_state: InitialState | None,
    steps: int | None,
) -> DynamicsEnv:
    from rs3kit.experiments.comparison import TASKS, task_setup
    from rs3kit.experiments.comparison import make_model as comparison_model
    from rs3kit.mpc import RS3Config

    task = TASKS[system]
    setup = task_setup(
        system, 0.0, horizon=1, controller=RS3Config(), sampling_variance=1.0, kappa=1.0
    )
    return DynamicsEnv(
        comparison_model(setup),
        setup.cost(),
        initial_state=np.array(task["x0"]) if initial_state is None else initial_state,
        steps=int(task["steps"]) if steps is None else steps,  # type: ignore[call-overload]
        control_noise=control_noise,
        noise_model=noise_model,
    )


def pendulum_env(
    *,
    control_noise: float | ArrayLike = 0.0,
    noise_model: str = "unclipped",
    initial_state: InitialState | None = None,
    steps: int | None = None,
) -> DynamicsEnv:
    """The paper's pendulum swing-up (``rs3kit/Pendulum-v0``).

    Gymnasium's pendulum with the paper's torque bound ``|u| <= 10``, the
    start hanging down ``[-pi, 0]``, the cost ``Q = diag(3, 0.01)``,
    ``R = 0.01`` (rewards are its negatives) and 100 steps of 0.05 s.

    Parameters
    ----------
    control_noise : float, default 0.0
        Standard deviation ``s`` of the control noise (Table 1: 0.3 to 3).
    noise_model : {"clipped", "unclipped"}, default "unclipped"
        Where it enters (the tuned settings' model, see ``docs/experiments.md``).
    initial_state : array_like of shape (2,) or callable, optional
        Another start, or ``initial_state(rng)`` drawing one.
    steps : int, optional
        Another episode length.

    Returns
    -------
    DynamicsEnv
        The environment.
    """
    return _swing_up("pendulum", control_noise, noise_model, initial_state, steps)


def cartpole_env(
    *,
    control_noise: float | ArrayLike = 0.0,
    noise_model: str = "unclipped",
    initial_state: InitialState | None = None,
    steps: int | None = None,
) -> DynamicsEnv:
    """The paper's cart-pole swing-up (``rs3kit/CartPole-v0``).

    Gymnasium's cart-pole equations (explicit Euler, 0.02 s) with a
    continuous force ``|u| <= 15``, the pole hanging down ``[0, 0, -pi, 0]``,
    the cost ``Q = diag(0.01, 0.1, 1, 0.1)``, ``R = 0.001`` and 150 steps.

    Parameters
    ----------
    control_noise : float, default 0.0
        Standard deviation ``s`` of the control noise (Table 1: 0.3 to 2).
    noise_model : {"clipped", "unclipped"}, default "unclipped"
        Where it enters.
    initial_state : array_like of shape (4,) or callable, optional
        Another start, or ``initial_state(rng)`` drawing one.
    steps : int, optional
        Another episode length.

    Returns
    -------
    DynamicsEnv
        The environment.
    """
    return _swing_up("cartpole", control_noise, noise_model, initial_state, steps)


def quadcopter_env(
    *,
    control_noise: float | ArrayLike = 0.0,
    noise_model: str = "unclipped",
    initial_state: InitialState | None = None,
    steps: int | None = None,
) -> DynamicsEnv:
    """The belief experiments' quadcopter flight to ``[2, 2, 2]`` (``rs3kit/Quadcopter-v0``).

    :class:`~rs3kit.systems.Quadcopter` with the paper's bounds, starting at
    rest at the origin, the cost of ``rs3kit reproduce belief quadcopter-*``
    and 100 steps of 0.05 s.

    Parameters
    ----------
    control_noise : float or array_like of shape (4,), default 0.0
        Standard deviations of the noise on thrust and torques (the paper's
        noise experiment: ``[1, 1, 1, 0.1]``).
    noise_model : {"clipped", "unclipped"}, default "unclipped"
        Where it enters.
    initial_state : array_like of shape (12,) or callable, optional
        Another start, or ``initial_state(rng)`` drawing one.
    steps : int, optional
        Another episode length.

    Returns
    -------
    DynamicsEnv
        The environment.
    """
    from rs3kit.experiments.belief import BELIEF_SETUPS

    setup = BELIEF_SETUPS["quadcopter-noise"]
    return DynamicsEnv(
        setup.model(),
        setup.cost(),
        initial_state=np.array(setup.x0_mean) if initial_state is None else initial_state,
        steps=setup.steps if steps is None else steps,
        control_noise=control_noise,
        noise_model=noise_model,
    )


def register_envs() -> None:
    """Register ``rs3kit/Pendulum-v0``, ``rs3kit/CartPole-v0`` and ``rs3kit/Quadcopter-v0``.

    Importing :mod:`rs3kit.envs` calls it; calling it again changes nothing.
    Options of the factories pass through ``gymnasium.make``:
    ``gymnasium.make("rs3kit/Pendulum-v0", control_noise=1.0)``.
    """
    factories = {
        "rs3kit/Pendulum-v0": "pendulum_env",
        "rs3kit/CartPole-v0": "cartpole_env",
        "rs3kit/Quadcopter-v0": "quadcopter_env",
    }
    for env_id, factory in factories.items():
        if env_id not in gymnasium.registry:
            # No max_episode_steps: the environment truncates itself after
            # its `steps` (which may be changed) and pays the terminal cost
            # then; gymnasium's TimeLimit would cut it off before.
            gymnasium.register(id=env_id, entry_point=f"rs3kit.envs.systems:{factory}")
