"""A goal-reaching cost among circular obstacles, with the episode's collision test."""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite, check_positive_int, check_real
from rs3kit.costs.symbolic import SymbolicCost

__all__ = ["ObstacleCost"]

FloatArray = NDArray[np.float64]


class ObstacleCost(SymbolicCost):
    r"""Reach a goal position, penalising the depth inside circular obstacles.

    With ``p`` the position (two states of ``x``), ``c_k`` and ``r_k`` the
    obstacles' centres and radii:

    .. math::
        l(x, u) = q \lVert p - p_{goal} \rVert^2 + u^T R u
                  + w \sum_k \max(0, r_k + m - \lVert p - c_k \rVert)^2,
        \qquad g(x) = q_f \lVert p - p_{goal} \rVert^2 .

    The penalty is the squared depth inside the obstacle grown by the margin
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
        self.nx = check_positive_int(nx, "nx")
        self.nu = check_positive_int(nu, "nu")
        self.goal = as_array(goal, "goal", ndim=1, shape=(2,)).copy()
        check_finite(self.goal, "goal")
        table = np.asarray(obstacles, dtype=float)
        table = table.reshape(0, 3) if table.size == 0 else table
        self.obstacles = as_array(table, "obstacles", ndim=2, shape=(None, 3), min_size=0).copy()
        check_finite(self.obstacles, "obstacles")
        if (self.obstacles[:, 2] <= 0).any():
            message = f"obstacle radii must be positive, got {self.obstacles[:, 2]}"
            raise ValueError(message)
        self.position = tuple(int(i) for i in position)
        if len(self.position) != 2 or not all(0 <= i < self.nx for i in self.position):
            message = f"position must be two state indices below {self.nx}, got {position!r}"
            raise ValueError(message)
        weights = np.full(self.nu, 0.01) if control_weights is None else control_weights
        self.control_weights = as_array(weights, "control_weights", ndim=1, shape=(self.nu,))
        for name, value in (
            ("goal_weight", goal_weight),
            ("collision_weight", collision_weight),
            ("terminal_weight", terminal_weight),
            ("margin", margin),
        ):
            check_real(value, name, low=0.0)
        if (self.control_weights < 0).any() or not np.isfinite(self.control_weights).all():
            message = f"control_weights must be finite and non-negative, got {self.control_weights}"
            raise ValueError(message)
        self.goal_weight = float(goal_weight)
        self.collision_weight = float(collision_weight)
        self.terminal_weight = float(terminal_weight)
        self.margin = float(margin)
        self.n_constraints = int(self.obstacles.shape[0])

    def _position(self, x: ca.SX) -> ca.SX:
        return ca.vertcat(x[self.position[0]], x[self.position[1]])

    def symbolic_running(self, x: ca.SX, u: ca.SX) -> ca.SX:
        """The stage cost (see the class).

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic state.
        u : casadi.SX of shape (nu, 1)
            Symbolic applied control.

        Returns
        -------
        casadi.SX of shape (1, 1)
            ``l(x, u)``.
        """
        p = self._position(x)
        cost = self.goal_weight * ca.sumsqr(p - self.goal)
        cost += ca.dot(ca.DM(self.control_weights), u * u)
        for cx, cy, radius in self.obstacles:
            distance = ca.sqrt((p[0] - cx) ** 2 + (p[1] - cy) ** 2)
            depth = ca.fmax(0.0, radius + self.margin - distance)
            cost += self.collision_weight * depth**2
        return cost

    def symbolic_terminal(self, x: ca.SX) -> ca.SX:
        """The terminal cost ``q_f ||p - p_goal||^2``.

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic final state.

        Returns
        -------
        casadi.SX of shape (1, 1)
            ``g(x)``.
        """
        return self.terminal_weight * ca.sumsqr(self._position(x) - self.goal)

    def symbolic_constraints(self, x: ca.SX, u: ca.SX) -> ca.SX:
        """The depth inside each obstacle, ``r_k - ||p - c_k||`` (the margin not included).

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic state.
        u : casadi.SX of shape (nu, 1)
            Symbolic applied control (unused).

        Returns
        -------
        casadi.SX of shape (K, 1)
            ``g_k(x) <= 0`` outside obstacle ``k``.
        """
        p = self._position(x)
        depths = [
            radius - ca.sqrt((p[0] - cx) ** 2 + (p[1] - cy) ** 2)
            for cx, cy, radius in self.obstacles
        ]
        return ca.vertcat(*depths) if depths else ca.SX(0, 1)

    def _constraints(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """:meth:`violation` of ``(B, nx)`` rows: ``(B, K)``."""
        return self.violation(x)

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
        p = x[..., list(self.position)]
        centres, radii = self.obstacles[:, :2], self.obstacles[:, 2]
        return radii - np.linalg.norm(p[..., None, :] - centres, axis=-1)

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
        depth = self.violation(states)
        return bool(depth.size and depth.max() > 0.0)
