"""Rollouts that step the policy in Python: for control laws with no symbolic form.

A neural network cannot be compiled into the fused rollout kernel. Here each
time step evaluates the policy once on all ``N x M`` states (batched, e.g. in
torch), adds the noise, clips, advances the model with the compiled step
kernel and adds the stage cost (a small numpy program), so the loop in Python
runs over time steps only.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import check_finite
from rs3kit.compile.graph import Program
from rs3kit.compile.numpy_backend import evaluate
from rs3kit.compile.rollout import CompiledRollout, CompiledStep, scenario_inputs
from rs3kit.costs.base import Cost
from rs3kit.dynamics.symbolic import SymbolicDynamics
from rs3kit.exceptions import ShapeError
from rs3kit.policies.base import Policy

__all__ = ["SteppedRollout"]

FloatArray = NDArray[np.float64]


class SteppedRollout(CompiledRollout):
    """A batched rollout that evaluates the policy step by step (made by ``compile_rollout``).

    Same interface and results as :class:`~rs3kit.compile.CompiledRollout`
    (costs ``(N, M)``, :meth:`trajectories`); the policy's
    :meth:`~rs3kit.policies.Policy.act_batch` runs once per time step on all
    ``N x M`` states and the model runs through the compiled step kernel.

    Parameters
    ----------
    dynamics : SymbolicDynamics
        The model.
    cost : Cost
        The trajectory cost.
    horizon : int
        The number of steps ``T``.
    policy : Policy
        The control law.
    step : CompiledStep
        The model's compiled one-step map.
    num_threads : int or None
        Unused (the step kernel picks its threads); kept for the interface.
    """

    def __init__(
        self,
        dynamics: SymbolicDynamics,
        cost: Cost,
        horizon: int,
        policy: Policy,
        step: CompiledStep,
        num_threads: int | None = None,
    ) -> None:
        x, u = ca.SX.sym("x", dynamics.nx), ca.SX.sym("u", dynamics.nu)
        running = Program.from_function(ca.Function("running", [x, u], [cost.running(x, u)]))
        terminal = Program.from_function(ca.Function("terminal", [x], [cost.terminal(x)]))
        super().__init__(
            dynamics, cost, horizon, step.backend, running, terminal, None, num_threads, policy
        )
        self._step_kernel = step

    def _inputs(
        self, x0: ArrayLike, params: ArrayLike | None, controls: ArrayLike, noise: ArrayLike | None
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
        """Validate as the fused rollout does, without copying broadcast parameters."""
        array = np.asarray(controls, dtype=np.float64)
        if array.ndim != 3 or array.shape[1:] != (self.horizon, self.block):
            message = (
                f"controls must have shape (N, {self.horizon}, {self.block}), got {array.shape}"
            )
            raise ShapeError(message)
        # A policy that is not time-indexed passes one block broadcast over
        # the steps (stride 0): check that block once, and keep the view.
        check_finite(array[:, :1] if array.strides[1] == 0 else array, "controls")
        x0_c, params_c, noise_c = scenario_inputs(
            self.dynamics, self.horizon, array.shape[0], x0, params, noise
        )
        return x0_c, params_c, array, noise_c

    def _run(
        self,
        x0: ArrayLike,
        params: ArrayLike | None,
        controls: ArrayLike,
        noise: ArrayLike | None,
        *,
        record: bool,
    ) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
        """Step the policy, the noise, the clip, the model and the cost through the horizon."""
        x0_c, params_c, controls_c, noise_c = self._inputs(x0, params, controls, noise)
        d = self.dynamics
        policy = self.policy
        if policy is None:  # pragma: no cover - compile_rollout always gives one
            message = "a stepped rollout needs a policy"
            raise RuntimeError(message)
        n, horizon = controls_c.shape[:2]
        m = x0_c.shape[0]
        x = np.repeat(x0_c[None], n, axis=0)  # (N, M, nx)
        p = np.broadcast_to(params_c, (n, m, d.n_params)).reshape(n * m, d.n_params)
        total = np.zeros(n * m)
        states = np.empty((n, m, horizon + 1, d.nx)) if record else None
        applied_all = np.empty((n, m, horizon, d.nu)) if record else None
        if states is not None:
            states[:, :, 0] = x
        alive = np.ones(n * m, dtype=bool)
        for t in range(horizon):
            planned = np.asarray(policy.act_batch(x, controls_c[:, t]), dtype=np.float64)
            if noise_c is not None:
                planned = planned + (noise_c[None, :, t] if noise_c.ndim == 3 else noise_c[:, :, t])
            applied = np.clip(planned, d.control_lower, d.control_upper).reshape(n * m, d.nu)
            flat = x.reshape(n * m, d.nx)
            with np.errstate(all="ignore"):
                total = total + evaluate(self._stage, [flat, applied])[0][0][:, 0]
            alive &= np.isfinite(flat).all(axis=1) & np.isfinite(applied).all(axis=1)
            # Diverged samples keep a finite placeholder so the kernel's input
            # check passes; their cost is already +inf-bound.
            safe = np.where(alive[:, None], flat, 0.0)
            safe_u = np.where(alive[:, None], applied, 0.0)
            moved = self._step_kernel(safe, safe_u, p)
            x = np.where(alive[:, None], moved, np.nan).reshape(n, m, d.nx)
            if states is not None and applied_all is not None:
                states[:, :, t + 1] = x
                applied_all[:, :, t] = applied.reshape(n, m, d.nu)
        flat = x.reshape(n * m, d.nx)
        with np.errstate(all="ignore"):
            total = total + evaluate(self._terminal, [np.nan_to_num(flat)])[0][0][:, 0]
        diverged = ~np.isfinite(total) | ~np.isfinite(flat).all(axis=1)
        costs = np.where(diverged, np.inf, total).reshape(n, m)
        return costs, states, applied_all

    def __repr__(self) -> str:
        """Summarise the rollout."""
        return f"SteppedRollout({self.dynamics!r}, horizon={self.horizon}, policy={self.policy!r})"
