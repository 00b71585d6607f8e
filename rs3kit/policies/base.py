"""The :class:`Policy` contract: a numeric control law (no CasADi)."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite, check_positive_int
from rs3kit.exceptions import ShapeError

__all__ = ["Policy"]

FloatArray = NDArray[np.float64]


class Policy(ABC):
    r"""A parameterised control law :math:`u_t = \pi_\eta(x_t, t)`, evaluated numerically.

    The search optimises the policy's parameters :math:`\eta`, flattened to
    a vector of length ``dim`` for the sampling distribution and laid out as
    ``parameter_shape``. A *time-indexed* policy has one block of
    ``block_size`` parameters per step of its ``horizon`` (the parameter
    shape starts with the horizon), so the controller can shift it between
    control steps (the paper's shift operator); other policies (a network)
    use the same parameters at every step. The policy's ``horizon`` is the
    planning horizon ``T`` of the controller and of its rollouts: it is
    stated here only.

    A subclass implements three members: :attr:`parameter_shape`,
    :attr:`time_indexed` and :meth:`act_batch`, the law on all ``N x M``
    states of a batch of rollouts at once (numpy, torch, anything that
    returns an array). :meth:`act`, for one state, is derived from it; the
    rollouts of a numeric policy step it in Python once per time step
    (:class:`~rs3kit.compile.SteppedRollout`). A law written in CasADi
    derives from :class:`~rs3kit.policies.SymbolicPolicy` instead, which the
    compile layer fuses into its kernels.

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
    Saturated proportional feedback with one learned gain per control,
    ``u = tanh(k * x[0])`` (not time-indexed):

    >>> import numpy as np
    >>> from rs3kit.policies import Policy
    >>> class Saturated(Policy):
    ...     parameter_shape = property(lambda self: (self.nu,))
    ...     time_indexed = property(lambda self: False)
    ...     def act_batch(self, x, eta_t):
    ...         return np.tanh(eta_t[:, None, :] * x[..., :1])
    >>> Saturated(nx=2, nu=1, horizon=10).act(np.array([0.5, 0.0]), np.array([2.0]), 0)
    array([0.76159416])
    """

    def __init__(self, nx: int, nu: int, horizon: int) -> None:
        self.nx = check_positive_int(nx, "nx")
        self.nu = check_positive_int(nu, "nu")
        self.horizon = check_positive_int(horizon, "horizon")

    @property
    @abstractmethod
    def parameter_shape(self) -> tuple[int, ...]:
        """The layout of the parameters, e.g. ``(T, nu)`` for an open-loop plan."""

    @property
    @abstractmethod
    def time_indexed(self) -> bool:
        """Whether the parameters are one block per time step (shiftable)."""

    @abstractmethod
    def act_batch(self, x: FloatArray, eta_t: FloatArray) -> FloatArray:
        """The law for many candidates and states at once.

        Parameters
        ----------
        x : ndarray of shape (N, M, nx)
            States of candidate ``n``'s ``M`` trajectories (float64; do not
            modify it).
        eta_t : ndarray of shape (N, block_size)
            Each candidate's parameters at this step.

        Returns
        -------
        ndarray of shape (N, M, nu)
            The planned controls, before noise and clipping.
        """

    def _batch(self, x: ArrayLike, eta_t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``act_batch``'s arguments, checked: states ``(N, M, nx)``, blocks ``(N, block_size)``.

        Non-finite states pass (a diverged trajectory of a rollout costs
        ``+inf``; the law need not refuse it); the parameters must be finite.

        Raises
        ------
        ShapeError
            If ``x`` is not ``(N, M, nx)`` or ``eta_t`` not ``(N, block_size)``.
        TypeError
            If either is not real.
        ValueError
            If ``eta_t`` is not finite.
        """
        states = as_array(x, "x", ndim=3, shape=(None, None, self.nx), min_size=0)
        blocks = as_array(eta_t, "eta_t", ndim=2, shape=(states.shape[0], self.block_size))
        check_finite(blocks, "eta_t")
        return states, blocks

    def act_tensor(self, x: Any, eta_t: Any) -> Any:
        """The law on torch tensors, for the torch rollout (``backend="torch"``).

        By default the tensors go to numpy, through :meth:`act_batch`, and
        back to the device: right for any policy, but a round trip per time
        step. A policy written in torch overrides it to stay on the device
        (:class:`~rs3kit.policies.NeuralPolicy` does).

        Parameters
        ----------
        x : torch.Tensor of shape (N, M, nx)
            States, on the rollout's device and dtype.
        eta_t : torch.Tensor of shape (N, block_size)
            Each candidate's parameters at this step.

        Returns
        -------
        torch.Tensor of shape (N, M, nu)
            The planned controls, on ``x``'s device and dtype.
        """
        states = x.detach().cpu().double().numpy()
        blocks = eta_t.detach().cpu().double().numpy()
        return x.new_tensor(np.asarray(self.act_batch(states, blocks), dtype=np.float64))

    @property
    def dim(self) -> int:
        """Length ``D`` of the flattened parameters."""
        return math.prod(self.parameter_shape)

    @property
    def block_size(self) -> int:
        """Parameters read at one time step: ``D / T`` if time-indexed, else ``D``."""
        return self.dim // self.horizon if self.time_indexed else self.dim

    def act(self, x: ArrayLike, eta: ArrayLike, t: int) -> FloatArray:
        """The planned control at step ``t`` of a plan (one state, one candidate).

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
            The control, before noise and clipping: :meth:`act_batch` on a
            batch of one.

        Raises
        ------
        ShapeError
            If ``x`` or ``eta`` has the wrong shape, or :meth:`act_batch`
            returns one.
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
        block = self.blocks(parameters[None])[:, t]
        control = np.asarray(self.act_batch(state[None, None], block), dtype=np.float64)
        if control.shape != (1, 1, self.nu):
            message = (
                f"{type(self).__name__}.act_batch returned shape {control.shape} for one "
                f"state, expected (1, 1, {self.nu})"
            )
            raise ShapeError(message)
        return control[0, 0]

    @property
    def blocks_are_parameters(self) -> bool:
        """Whether :meth:`blocks` only lays the parameters out (a reshape or a broadcast).

        True for the built-in laws but :class:`~rs3kit.policies.SplinePolicy`;
        the compiled kernel that samples the blocks itself needs it.
        """
        return True

    def shift_parameters(self, eta: ArrayLike, steps: int) -> FloatArray | None:
        """The parameters of the same plan ``steps`` steps later, for a warm start.

        Time-indexed policies leave it to the distribution's
        :meth:`~rs3kit.sampling.TimeIndexedDistribution.shift`; a policy
        whose parameters are not time blocks may move them here (the
        controller re-centres its distribution there). None by default: no
        shift.

        Parameters
        ----------
        eta : array_like of shape (D,)
            Parameters.
        steps : int
            Steps applied since the plan was made.

        Returns
        -------
        ndarray of shape (D,) or None
            The moved parameters, or None.
        """
        return None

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
            policy that is not time-indexed: a read-only broadcast view).
        """
        array = as_array(eta, "eta", ndim=2, shape=(None, self.dim))
        if self.time_indexed:
            return array.reshape(array.shape[0], self.horizon, self.block_size)
        return np.broadcast_to(array[:, None, :], (array.shape[0], self.horizon, self.dim))

    def __repr__(self) -> str:
        """Summarise the policy."""
        return f"{type(self).__name__}(nx={self.nx}, nu={self.nu}, horizon={self.horizon})"
