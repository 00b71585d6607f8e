"""The :class:`Dynamics` contract."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite, check_real, real_array, returned_array
from rs3kit.exceptions import ShapeError

__all__ = ["Dynamics"]

FloatArray = NDArray[np.float64]


class Dynamics(ABC):
    r"""A discrete-time model :math:`x_{t+1} = F(x_t, u_t; p)` with named parameters.

    Parameters
    ----------
    state_names : sequence of str
        One name per state; ``nx = len(state_names)``.
    control_names : sequence of str
        One name per control; ``nu = len(control_names)``.
    parameters : mapping of str to float
        The model parameters by name, with their nominal values, in the order
        of the parameter vector ``p`` (``n_params = len(parameters)``).
    dt : float
        The time step in seconds, ``> 0``.
    control_lower, control_upper : array_like of shape (nu,), optional
        Box bounds of the applied control (``-inf`` / ``+inf`` by default);
        :meth:`step` clips to them, as do rollouts.
    uncertain : sequence of str, optional
        Names of the parameters that are uncertain in the paper's
        experiments (estimated by the particle filter), a subset of
        ``parameters``.

    Attributes
    ----------
    state_names, control_names, parameter_names : tuple of str
        The names, in the order of ``x``, ``u`` and ``p``.
    nominal_parameters : ndarray of shape (n_params,)
        The nominal parameter vector (read-only), e.g. for
        ``ControlNoise(std, params=model.nominal_parameters)``.
    control_lower, control_upper : ndarray of shape (nu,)
        The control bounds (read-only); ``np.tile(model.control_lower, T)``
        bounds an open-loop plan of ``T`` steps.
    dt : float
        The time step.
    uncertain_parameters : tuple of str
        The uncertain parameters' names.

    Notes
    -----
    The contract, checked by :func:`rs3kit.testing.check_dynamics`:

    - :meth:`step` maps ``x (..., nx)``, ``u (..., nu)`` and
      ``params (..., n_params)`` to ``(..., nx)``, broadcasting the leading
      axes, deterministically, without modifying its inputs;
    - the control is clipped to ``[control_lower, control_upper]`` before
      it acts;
    - the nominal parameters are finite.

    Subclasses implement :meth:`_step` on flattened, validated arrays (a
    *numeric* model: numpy, torch, anything that returns an array); the
    controller rolls it out with :class:`~rs3kit.compile.SteppedRollout`,
    one batched ``_step`` call over all ``N x M`` states per time step.
    Models written as CasADi expressions subclass
    :class:`~rs3kit.dynamics.SymbolicDynamics` instead, which implements
    :meth:`_step` with a compiled kernel and is fused with a symbolic cost
    and policy into one generated rollout kernel. Both kinds work with
    :func:`rs3kit.compile.compile_rollout` and :class:`~rs3kit.RS3Controller`.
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
    ) -> None:
        self.state_names = tuple(str(name) for name in state_names)
        self.control_names = tuple(str(name) for name in control_names)
        self.parameter_names = tuple(str(name) for name in parameters)
        if not self.state_names or not self.control_names:
            message = "a model needs at least one state and one control"
            raise ValueError(message)
        for kind, names in (
            ("state", self.state_names),
            ("control", self.control_names),
            ("parameter", self.parameter_names),
        ):
            if len(set(names)) != len(names):
                message = f"{kind} names must be unique, got {names}"
                raise ValueError(message)
        nominal = np.array(
            [check_real(value, f"parameters[{name!r}]") for name, value in parameters.items()],
            dtype=np.float64,
        )
        nominal.setflags(write=False)
        self.nominal_parameters = nominal
        dt = float(dt)
        if not (np.isfinite(dt) and dt > 0):
            message = f"dt must be positive and finite, got {dt!r}"
            raise ValueError(message)
        self.dt = dt
        lower = np.full(self.nu, -np.inf) if control_lower is None else control_lower
        upper = np.full(self.nu, np.inf) if control_upper is None else control_upper
        self.control_lower = as_array(lower, "control_lower", ndim=1, shape=(self.nu,)).copy()
        self.control_upper = as_array(upper, "control_upper", ndim=1, shape=(self.nu,)).copy()
        if np.isnan(self.control_lower).any() or np.isnan(self.control_upper).any():
            message = "control bounds must not be NaN"
            raise ValueError(message)
        if not (self.control_lower < self.control_upper).all():
            message = "control_lower must be below control_upper"
            raise ValueError(message)
        self.control_lower.setflags(write=False)
        self.control_upper.setflags(write=False)
        unknown = set(uncertain) - set(self.parameter_names)
        if unknown:
            message = f"uncertain parameters {sorted(unknown)} are not model parameters"
            raise ValueError(message)
        self.uncertain_parameters = tuple(uncertain)

    positive_parameters: tuple[str, ...] = ()
    """Parameters that must be positive (masses, lengths): :meth:`check_parameters`."""

    def check_parameters(self, params: ArrayLike, name: str = "params") -> FloatArray:
        """Check parameter rows: shape ``(..., n_params)``, finite, in their domains.

        Parameters
        ----------
        params : array_like of shape (..., n_params)
            Parameter values (one row per scenario, or a single row).
        name : str, default "params"
            The argument's name, used in error messages.

        Returns
        -------
        ndarray of shape (..., n_params)
            ``params`` as float64.

        Raises
        ------
        ShapeError
            If the last axis is not ``n_params``.
        ValueError
            If a value is not finite, or one of :attr:`positive_parameters`
            is not positive (the message names it).
        """
        array = self._last_axis(params, name, self.n_params)
        for parameter in self.positive_parameters:
            column = array[..., self.parameter_index(parameter)]
            if (column <= 0).any():
                message = (
                    f"{name}: the parameter {parameter!r} must be positive, "
                    f"got {float(column.min())!r}"
                )
                raise ValueError(message)
        return array

    @property
    def nx(self) -> int:
        """Number of states."""
        return len(self.state_names)

    @property
    def nu(self) -> int:
        """Number of controls."""
        return len(self.control_names)

    @property
    def n_params(self) -> int:
        """Number of model parameters."""
        return len(self.parameter_names)

    def parameter_index(self, name: str) -> int:
        """Position of a named parameter in the parameter vector.

        Parameters
        ----------
        name : str
            A parameter name.

        Returns
        -------
        int
            Its index in ``params[..., :]``.

        Raises
        ------
        KeyError
            If the model has no such parameter.
        """
        try:
            return self.parameter_names.index(name)
        except ValueError:
            message = (
                f"{type(self).__name__} has no parameter {name!r}; it has {self.parameter_names}"
            )
            raise KeyError(message) from None

    def step(
        self, x: ArrayLike, u: ArrayLike, params: ArrayLike | None = None, *, clip: bool = True
    ) -> FloatArray:
        """Advance states by one time step ``dt``.

        Parameters
        ----------
        x : array_like of shape (..., nx)
            States.
        u : array_like of shape (..., nu)
            Controls, clipped to the bounds before they act.
        params : array_like of shape (..., n_params), optional
            Model parameters per sample; the nominal ones by default.
        clip : bool, default True
            Clip ``u`` to the bounds. ``False`` applies it as given: a plant
            whose noise adds to the bounded control (``clip(u) + w``,
            the ``"unclipped"`` noise model of :func:`~rs3kit.sim.simulate`).

        Returns
        -------
        ndarray of shape (..., nx)
            The next states; the leading axes are those of the three inputs
            broadcast together.

        Raises
        ------
        ShapeError
            If a last axis has the wrong size or the leading axes do not
            broadcast, or :meth:`_step` returns another shape than
            ``(B, nx)`` (the message names both).
        ValueError
            If an input holds NaN or inf.
        """
        x_array = self._last_axis(x, "x", self.nx)
        u_array = self._last_axis(u, "u", self.nu)
        p_array = self._last_axis(
            self.nominal_parameters if params is None else params, "params", self.n_params
        )
        try:
            lead = np.broadcast_shapes(x_array.shape[:-1], u_array.shape[:-1], p_array.shape[:-1])
        except ValueError as error:
            message = (
                f"leading axes of x {x_array.shape}, u {u_array.shape} and params "
                f"{p_array.shape} do not broadcast"
            )
            raise ShapeError(message) from error
        size = int(np.prod(lead))

        def flat(array: FloatArray, width: int) -> FloatArray:
            return np.ascontiguousarray(np.broadcast_to(array, (*lead, width)).reshape(size, width))

        u_flat = flat(u_array, self.nu)
        if clip:
            u_flat = np.clip(u_flat, self.control_lower, self.control_upper)
        result = self._step(flat(x_array, self.nx), u_flat, flat(p_array, self.n_params))
        checked = returned_array(result, (size, self.nx), self, "_step", " in step")
        return checked.reshape(*lead, self.nx)

    @staticmethod
    def _last_axis(value: ArrayLike, name: str, width: int) -> FloatArray:
        """Validate an array whose last axis has ``width`` entries.

        Parameters
        ----------
        value : array_like of shape (..., width)
            The argument.
        name : str
            Its name, for error messages.
        width : int
            The required size of the last axis.

        Returns
        -------
        ndarray of shape (..., width)
            As float64.
        """
        array = real_array(value, name)
        if array.ndim == 0 or array.shape[-1] != width:
            message = f"{name} must have shape (..., {width}), got {array.shape}"
            raise ShapeError(message)
        check_finite(array, name)
        return array

    def jacobians(
        self, x: ArrayLike, u: ArrayLike, params: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray]:
        r"""The Jacobians of the step at a batch of points, ``A = dF/dx`` and ``B = dF/du``.

        The derivative of the unclipped step ``F(x, u, p)`` (the clip's kink
        is left out: a linearisation along a nominal trajectory whose
        controls lie on a bound still sees the actuator's effect). Used by
        closed-loop scenario prediction (:class:`~rs3kit.feedback.AncillaryLQR`).

        Parameters
        ----------
        x : array_like of shape (B, nx)
            States.
        u : array_like of shape (B, nu)
            Controls.
        params : array_like of shape (B, n_params) or (n_params,), optional
            Parameters per row, or one vector for all; the nominal ones by
            default.

        Returns
        -------
        A : ndarray of shape (B, nx, nx)
            :math:`\partial x_{t+1} / \partial x_t`.
        B : ndarray of shape (B, nx, nu)
            :math:`\partial x_{t+1} / \partial u_t`.

        Raises
        ------
        ShapeError
            If a shape is wrong, or :meth:`_jacobians` returns other shapes.
        ValueError
            If an input is not finite.

        Notes
        -----
        A symbolic model differentiates its CasADi expression exactly; a
        numeric one uses central differences of :meth:`_step` (relative step
        :math:`6 \cdot 10^{-6}`, error about :math:`10^{-10}` for a smooth
        model) unless it overrides :meth:`_jacobians` with its own.
        """
        x_array = as_array(x, "x", ndim=2, shape=(None, self.nx))
        size = x_array.shape[0]
        u_array = as_array(u, "u", ndim=2, shape=(size, self.nu))
        if params is None:
            params = self.nominal_parameters
        p_array = real_array(params, "params")
        if p_array.shape == (self.n_params,):
            p_array = np.broadcast_to(p_array, (size, self.n_params))
        if p_array.shape != (size, self.n_params):
            message = (
                f"params must have shape ({size}, {self.n_params}) or ({self.n_params},), "
                f"got {p_array.shape}"
            )
            raise ShapeError(message)
        for name, array in (("x", x_array), ("u", u_array), ("params", p_array)):
            check_finite(array, name)
        a, b = self._jacobians(
            np.ascontiguousarray(x_array),
            np.ascontiguousarray(u_array),
            np.ascontiguousarray(p_array),
        )
        a = returned_array(a, (size, self.nx, self.nx), self, "_jacobians", " (A)")
        b = returned_array(b, (size, self.nx, self.nu), self, "_jacobians", " (B)")
        return a, b

    def _jacobians(
        self, x: FloatArray, u: FloatArray, params: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Jacobians of ``_step`` at validated rows ``(B, nx), (B, nu), (B, n_params)``.

        The default: central differences of :meth:`_step`, all ``2 (nx +
        nu)`` perturbations of every row in one batched call. Override it
        with a model's own derivatives; return ``A (B, nx, nx)`` and
        ``B (B, nx, nu)``.
        """
        size, nx, nu = x.shape[0], self.nx, self.nu
        z = np.concatenate([x, u], axis=1)  # (B, nx + nu)
        width = nx + nu
        h = 6e-6 * np.maximum(1.0, np.abs(z))  # (B, nx + nu)
        offsets = np.eye(width)[:, None, :] * h[None]  # (nx + nu, B, nx + nu)
        points = np.concatenate([z[None] + offsets, z[None] - offsets])  # (2 (nx + nu), B, .)
        rows = points.reshape(-1, width)
        p = np.tile(params, (2 * width, 1))
        moved = returned_array(
            self._step(rows[:, :nx].copy(), rows[:, nx:].copy(), p),
            (rows.shape[0], nx),
            self,
            "_step",
            " in jacobians",
        ).reshape(2, width, size, nx)
        slopes = (moved[0] - moved[1]) / (2.0 * h.T[:, :, None])  # (nx + nu, B, nx)
        jacobian = np.transpose(slopes, (1, 2, 0))  # (B, nx, nx + nu)
        return np.ascontiguousarray(jacobian[:, :, :nx]), np.ascontiguousarray(jacobian[:, :, nx:])

    @abstractmethod
    def _step(self, x: FloatArray, u: FloatArray, params: FloatArray) -> FloatArray:
        """Advance flattened samples: ``(B, nx), (B, nu), (B, n_params) -> (B, nx)``.

        The controls are already clipped to the bounds (unless the caller
        asked for ``step(..., clip=False)`` or the noise is unclipped: then
        they may lie past them). Through :meth:`step`
        the inputs are validated and finite; a rollout passes the rows of
        diverged trajectories on as they are (non-finite), so return
        non-finite states for them rather than raising.
        """

    def __repr__(self) -> str:
        """Summarise the model."""
        return f"{type(self).__name__}(nx={self.nx}, nu={self.nu}, dt={self.dt})"
