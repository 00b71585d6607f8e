"""Control laws written in CasADi, which the compile layer fuses into its rollout kernels."""

from __future__ import annotations

from abc import abstractmethod

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from rs3kit.policies.base import Policy

__all__ = ["SymbolicPolicy"]

FloatArray = NDArray[np.float64]

# Batch sizes whose mapped CasADi function is kept (a rollout uses one or two).
_MAPS_KEPT = 8


class SymbolicPolicy(Policy):
    r"""A policy whose law is a CasADi expression: fused into the compiled rollout.

    A subclass implements :attr:`parameter_shape`, :attr:`time_indexed` and
    :meth:`symbolic_control`; :func:`rs3kit.compile.compile_rollout` then
    runs the whole closed loop (law, noise, clipping, model, cost) in one
    generated C kernel. The numeric :meth:`act_batch` evaluates the same
    expression through CasADi (a few microseconds per call plus a
    per-sample cost); override it with numpy for speed where the law is used
    numerically (``rs3kit.testing.check_policy`` checks that the two agree).

    Parameters
    ----------
    nx : int
        States the policy reads.
    nu : int
        Controls it returns.
    horizon : int
        Steps ``T`` of a plan.

    Examples
    --------
    Proportional feedback on the first state with one gain per step:

    >>> import numpy as np
    >>> from rs3kit.policies import SymbolicPolicy
    >>> class Proportional(SymbolicPolicy):
    ...     parameter_shape = property(lambda self: (self.horizon, 1))
    ...     time_indexed = property(lambda self: True)
    ...     def symbolic_control(self, x, eta_t):
    ...         return eta_t[0] * x[0]
    >>> Proportional(nx=2, nu=1, horizon=3).act(np.array([2.0, 0.0]), np.array([1.0, -1.0, 0.5]), 1)
    array([-2.])
    """

    def __init__(self, nx: int, nu: int, horizon: int) -> None:
        super().__init__(nx, nu, horizon)
        self._law: ca.Function | None = None  # the numeric law, built on first use
        self._maps: dict[int, ca.Function] = {}  # the law mapped over a batch, by batch size

    @abstractmethod
    def symbolic_control(self, x: ca.SX, eta_t: ca.SX) -> ca.SX:
        """The control law in CasADi, before noise and clipping.

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic state.
        eta_t : casadi.SX of shape (block_size, 1)
            The parameters read at this step.

        Returns
        -------
        casadi.SX of shape (nu, 1)
            The planned control.
        """

    def act_batch(self, x: FloatArray, eta_t: FloatArray) -> FloatArray:
        """Evaluate :meth:`symbolic_control` on a batch through CasADi.

        Parameters
        ----------
        x : ndarray of shape (N, M, nx)
            States of candidate ``n``'s ``M`` trajectories.
        eta_t : ndarray of shape (N, block_size)
            Each candidate's parameters at this step.

        Returns
        -------
        ndarray of shape (N, M, nu)
            The planned controls (before noise and clipping).
        """
        states, blocks = self._batch(x, eta_t)
        n, m = states.shape[:2]
        if self._law is None:
            xs, es = ca.SX.sym("x", self.nx), ca.SX.sym("e", self.block_size)
            self._law = ca.Function("law", [xs, es], [ca.SX(self.symbolic_control(xs, es))])
        if n * m not in self._maps:
            if len(self._maps) >= _MAPS_KEPT:
                self._maps.clear()
            self._maps[n * m] = self._law.map(n * m)
        columns = self._maps[n * m](
            states.reshape(n * m, self.nx).T, np.repeat(blocks, m, axis=0).T
        )
        return np.asarray(columns, dtype=np.float64).T.reshape(n, m, self.nu)
