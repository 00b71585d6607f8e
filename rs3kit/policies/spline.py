"""Spline plans: a few knots per control, interpolated over the horizon."""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import make_interp_spline

from rs3kit._validation import as_array, check_finite, check_positive_int
from rs3kit.policies.symbolic import SymbolicPolicy

__all__ = ["SplinePolicy"]

FloatArray = NDArray[np.float64]


class SplinePolicy(SymbolicPolicy):
    r"""An open-loop plan through ``K`` knots: :math:`u_t = \sum_k B_k(t) c_k`.

    The parameters are the knot values :math:`c_k` ``(K, nu)`` at the times
    :math:`t_k`, ``K`` equally spaced steps from ``0`` to ``T - 1``; the
    plan at step ``t`` is the interpolating spline of degree ``degree``
    through them (1: piecewise linear; 3: cubic, ``not-a-knot``). The map is
    linear, :math:`u = B c` with the basis :attr:`basis` ``(T, K)``, so the
    rollout reads the interpolated controls as an open-loop plan
    (:meth:`blocks` expands the knots) and the compiled kernels apply
    unchanged; the controller samples in the ``K nu`` knot values (fewer
    and smoother than ``T nu`` per-step ones) on its numpy path. A solve
    warm-starts the next one by moving the distribution to the knots of the
    same spline ``tau`` steps later (:meth:`shift_parameters`; past the end
    the last control holds).

    Parameters
    ----------
    nx : int
        States (unused by the law, kept for the interface).
    nu : int
        Controls.
    horizon : int
        Steps ``T``.
    knots : int
        Knots ``K``: ``2 <= K <= T`` and ``K > degree``.
    degree : {1, 3}, default 3
        The spline's degree.

    Raises
    ------
    ValueError
        If ``knots`` or ``degree`` is out of range.

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.policies import SplinePolicy
    >>> policy = SplinePolicy(nx=2, nu=1, horizon=5, knots=3, degree=1)
    >>> policy.blocks(np.array([[0.0, 1.0, 0.0]]))[0, :, 0]  # knots at steps 0, 2, 4
    array([0. , 0.5, 1. , 0.5, 0. ])
    """

    def __init__(self, nx: int, nu: int, horizon: int, knots: int, *, degree: int = 3) -> None:
        super().__init__(nx, nu, horizon)
        self.knots = check_positive_int(knots, "knots")
        if degree not in (1, 3):
            message = f"degree must be 1 or 3, got {degree!r}"
            raise ValueError(message)
        if not 2 <= self.knots <= self.horizon or self.knots <= degree:
            message = (
                f"knots must be between 2 and the horizon {self.horizon} and above the degree "
                f"{degree}, got {knots}"
            )
            raise ValueError(message)
        self.degree = int(degree)
        self.knot_times = np.linspace(0.0, self.horizon - 1.0, self.knots)
        self._spline = make_interp_spline(self.knot_times, np.eye(self.knots), k=self.degree)
        self.basis = self._evaluate(np.arange(self.horizon, dtype=float))

    def _evaluate(self, times: FloatArray) -> FloatArray:
        """The basis at ``times`` ``(n,)`` (clamped to the horizon): ``(n, K)``."""
        clamped = np.clip(times, 0.0, self.horizon - 1.0)
        return np.asarray(self._spline(clamped), dtype=np.float64)

    @property
    def parameter_shape(self) -> tuple[int, ...]:
        """``(K, nu)``: the knot values."""
        return (self.knots, self.nu)

    @property
    def time_indexed(self) -> bool:
        """False: the parameters are knots, not one block per step."""
        return False

    @property
    def block_size(self) -> int:
        """``nu``: the rollout reads one interpolated control per step."""
        return self.nu

    @property
    def blocks_are_parameters(self) -> bool:
        """False: :meth:`blocks` interpolates, it does not reshape."""
        return False

    def blocks(self, eta: ArrayLike) -> FloatArray:
        """The interpolated plans of ``N`` candidates.

        Parameters
        ----------
        eta : array_like of shape (N, K * nu)
            Knot values, knot by knot.

        Returns
        -------
        ndarray of shape (N, T, nu)
            ``B c`` for each candidate.
        """
        array = as_array(eta, "eta", ndim=2, shape=(None, self.dim))
        knots = array.reshape(array.shape[0], self.knots, self.nu)
        return np.einsum("tk,nku->ntu", self.basis, knots)

    def shift_parameters(self, eta: ArrayLike, steps: int) -> FloatArray | None:
        """The knots of the same plan ``steps`` steps later (the last control held after it).

        Parameters
        ----------
        eta : array_like of shape (K * nu,)
            Knot values.
        steps : int
            Steps ``tau >= 0`` applied since the plan was made.

        Returns
        -------
        ndarray of shape (K * nu,)
            The spline's values at ``t_k + tau``: a plan that starts where the
            old one stands now.
        """
        array = as_array(eta, "eta", ndim=1, shape=(self.dim,))
        check_finite(array, "eta")
        steps = check_positive_int(steps, "steps", minimum=0)
        moved = self._evaluate(self.knot_times + steps)
        return (moved @ array.reshape(self.knots, self.nu)).reshape(self.dim)

    def symbolic_control(self, x: ca.SX, eta_t: ca.SX) -> ca.SX:
        """The planned control is the interpolated block itself.

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic state (unused).
        eta_t : casadi.SX of shape (nu, 1)
            The interpolated control of this step.

        Returns
        -------
        casadi.SX of shape (nu, 1)
            ``eta_t``.
        """
        return eta_t

    def act_batch(self, x: ArrayLike, eta_t: ArrayLike) -> FloatArray:
        """The interpolated control for every state.

        Parameters
        ----------
        x : ndarray of shape (N, M, nx)
            States (unused).
        eta_t : ndarray of shape (N, nu)
            Each candidate's interpolated control at this step.

        Returns
        -------
        ndarray of shape (N, M, nu)
            ``eta_t`` for every scenario.
        """
        states, blocks = self._batch(x, eta_t)
        return np.broadcast_to(blocks[:, None, :], (*states.shape[:2], self.nu)).copy()

    def __repr__(self) -> str:
        """Summarise the policy."""
        return (
            f"SplinePolicy(nx={self.nx}, nu={self.nu}, horizon={self.horizon}, "
            f"knots={self.knots}, degree={self.degree})"
        )
