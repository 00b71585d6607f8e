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
    Constraints are declared by setting ``n_constraints`` and returning
    them from :meth:`symbolic_constraints`; the kernels track each
    trajectory's worst value of each.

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

    def symbolic_constraints(self, x: ca.SX, u: ca.SX) -> ca.SX:
        r"""The constraints :math:`g(x, u) \le 0` in CasADi (none by default).

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic state (in a rollout: the state reached).
        u : casadi.SX of shape (nu, 1)
            Symbolic applied control (the control that reached it).

        Returns
        -------
        casadi.SX of shape (n_constraints, 1)
            One expression per constraint, positive where it is violated.
        """
        return ca.SX(0, 1)

    def _function(
        self, nx: int, nu: int | None, batch: int, constraints: bool = False
    ) -> ca.Function:
        """The stage (``nu`` given), terminal or constraint terms of ``batch`` rows, cached."""
        cache: dict[tuple[int, int | None, bool], ca.Function] = self.__dict__.setdefault(
            "_numeric_functions", {}
        )
        maps: dict[tuple[int, int | None, bool, int], ca.Function] = self.__dict__.setdefault(
            "_numeric_maps", {}
        )
        key = (nx, nu, constraints)
        if key not in cache:
            x = ca.SX.sym("x", nx)
            if nu is None:
                name, inputs, value = "symbolic_terminal", [x], self.symbolic_terminal(x)
            else:
                u = ca.SX.sym("u", nu)
                name = "symbolic_constraints" if constraints else "symbolic_running"
                inputs, value = [x, u], getattr(self, name)(x, u)
            value = ca.SX(value)
            expected = (self.n_constraints, 1) if constraints else (1, 1)
            if value.shape != expected and not (constraints and value.numel() == 0 == expected[0]):
                what = f"shape (n_constraints, 1) = {expected}" if constraints else "a scalar"
                message = f"{type(self).__name__}.{name} must return {what}, got {value.shape}"
                raise ShapeError(message)
            cache[key] = ca.Function(name, inputs, [ca.densify(value)])
        if (*key, batch) not in maps:
            if len(maps) >= _MAPS_KEPT:
                maps.clear()
            maps[(*key, batch)] = cache[key].map(batch)
        return maps[(*key, batch)]

    def _running(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """Evaluate :meth:`symbolic_running` on ``(B, nx), (B, nu)`` rows."""
        if x.shape[0] == 0:
            return np.empty(0)
        function = self._function(x.shape[1], u.shape[1], x.shape[0])
        return np.asarray(function(x.T, u.T), dtype=np.float64).reshape(-1)

    def _constraints(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """Evaluate :meth:`symbolic_constraints` on ``(B, nx), (B, nu)`` rows."""
        if x.shape[0] == 0 or self.n_constraints == 0:
            return np.zeros((x.shape[0], self.n_constraints))
        function = self._function(x.shape[1], u.shape[1], x.shape[0], constraints=True)
        values = np.asarray(function(x.T, u.T), dtype=np.float64)
        return values.reshape(self.n_constraints, x.shape[0]).T

    def _terminal(self, x: FloatArray) -> FloatArray:
        """Evaluate :meth:`symbolic_terminal` on ``(B, nx)`` rows."""
        if x.shape[0] == 0:
            return np.empty(0)
        function = self._function(x.shape[1], None, x.shape[0])
        return np.asarray(function(x.T), dtype=np.float64).reshape(-1)
