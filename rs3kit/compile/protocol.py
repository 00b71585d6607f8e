"""The :class:`Rollout` protocol: what the controller needs of a batched rollout."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite
from rs3kit.exceptions import ShapeError

__all__ = ["ConstrainedRollout", "RecordingRollout", "Rollout", "RolloutResult", "Tube"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class RolloutResult:
    """Trajectories of a batch of rollouts.

    Parameters
    ----------
    costs : ndarray of shape (N, M)
        Trajectory costs (``+inf`` for diverged ones).
    states : ndarray of shape (N, M, T + 1, nx)
        States, the initial ones first.
    controls : ndarray of shape (N, M, T, nu)
        The applied controls: planned plus noise, clipped to the bounds.
    violations : ndarray of shape (N, M, n_constraints)
        The worst value of each of the cost's constraints along each
        trajectory (``(N, M, 0)`` for a cost without constraints).
    """

    costs: FloatArray
    states: FloatArray
    controls: FloatArray
    violations: FloatArray


@dataclass(frozen=True)
class Tube:
    r"""The ancillary feedback of closed-loop scenario prediction, for one solve.

    With a tube, a rollout first rolls every candidate out once without
    uncertainty, from ``x0`` with ``params`` and no noise: its *nominal*
    trajectory :math:`\bar x^{(n)}_t`. Then each scenario runs the
    candidate's law with a feedback on its deviation from that nominal,

    .. math:: u_t = \mathrm{clip}\big(\pi(x_t, \eta_t)
              + K_t (x_t - \bar x^{(n)}_t) + w_t\big)

    (or ``clip(...) + w_t`` for unclipped noise), so the scenarios spread as
    the re-planned closed loop would, not as an open-loop plan does. The
    gains are shared by the candidates (:func:`rs3kit.feedback.lqr_gains`
    computes them along the current plan); ``K_t = 0`` is the plain rollout.

    Parameters
    ----------
    gains : array_like of shape (T, nu, nx)
        The feedback gain of each step.
    x0 : array_like of shape (nx,)
        The nominal initial state.
    params : array_like of shape (n_params,)
        The nominal model parameters.

    Raises
    ------
    ShapeError
        If the arrays' ranks or sizes disagree.
    ValueError
        If an entry is not finite.
    """

    gains: FloatArray
    x0: FloatArray
    params: FloatArray

    def __post_init__(self) -> None:
        """Store the arrays as read-only, C-contiguous float64, checked."""
        gains = as_array(self.gains, "gains", ndim=3, shape=(None, None, None))
        horizon, nu, nx = gains.shape
        x0 = as_array(self.x0, "x0", ndim=1, shape=(nx,))
        params = as_array(self.params, "params", ndim=1, shape=(None,), min_size=0)
        for name, array in (("gains", gains), ("x0", x0), ("params", params)):
            check_finite(array, name)
            frozen = np.ascontiguousarray(array, dtype=np.float64).copy()
            frozen.setflags(write=False)
            object.__setattr__(self, name, frozen)
        if horizon < 1 or nu < 1:
            message = f"gains must have shape (T, nu, nx) with T, nu >= 1, got {gains.shape}"
            raise ShapeError(message)

    @property
    def horizon(self) -> int:
        """``T``, the number of gains."""
        return int(self.gains.shape[0])

    def check(self, horizon: int, nx: int, nu: int, n_params: int) -> Tube:
        """Check this tube against a rollout's dimensions.

        Parameters
        ----------
        horizon, nx, nu, n_params : int
            The rollout's ``T`` and its model's dimensions.

        Returns
        -------
        Tube
            ``self``.

        Raises
        ------
        ShapeError
            If a dimension differs.
        """
        expected = ((horizon, nu, nx), (nx,), (n_params,))
        actual = (self.gains.shape, self.x0.shape, self.params.shape)
        if actual != expected:
            message = (
                f"the tube's gains, x0 and params must have shapes (T, nu, nx) = {expected[0]}, "
                f"(nx,) = {expected[1]} and (n_params,) = {expected[2]}, got {actual}"
            )
            raise ShapeError(message)
        return self


@runtime_checkable
class Rollout(Protocol):
    r"""A batched rollout: ``N`` candidate policies, each in the same ``M`` scenarios.

    Anything with this call signature and the attributes ``horizon``,
    ``nx`` and ``nu`` can be given to
    :class:`~rs3kit.RS3Controller` (``rollout=``). It must be a
    deterministic function of its inputs (disturbances are inputs), and
    apply ``u_t = clip(pi(x_t, eta_t) + w_t)`` with the model's control
    bounds, or ``u_t = clip(pi(x_t, eta_t)) + w_t`` when it has an
    attribute ``noise_model = "unclipped"`` (the controller checks that it
    is its scenario source's). :func:`~rs3kit.compile.compile_rollout` builds the fastest
    built-in that applies: the fused C kernel
    (:class:`~rs3kit.compile.CompiledRollout`, a symbolic model, cost and
    policy) or the stepped one (:class:`~rs3kit.compile.SteppedRollout`,
    any model, cost and policy, one batched call of each per time step).

    Parameters
    ----------
    *args, **kwargs
        Protocols take no construction arguments of their own.

    Attributes
    ----------
    horizon : int
        The number of steps ``T``.
    nx, nu : int
        State and control dimensions of the model.
    """

    horizon: int
    nx: int
    nu: int

    def __call__(
        self,
        x0: ArrayLike,
        params: ArrayLike | None,
        blocks: ArrayLike,
        noise: ArrayLike | None = None,
    ) -> FloatArray:
        """Trajectory costs of every candidate in every scenario.

        Parameters
        ----------
        x0 : array_like of shape (M, nx)
            Initial state of each scenario.
        params : array_like of shape (M, n_params) or None
            Model parameters of each scenario (``None``: nominal).
        blocks : array_like of shape (N, T, block_size)
            Each candidate's policy parameters, laid out by
            :meth:`Policy.blocks <rs3kit.policies.Policy.blocks>` (for an
            open-loop plan the planned controls ``(N, T, nu)``).
        noise : array_like of shape (M, T, nu) or (N, M, T, nu), optional
            Additive control noise: shared by all candidates (common random
            numbers) or one per candidate and scenario; ``None``: none.

        Returns
        -------
        ndarray of shape (N, M)
            ``g(x_T) + sum_t l(x_t, u_t)``; ``+inf`` where the trajectory
            diverged.
        """
        ...  # pragma: no cover - a protocol


@runtime_checkable
class RecordingRollout(Rollout, Protocol):
    """A :class:`Rollout` that can also return the states and applied controls.

    Both built-ins are recording rollouts; the controller needs only
    :class:`Rollout`, plots and diagnostics use :meth:`trajectories`.

    Parameters
    ----------
    *args, **kwargs
        Protocols take no construction arguments of their own.
    """

    def trajectories(
        self,
        x0: ArrayLike,
        params: ArrayLike | None,
        blocks: ArrayLike,
        noise: ArrayLike | None = None,
    ) -> RolloutResult:
        """Costs, states and applied controls of every rollout.

        Parameters
        ----------
        x0 : array_like of shape (M, nx)
            Initial state of each scenario.
        params : array_like of shape (M, n_params) or None
            Model parameters of each scenario (``None``: nominal).
        blocks : array_like of shape (N, T, block_size)
            Each candidate's policy parameters.
        noise : array_like of shape (M, T, nu) or (N, M, T, nu), optional
            Additive control noise.

        Returns
        -------
        RolloutResult
            Costs ``(N, M)``, states ``(N, M, T + 1, nx)`` and applied
            controls ``(N, M, T, nu)``.
        """
        ...  # pragma: no cover - a protocol


@runtime_checkable
class ConstrainedRollout(Rollout, Protocol):
    """A :class:`Rollout` that also reports each trajectory's worst constraint values.

    Both built-ins are; :class:`~rs3kit.RS3Controller` needs one for a
    :class:`~rs3kit.risk.RiskConstraint`.

    Parameters
    ----------
    *args, **kwargs
        Protocols take no construction arguments of their own.

    Attributes
    ----------
    n_constraints : int
        The number of constraints of the cost.
    """

    n_constraints: int

    def costs_and_violations(
        self,
        x0: ArrayLike,
        params: ArrayLike | None,
        blocks: ArrayLike,
        noise: ArrayLike | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        """Trajectory costs and the worst value of each constraint along each trajectory.

        Parameters
        ----------
        x0 : array_like of shape (M, nx)
            Initial state of each scenario.
        params : array_like of shape (M, n_params) or None
            Model parameters of each scenario (``None``: nominal).
        blocks : array_like of shape (N, T, block_size)
            Each candidate's policy parameters.
        noise : array_like of shape (M, T, nu) or (N, M, T, nu), optional
            Additive control noise.

        Returns
        -------
        costs : ndarray of shape (N, M)
            The trajectory costs.
        violations : ndarray of shape (N, M, n_constraints)
            ``max_t g_c(x_(t+1), u_t)`` per constraint (``+inf``: diverged).
        """
        ...  # pragma: no cover - a protocol
