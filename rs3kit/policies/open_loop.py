"""Open-loop control sequences: the paper's policy."""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array
from rs3kit.policies.symbolic import SymbolicPolicy

__all__ = ["OpenLoopPolicy"]


class OpenLoopPolicy(SymbolicPolicy):
    r"""A control sequence, :math:`u_t = \eta_t`: parameters ``(T, nu)``, time-indexed.

    Parameters
    ----------
    nx : int
        States (unused by the law, kept for the interface).
    nu : int
        Controls.
    horizon : int
        Steps ``T``.
    lower, upper : array_like of shape (nu,), optional
        Clip the planned controls to these bounds, :math:`u_t =
        \mathrm{clip}(\eta_t)`: with an untruncated sampling distribution
        every candidate then plans admissible controls (the samples are
        clipped at the bounds, an alternative to truncated sampling).

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.policies import OpenLoopPolicy
    >>> policy = OpenLoopPolicy(nx=2, nu=1, horizon=3)
    >>> policy.act(np.zeros(2), np.array([0.5, 1.0, 1.5]), 1)
    array([1.])
    """

    def __init__(
        self,
        nx: int,
        nu: int,
        horizon: int,
        *,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
    ) -> None:
        super().__init__(nx, nu, horizon)
        self.lower = (
            np.full(nu, -np.inf)
            if lower is None
            else as_array(lower, "lower", ndim=1, shape=(nu,)).copy()
        )
        self.upper = (
            np.full(nu, np.inf)
            if upper is None
            else as_array(upper, "upper", ndim=1, shape=(nu,)).copy()
        )
        if (
            np.isnan(self.lower).any()
            or np.isnan(self.upper).any()
            or not (self.lower < self.upper).all()
        ):
            message = "lower must be below upper (no NaN)"
            raise ValueError(message)

    @property
    def parameter_shape(self) -> tuple[int, ...]:
        """``(T, nu)``."""
        return (self.horizon, self.nu)

    @property
    def time_indexed(self) -> bool:
        """Always true: one control per step."""
        return True

    def symbolic_control(self, x: ca.SX, eta_t: ca.SX) -> ca.SX:
        """The planned control is the parameter block itself.

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic state (unused).
        eta_t : casadi.SX of shape (nu, 1)
            The planned control.

        Returns
        -------
        casadi.SX of shape (nu, 1)
            ``eta_t``, clipped to the policy's bounds where they are finite.
        """
        control = ca.SX(eta_t)
        for i in range(self.nu):
            if np.isfinite(self.lower[i]):
                control[i] = ca.fmax(control[i], self.lower[i])
            if np.isfinite(self.upper[i]):
                control[i] = ca.fmin(control[i], self.upper[i])
        return control

    def act_batch(self, x: ArrayLike, eta_t: ArrayLike) -> NDArray[np.float64]:
        """Each candidate's planned control, for all of its states.

        Parameters
        ----------
        x : array_like of shape (N, M, nx)
            States (unused).
        eta_t : array_like of shape (N, nu)
            The planned controls of this step.

        Returns
        -------
        ndarray of shape (N, M, nu)
            ``eta_t`` clipped to the policy's bounds, repeated over ``M``.
        """
        states, blocks = self._batch(x, eta_t)
        blocks = np.clip(blocks, self.lower, self.upper)
        return np.repeat(blocks[:, None, :], states.shape[1], axis=1)
