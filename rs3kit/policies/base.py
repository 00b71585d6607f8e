"""The :class:`Policy` contract."""

from __future__ import annotations

from abc import ABC, abstractmethod

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite, check_positive_int
from rs3kit.exceptions import ShapeError

__all__ = ["Policy"]

FloatArray = NDArray[np.float64]


class Policy(ABC):
    r"""A parameterised control law :math:`u_t = \pi_\eta(x_t, t)`.

    The search optimises the policy's parameters :math:`\eta`, flattened to
    a vector of length ``dim`` for the sampling distribution and laid out as
    ``parameter_shape``. A *time-indexed* policy has one block of
    ``block_size`` parameters per step of its ``horizon`` (the parameter
    shape starts with the horizon), so the controller can shift it between
    control steps (the paper's shift operator); other policies (a network)
    use the same parameters at every step.

    Subclasses implement :meth:`symbolic_control`, the law in CasADi (so a
    compiled rollout runs the whole closed loop), and may override
    :meth:`_act` and :meth:`act_batch` for speed; the base validates. A
    policy with no symbolic form (a neural network) sets ``symbolic =
    False`` and implements :meth:`act_batch`: its rollouts then run step by
    step, the law evaluated on all ``N x M`` states at once and the model
    through the compiled step kernel.

    Parameters
    ----------
    nx : int
        States the policy reads.
    nu : int
        Controls it returns.
    horizon : int
        Steps ``T`` of a plan.
    """

    symbolic: bool = True
    """Whether :meth:`symbolic_control` exists (then the rollout is fused and compiled)."""

    def __init__(self, nx: int, nu: int, horizon: int) -> None:
        self.nx = check_positive_int(nx, "nx")
        self.nu = check_positive_int(nu, "nu")
        self.horizon = check_positive_int(horizon, "horizon")
        self._law: ca.Function | None = None  # the numeric law, built on first use

    @property
    @abstractmethod
    def parameter_shape(self) -> tuple[int, ...]:
        """The layout of the parameters, e.g. ``(T, nu)`` for an open-loop plan."""

    @property
    @abstractmethod
    def time_indexed(self) -> bool:
        """Whether the parameters are one block per time step (shiftable)."""

    @property
    def dim(self) -> int:
        """Length ``D`` of the flattened parameters."""
        return int(np.prod(self.parameter_shape))

    @property
    def block_size(self) -> int:
        """Parameters read at one time step: ``D / T`` if time-indexed, else ``D``."""
        return self.dim // self.horizon if self.time_indexed else self.dim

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

    def act(self, x: ArrayLike, eta: ArrayLike, t: int) -> FloatArray:
        """The planned control at step ``t`` of a plan.

        Parameters
        ----------
        x : array_like of shape (nx,)
            The current state.
        eta : array_like of shape (D,)
            The flattened policy parameters.
        t : int
            The step within the plan, ``0 <= t < horizon``.

        Returns
        -------
        ndarray of shape (nu,)
            The control, before noise and clipping.

        Raises
        ------
        ShapeError
            If ``x`` or ``eta`` has the wrong shape.
        ValueError
            If ``t`` is out of range or an input is not finite.
        """
        state = as_array(x, "x", ndim=1, shape=(self.nx,))
        parameters = as_array(eta, "eta", ndim=1, shape=(self.dim,))
        check_finite(state, "x")
        check_finite(parameters, "eta")
        t = check_positive_int(t, "t", minimum=0)
        if t >= self.horizon:
            message = f"t must be below the horizon {self.horizon}, got {t}"
            raise ValueError(message)
        control = np.asarray(self._act(state, parameters, t), dtype=np.float64)
        if control.shape != (self.nu,):
            message = (
                f"{type(self).__name__}._act returned shape {control.shape}, expected ({self.nu},)"
            )
            raise ShapeError(message)
        return control

    def _act(self, x: FloatArray, eta: FloatArray, t: int) -> FloatArray:
        """Evaluate :meth:`symbolic_control` numerically (override for speed)."""
        block = eta[t * self.block_size : (t + 1) * self.block_size] if self.time_indexed else eta
        if self._law is None:
            xs, es = ca.SX.sym("x", self.nx), ca.SX.sym("e", self.block_size)
            self._law = ca.Function("law", [xs, es], [self.symbolic_control(xs, es)])
        return np.asarray(self._law(x, block), dtype=np.float64).reshape(self.nu)

    def act_batch(self, x: ArrayLike, eta_t: ArrayLike) -> FloatArray:
        """The law for many candidates and states at once.

        Parameters
        ----------
        x : array_like of shape (N, M, nx)
            States of candidate ``n``'s ``M`` trajectories.
        eta_t : array_like of shape (N, block_size)
            Each candidate's parameters at this step.

        Returns
        -------
        ndarray of shape (N, M, nu)
            The planned controls (before noise and clipping).
        """
        states = np.asarray(x, dtype=np.float64)
        blocks = np.asarray(eta_t, dtype=np.float64)
        n, m = states.shape[:2]
        if self._law is None:
            xs, es = ca.SX.sym("x", self.nx), ca.SX.sym("e", self.block_size)
            self._law = ca.Function("law", [xs, es], [self.symbolic_control(xs, es)])
        columns = self._law.map(n * m)(
            states.reshape(n * m, self.nx).T, np.repeat(blocks, m, axis=0).T
        )
        return np.asarray(columns, dtype=np.float64).T.reshape(n, m, self.nu)

    def blocks(self, eta: ArrayLike) -> FloatArray:
        """Lay flattened parameters out as the rollout reads them.

        Parameters
        ----------
        eta : array_like of shape (N, D)
            Flattened parameters of ``N`` candidates.

        Returns
        -------
        ndarray of shape (N, T, block_size)
            Block ``t`` of each candidate (the same block at every ``t`` for a
            policy that is not time-indexed).
        """
        array = as_array(eta, "eta", ndim=2, shape=(None, self.dim))
        if self.time_indexed:
            return array.reshape(array.shape[0], self.horizon, self.block_size)
        return np.broadcast_to(array[:, None, :], (array.shape[0], self.horizon, self.dim))

    def __repr__(self) -> str:
        """Summarise the policy."""
        return f"{type(self).__name__}(nx={self.nx}, nu={self.nu}, horizon={self.horizon})"
