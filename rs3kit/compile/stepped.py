"""The stepped rollout: any model, cost and policy, one batched call of each per time step.

A neural network cannot be compiled into the fused kernel, and neither can a
model or cost written in numpy. Here each time step evaluates the policy
once on all ``N x M`` states (``act_batch``: numpy, torch, ...), adds the
noise and clips (``clip(u + w)``, or ``clip(u) + w`` for unclipped noise),
adds the stage cost (``Cost._running`` on all rows) and
advances the model (``Dynamics._step`` on all rows; a symbolic model through
its compiled step kernel), so the loop in Python runs over time steps only.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import check_finite, check_noise_model, real_array
from rs3kit.compile.protocol import Tube
from rs3kit.compile.rollout import BatchedRollout, CompiledStep, scenario_inputs
from rs3kit.costs.base import Cost
from rs3kit.dynamics.base import Dynamics
from rs3kit.exceptions import ShapeError
from rs3kit.policies.base import Policy

__all__ = ["SteppedRollout"]

FloatArray = NDArray[np.float64]
StepFunction = Callable[[FloatArray, FloatArray, FloatArray], FloatArray]


class SteppedRollout(BatchedRollout):
    """A batched rollout that steps the policy, the cost and the model in Python.

    Made by :func:`~rs3kit.compile.compile_rollout` for a numeric model, a
    numeric cost or a numeric policy; a :class:`~rs3kit.compile.Rollout`
    with the same results as the fused :class:`~rs3kit.compile.CompiledRollout`
    (to rounding) where both apply. Per time step it makes one call of the
    policy's :meth:`~rs3kit.policies.Policy.act_batch` on the ``(N, M,
    nx)`` states, one of the cost's ``_running`` and one of the model's
    step on the ``N M`` rows. Trajectories that diverge carry non-finite
    states to the end (numpy warnings are silenced) and cost ``+inf``; a
    numeric ``_step`` must accept such rows.

    Parameters
    ----------
    dynamics : Dynamics
        The model.
    cost : Cost
        The trajectory cost (evaluated through its numeric ``_running`` and
        ``_terminal``).
    horizon : int
        The number of steps ``T`` (the policy's horizon).
    policy : Policy
        The control law.
    step : CompiledStep, optional
        The model's compiled one-step map without the clip (for a symbolic
        model: ``compile_step(model, clip=False)``); ``None`` steps through
        ``dynamics._step``.
    noise_model : {"clipped", "unclipped"}, default "clipped"
        The applied control: ``clip(pi(x, eta_t) + w)`` or
        ``clip(pi(x, eta_t)) + w``.
    """

    def __init__(
        self,
        dynamics: Dynamics,
        cost: Cost,
        horizon: int,
        policy: Policy,
        step: CompiledStep | None = None,
        *,
        noise_model: str = "clipped",
    ) -> None:
        self.noise_model = check_noise_model(noise_model)
        self.dynamics = dynamics
        self.cost = cost
        self.horizon = horizon
        self.policy = policy
        self.nx, self.nu = dynamics.nx, dynamics.nu
        self.block = policy.block_size
        self.backend = "numeric" if step is None else step.backend
        self._advance: StepFunction = dynamics._step if step is None else step.apply

    def _inputs(
        self, x0: ArrayLike, params: ArrayLike | None, blocks: ArrayLike, noise: ArrayLike | None
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
        """Validate the inputs, without copying broadcast policy parameters."""
        array = real_array(blocks, "blocks")
        if array.ndim != 3 or array.shape[1:] != (self.horizon, self.block):
            message = f"blocks must have shape (N, {self.horizon}, {self.block}), got {array.shape}"
            raise ShapeError(message)
        # A policy that is not time-indexed passes one block broadcast over
        # the steps (stride 0): check that block once, and keep the view.
        check_finite(array[:, :1] if array.strides[1] == 0 else array, "blocks")
        x0_c, params_c, noise_c = scenario_inputs(
            self.dynamics, self.horizon, array.shape[0], x0, params, noise
        )
        return x0_c, params_c, array, noise_c

    def _run(
        self,
        x0: ArrayLike,
        params: ArrayLike | None,
        blocks: ArrayLike,
        noise: ArrayLike | None,
        *,
        record: bool,
        tube: Tube | None = None,
    ) -> tuple[FloatArray, FloatArray | None, FloatArray | None, FloatArray]:
        """Step the policy, the noise, the clip, the cost and the model through the horizon."""
        tube = self._checked_tube(tube)
        x0_c, params_c, blocks_c, noise_c = self._inputs(x0, params, blocks, noise)
        nominal = None if tube is None else self.nominal_states(blocks_c, tube)
        d, policy = self.dynamics, self.policy
        n, horizon = blocks_c.shape[:2]
        m = x0_c.shape[0]
        rows = n * m
        x = np.repeat(x0_c[None], n, axis=0)  # (N, M, nx)
        p = np.ascontiguousarray(
            np.broadcast_to(params_c, (n, m, d.n_params)).reshape(rows, d.n_params)
        )
        lower, upper = d.control_lower, d.control_upper
        unclipped = self.noise_model == "unclipped"
        total = np.zeros(rows)
        n_c = self.n_constraints
        worst = np.full((rows, n_c), -np.inf)
        states = np.empty((n, m, horizon + 1, d.nx)) if record else None
        applied_all = np.empty((n, m, horizon, d.nu)) if record else None
        if states is not None:
            states[:, :, 0] = x
        with np.errstate(all="ignore"):
            for t in range(horizon):
                law = policy.act_batch(x, blocks_c[:, t])
                planned = self._checked(law, (n, m, d.nu), policy, "act_batch")
                if tube is not None and nominal is not None:
                    deviation = x - nominal[:, None, t]  # (N, M, nx)
                    planned = planned + deviation @ tube.gains[t].T
                if noise_c is None:
                    applied = np.clip(planned, lower, upper)
                else:
                    w = noise_c[:, t] if noise_c.ndim == 3 else noise_c[:, :, t]
                    if unclipped:
                        applied = np.clip(planned, lower, upper) + w
                    else:
                        applied = np.clip(planned + w, lower, upper)
                applied = applied.reshape(rows, d.nu)
                flat = x.reshape(rows, d.nx)
                running = self.cost._running(flat, applied)
                total += self._checked(running, (rows,), self.cost, "_running")
                moved = self._advance(flat, applied, p)
                x = self._checked(moved, (rows, d.nx), d, "_step").reshape(n, m, d.nx)
                if n_c:
                    limits = self.cost._constraints(x.reshape(rows, d.nx), applied)
                    limits = self._checked(limits, (rows, n_c), self.cost, "_constraints")
                    worst = np.where(limits > worst, limits, worst)
                if states is not None and applied_all is not None:
                    states[:, :, t + 1] = x
                    applied_all[:, :, t] = applied.reshape(n, m, d.nu)
            flat = x.reshape(rows, d.nx)
            total += self._checked(self.cost._terminal(flat), (rows,), self.cost, "_terminal")
        diverged = ~np.isfinite(total) | ~np.isfinite(flat).all(axis=1)
        costs = np.where(diverged, np.inf, total).reshape(n, m)
        violations = np.where(diverged[:, None], np.inf, worst).reshape(n, m, n_c)
        return costs, states, applied_all, violations

    @staticmethod
    def _checked(value: ArrayLike, shape: tuple[int, ...], owner: object, what: str) -> FloatArray:
        """``value`` as float64 of ``shape``, or a :class:`ShapeError` naming ``owner.what``."""
        array = real_array(value, f"{type(owner).__name__}.{what}")
        if array.shape != shape:
            message = (
                f"{type(owner).__name__}.{what} returned shape {array.shape} in the stepped "
                f"rollout, expected {shape}"
            )
            raise ShapeError(message)
        return array

    def __repr__(self) -> str:
        """Summarise the rollout."""
        return f"SteppedRollout({self.dynamics!r}, horizon={self.horizon}, policy={self.policy!r})"
