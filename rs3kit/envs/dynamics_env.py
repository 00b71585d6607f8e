"""Any rs3kit model and cost as a gymnasium environment."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import (
    as_array,
    check_cost_dimensions,
    check_finite,
    check_noise_model,
    check_positive_int,
    check_std,
    real_array,
)
from rs3kit.costs.base import Cost
from rs3kit.dynamics.base import Dynamics
from rs3kit.exceptions import ShapeError

__all__ = ["DynamicsEnv"]

FloatArray = NDArray[np.float64]
InitialState = ArrayLike | Callable[[np.random.Generator], ArrayLike]


class DynamicsEnv(gymnasium.Env):
    r"""A model (:class:`~rs3kit.dynamics.Dynamics`) and a cost as a gymnasium environment.

    The observation is the model's full state (``float64``, unbounded); the
    action is its control inside the model's bounds. A step draws the control
    noise ``w ~ N(0, diag(control_noise^2))`` from the environment's
    generator, applies ``clip(u + w)`` (``noise_model="clipped"``) or
    ``clip(u) + w`` (``"unclipped"``), as :func:`~rs3kit.sim.simulate` does,
    and returns the reward ``-l(x, u_applied)``; the step that ends the
    episode (``steps`` of them: ``truncated``) also subtracts the terminal
    cost ``g(x_K)``. So an episode's rewards sum to minus the cost that
    :func:`~rs3kit.sim.simulate` reports for the same noise. With a fixed
    start, ``reset(seed=s)`` draws the same noise as
    ``simulate(rng=np.random.default_rng(s))`` (gymnasium seeds a PCG64
    generator from ``SeedSequence(s)``, as numpy does); a drawn start takes
    its draws from the same generator first. ``rs3kit run`` draws its plant
    noise from another stream of the seed (:func:`~rs3kit.sim.episode_streams`).

    Parameters
    ----------
    model : Dynamics
        The plant.
    cost : Cost
        The episode cost; rewards are its negatives.
    initial_state : array_like of shape (nx,) or callable
        The start, or ``initial_state(rng) -> (nx,)`` drawn at every reset
        from the environment's generator (``reset(seed=...)`` makes it
        reproducible).
    steps : int
        Episode length; the episode is ``truncated`` after it.
    control_noise : float or array_like of shape (nu,), default 0.0
        Standard deviation of the additive Gaussian control noise.
    noise_model : {"clipped", "unclipped"}, default "clipped"
        Where the noise enters (see :func:`~rs3kit.sim.simulate`).
    params : array_like of shape (n_params,), optional
        The plant's parameters (its nominal ones by default).

    Attributes
    ----------
    state : ndarray of shape (nx,)
        The current state (what :func:`~rs3kit.sim.simulate_env` observes).

    Raises
    ------
    TypeError
        If ``model`` is no Dynamics or ``cost`` no Cost.
    ValueError
        If ``steps`` is not positive, a noise level is negative, the noise
        model is unknown or the initial state is not finite.

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.costs import QuadraticCost
    >>> from rs3kit.systems import Pendulum
    >>> env = DynamicsEnv(Pendulum(), QuadraticCost([1.0, 0.1], [0.01], [0.0, 0.0]),
    ...                   initial_state=[np.pi, 0.0], steps=3)
    >>> observation, info = env.reset(seed=0)
    >>> observation.tolist()
    [3.141592653589793, 0.0]
    >>> _, reward, terminated, truncated, _ = env.step(np.array([1.0]))
    >>> round(reward, 4), terminated, truncated
    (-9.8796, False, False)
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 (gymnasium's class attribute)

    def __init__(
        self,
        model: Dynamics,
        cost: Cost,
        *,
        initial_state: InitialState,
        steps: int,
        control_noise: float | ArrayLike = 0.0,
        noise_model: str = "clipped",
        params: ArrayLike | None = None,
    ) -> None:
        if not isinstance(model, Dynamics):
            message = f"model must be a Dynamics model, got {type(model).__name__}"
            raise TypeError(message)
        if not isinstance(cost, Cost):
            message = f"cost must be a Cost, got {type(cost).__name__}"
            raise TypeError(message)
        check_cost_dimensions(cost, model)
        self.model = model
        self.cost = cost
        self.steps = check_positive_int(steps, "steps")
        noise = real_array(control_noise, "control_noise")
        if noise.ndim == 0:
            noise = np.full(model.nu, float(noise))
        self.control_noise = check_std(noise, model.nu, "control_noise")
        self.noise_model = check_noise_model(noise_model)
        self.params = (
            model.nominal_parameters
            if params is None
            else as_array(params, "params", ndim=1, shape=(model.n_params,), min_size=0).copy()
        )
        model.check_parameters(self.params)
        if not callable(initial_state):
            start = as_array(initial_state, "initial_state", ndim=1, shape=(model.nx,)).copy()
            check_finite(start, "initial_state")
            initial_state = start
        self.initial_state = initial_state
        self.action_space = gymnasium.spaces.Box(
            model.control_lower, model.control_upper, dtype=np.float64
        )
        self.observation_space = gymnasium.spaces.Box(
            -np.inf, np.inf, shape=(model.nx,), dtype=np.float64
        )
        self.state = np.full(model.nx, np.nan)
        self._step = 0

    def _start(self) -> FloatArray:
        if not callable(self.initial_state):
            return np.array(self.initial_state, dtype=float)
        start = real_array(self.initial_state(self.np_random), "initial_state(rng)")
        if start.shape != (self.model.nx,):
            message = f"initial_state(rng) must return shape ({self.model.nx},), got {start.shape}"
            raise ShapeError(message)
        check_finite(start, "initial_state(rng)")
        return start.astype(float)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Start an episode.

        Parameters
        ----------
        seed : int, optional
            Seeds the environment's generator (the start and the noise).
        options : dict, optional
            Unused (gymnasium's signature).

        Returns
        -------
        observation : ndarray of shape (nx,)
            The initial state.
        info : dict
            Empty.
        """
        super().reset(seed=seed)
        self.state = self._start()
        self._step = 0
        return self.state.copy(), {}

    def step(self, action: ArrayLike) -> tuple[FloatArray, float, bool, bool, dict[str, Any]]:
        """Apply a control for one time step.

        Parameters
        ----------
        action : array_like of shape (nu,)
            The control (the noise is added as ``noise_model`` says).

        Returns
        -------
        observation : ndarray of shape (nx,)
            The next state.
        reward : float
            ``-l(x, u_applied)``, minus ``g(x_K)`` on the last step.
        terminated : bool
            True if the state diverged (is no longer finite; the reward is
            then ``-inf``): the tasks have no other terminal states.
        truncated : bool
            True on the episode's last step.
        info : dict
            ``applied_control`` (ndarray of shape (nu,)): the control the
            plant received.

        Raises
        ------
        RuntimeError
            If called before :meth:`reset` or after the episode ended.
        ValueError
            If the action is not finite.
        """
        if not np.isfinite(self.state).all() or self._step >= self.steps:  # no episode running
            message = "call reset() before step(): the episode has not started or has ended"
            raise RuntimeError(message)
        control = real_array(action, "action").reshape(-1)
        if control.shape != (self.model.nu,):
            message = f"action must have shape ({self.model.nu},), got {np.shape(action)}"
            raise ShapeError(message)
        check_finite(control, "action")
        lower, upper = self.model.control_lower, self.model.control_upper
        noise = self.control_noise * self.np_random.standard_normal(self.model.nu)
        if self.noise_model == "unclipped":
            applied = np.clip(control, lower, upper) + noise
        else:
            applied = np.clip(control + noise, lower, upper)
        reward = -float(self.cost.running(self.state, applied))
        self.state = self.model.step(self.state, applied, self.params, clip=False)
        self._step += 1
        truncated = self._step >= self.steps
        if truncated:
            reward -= float(self.cost.terminal(self.state))
        terminated = not np.isfinite(self.state).all()
        if terminated or not np.isfinite(reward):
            reward = -np.inf
        return self.state.copy(), reward, terminated, truncated, {"applied_control": applied}
