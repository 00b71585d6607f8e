"""Vectorised numpy execution of a :class:`~rs3kit.compile.graph.Program`.

The fallback backend: no C compiler needed. Each node is one numpy operation
over the whole batch, in the program's order, so the results agree with the
compiled kernel to rounding.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from rs3kit.compile.graph import OPS, Program

__all__ = ["evaluate", "numpy_rollout", "numpy_step"]

FloatArray = NDArray[np.float64]


def evaluate(
    program: Program,
    inputs: Sequence[FloatArray],
    known: Mapping[int, FloatArray] | None = None,
) -> tuple[list[FloatArray], dict[int, FloatArray]]:
    """Run a program on a batch.

    Parameters
    ----------
    program : Program
        The program.
    inputs : sequence of ndarray of shape (B, size_i)
        One array per program input.
    known : mapping of int to ndarray of shape (B,), optional
        Node values already computed (hoisted out of a loop); they are reused.

    Returns
    -------
    outputs : list of ndarray of shape (B, size_o)
        One array per program output.
    values : dict of int to ndarray of shape (B,)
        Every node's value.
    """
    batch = inputs[0].shape[0]
    values: dict[int, FloatArray] = dict(known or {})
    with np.errstate(all="ignore"):
        for index, node in enumerate(program.nodes):
            if index in values:
                continue
            if node.op == ca.OP_CONST:
                values[index] = np.full(batch, node.value)
            elif node.op == ca.OP_INPUT:
                values[index] = inputs[node.source[0]][:, node.source[1]]
            else:
                values[index] = OPS[node.op].numpy(*(values[a] for a in node.args))
    outputs = [
        np.stack([values[i] for i in entries], axis=-1) if entries else np.zeros((batch, 0))
        for entries in program.outputs
    ]
    return outputs, values


def numpy_step(program: Program, x: FloatArray, u: FloatArray, p: FloatArray) -> FloatArray:
    """One step of a batch with the step program.

    Parameters
    ----------
    program : Program
        The step program (inputs ``x, u, p``).
    x : ndarray of shape (B, nx)
        States.
    u : ndarray of shape (B, nu)
        Controls.
    p : ndarray of shape (B, n_params)
        Parameters.

    Returns
    -------
    ndarray of shape (B, nx)
        The next states.
    """
    return evaluate(program, [x, u, p])[0][0]


def numpy_rollout(
    stage: Program,
    terminal: Program,
    x0: FloatArray,
    params: FloatArray,
    blocks: FloatArray,
    noise: FloatArray,
    *,
    shared_noise: bool,
    record: bool,
    feedback: tuple[FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray | None, FloatArray | None, FloatArray]:
    """Roll out ``N x M`` trajectories.

    Parameters
    ----------
    stage, terminal : Program
        The programs of :func:`~rs3kit.compile.graph.rollout_programs`.
    x0 : ndarray of shape (M, nx)
        Initial states.
    params : ndarray of shape (M, n_params)
        Parameters per scenario.
    blocks : ndarray of shape (N, T, block)
        The policy's parameters per candidate and step (planned controls for
        an open-loop policy).
    noise : ndarray of shape (M, T, nu) or (N, M, T, nu)
        Additive control noise.
    shared_noise : bool
        Whether ``noise`` is ``(M, T, nu)`` (shared by all candidates).
    record : bool
        Whether to return the states and applied controls.
    feedback : tuple of ndarray of shapes (T, nu, nx) and (N, T + 1, nx), optional
        The tube's gains and each candidate's nominal states, for a stage
        program built with ``feedback=True`` (its inputs 4 and 5).

    Returns
    -------
    costs : ndarray of shape (N, M)
        Trajectory costs, ``+inf`` where the cost or the final state is not
        finite.
    states : ndarray of shape (N, M, T + 1, nx) or None
        The states, when recorded.
    applied : ndarray of shape (N, M, T, nu) or None
        The applied controls, when recorded.
    violations : ndarray of shape (N, M, n_constraints)
        The worst value of each constraint over the states reached
        (``+inf`` where the trajectory diverged).
    """
    n, horizon, _ = blocks.shape
    nu = noise.shape[-1]
    m, nx = x0.shape
    size = n * m
    x = np.broadcast_to(x0, (n, m, nx)).reshape(size, nx)
    p = np.ascontiguousarray(np.broadcast_to(params, (n, m, params.shape[1])).reshape(size, -1))
    constant = stage.constant_in_loop((0, 1, 2, 4, 5))
    hoisted: dict[int, FloatArray] | None = None
    total = np.zeros(size)
    worst = np.full((size, len(stage.outputs[3])), -np.inf)
    states = np.empty((size, horizon + 1, nx)) if record else None
    applied = np.empty((size, horizon, nu)) if record else None
    if states is not None:
        states[:, 0] = x
    for t in range(horizon):
        v = np.repeat(blocks[:, t], m, axis=0)
        w = np.tile(noise[:, t], (n, 1)) if shared_noise else noise[:, :, t].reshape(size, nu)
        inputs = [x, v, w, p]
        if feedback is not None:
            gains, nominal = feedback
            gain = np.broadcast_to(gains[t].reshape(1, -1), (size, gains[t].size))
            inputs += [gain, np.repeat(nominal[:, t], m, axis=0)]
        (x, running, u, limits), values = evaluate(stage, inputs, hoisted)
        if hoisted is None:
            hoisted = {i: values[i] for i, c in enumerate(constant) if c}
        with np.errstate(all="ignore"):
            total = total + running[:, 0]
        worst = np.where(limits > worst, limits, worst)  # as the kernel: NaN leaves it
        if states is not None and applied is not None:
            states[:, t + 1] = x
            applied[:, t] = u
    final = evaluate(terminal, [x, p])[0][0][:, 0]
    with np.errstate(all="ignore"):
        total = total + final
    diverged = ~np.isfinite(total) | ~np.isfinite(x).all(axis=1)
    costs = np.where(diverged, np.inf, total).reshape(n, m)
    violations = np.where(diverged[:, None], np.inf, worst).reshape(n, m, -1)
    if states is None or applied is None:
        return costs, None, None, violations
    return (
        costs,
        states.reshape(n, m, horizon + 1, nx),
        applied.reshape(n, m, horizon, nu),
        violations,
    )
