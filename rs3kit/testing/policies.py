"""Contract check for :class:`~rs3kit.policies.Policy` subclasses."""

from __future__ import annotations

import casadi as ca
import numpy as np

from rs3kit._validation import check_rng
from rs3kit.policies.base import Policy
from rs3kit.policies.symbolic import SymbolicPolicy
from rs3kit.testing.contracts import _rejects, _require

__all__ = ["check_policy"]


def check_policy(
    policy: Policy, *, rng: np.random.Generator, scale: float = 1.0, rtol: float = 1e-9
) -> None:
    """Check a policy against the :class:`~rs3kit.policies.Policy` contract.

    For every policy, numeric or symbolic: the parameter layout (``dim``,
    ``block_size``, :meth:`blocks`); that :meth:`act_batch` on ``(N, M,
    nx)`` states returns finite ``(N, M, nu)`` controls without modifying
    its inputs, and that each candidate's controls depend on its own block
    only (a batch equals its candidates evaluated one by one); that
    :meth:`act` returns ``(nu,)`` controls, deterministically, equal to
    :meth:`act_batch` sample by sample (to ``rtol``); that bad shapes, NaN
    and out-of-range steps are rejected. For a
    :class:`~rs3kit.policies.SymbolicPolicy`, also that
    :meth:`symbolic_control` evaluated by CasADi equals :meth:`act`.

    Parameters
    ----------
    policy : Policy
        The policy to check.
    rng : numpy.random.Generator
        Draws the test states and parameters.
    scale : float, default 1.0
        Standard deviation of the random parameters (small for a network
        whose weights should stay near its initialisation).
    rtol : float, default 1e-9
        Tolerance between the batched, single and symbolic evaluations
        (loosen it for float32 networks).

    Raises
    ------
    AssertionError
        Naming the policy and what broke.
    """
    check_rng(rng)
    d, t_max = policy.dim, policy.horizon
    shape = policy.parameter_shape
    _require(int(np.prod(shape)) == d, policy, f"dim {d} is not the size of {shape}")
    if policy.time_indexed:
        _require(shape[0] == t_max, policy, f"a time-indexed layout must start with T={t_max}")
        _require(policy.block_size * t_max == d, policy, "block_size * horizon != dim")
    else:
        _require(policy.block_size == d, policy, "a policy that is not time-indexed reads all D")
    n, m = 3, 4
    eta = scale * rng.standard_normal((n, d))
    x = rng.standard_normal((n, m, policy.nx))
    blocks = policy.blocks(eta)
    _require(
        blocks.shape == (n, t_max, policy.block_size),
        policy,
        f"blocks has shape {blocks.shape}, not {(n, t_max, policy.block_size)}",
    )
    law = None
    if isinstance(policy, SymbolicPolicy):
        xs, es = ca.SX.sym("x", policy.nx), ca.SX.sym("e", policy.block_size)
        law = ca.Function("law", [xs, es], [policy.symbolic_control(xs, es)])
    for t in sorted({0, t_max - 1}):
        x_copy, block_copy = x.copy(), np.array(blocks[:, t])
        batch = np.asarray(policy.act_batch(x, np.array(blocks[:, t])))
        _require(
            batch.shape == (n, m, policy.nu),
            policy,
            f"act_batch returned shape {batch.shape}, not {(n, m, policy.nu)}",
        )
        _require(bool(np.isfinite(batch).all()), policy, "act_batch returned non-finite controls")
        _require(
            bool(np.array_equal(x, x_copy) and np.array_equal(blocks[:, t], block_copy)),
            policy,
            "act_batch modified its input",
        )
        for i in range(n):
            alone = np.asarray(policy.act_batch(x[i : i + 1], block_copy[i : i + 1]))
            _require(
                np.allclose(alone[0], batch[i], rtol=rtol, atol=rtol),
                policy,
                f"act_batch of candidate {i} alone differs from the batch at step {t}",
            )
        for i in range(n):
            for j in range(m):
                single = policy.act(x[i, j], eta[i], t)
                _require(single.shape == (policy.nu,), policy, "act must return (nu,)")
                _require(bool(np.isfinite(single).all()), policy, "act returned non-finite")
                _require(
                    np.allclose(batch[i, j], single, rtol=rtol, atol=rtol),
                    policy,
                    f"act_batch differs from act at step {t}",
                )
                _require(
                    np.array_equal(single, policy.act(x[i, j], eta[i], t)),
                    policy,
                    "act is not deterministic",
                )
                if law is not None:
                    symbolic = np.asarray(law(x[i, j], blocks[i, t])).reshape(policy.nu)
                    _require(
                        np.allclose(symbolic, single, rtol=rtol, atol=rtol),
                        policy,
                        f"symbolic_control differs from act at step {t}",
                    )
    _rejects(policy, lambda z: policy.act(z, eta[0], 0), np.zeros(policy.nx + 1), "a long state")
    _rejects(policy, lambda e: policy.act(x[0, 0], e, 0), np.zeros(d + 1), "long parameters")
    _rejects(policy, lambda z: policy.act(z, eta[0], 0), np.full(policy.nx, np.nan), "a NaN state")
    _rejects(policy, lambda t: policy.act(x[0, 0], eta[0], t), t_max, "a step beyond the horizon")
