"""Quadratic tracking costs with angle wrapping."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite, real_array
from rs3kit.costs.symbolic import SymbolicCost
from rs3kit.exceptions import ShapeError

__all__ = ["QuadraticCost", "wrap_angle"]

FloatArray = NDArray[np.float64]


def wrap_angle(angle: ca.SX) -> ca.SX:
    r"""Wrap an angle to about ``[-pi, pi)``: :math:`a - 2\pi\lfloor (a + \pi) / 2\pi \rfloor`.

    Parameters
    ----------
    angle : casadi.SX
        Symbolic angles, any shape.

    Returns
    -------
    casadi.SX
        The wrapped angles. ``floor`` vectorises, unlike ``atan2``; the
        division is a multiplication by the rounded ``1 / (2 pi)``, which is
        several times cheaper and moves the cut by at most a few ulps.
    """
    return angle - 2 * np.pi * ca.floor((angle + np.pi) * (0.5 / np.pi))


def _square_matrix(value: ArrayLike, name: str, size: int) -> FloatArray:
    """A symmetric positive semi-definite ``(size, size)`` weight matrix.

    Parameters
    ----------
    value : array_like of shape (size,) or (size, size)
        Diagonal weights or a full matrix.
    name : str
        The argument's name, for error messages.
    size : int
        The dimension.

    Returns
    -------
    ndarray of shape (size, size)
        The matrix.
    """
    array = real_array(value, name)
    matrix = np.diag(array) if array.ndim == 1 else array
    matrix = as_array(matrix, name, ndim=2, shape=(size, size))
    check_finite(matrix, name)
    if not np.allclose(matrix, matrix.T, rtol=1e-12, atol=0.0):
        message = f"{name} must be symmetric"
        raise ValueError(message)
    if np.linalg.eigvalsh(matrix).min() < -1e-12 * max(1.0, np.abs(matrix).max()):
        message = f"{name} must be positive semi-definite"
        raise ValueError(message)
    return matrix


class QuadraticCost(SymbolicCost):
    r"""Quadratic cost on the state error and the control.

    .. math:: l(x, u) = e^T Q e + u^T R u, \qquad g(x) = e^T Q_f e,
              \qquad e = \mathrm{wrap}(x - x_{target}),

    where the entries of ``e`` listed in ``angles`` are wrapped to
    ``[-pi, pi)`` (so a pendulum at ``theta = 2 pi`` is upright).

    Parameters
    ----------
    Q : array_like of shape (nx,) or (nx, nx)
        State weights (a vector means a diagonal matrix), symmetric PSD.
    R : array_like of shape (nu,) or (nu, nu)
        Control weights, symmetric PSD.
    target : array_like of shape (nx,)
        The target state :math:`x_{target}`.
    Qf : array_like of shape (nx,) or (nx, nx), optional
        Terminal weights; ``Q`` by default (the paper sets :math:`g = l`
        without the control term).
    angles : sequence of int, optional
        Indices of angular states whose error is wrapped.

    Examples
    --------
    The paper's pendulum cost:

    >>> import numpy as np
    >>> from rs3kit.costs import QuadraticCost
    >>> cost = QuadraticCost(Q=[3.0, 0.01], R=[0.01], target=[0.0, 0.0], angles=(0,))
    """

    def __init__(
        self,
        Q: ArrayLike,  # noqa: N803 (the textbook name)
        R: ArrayLike,  # noqa: N803
        target: ArrayLike,
        *,
        Qf: ArrayLike | None = None,  # noqa: N803
        angles: Sequence[int] = (),
    ) -> None:
        target_array = as_array(target, "target", ndim=1, shape=(None,))
        check_finite(target_array, "target")
        nx = target_array.shape[0]
        self.target = target_array.copy()
        self.Q = _square_matrix(Q, "Q", nx)
        r_array = real_array(R, "R")
        nu = r_array.shape[0] if r_array.ndim >= 1 else 0
        if nu == 0:
            message = f"R must have shape (nu,) or (nu, nu), got {r_array.shape}"
            raise ShapeError(message)
        self.R = _square_matrix(R, "R", nu)
        self.Qf = self.Q.copy() if Qf is None else _square_matrix(Qf, "Qf", nx)
        self.angles = tuple(int(i) for i in angles)
        if any(not 0 <= i < nx for i in self.angles) or len(set(self.angles)) != len(self.angles):
            message = f"angles must be distinct indices in [0, {nx}), got {angles}"
            raise ValueError(message)
        for array in (self.target, self.Q, self.R, self.Qf):
            array.setflags(write=False)

    @property
    def nx(self) -> int:
        """Number of states the cost expects."""
        return self.target.shape[0]

    @property
    def nu(self) -> int:
        """Number of controls the cost expects."""
        return self.R.shape[0]

    def symbolic_error(self, x: ca.SX) -> ca.SX:
        """The state error ``x - target`` with angle entries wrapped, in CasADi.

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic state.

        Returns
        -------
        casadi.SX of shape (nx, 1)
            The error.
        """
        self._check(x, self.nx, "x")
        error = x - ca.DM(self.target)
        for i in self.angles:
            error[i] = wrap_angle(error[i])
        return error

    @staticmethod
    def _check(value: ca.SX, size: int, name: str) -> None:
        """Raise :class:`ShapeError` unless ``value`` is a column of ``size``.

        Parameters
        ----------
        value : casadi.SX
            The symbolic argument.
        size : int
            Its required length.
        name : str
            Its name, for error messages.
        """
        if value.shape != (size, 1):
            message = f"{name} must be an SX column of {size}, got shape {value.shape}"
            raise ShapeError(message)

    def symbolic_running(self, x: ca.SX, u: ca.SX) -> ca.SX:
        """The stage cost ``e^T Q e + u^T R u`` in CasADi.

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
        self._check(u, self.nu, "u")
        error = self.symbolic_error(x)
        return ca.bilin(ca.DM(self.Q), error, error) + ca.bilin(ca.DM(self.R), u, u)

    def symbolic_terminal(self, x: ca.SX) -> ca.SX:
        """The terminal cost ``e^T Qf e`` in CasADi.

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic final state.

        Returns
        -------
        casadi.SX of shape (1, 1)
            The terminal cost.
        """
        error = self.symbolic_error(x)
        return ca.bilin(ca.DM(self.Qf), error, error)

    def error(self, x: ArrayLike) -> FloatArray:
        """The state error ``x - target``, angle entries wrapped as by :func:`wrap_angle`.

        Parameters
        ----------
        x : array_like of shape (..., nx)
            States.

        Returns
        -------
        ndarray of shape (..., nx)
            The errors.

        Raises
        ------
        ShapeError
            If the last axis of ``x`` is not ``nx``.
        """
        x = real_array(x, "x")
        if x.ndim == 0 or x.shape[-1] != self.nx:
            message = f"x must have {self.nx} entries per row, got shape {x.shape}"
            raise ShapeError(message)
        error = x - self.target
        for i in self.angles:
            angle = error[..., i]
            error[..., i] = angle - 2 * np.pi * np.floor((angle + np.pi) * (0.5 / np.pi))
        return error

    def _running(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """``e^T Q e + u^T R u`` of rows ``(B, nx), (B, nu) -> (B,)``, in numpy."""
        if u.shape[-1] != self.nu:
            message = f"u must have {self.nu} entries per row, got shape {u.shape}"
            raise ShapeError(message)
        error = self.error(x)
        return ((error @ self.Q) * error).sum(axis=1) + ((u @ self.R) * u).sum(axis=1)

    def _terminal(self, x: FloatArray) -> FloatArray:
        """``e^T Qf e`` of rows ``(B, nx) -> (B,)``, in numpy."""
        error = self.error(x)
        return ((error @ self.Qf) * error).sum(axis=1)

    def __repr__(self) -> str:
        """Summarise the cost."""
        return (
            f"QuadraticCost(Q={self.Q.tolist()}, R={self.R.tolist()}, "
            f"target={self.target.tolist()}, Qf={self.Qf.tolist()}, angles={self.angles})"
        )
