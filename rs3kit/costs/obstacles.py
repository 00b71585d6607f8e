"""A goal-reaching cost among circular obstacles, with the episode's collision test."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite, check_positive_int, check_real
from rs3kit.costs.constrained import ConstrainedCost
from rs3kit.costs.quadratic import QuadraticCost

__all__ = ["ObstacleCost"]

FloatArray = NDArray[np.float64]


class ObstacleCost(ConstrainedCost):
    r"""Reach a goal position, penalising the depth inside circular obstacles.

    With ``p`` the position (two states of ``x``), ``c_k`` and ``r_k`` the
    obstacles' centres and radii:

    .. math::
        l(x, u) = q \lVert p - p_{goal} \rVert^2 + u^T R u
                  + w \sum_k \max(0, r_k + m - \lVert p - c_k \rVert)^2,
        \qquad g(x) = q_f \lVert p - p_{goal} \rVert^2 .

    A :class:`~rs3kit.costs.ConstrainedCost` on the quadratic goal cost: the
    penalty is the squared depth inside the obstacle grown by the margin
    ``m``; :meth:`violation` gives the depth itself (positive inside), which
    the cost declares as its ``K`` constraints :math:`g_k(x) = r_k - \lVert
    p - c_k \rVert \le 0` (:meth:`symbolic_constraints`, so rollouts
    return each trajectory's deepest intrusion), and :meth:`collided`
    whether an episode ever entered an obstacle.

    Parameters
    ----------
    goal : array_like of shape (2,)
        The goal position.
    obstacles : array_like of shape (K, 3)
        One row ``[c_x, c_y, r]`` per obstacle (``r > 0``); ``K`` may be 0.
    nx, nu : int
        The model's state and control dimensions.
    position : sequence of int, default (0, 1)
        The states holding the position.
    goal_weight : float, default 1.0
        ``q``.
    control_weights : array_like of shape (nu,), optional
        The diagonal of ``R`` (0.01 each by default).
    collision_weight : float, default 100.0
        ``w``.
    terminal_weight : float, default 10.0
        ``q_f``.
    margin : float, default 0.0
        ``m``, a clearance the penalty keeps (``>= 0``).

    Examples
    --------
    >>> import numpy as np
    >>> cost = ObstacleCost([3.0, 0.0], [[1.5, 0.0, 0.5]], nx=3, nu=2)
    >>> round(float(cost.running(np.array([1.5, 0.3, 0.0]), np.zeros(2))), 6)  # 2.34 + 100 * 0.2**2
    6.34
    >>> cost.violation(np.array([[1.5, 0.3, 0.0], [0.0, 0.0, 0.0]])).round(3)
    array([[ 0.2],
           [-1. ]])
    """

    def __init__(
        self,
        goal: ArrayLike,
        obstacles: ArrayLike,
        *,
        nx: int,
        nu: int,
        position: tuple[int, int] = (0, 1),
        goal_weight: float = 1.0,
        control_weights: ArrayLike | None = None,
        collision_weight: float = 100.0,
        terminal_weight: float = 10.0,
        margin: float = 0.0,
    ) -> None:
        nx = check_positive_int(nx, "nx")
        nu = check_positive_int(nu, "nu")
        self.goal = as_array(goal, "goal", ndim=1, shape=(2,)).copy()
        check_finite(self.goal, "goal")
        indices = tuple(int(i) for i in position)
        if len(indices) != 2 or not all(0 <= i < nx for i in indices):
            message = f"position must be two state indices below {nx}, got {position!r}"
            raise ValueError(message)
        weights = np.full(nu, 0.01) if control_weights is None else control_weights
        self.control_weights = as_array(weights, "control_weights", ndim=1, shape=(nu,))
        if (self.control_weights < 0).any() or not np.isfinite(self.control_weights).all():
            message = f"control_weights must be finite and non-negative, got {self.control_weights}"
            raise ValueError(message)
        for name, value in (
            ("goal_weight", goal_weight),
            ("collision_weight", collision_weight),
            ("terminal_weight", terminal_weight),
        ):
            check_real(value, name, low=0.0)
        self.goal_weight = float(goal_weight)
        self.collision_weight = float(collision_weight)
        self.terminal_weight = float(terminal_weight)
        # The goal term is a quadratic cost on the two position states only.
        target, stage, final = np.zeros(nx), np.zeros(nx), np.zeros(nx)
        target[list(indices)] = self.goal
        stage[list(indices)] = self.goal_weight
        final[list(indices)] = self.terminal_weight
        base = QuadraticCost(stage, self.control_weights, target, Qf=final)
        super().__init__(
            base, discs=obstacles, position=indices, weight=self.collision_weight, margin=margin
        )
        self.obstacles = self.discs

    def violation(self, states: ArrayLike) -> FloatArray:
        """How deep each state is inside each obstacle (negative: outside).

        Parameters
        ----------
        states : array_like of shape (..., nx)
            States.

        Returns
        -------
        ndarray of shape (..., K)
            ``r_k - ||p - c_k||`` (the margin not included): the constraint
            ``g_k(x) <= 0`` of staying out.
        """
        x = np.asarray(states, dtype=float)
        if x.shape[-1:] != (self.nx,):
            message = f"states must have shape (..., {self.nx}), got {x.shape}"
            raise ValueError(message)
        rows = x.reshape(-1, self.nx)
        return self._constraints(rows, np.zeros((rows.shape[0], 0))).reshape(*x.shape[:-1], -1)

    def collided(self, states: ArrayLike) -> bool:
        """Whether a trajectory ever entered an obstacle.

        Parameters
        ----------
        states : array_like of shape (K + 1, nx)
            The episode's states.

        Returns
        -------
        bool
            True if some state lies inside some obstacle.
        """
        return self.violated(states)
