"""Contract check for :class:`~rs3kit.dynamics.Dynamics` models."""

from __future__ import annotations

import numpy as np

from rs3kit._validation import check_rng
from rs3kit.dynamics.base import Dynamics
from rs3kit.dynamics.symbolic import SymbolicDynamics
from rs3kit.testing.contracts import _rejects, _require

__all__ = ["check_dynamics"]


def _controls(dynamics: Dynamics, rng: np.random.Generator, size: int) -> np.ndarray:
    """Controls inside the bounds (standard normal on unbounded sides)."""
    lower = np.where(np.isfinite(dynamics.control_lower), dynamics.control_lower, -1.0)
    upper = np.where(np.isfinite(dynamics.control_upper), dynamics.control_upper, 1.0)
    return rng.uniform(lower, upper, size=(size, dynamics.nu))


def check_dynamics(dynamics: Dynamics, *, rng: np.random.Generator) -> None:
    """Check a model against the :class:`~rs3kit.dynamics.Dynamics` contract.

    Checks names and nominal parameters; that :meth:`~Dynamics.step` maps
    ``(nx,)``, ``(B, nx)`` and ``(2, 3, nx)`` inputs to states of the same
    leading shape, broadcasting controls and parameters; that a batch equals
    its samples stepped one by one; determinism; that controls beyond the
    bounds act like the bounds (both sides); that the inputs are not modified; and that
    bad shapes and NaN are rejected; that the states of its rollout
    (:func:`~rs3kit.compile.compile_rollout`: fused for a symbolic model,
    stepped for a numeric one) are the iterated step. For a
    :class:`~rs3kit.dynamics.SymbolicDynamics` it also checks that the
    compiled step agrees with the numpy backend (``rtol=1e-9``).

    Parameters
    ----------
    dynamics : Dynamics
        The model to check.
    rng : numpy.random.Generator
        Draws the test states and controls.

    Raises
    ------
    AssertionError
        If a property fails; the message says which.
    """
    check_rng(rng)
    nx, nu, n_params = dynamics.nx, dynamics.nu, dynamics.n_params
    _require(len(dynamics.state_names) == nx, dynamics, "nx does not match state_names")
    _require(
        dynamics.nominal_parameters.shape == (n_params,),
        dynamics,
        "nominal_parameters is not (n_params,)",
    )
    _require(
        bool(np.isfinite(dynamics.nominal_parameters).all()),
        dynamics,
        "nominal parameters are not finite",
    )
    batch = 16
    x = 0.5 * rng.normal(size=(batch, nx))
    u = _controls(dynamics, rng, batch)
    p = np.tile(dynamics.nominal_parameters, (batch, 1))
    x_copy, u_copy = x.copy(), u.copy()
    stepped = dynamics.step(x, u, p)
    _require(stepped.shape == (batch, nx), dynamics, f"step of (B, nx) gave {stepped.shape}")
    _require(bool(np.isfinite(stepped).all()), dynamics, "step gave non-finite states")
    _require(
        bool(np.array_equal(dynamics.step(x, u, p), stepped)), dynamics, "step is not deterministic"
    )
    _require(
        bool(np.array_equal(x, x_copy) and np.array_equal(u, u_copy)),
        dynamics,
        "step modified its input",
    )
    single = np.stack([dynamics.step(x[i], u[i], p[i]) for i in range(batch)])
    _require(
        bool(np.allclose(single, stepped, rtol=1e-12, atol=1e-12)),
        dynamics,
        "a batch differs from its samples stepped one by one",
    )
    _require(
        bool(np.allclose(dynamics.step(x, u), stepped, rtol=1e-12, atol=1e-12)),
        dynamics,
        "params=None is not the nominal parameters",
    )
    broadcast = dynamics.step(x.reshape(2, 8, nx)[:, None], u[0], dynamics.nominal_parameters)
    _require(broadcast.shape == (2, 1, 8, nx), dynamics, f"broadcasting gave {broadcast.shape}")
    for bound in (dynamics.control_lower, dynamics.control_upper):
        finite = np.isfinite(bound)
        if finite.any():
            at = np.where(finite, bound, u[0])
            beyond = np.where(finite, bound + np.sign(bound - u[0]) * 5.0, u[0])
            _require(
                bool(
                    np.array_equal(
                        dynamics.step(x, np.broadcast_to(beyond, (batch, nu)), p),
                        dynamics.step(x, np.broadcast_to(at, (batch, nu)), p),
                    )
                ),
                dynamics,
                "a control beyond a bound acts differently from the bound",
            )
    _rejects(
        dynamics,
        lambda value: dynamics.step(value, u, p),
        np.ones((batch, nx + 1)),
        "states of the wrong width",
    )
    _rejects(
        dynamics,
        lambda value: dynamics.step(x, value, p),
        np.ones((batch, nu + 1)),
        "controls of the wrong width",
    )
    _rejects(
        dynamics,
        lambda value: dynamics.step(x, u, value),
        np.ones((batch, n_params + 1)),
        "parameters of the wrong width",
    )
    bad = x.copy()
    bad[0, 0] = np.nan
    _rejects(dynamics, lambda value: dynamics.step(value, u, p), bad, "NaN states")
    clipped = np.clip(u, dynamics.control_lower, dynamics.control_upper)
    if isinstance(dynamics, SymbolicDynamics):
        from rs3kit.compile import compile_step

        reference = compile_step(dynamics, backend="numpy")(x, clipped, p)
        _require(
            bool(np.allclose(stepped, reference, rtol=1e-9, atol=1e-12)),
            dynamics,
            "the compiled step differs from the numpy backend",
        )
    _check_rollout(dynamics, x, clipped, p)


def _check_rollout(dynamics: Dynamics, x: np.ndarray, clipped: np.ndarray, p: np.ndarray) -> None:
    """The model's rollout (fused or stepped) follows its iterated step."""
    from rs3kit.compile import compile_rollout
    from rs3kit.costs import QuadraticCost

    horizon = 3
    cost = QuadraticCost(np.ones(dynamics.nx), np.ones(dynamics.nu), np.zeros(dynamics.nx))
    rollout = compile_rollout(dynamics, cost, horizon)
    controls = np.repeat(clipped[:2, None, :], horizon, axis=1)
    result = rollout.trajectories(x[:4], p[:4], controls)
    state = np.broadcast_to(x[:4], (2, 4, dynamics.nx))
    for t in range(horizon):
        state = dynamics.step(state, controls[:, None, t], p[:4])
        _require(
            bool(np.allclose(result.states[:, :, t + 1], state, rtol=1e-9, atol=1e-12)),
            dynamics,
            "a rollout's states are not the iterated step",
        )
