"""Time-varying linear feedback, u_t = K_t (x_t - x_ref) + v_t."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite, check_real
from rs3kit.costs.quadratic import wrap_angle
from rs3kit.policies.symbolic import SymbolicPolicy
from rs3kit.sampling import Gaussian

__all__ = ["LinearFeedbackPolicy"]

FloatArray = NDArray[np.float64]


class LinearFeedbackPolicy(SymbolicPolicy):
    r"""Linear feedback around a reference: :math:`u_t = K_t (x_t - x_{ref}) + v_t`.

    Time-indexed: block ``t`` holds the gain ``K_t`` (``nu x nx``, row by
    row) followed by the feed-forward term ``v_t`` (``nu``), so the
    parameters are ``(T, nu * nx + nu)`` and the controller shifts them like
    an open-loop plan. With ``K = 0`` it is :class:`OpenLoopPolicy`. The law
    is symbolic, so the compiled rollout runs the whole closed loop in one
    call.

    Parameters
    ----------
    nx, nu : int
        State and control dimensions.
    horizon : int
        Steps ``T``.
    reference : array_like of shape (nx,), optional
        ``x_ref`` (the origin by default), for instance the upright state.
    angles : sequence of int, default ()
        States whose error ``x_i - x_ref_i`` is wrapped to ``[-pi, pi)`` (as
        in :class:`~rs3kit.costs.QuadraticCost`), so a pendulum at
        ``theta = 2 pi`` is at its upright reference.

    Examples
    --------
    >>> import numpy as np
    >>> policy = LinearFeedbackPolicy(nx=2, nu=1, horizon=2)
    >>> block = [-1.0, -0.5, 0.2]  # K = [-1, -0.5], v = 0.2
    >>> policy.act(np.array([1.0, 2.0]), np.array(block * 2), 0)
    array([-1.8])
    """

    def __init__(
        self,
        nx: int,
        nu: int,
        horizon: int,
        *,
        reference: ArrayLike | None = None,
        angles: Sequence[int] = (),
    ) -> None:
        super().__init__(nx, nu, horizon)
        self.reference = (
            np.zeros(nx)
            if reference is None
            else as_array(reference, "reference", ndim=1, shape=(nx,)).copy()
        )
        check_finite(self.reference, "reference")
        self.angles = tuple(int(i) for i in angles)
        if any(not 0 <= i < nx for i in self.angles) or len(set(self.angles)) != len(self.angles):
            message = f"angles must be distinct state indices below {nx}, got {self.angles}"
            raise ValueError(message)

    @property
    def parameter_shape(self) -> tuple[int, ...]:
        """``(T, nu * nx + nu)``: the gain row by row, then the feed-forward."""
        return (self.horizon, self.nu * self.nx + self.nu)

    @property
    def time_indexed(self) -> bool:
        """Always true: one gain and feed-forward per step."""
        return True

    def symbolic_control(self, x: ca.SX, eta_t: ca.SX) -> ca.SX:
        """The law ``K_t (x - x_ref) + v_t`` in CasADi.

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic state.
        eta_t : casadi.SX of shape (nu * nx + nu, 1)
            The gain (row by row) and the feed-forward of this step.

        Returns
        -------
        casadi.SX of shape (nu, 1)
            The planned control.
        """
        error = ca.SX(x - ca.DM(self.reference))
        for i in self.angles:
            error[i] = wrap_angle(error[i])
        nx, nu = self.nx, self.nu
        control = ca.SX(nu, 1)
        for row in range(nu):
            total = eta_t[nu * nx + row]
            for col in range(nx):
                total = total + eta_t[row * nx + col] * error[col]
            control[row] = total
        return control

    def act_batch(self, x: ArrayLike, eta_t: ArrayLike) -> FloatArray:
        """The law for many candidates and states at once.

        Parameters
        ----------
        x : array_like of shape (N, M, nx)
            States of candidate ``n``'s ``M`` trajectories.
        eta_t : array_like of shape (N, block_size)
            Each candidate's block at this step.

        Returns
        -------
        ndarray of shape (N, M, nu)
            The planned controls (before noise and clipping).
        """
        states, blocks = self._batch(x, eta_t)
        n = blocks.shape[0]
        gains = blocks[:, : self.nu * self.nx].reshape(n, self.nu, self.nx)
        error = states - self.reference
        for i in self.angles:
            angle = error[..., i]
            error[..., i] = angle - 2 * np.pi * np.floor((angle + np.pi) * (0.5 / np.pi))
        return np.einsum("nij,nmj->nmi", gains, error) + blocks[:, None, self.nu * self.nx :]

    def initial_distribution(
        self,
        *,
        gain_variance: float,
        feedforward_variance: float,
        gain: ArrayLike | None = None,
        feedforward: ArrayLike | None = None,
    ) -> Gaussian:
        """A sensible starting distribution: separate variances for gains and feed-forward.

        Parameters
        ----------
        gain_variance : float
            Variance of every gain entry (small: gains multiply the state).
        feedforward_variance : float
            Variance of every feed-forward entry (as an open-loop plan's).
        gain : array_like of shape (nu, nx), optional
            The mean gain at every step (zero: start as open loop).
        feedforward : array_like of shape (nu,), optional
            The mean feed-forward (zero by default).

        Returns
        -------
        Gaussian
            A diagonal Gaussian over ``(T * block_size,)``.
        """
        gain_variance = check_real(gain_variance, "gain_variance", low=0.0, low_open=True)
        feedforward_variance = check_real(
            feedforward_variance, "feedforward_variance", low=0.0, low_open=True
        )
        k = (
            np.zeros((self.nu, self.nx))
            if gain is None
            else _finite(as_array(gain, "gain", ndim=2, shape=(self.nu, self.nx)), "gain")
        )
        v = (
            np.zeros(self.nu)
            if feedforward is None
            else _finite(
                as_array(feedforward, "feedforward", ndim=1, shape=(self.nu,)), "feedforward"
            )
        )
        mean = np.tile(np.concatenate([k.ravel(), v]), self.horizon)
        variance = np.tile(
            np.concatenate(
                [np.full(self.nu * self.nx, gain_variance), np.full(self.nu, feedforward_variance)]
            ),
            self.horizon,
        )
        return Gaussian(mean, variance)


def _finite(array: FloatArray, name: str) -> FloatArray:
    """``array``, checked finite (the message names ``name``)."""
    check_finite(array, name)
    return array
