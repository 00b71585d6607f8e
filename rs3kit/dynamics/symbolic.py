"""Models written as CasADi expressions, discretised symbolically."""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import check_positive_int
from rs3kit.dynamics.base import Dynamics
from rs3kit.exceptions import ShapeError

__all__ = ["INTEGRATORS", "SymbolicDynamics"]

FloatArray = NDArray[np.float64]

Integrator = Literal["euler", "semi_implicit_euler", "rk4"]
#: The discretisations of a continuous-time model.
INTEGRATORS: tuple[str, ...] = ("euler", "semi_implicit_euler", "rk4")


class SymbolicDynamics(Dynamics):
    r"""A model whose equations are CasADi SX expressions.

    Write :meth:`equations`: given symbolic column vectors ``x`` (nx),
    ``u`` (nu) and ``p`` (n_params), return the continuous-time right-hand
    side :math:`\dot x = f(x, u, p)` (``time="continuous"``) or the next
    state :math:`x_{t+1} = F(x_t, u_t, p)` (``time="discrete"``) as an SX
    column of ``nx`` entries. The base class discretises a continuous model
    with the chosen integrator and ``substeps`` equal sub-steps of
    ``dt / substeps``; :func:`rs3kit.compile.compile_rollout` turns the
    result into a batched kernel, and :meth:`step` runs it on arrays.
    Because the parameters are symbolic inputs, every scenario of a rollout
    can carry its own parameter vector.

    Parameters
    ----------
    state_names : sequence of str
        One name per state; ``nx = len(state_names)``.
    control_names : sequence of str
        One name per control; ``nu = len(control_names)``.
    parameters : mapping of str to float
        Parameter names and nominal values, in the order of ``p``.
    dt : float
        The time step, ``> 0``.
    control_lower, control_upper : array_like of shape (nu,), optional
        Box bounds of the applied control (unbounded by default).
    uncertain : sequence of str, optional
        The parameters that are uncertain (estimated in the paper's
        experiments).
    time : {"continuous", "discrete"}, default "continuous"
        What :meth:`equations` returns.
    integrator : {"euler", "semi_implicit_euler", "rk4"}, default "rk4"
        The discretisation of a continuous model: explicit Euler,
        semi-implicit (symplectic) Euler, or classical 4th-order Runge-Kutta.
    substeps : int, default 1
        Integrator steps per ``dt``.
    velocity_states : sequence of int, optional
        For ``"semi_implicit_euler"``: the states updated first (velocities);
        the others (positions) are then updated with the new velocities.
    angle_states : sequence of int, optional
        States that are angles. This is a record for your own code: a cost
        or a policy wraps only the states named in its own ``angles=``
        (:class:`~rs3kit.costs.QuadraticCost`,
        :class:`~rs3kit.policies.LinearFeedbackPolicy`), for instance
        ``QuadraticCost(q, r, target, angles=model.angle_states)``.

    Notes
    -----
    Semi-implicit Euler updates the velocity states
    :math:`v' = v + h f_v(q, v, u)`, then the others
    :math:`q' = q + h f_q(q, v', u)`. The equations may use any CasADi
    operation that :mod:`rs3kit.compile` translates (arithmetic, ``sin``,
    ``cos``, ``tan``, ``exp``, ``log``, ``sqrt``, powers, ``fmin``/``fmax``,
    ``fabs``, ``floor``, ``atan2``, ``tanh``, comparisons, ``if_else``).

    Examples
    --------
    A damped pendulum, :math:`\ddot\theta = -(g/l)\sin\theta - c\dot\theta + u`:

    >>> import casadi as ca
    >>> import numpy as np
    >>> from rs3kit.dynamics import SymbolicDynamics
    >>> class DampedPendulum(SymbolicDynamics):
    ...     def __init__(self):
    ...         super().__init__(
    ...             state_names=("theta", "theta_dot"),
    ...             control_names=("torque",),
    ...             parameters={"g": 9.81, "l": 1.0, "c": 0.1},
    ...             dt=0.05,
    ...         )
    ...     def equations(self, x, u, p):
    ...         g, l, c = ca.vertsplit(p)
    ...         return ca.vertcat(x[1], -g / l * ca.sin(x[0]) - c * x[1] + u[0])
    >>> model = DampedPendulum()
    >>> model.step(np.zeros((4, 2)), np.ones((4, 1))).shape
    (4, 2)
    """

    def __init__(
        self,
        *,
        state_names: Sequence[str],
        control_names: Sequence[str],
        parameters: Mapping[str, float],
        dt: float,
        control_lower: ArrayLike | None = None,
        control_upper: ArrayLike | None = None,
        uncertain: Sequence[str] = (),
        time: Literal["continuous", "discrete"] = "continuous",
        integrator: Integrator = "rk4",
        substeps: int = 1,
        velocity_states: Sequence[int] = (),
        angle_states: Sequence[int] = (),
    ) -> None:
        super().__init__(
            state_names=state_names,
            control_names=control_names,
            parameters=parameters,
            dt=dt,
            control_lower=control_lower,
            control_upper=control_upper,
            uncertain=uncertain,
        )
        if time not in ("continuous", "discrete"):
            message = f"time must be 'continuous' or 'discrete', got {time!r}"
            raise ValueError(message)
        if integrator not in INTEGRATORS:
            message = f"integrator must be one of {INTEGRATORS}, got {integrator!r}"
            raise ValueError(message)
        self.time = time
        self.integrator = integrator
        self.substeps = check_positive_int(substeps, "substeps")
        self.velocity_states = self._indices(velocity_states, "velocity_states")
        self.angle_states = self._indices(angle_states, "angle_states")
        if (
            time == "continuous"
            and integrator == "semi_implicit_euler"
            and not self.velocity_states
        ):
            message = "semi_implicit_euler needs velocity_states (the states updated first)"
            raise ValueError(message)
        self._step_kernel: Any = None
        self._jacobian_function: Any = None
        self._jacobian_maps: dict[int, Any] = {}

    def _indices(self, indices: Sequence[int], name: str) -> tuple[int, ...]:
        """Validate distinct state indices.

        Parameters
        ----------
        indices : sequence of int
            Indices into the state vector.
        name : str
            The argument's name, for error messages.

        Returns
        -------
        tuple of int
            The indices.
        """
        result = tuple(int(i) for i in indices)
        if len(set(result)) != len(result) or any(not 0 <= i < self.nx for i in result):
            message = f"{name} must be distinct indices in [0, {self.nx}), got {indices}"
            raise ValueError(message)
        return result

    @abstractmethod
    def equations(self, x: ca.SX, u: ca.SX, p: ca.SX) -> ca.SX:
        """The model: ``xdot = f(x, u, p)`` or ``x_next = F(x, u, p)``.

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic state.
        u : casadi.SX of shape (nu, 1)
            Symbolic (already clipped) control.
        p : casadi.SX of shape (n_params, 1)
            Symbolic parameters, in the order of ``parameter_names``.

        Returns
        -------
        casadi.SX of shape (nx, 1)
            The right-hand side (continuous time) or the next state
            (discrete time).
        """

    def _equations_checked(self, x: ca.SX, u: ca.SX, p: ca.SX) -> ca.SX:
        """Call :meth:`equations` and check the result's shape.

        Parameters
        ----------
        x, u, p : casadi.SX
            Symbolic state, control and parameters.

        Returns
        -------
        casadi.SX of shape (nx, 1)
            The equations' value.
        """
        value = self.equations(x, u, p)
        if isinstance(value, (list, tuple)):  # one expression per state
            value = ca.vertcat(*value)
        if not isinstance(value, ca.SX):
            try:
                value = ca.SX(value)
            except NotImplementedError as error:
                message = (
                    f"{type(self).__name__}.equations must return a casadi SX column (or a "
                    f"list of {self.nx} SX expressions), got {type(value).__name__}"
                )
                raise TypeError(message) from error
        if value.shape != (self.nx, 1):
            message = (
                f"{type(self).__name__}.equations must return an SX column of "
                f"{self.nx} entries, got shape {value.shape}"
            )
            raise ShapeError(message)
        return value

    def symbolic_step(self, x: ca.SX, u: ca.SX, p: ca.SX) -> ca.SX:
        """The discretised map ``x_next = F(x, u, p)`` as SX (no control clipping).

        Parameters
        ----------
        x : casadi.SX of shape (nx, 1)
            Symbolic state.
        u : casadi.SX of shape (nu, 1)
            Symbolic control, applied as given.
        p : casadi.SX of shape (n_params, 1)
            Symbolic parameters.

        Returns
        -------
        casadi.SX of shape (nx, 1)
            The next state after ``dt``.
        """
        if self.time == "discrete":
            return self._equations_checked(x, u, p)
        h = self.dt / self.substeps
        state = x
        for _ in range(self.substeps):
            state = self._integrate(state, u, p, h)
        return state

    def _integrate(self, x: ca.SX, u: ca.SX, p: ca.SX, h: float) -> ca.SX:
        """One integrator step of length ``h``.

        Parameters
        ----------
        x, u, p : casadi.SX
            Symbolic state, control and parameters.
        h : float
            The step length.

        Returns
        -------
        casadi.SX of shape (nx, 1)
            The state after ``h``.
        """
        f = self._equations_checked
        if self.integrator == "euler":
            return x + h * f(x, u, p)
        if self.integrator == "rk4":
            k1 = f(x, u, p)
            k2 = f(x + h / 2 * k1, u, p)
            k3 = f(x + h / 2 * k2, u, p)
            k4 = f(x + h * k3, u, p)
            return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        velocities = list(self.velocity_states)
        positions = [i for i in range(self.nx) if i not in self.velocity_states]
        rates = f(x, u, p)
        new = ca.SX(x)
        for i in velocities:
            new[i] = x[i] + h * rates[i]
        if positions:
            rates_new = f(new, u, p)
            for i in positions:
                new[i] = x[i] + h * rates_new[i]
        return new

    def _jacobians(
        self, x: FloatArray, u: FloatArray, params: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The exact Jacobians of the unclipped step, by CasADi (see :meth:`Dynamics.jacobians`)."""
        if self._jacobian_function is None:
            xs = ca.SX.sym("x", self.nx)
            us = ca.SX.sym("u", self.nu)
            ps = ca.SX.sym("p", self.n_params)
            step = self.symbolic_step(xs, us, ps)
            self._jacobian_function = ca.Function(
                "jacobians", [xs, us, ps], [ca.jacobian(step, xs), ca.jacobian(step, us)]
            )
        size = x.shape[0]
        mapped = self._jacobian_maps.get(size)
        if mapped is None:  # one map per batch size (a solve's is the horizon): built once
            mapped = self._jacobian_maps[size] = self._jacobian_function.map(size)
        a, b = mapped(x.T, u.T, params.T)  # (nx, nx B) and (nx, nu B), one block per row
        a_rows = np.array(a).reshape(self.nx, size, self.nx).transpose(1, 0, 2)
        b_rows = np.array(b).reshape(self.nx, size, self.nu).transpose(1, 0, 2)
        return np.ascontiguousarray(a_rows), np.ascontiguousarray(b_rows)

    def _step(self, x: FloatArray, u: FloatArray, params: FloatArray) -> FloatArray:
        """Run the compiled one-step kernel (see :class:`Dynamics`)."""
        if self._step_kernel is None:
            from rs3kit.compile import compile_step  # compile imports dynamics

            self._step_kernel = compile_step(self, clip=False)  # step() clipped
        return self._step_kernel(x, u, params)
