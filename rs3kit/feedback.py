r"""Closed-loop scenario prediction: an ancillary LQR feedback around each candidate's plan.

An open-loop plan rolled out in ``M`` scenarios spreads as if nobody
corrected it for the whole horizon; the executed trajectory is re-planned
at every step and spreads far less. The controller's risk then fights a tail
the closed loop never meets (and, on a constrained task, keeps away from
obstacles that the re-planned trajectory would pass safely). With
:class:`AncillaryLQR` every scenario runs the candidate's controls with a
feedback on its deviation from the candidate's own nominal trajectory
:math:`\bar x` (no uncertainty),

.. math:: u_t = \mathrm{clip}\big(\eta_t + K_t (x_t - \bar x_t) + w_t\big),

where :math:`K_t` is the time-varying LQR gain of the model linearised along
the current plan's nominal trajectory (exact Jacobians for a symbolic model,
:meth:`Dynamics.jacobians <rs3kit.dynamics.Dynamics.jacobians>`), recomputed
once per solve and shared by the candidates. The rollouts take it as a
:class:`~rs3kit.compile.Tube`.

This is the ancillary controller of tube MPC, used here only to *predict*:
the controller still applies the plan's first control, and re-plans. Its
nearest published relatives differ in what they feed back and where:
MPPI-Generic's tube-MPPI (Williams et al. 2018) runs a nominal and an actual
MPPI and tracks the nominal with iLQR on the *plant*; robust MPPI (Gandhi et
al. 2021) samples around an augmented nominal state and feeds back in the
*executed* controls too. Here the feedback lives inside the scenario
rollouts (each candidate its own nominal, one gain per solve), so that the
risk over the scenarios measures the spread of the closed loop, and nothing
else in the controller changes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite
from rs3kit.compile.protocol import Tube
from rs3kit.costs.base import Cost
from rs3kit.dynamics.base import Dynamics
from rs3kit.exceptions import ShapeError

__all__ = ["AncillaryLQR", "lqr_gains"]

FloatArray = NDArray[np.float64]


def lqr_gains(
    a: ArrayLike, b: ArrayLike, q: ArrayLike, r: ArrayLike, qf: ArrayLike | None = None
) -> FloatArray:
    r"""The finite-horizon, time-varying discrete LQR gains.

    For :math:`\delta x_{t+1} = A_t \delta x_t + B_t \delta u_t` and the cost
    :math:`\delta x_T^\top Q_f \delta x_T + \sum_t \delta x_t^\top Q \delta x_t
    + \delta u_t^\top R \delta u_t`, the optimal law is
    :math:`\delta u_t = K_t \delta x_t` with the Riccati recursion
    :math:`P_T = Q_f`,
    :math:`K_t = -(R + B_t^\top P_{t+1} B_t)^{-1} B_t^\top P_{t+1} A_t`,
    :math:`P_t = Q + A_t^\top P_{t+1} (A_t + B_t K_t)`.

    Parameters
    ----------
    a : array_like of shape (T, nx, nx)
        The state Jacobians along the trajectory.
    b : array_like of shape (T, nx, nu)
        The control Jacobians.
    q : array_like of shape (nx, nx)
        The state weight (symmetric, positive semi-definite).
    r : array_like of shape (nu, nu)
        The control weight (symmetric, positive definite).
    qf : array_like of shape (nx, nx), optional
        The terminal weight (``q`` by default).

    Returns
    -------
    ndarray of shape (T, nu, nx)
        The gains: ``u_t = ubar_t + K_t (x_t - xbar_t)``.

    Raises
    ------
    ShapeError
        If the shapes disagree.
    ValueError
        If an input is not finite or ``R + B' P B`` is singular.

    Examples
    --------
    A long horizon's first gain is the infinite-horizon one (a scalar
    integrator with ``q = r = 1``: ``K = -(sqrt(5) - 1) / 2``):

    >>> import numpy as np
    >>> K = lqr_gains(np.ones((50, 1, 1)), np.ones((50, 1, 1)), [[1.0]], [[1.0]])
    >>> round(float(K[0, 0, 0]), 6)
    -0.618034
    """
    a_array = as_array(a, "a", ndim=3, shape=(None, None, None))
    horizon, nx, _ = a_array.shape
    if a_array.shape[2] != nx:
        message = f"a must have shape (T, nx, nx), got {a_array.shape}"
        raise ShapeError(message)
    b_array = as_array(b, "b", ndim=3, shape=(horizon, nx, None))
    nu = b_array.shape[2]
    q_array = as_array(q, "q", ndim=2, shape=(nx, nx))
    r_array = as_array(r, "r", ndim=2, shape=(nu, nu))
    qf_array = q_array if qf is None else as_array(qf, "qf", ndim=2, shape=(nx, nx))
    for name, array in (("a", a_array), ("b", b_array), ("q", q_array), ("r", r_array)):
        check_finite(array, name)
    check_finite(qf_array, "qf")
    gains = np.empty((horizon, nu, nx))
    p = qf_array
    for t in range(horizon - 1, -1, -1):
        at, bt = a_array[t], b_array[t]
        pb = p @ bt
        s = r_array + bt.T @ pb
        try:
            k = -np.linalg.solve(s, pb.T @ at)
        except np.linalg.LinAlgError as error:
            message = f"R + B' P B is singular at step {t}: give a positive definite control weight"
            raise ValueError(message) from error
        gains[t] = k
        p = q_array + at.T @ p @ (at + bt @ k)
        p = 0.5 * (p + p.T)
    return gains


def _weights(value: ArrayLike, name: str, size: int) -> FloatArray:
    """A weight given as a diagonal ``(size,)`` or a matrix ``(size, size)``."""
    array = np.asarray(value, dtype=np.float64)
    if array.shape == (size,):
        array = np.diag(array)
    matrix = as_array(array, name, ndim=2, shape=(size, size))
    check_finite(matrix, name)
    if not np.allclose(matrix, matrix.T):
        message = f"{name} must be symmetric"
        raise ValueError(message)
    return matrix


def _quadratic_weights(cost: Cost) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """``(Q, R, Qf)`` of a quadratic cost (or of the base of a wrapping one), else ``None``."""
    while cost is not None:
        if all(hasattr(cost, name) for name in ("Q", "R", "Qf")):
            return cost.Q, cost.R, cost.Qf  # type: ignore[attr-defined]
        cost = getattr(cost, "base", None)  # type: ignore[assignment]
    return None


@dataclass(frozen=True)
class AncillaryLQR:
    r"""Predict the scenarios in closed loop, under an LQR feedback along the plan.

    Give it to :class:`~rs3kit.RS3Controller` (``feedback=``): at every
    solve the controller rolls the current plan out from the state estimate
    with the scenario source's nominal parameters and no noise, linearises
    the model along it, and computes the gains :math:`K_t` of
    :func:`lqr_gains`; every candidate's scenarios then run under
    :math:`u_t = \mathrm{clip}(\eta_t + K_t (x_t - \bar x_t) + w_t)` around
    the candidate's own nominal :math:`\bar x` (see :mod:`rs3kit.feedback`).

    Parameters
    ----------
    state_weights : array_like of shape (nx,) or (nx, nx), optional
        :math:`Q` of the feedback's LQR (a diagonal or a matrix). By default
        the cost's own ``Q`` when it is a
        :class:`~rs3kit.costs.QuadraticCost` (or wraps one, as
        :class:`~rs3kit.costs.ConstrainedCost` does).
    control_weights : array_like of shape (nu,) or (nu, nu), optional
        :math:`R`, positive definite (the cost's ``R`` by default).
    terminal_weights : array_like of shape (nx,) or (nx, nx), optional
        :math:`Q_f` (the cost's ``Qf`` by default, else ``state_weights``).

    Notes
    -----
    When it helps: uncertainty that accumulates over the horizon (uncertain
    parameters, drift, control noise) on a task whose risk lives in the tail
    of the trajectories (obstacles, walls, limits). There the open-loop
    scenarios' spread grows with the horizon and makes a CVaR plan hedge
    against deviations the re-planned loop corrects anyway. When it does not:
    where the spread is fixed at the start (an uncertain initial state with
    little dynamics), where the feedback cannot act (controls on their bounds
    throughout), or with a long horizon of a strongly nonlinear model, whose
    linearisation along the nominal holds near it only. It costs one extra
    rollout per candidate (the nominal, ``1 / M`` of the work) and one
    linearisation and Riccati recursion per solve.

    Examples
    --------
    >>> from rs3kit.costs import QuadraticCost
    >>> from rs3kit.systems import Pendulum
    >>> lqr = AncillaryLQR()
    >>> q, r, qf = lqr.weights(Pendulum(), QuadraticCost([1.0, 0.1], [0.1], [0.0, 0.0]))
    >>> r.tolist()
    [[0.1]]
    """

    state_weights: ArrayLike | None = None
    control_weights: ArrayLike | None = None
    terminal_weights: ArrayLike | None = None

    def weights(self, dynamics: Dynamics, cost: Cost) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The LQR's weights for a model and a cost.

        Parameters
        ----------
        dynamics : Dynamics
            The model (its dimensions).
        cost : Cost
            The controller's cost (its quadratic weights are the defaults).

        Returns
        -------
        q : ndarray of shape (nx, nx)
            The state weight.
        r : ndarray of shape (nu, nu)
            The control weight.
        qf : ndarray of shape (nx, nx)
            The terminal weight.

        Raises
        ------
        ValueError
            If a weight is missing and the cost is not quadratic, or a weight
            is not symmetric.
        ShapeError
            If a weight has the wrong size.
        """
        nx, nu = dynamics.nx, dynamics.nu
        found = _quadratic_weights(cost)
        if (self.state_weights is None or self.control_weights is None) and found is None:
            message = (
                f"AncillaryLQR needs state_weights and control_weights: the cost "
                f"{type(cost).__name__} is not a QuadraticCost whose Q and R it could use"
            )
            raise ValueError(message)
        q = _weights(found[0] if self.state_weights is None else self.state_weights, "Q", nx)  # type: ignore[index]
        r = _weights(found[1] if self.control_weights is None else self.control_weights, "R", nu)  # type: ignore[index]
        if self.terminal_weights is not None:
            qf = _weights(self.terminal_weights, "Qf", nx)
        elif found is not None and self.state_weights is None:
            qf = _weights(found[2], "Qf", nx)
        else:
            qf = q
        return q, r, qf

    def tube(
        self,
        dynamics: Dynamics,
        weights: tuple[FloatArray, FloatArray, FloatArray],
        states: ArrayLike,
        controls: ArrayLike,
        params: ArrayLike,
    ) -> Tube:
        """The tube of one solve: the gains along a nominal trajectory.

        Parameters
        ----------
        dynamics : Dynamics
            The model.
        weights : tuple of ndarray
            ``(Q, R, Qf)`` from :meth:`weights`.
        states : array_like of shape (T + 1, nx)
            The plan's nominal states (the first is the tube's ``x0``).
        controls : array_like of shape (T, nu)
            The controls applied along it.
        params : array_like of shape (n_params,)
            The nominal parameters.

        Returns
        -------
        Tube
            Gains ``(T, nu, nx)``, ``x0`` and ``params``.
        """
        x = as_array(states, "states", ndim=2, shape=(None, dynamics.nx))
        u = as_array(controls, "controls", ndim=2, shape=(x.shape[0] - 1, dynamics.nu))
        p = as_array(params, "params", ndim=1, shape=(dynamics.n_params,), min_size=0)
        a, b = dynamics.jacobians(x[:-1], u, p)
        return Tube(lqr_gains(a, b, *weights), x[0], p)
