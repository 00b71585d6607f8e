"""Closed-loop simulation on a gymnasium environment as the plant."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rs3kit._validation import check_positive_int, real_array
from rs3kit.exceptions import ShapeError
from rs3kit.sim.closed_loop import Controller, Trajectory

__all__ = ["simulate_env"]

FloatArray = NDArray[np.float64]
Observe = Callable[[Any, Any], Any]


def unwrapped_state(env: Any, observation: Any) -> FloatArray:
    """The state of a classic-control environment: ``env.unwrapped.state``.

    Parameters
    ----------
    env : gymnasium.Env
        The environment.
    observation : object
        Its observation (unused: the state is read from the environment).

    Returns
    -------
    ndarray of shape (nx,)
        A float64 copy of the state.

    Raises
    ------
    AttributeError
        If the environment keeps no ``state`` (pass ``observe=`` then).
    """
    state = getattr(env.unwrapped, "state", None)
    if state is None:
        message = (
            f"{type(env.unwrapped).__name__} keeps no `state` attribute: pass "
            "observe=lambda env, observation: ... to read the controller's state"
        )
        raise AttributeError(message)
    return np.array(state, dtype=float).reshape(-1)


def simulate_env(
    env: Any,
    controller: Controller,
    *,
    steps: int,
    seed: int,
    observe: Observe | None = None,
) -> Trajectory:
    """Run a controller on a gymnasium environment for at most ``steps`` steps.

    The loop: ``env.reset(seed=seed)``, then repeatedly read the state
    (``observe(env, observation)``), ask the controller, and ``env.step``
    the control (cast to the action space's dtype) until ``steps`` steps or
    the episode terminates or is truncated. The controller is reset with the
    controller stream of :func:`~rs3kit.sim.episode_streams` (``seed``), so
    its randomness is apart from the environment's. The environment draws
    its own randomness from ``reset(seed=seed)``: on ``rs3kit/Pendulum-v0``
    that is other noise than ``rs3kit run`` draws for the same seed (its plant
    uses the plant stream of :func:`~rs3kit.sim.episode_streams`).

    Parameters
    ----------
    env : gymnasium.Env
        The plant, with a ``Box`` action space of the controller's ``nu``
        controls.
    controller : Controller
        For instance an :class:`~rs3kit.mpc.RS3Controller` whose model
        follows the environment's equations (``Pendulum.gym()`` for
        gymnasium's ``Pendulum-v1``).
    steps : int
        The most steps to run.
    seed : int
        The episode seed (the environment's ``reset(seed=...)``).
    observe : callable, optional
        ``observe(env, observation) -> (nx,)``, the state the controller
        sees; by default the unwrapped environment's ``state``, as
        gymnasium's classic-control environments keep it.

    Returns
    -------
    Trajectory
        ``states`` ``(K + 1, nx)`` as observed, ``controls`` ``(K, nu)`` as
        given to ``env.step``, ``rewards`` ``(K,)``, ``running_costs`` their
        negatives, ``terminal_cost`` 0 and ``total_cost`` minus the return.

    Raises
    ------
    TypeError
        If ``seed`` is not an integer, or the controller has no
        ``act``/``reset`` or its ``act`` returns no ``(control, info)`` pair.
    ValueError
        If ``seed`` is negative or a control is not finite.
    ShapeError
        If the observed state changes size, or a control has the wrong shape.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        message = f"seed must be an integer (gymnasium's reset(seed=...)), got {seed!r}"
        raise TypeError(message)
    if seed < 0:
        message = f"seed must be a non-negative integer, got {seed}"
        raise ValueError(message)
    steps = check_positive_int(steps, "steps")
    for method in ("act", "reset"):
        if not callable(getattr(controller, method, None)):
            message = f"controller must have an {method}() method, got {type(controller).__name__}"
            raise TypeError(message)
    read = unwrapped_state if observe is None else observe
    action_space = env.action_space
    dtype = getattr(action_space, "dtype", np.float64)
    shape = getattr(action_space, "shape", None)
    controller.reset(np.random.SeedSequence(int(seed)).spawn(2)[1])
    observation, _ = env.reset(seed=int(seed))
    state = real_array(read(env, observation), "the observed state").reshape(-1)
    states, controls, rewards, times = [state], [], [], []
    for _ in range(steps):
        answer = controller.act(state)
        if not (isinstance(answer, tuple) and len(answer) == 2):
            message = f"controller.act must return (control, info), got {type(answer).__name__}"
            raise TypeError(message)
        control, info = answer
        control = real_array(control, "the control of controller.act").reshape(-1)
        if not np.isfinite(control).all():
            message = f"controller.act returned a control that is not finite: {control}"
            raise ValueError(message)
        if shape is not None and control.shape != tuple(shape):
            message = f"the controller returned shape {control.shape}; the env takes {shape}"
            raise ShapeError(message)
        observation, reward, terminated, truncated, _ = env.step(control.astype(dtype))
        state = real_array(read(env, observation), "the observed state").reshape(-1)
        if state.shape != states[0].shape:
            message = f"the observed state changed shape: {states[0].shape} to {state.shape}"
            raise ShapeError(message)
        states.append(state)
        controls.append(control)
        rewards.append(float(reward))
        times.append(getattr(info, "solve_time", np.nan))
        if terminated or truncated:
            break
    returns = np.array(rewards)
    return Trajectory(
        states=np.array(states),
        controls=np.array(controls),
        running_costs=-returns,
        terminal_cost=0.0,
        total_cost=float(-returns.sum()),
        solve_times=np.array(times),
        rewards=returns,
        planned_controls=np.array(controls),
    )
