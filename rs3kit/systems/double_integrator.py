"""A linear double integrator, for checks against LQR."""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from rs3kit._validation import check_bound, check_positive_int, check_positive_reals
from rs3kit.dynamics.symbolic import SymbolicDynamics

__all__ = ["DoubleIntegrator"]


class DoubleIntegrator(SymbolicDynamics):
    r"""Point masses pushed by forces: :math:`\ddot q = u / m` in ``dim`` axes.

    State ``[q_1..q_dim, v_1..v_dim]``, control ``[u_1..u_dim]``,
    parameter ``[mass]``. RK4 is exact for this system (its state matrix is
    nilpotent), so :meth:`linear_matrices` gives the discrete map exactly.

    Parameters
    ----------
    dim : int, default 1
        Number of axes.
    mass : float, default 1.0
        The mass of each point.
    dt : float, default 0.1
        Time step.
    max_force : float, default inf
        Force bound per axis.

    Examples
    --------
    >>> from rs3kit.systems import DoubleIntegrator
    >>> a, b = DoubleIntegrator().linear_matrices()
    >>> a
    array([[1. , 0.1],
           [0. , 1. ]])
    """

    positive_parameters = ("mass",)

    def __init__(
        self, *, dim: int = 1, mass: float = 1.0, dt: float = 0.1, max_force: float = np.inf
    ) -> None:
        self.dim = check_positive_int(dim, "dim")
        check_positive_reals(mass=mass)
        check_bound(max_force, "max_force")
        super().__init__(
            state_names=[f"q{i}" for i in range(dim)] + [f"v{i}" for i in range(dim)],
            control_names=[f"u{i}" for i in range(dim)],
            parameters={"mass": mass},
            dt=dt,
            control_lower=np.full(dim, -max_force),
            control_upper=np.full(dim, max_force),
            uncertain=("mass",),
            integrator="rk4",
            velocity_states=tuple(range(dim, 2 * dim)),
        )

    def equations(self, x: ca.SX, u: ca.SX, p: ca.SX) -> ca.SX:
        """The rates ``[v, u / m]``.

        Parameters
        ----------
        x : casadi.SX of shape (2 dim, 1)
            Positions then velocities.
        u : casadi.SX of shape (dim, 1)
            Forces.
        p : casadi.SX of shape (1, 1)
            ``[mass]``.

        Returns
        -------
        casadi.SX of shape (2 dim, 1)
            The rates.
        """
        return ca.vertcat(x[self.dim :], u / p[0])

    def linear_matrices(
        self, mass: float | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The exact discrete map ``x' = A x + B u`` (zero-order hold).

        Parameters
        ----------
        mass : float, optional
            The mass (nominal by default).

        Returns
        -------
        A : ndarray of shape (2 dim, 2 dim)
            State matrix.
        B : ndarray of shape (2 dim, dim)
            Input matrix.
        """
        m = float(self.nominal_parameters[0] if mass is None else mass)
        eye, zero = np.eye(self.dim), np.zeros((self.dim, self.dim))
        a = np.block([[eye, self.dt * eye], [zero, eye]])
        b = np.vstack([0.5 * self.dt**2 / m * eye, self.dt / m * eye])
        return a, b
