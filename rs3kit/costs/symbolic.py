"""Costs written in CasADi: fused into the compiled rollout, evaluated numerically too."""

from __future__ import annotations

from abc import abstractmethod

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from rs3kit.costs.base import Cost
from rs3kit.exceptions import ShapeError

__all__ = ["SymbolicCost"]

FloatArray = NDArray[np.float64]

# Batch sizes whose mapped CasADi function is kept (a rollout uses one or two).
_MAPS_KEPT = 8


class SymbolicCost(Cost):
    r"""A cost whose stage and terminal terms are CasADi SX expressions.

    Subclasses return SX scalars from :meth:`symbolic_running` (the stage
    cost :math:`l`, given the state and the applied control) and
    :meth:`symbolic_terminal` (:math:`g`). The compile layer sums them inside
    the rollout kernel; the numeric ``_running`` and ``_terminal`` evaluate
    the same expressions through CasADi, once per batch (override them with
    numpy for speed, as :class:`~rs3kit.costs.QuadraticCost` does).

    Examples
    --------
    >>> import casadi as ca
    >>> import numpy as np
    >>> from rs3kit.costs import SymbolicCost
    >>> class Distance(SymbolicCost):
    ...     def symbolic_running(self, x, u):
    ...         return ca.sumsqr(x)
    ...     def symbolic_terminal(self, x):
    ...         return 10 * ca.sumsqr(x)
    >>> Distance().terminal(np.array([[1.0, 2.0]]))
    array([50.])
    """

    @abstractmethod
    def symbolic_running(self, x: ca.SX, u: ca.SX) -> ca.SX:
        """The stage cost :math:`l(x_t, u_t)` in CasADi.

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic state.
        u : casadi.SX of shape (nu, 1)
            Symbolic applied control.

        Returns
        -------
        casadi.SX of shape (1, 1)
            The stage cost.
        """

    @abstractmethod
    def symbolic_terminal(self, x: ca.SX) -> ca.SX:
        """The terminal cost :math:`g(x_T)` in CasADi.

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic final state.

        Returns
        -------
        casadi.SX of shape (1, 1)
            The terminal cost.
        """

    def _function(self, nx: int, nu: int | None, batch: int) -> ca.Function:
        """The stage (``nu`` given) or terminal term mapped over ``batch`` rows, built once."""
        cache: dict[tuple[int, int | None], ca.Function] = self.__dict__.setdefault(
            "_numeric_functions", {}
        )
        maps: dict[tuple[int, int | None, int], ca.Function] = self.__dict__.setdefault(
            "_numeric_maps", {}
        )
        if (nx, nu) not in cache:
            x = ca.SX.sym("x", nx)
            if nu is None:
                name, inputs, value = "symbolic_terminal", [x], self.symbolic_terminal(x)
            else:
                u = ca.SX.sym("u", nu)
                name, inputs, value = "symbolic_running", [x, u], self.symbolic_running(x, u)
            value = ca.SX(value)
            if value.shape != (1, 1):
                message = f"{type(self).__name__}.{name} must return a scalar, got {value.shape}"
                raise ShapeError(message)
            cache[(nx, nu)] = ca.Function(name, inputs, [value])
        if (nx, nu, batch) not in maps:
            if len(maps) >= _MAPS_KEPT:
                maps.clear()
            maps[(nx, nu, batch)] = cache[(nx, nu)].map(batch)
        return maps[(nx, nu, batch)]

    def _running(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """Evaluate :meth:`symbolic_running` on ``(B, nx), (B, nu)`` rows."""
        if x.shape[0] == 0:
            return np.empty(0)
        function = self._function(x.shape[1], u.shape[1], x.shape[0])
        return np.asarray(function(x.T, u.T), dtype=np.float64).reshape(-1)

    def _terminal(self, x: FloatArray) -> FloatArray:
        """Evaluate :meth:`symbolic_terminal` on ``(B, nx)`` rows."""
        if x.shape[0] == 0:
            return np.empty(0)
        function = self._function(x.shape[1], None, x.shape[0])
        return np.asarray(function(x.T), dtype=np.float64).reshape(-1)
