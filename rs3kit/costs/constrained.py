r"""A cost with constraints: any symbolic cost plus discs to avoid and state bounds to keep.

:class:`ConstrainedCost` adds to a base cost the two constraint kinds the
risk tasks need, declares them (so rollouts return each trajectory's worst
value and :class:`~rs3kit.risk.RiskConstraint` can bound their CVaR) and
penalises them softly (so an unconstrained controller sees them too):

- discs: :math:`g_k(x) = r_k - \lVert p - c_k \rVert \le 0` for a 2-D
  position :math:`p` (two states of ``x``): stay out of disc ``k``;
- state bounds: :math:`g(x) = x_i - b^{hi}_i \le 0` and
  :math:`b^{lo}_i - x_i \le 0`: stay inside a box (the cart-pole's track).

.. math::
    l(x, u) = l_{base}(x, u) + w \sum_c \max(0, g_c(x) + m)^2 ,
    \qquad g(x_T) = g_{base}(x_T).
"""

from __future__ import annotations

from collections.abc import Mapping

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite, check_real
from rs3kit.costs.symbolic import SymbolicCost

__all__ = ["ConstrainedCost"]

FloatArray = NDArray[np.float64]


class ConstrainedCost(SymbolicCost):
    r"""A base cost with disc obstacles and state bounds, declared and softly penalised.

    See the module for the formulas. The constraints are ordered: the discs
    first, then for each bounded state its upper and its lower bound (only
    the finite ones).

    Parameters
    ----------
    base : SymbolicCost
        The cost to add the constraints to.
    discs : array_like of shape (K, 3), optional
        One row ``[c_1, c_2, r]`` per disc (``r > 0``).
    position : tuple of int, default (0, 1)
        The two states holding the discs' position.
    bounds : mapping of int to (float, float), optional
        ``{state: (lower, upper)}``; ``-inf``/``inf`` for no bound on a side.
    weight : float, default 100.0
        ``w``, the soft penalty's weight (``>= 0``; ``0`` declares the
        constraints without penalising them).
    margin : float, default 0.0
        ``m``, a clearance the penalty keeps (``>= 0``; the declared
        constraints have none).

    Examples
    --------
    The cart-pole's track, ``|x| <= 1``:

    >>> import numpy as np
    >>> from rs3kit.costs import QuadraticCost
    >>> base = QuadraticCost([0.0, 0.0, 1.0, 0.0], [0.0], [0.0] * 4)
    >>> cost = ConstrainedCost(base, bounds={0: (-1.0, 1.0)}, weight=10.0)
    >>> cost.n_constraints
    2
    >>> cost.constraints(np.array([1.2, 0.0, 0.0, 0.0]), np.zeros(1)).round(3)
    array([ 0.2, -2.2])
    >>> round(float(cost.running(np.array([1.2, 0.0, 0.0, 0.0]), np.zeros(1))), 6)  # 10 * 0.2**2
    0.4
    """

    def __init__(
        self,
        base: SymbolicCost,
        *,
        discs: ArrayLike | None = None,
        position: tuple[int, int] = (0, 1),
        bounds: Mapping[int, tuple[float, float]] | None = None,
        weight: float = 100.0,
        margin: float = 0.0,
    ) -> None:
        if not isinstance(base, SymbolicCost):
            message = f"base must be a SymbolicCost, got {type(base).__name__}"
            raise TypeError(message)
        self.base = base
        table = np.zeros((0, 3)) if discs is None else np.asarray(discs, dtype=float)
        table = table.reshape(0, 3) if table.size == 0 else table
        self.discs = as_array(table, "discs", ndim=2, shape=(None, 3), min_size=0).copy()
        check_finite(self.discs, "discs")
        if (self.discs[:, 2] <= 0).any():
            message = f"disc radii must be positive, got {self.discs[:, 2]}"
            raise ValueError(message)
        self.position = tuple(int(i) for i in position)
        if len(self.position) != 2 or min(self.position) < 0:
            message = f"position must be two state indices, got {position!r}"
            raise ValueError(message)
        self.bounds: dict[int, tuple[float, float]] = {}
        for state, pair in dict(bounds or {}).items():
            lower, upper = (float(v) for v in pair)
            if int(state) < 0 or np.isnan(lower) or np.isnan(upper) or not lower < upper:
                message = (
                    f"bounds must map state indices to (lower, upper) with lower < upper, "
                    f"got {state!r}: {pair!r}"
                )
                raise ValueError(message)
            self.bounds[int(state)] = (lower, upper)
        self.weight = check_real(weight, "weight", low=0.0)
        self.margin = check_real(margin, "margin", low=0.0)
        sides = sum(np.isfinite(pair).sum() for pair in self.bounds.values())
        self.n_constraints = int(self.discs.shape[0] + sides)
        for name in ("nx", "nu"):
            if hasattr(base, name):
                setattr(self, name, getattr(base, name))

    @property
    def constraint_names(self) -> tuple[str, ...]:
        """A label for each constraint, in order: ``"disc k"``, ``"x_i <= b"``, ``"x_i >= b"``."""
        names = [f"disc {k} at ({c1:g}, {c2:g})" for k, (c1, c2, _) in enumerate(self.discs)]
        for state, (lower, upper) in self.bounds.items():
            if np.isfinite(upper):
                names.append(f"x[{state}] <= {upper:g}")
            if np.isfinite(lower):
                names.append(f"x[{state}] >= {lower:g}")
        return tuple(names)

    def symbolic_constraints(self, x: ca.SX, u: ca.SX) -> ca.SX:
        """The discs' depths, then the bounds' excesses (see the class).

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic state.
        u : casadi.SX of shape (nu, 1)
            Symbolic applied control (unused).

        Returns
        -------
        casadi.SX of shape (n_constraints, 1)
            ``g_c(x) <= 0`` where satisfied.
        """
        i, j = self.position
        values = [
            radius - ca.sqrt((x[i] - c1) ** 2 + (x[j] - c2) ** 2) for c1, c2, radius in self.discs
        ]
        for state, (lower, upper) in self.bounds.items():
            if np.isfinite(upper):
                values.append(x[state] - upper)
            if np.isfinite(lower):
                values.append(lower - x[state])
        return ca.vertcat(*values) if values else ca.SX(0, 1)

    def symbolic_running(self, x: ca.SX, u: ca.SX) -> ca.SX:
        """The base's stage cost plus the soft penalty.

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic state.
        u : casadi.SX of shape (nu, 1)
            Symbolic applied control.

        Returns
        -------
        casadi.SX of shape (1, 1)
            ``l_base + w sum_c max(0, g_c + m)^2``.
        """
        cost = ca.SX(self.base.symbolic_running(x, u))
        if self.weight > 0 and self.n_constraints:
            excess = ca.fmax(0.0, self.symbolic_constraints(x, u) + self.margin)
            cost += self.weight * ca.sumsqr(excess)
        return cost

    def symbolic_terminal(self, x: ca.SX) -> ca.SX:
        """The base's terminal cost.

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic final state.

        Returns
        -------
        casadi.SX of shape (1, 1)
            ``g_base(x)``.
        """
        return self.base.symbolic_terminal(x)

    def _constraints(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """The constraints of ``(B, nx)`` rows in numpy: ``(B, n_constraints)``."""
        i, j = self.position
        columns = [radius - np.hypot(x[:, i] - c1, x[:, j] - c2) for c1, c2, radius in self.discs]
        for state, (lower, upper) in self.bounds.items():
            if np.isfinite(upper):
                columns.append(x[:, state] - upper)
            if np.isfinite(lower):
                columns.append(lower - x[:, state])
        return np.stack(columns, axis=1) if columns else np.zeros((x.shape[0], 0))

    def violated(self, states: ArrayLike) -> bool:
        """Whether a trajectory broke a constraint at some state.

        Parameters
        ----------
        states : array_like of shape (K + 1, nx)
            An episode's states (the initial one included).

        Returns
        -------
        bool
            True if some constraint is positive at some state.
        """
        x = as_array(states, "states", ndim=2, shape=(None, None))
        if not self.n_constraints:
            return False
        return bool((self._constraints(x, np.zeros((x.shape[0], 0))) > 0).any())
