"""The :class:`Cost` contract: a trajectory cost evaluated numerically on batches (no CasADi)."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import real_array, returned_array
from rs3kit.exceptions import ShapeError

__all__ = ["Cost"]

FloatArray = NDArray[np.float64]


def _batch(value: ArrayLike, name: str) -> FloatArray:
    """``value`` as a float64 array of rank >= 1 (its last axis the features)."""
    array = real_array(value, name)
    if array.ndim == 0:
        message = f"{name} must have shape (..., n), got a scalar"
        raise ShapeError(message)
    return array


class Cost(ABC):
    r"""A trajectory cost :math:`J = g(x_T) + \sum_{t=0}^{T-1} l(x_t, u_t)`.

    Subclasses implement the stage cost ``_running(x (B, nx), u (B, nu)) ->
    (B,)`` and the terminal cost ``_terminal(x (B, nx)) -> (B,)`` on
    batches of float64 rows; the public :meth:`running` and :meth:`terminal`
    accept any leading axes and check the shapes. ``u`` is the *applied*
    control (after noise and clipping). Numeric rollouts sum these in
    Python, one call per time step over all ``N x M`` trajectories; a
    rollout whose cost is not finite (a diverged trajectory) costs ``+inf``.

    A cost may also declare ``n_constraints`` constraints
    :math:`g(x, u) \le 0` (``_constraints(x (B, nx), u (B, nu)) -> (B,
    n_constraints)``). Rollouts evaluate them at every state a trajectory
    reaches, with the control that reached it (:math:`g(x_{t+1}, u_t)`,
    ``t = 0, ..., T - 1``; the initial state is given, not planned) and
    return each trajectory's worst value :math:`\max_t g_c` per constraint;
    :class:`~rs3kit.risk.RiskConstraint` bounds its CVaR.
    A cost written in CasADi derives from :class:`~rs3kit.costs.SymbolicCost`
    instead, which the compile layer fuses into its kernels and which is
    evaluated numerically too.

    Examples
    --------
    A cost written only in numpy (rollouts of it run step by step):

    >>> import numpy as np
    >>> from rs3kit.costs import Cost
    >>> class Distance(Cost):
    ...     def _running(self, x, u):
    ...         return (x**2).sum(axis=1)
    ...     def _terminal(self, x):
    ...         return 10 * (x**2).sum(axis=1)
    >>> Distance().running(np.ones((4, 3, 2)), np.zeros((4, 3, 1))).shape
    (4, 3)
    """

    #: The number of constraints ``g(x, u) <= 0`` the cost declares.
    n_constraints: int = 0

    @abstractmethod
    def _running(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """The stage cost of validated rows: ``(B, nx), (B, nu) -> (B,)``."""

    @abstractmethod
    def _terminal(self, x: FloatArray) -> FloatArray:
        """The terminal cost of validated rows: ``(B, nx) -> (B,)``."""

    def _constraints(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """The constraint values of validated rows: ``(B, nx), (B, nu) -> (B, n_constraints)``."""
        return np.zeros((x.shape[0], 0))

    def _pair(self, x: ArrayLike, u: ArrayLike) -> tuple[FloatArray, FloatArray, tuple[int, ...]]:
        """``x`` and ``u`` as ``(B, nx)`` and ``(B, nu)`` rows, and their leading axes."""
        states, controls = _batch(x, "x"), _batch(u, "u")
        lead = states.shape[:-1]
        if controls.shape[:-1] != lead:
            message = f"x {states.shape} and u {controls.shape} must have the same leading axes"
            raise ShapeError(message)
        size = int(np.prod(lead))
        return (
            states.reshape(size, states.shape[-1]),
            controls.reshape(size, controls.shape[-1]),
            lead,
        )

    def constraints(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """The constraint values :math:`g(x, u)` of a batch (``<= 0``: satisfied).

        Parameters
        ----------
        x : array_like of shape (..., nx)
            States (in a rollout: the state reached).
        u : array_like of shape (..., nu)
            Applied controls (in a rollout: the control that reached it).

        Returns
        -------
        ndarray of shape (..., n_constraints)
            One value per constraint; positive where it is violated.

        Raises
        ------
        ShapeError
            If the leading axes differ or the cost returns the wrong shape.
        """
        states, controls, lead = self._pair(x, u)
        expected = (states.shape[0], self.n_constraints)
        values = returned_array(self._constraints(states, controls), expected, self, "_constraints")
        return values.reshape(*lead, self.n_constraints)

    def running(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """The stage cost :math:`l(x, u)` of a batch.

        Parameters
        ----------
        x : array_like of shape (..., nx)
            States.
        u : array_like of shape (..., nu)
            Applied controls, with the same leading axes as ``x``.

        Returns
        -------
        ndarray of shape (...)
            The stage costs (a 0-d array for one state).

        Raises
        ------
        ShapeError
            If the leading axes differ or the cost returns the wrong shape.
        """
        states, controls, lead = self._pair(x, u)
        values = self._running(states, controls)
        return self._checked(values, states.shape[0], "_running").reshape(lead)

    def terminal(self, x: ArrayLike) -> FloatArray:
        """The terminal cost :math:`g(x)` of a batch.

        Parameters
        ----------
        x : array_like of shape (..., nx)
            Final states.

        Returns
        -------
        ndarray of shape (...)
            The terminal costs (a 0-d array for one state).

        Raises
        ------
        ShapeError
            If the cost returns the wrong shape.
        """
        states = _batch(x, "x")
        lead = states.shape[:-1]
        size = int(np.prod(lead))
        values = self._terminal(states.reshape(size, states.shape[-1]))
        return self._checked(values, size, "_terminal").reshape(lead)

    def _checked(self, values: ArrayLike, size: int, name: str) -> FloatArray:
        """``values`` as float64 ``(size,)``, or a :class:`ShapeError` naming the method."""
        return returned_array(values, (size,), self, name)
