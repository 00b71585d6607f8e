"""The compile layer's programs executed by torch: batched rollouts on a CPU or a GPU.

The third translation of a :class:`~rs3kit.compile.graph.Program` (beside
the generated C and numpy): every node is one elementwise torch operation on
a batch of ``N x M`` samples, in the program's order, so the result agrees
with the numpy backend to rounding in float64 (and runs on whatever device
and dtype the inputs have). torch is imported here only, when a rollout is
made: it stays optional.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import casadi as ca

from rs3kit.compile.graph import Program
from rs3kit.exceptions import CompilationError

__all__ = ["torch_evaluate", "torch_operations", "torch_rollout"]

Tensor = Any  # torch.Tensor (torch is optional)


def torch_operations() -> dict[int, Callable[..., Tensor]]:
    """The elementwise torch function of every operation the compile layer translates.

    Each follows the numpy backend's semantics (:data:`~rs3kit.compile.graph.OPS`):
    ``fmin``/``fmax`` return the second operand when the comparison fails
    (NaN), ``sign`` keeps ``-0.0`` and NaN, comparisons give ``0.0``/``1.0``.

    Returns
    -------
    dict of int to callable
        CasADi operation code to a function of one or two tensors.

    Raises
    ------
    ImportError
        If torch is not installed.
    """
    import torch

    def boolean(function: Callable[..., Tensor]) -> Callable[..., Tensor]:
        def apply(*operands: Tensor) -> Tensor:
            return function(*operands).to(operands[0].dtype)

        return apply

    def sign(a: Tensor) -> Tensor:
        return torch.where(a > 0, torch.ones_like(a), torch.where(a < 0, -torch.ones_like(a), a))

    return {
        ca.OP_ASSIGN: lambda a: a,
        ca.OP_ADD: torch.add,
        ca.OP_SUB: torch.sub,
        ca.OP_MUL: torch.mul,
        ca.OP_DIV: torch.div,
        ca.OP_NEG: torch.neg,
        ca.OP_TWICE: lambda a: a + a,
        ca.OP_SQ: lambda a: a * a,
        ca.OP_INV: lambda a: 1.0 / a,
        ca.OP_SQRT: torch.sqrt,
        ca.OP_EXP: torch.exp,
        ca.OP_LOG: torch.log,
        ca.OP_POW: torch.pow,
        ca.OP_CONSTPOW: torch.pow,
        ca.OP_SIN: torch.sin,
        ca.OP_COS: torch.cos,
        ca.OP_TAN: torch.tan,
        ca.OP_ASIN: torch.asin,
        ca.OP_ACOS: torch.acos,
        ca.OP_ATAN: torch.atan,
        ca.OP_ATAN2: torch.atan2,
        ca.OP_SINH: torch.sinh,
        ca.OP_COSH: torch.cosh,
        ca.OP_TANH: torch.tanh,
        ca.OP_FABS: torch.abs,
        ca.OP_FLOOR: torch.floor,
        ca.OP_CEIL: torch.ceil,
        ca.OP_FMOD: torch.fmod,
        ca.OP_FMIN: lambda a, b: torch.where(a < b, a, b),
        ca.OP_FMAX: lambda a, b: torch.where(a > b, a, b),
        ca.OP_HYPOT: torch.hypot,
        ca.OP_COPYSIGN: torch.copysign,
        ca.OP_SIGN: sign,
        ca.OP_LT: boolean(torch.lt),
        ca.OP_LE: boolean(torch.le),
        ca.OP_EQ: boolean(torch.eq),
        ca.OP_NE: boolean(torch.ne),
        ca.OP_NOT: boolean(lambda a: a == 0),
        ca.OP_AND: boolean(lambda a, b: (a != 0) & (b != 0)),
        ca.OP_OR: boolean(lambda a, b: (a != 0) | (b != 0)),
        ca.OP_IF_ELSE_ZERO: lambda a, b: torch.where(a != 0, b, torch.zeros_like(b)),
    }


def torch_evaluate(
    program: Program,
    inputs: Sequence[Tensor],
    known: Mapping[int, Tensor] | None = None,
    *,
    operations: Mapping[int, Callable[..., Tensor]] | None = None,
) -> tuple[list[Tensor], dict[int, Tensor]]:
    """Run a program on a batch of tensors.

    Parameters
    ----------
    program : Program
        The program.
    inputs : sequence of torch.Tensor of shape (B, size_i)
        One tensor per program input, all of one dtype and device.
    known : mapping of int to torch.Tensor of shape (B,), optional
        Node values already computed (hoisted out of a loop).
    operations : mapping, optional
        :func:`torch_operations` (made once by a caller that loops).

    Returns
    -------
    outputs : list of torch.Tensor of shape (B, size_o)
        One tensor per program output.
    values : dict of int to torch.Tensor of shape (B,)
        Every node's value.

    Raises
    ------
    CompilationError
        If the program holds an operation without a torch translation.
    """
    import torch

    table = torch_operations() if operations is None else operations
    reference = inputs[0]
    batch = reference.shape[0]
    values: dict[int, Tensor] = dict(known or {})
    for index, node in enumerate(program.nodes):
        if index in values:
            continue
        if node.op == ca.OP_CONST:
            values[index] = torch.full(
                (batch,), node.value, dtype=reference.dtype, device=reference.device
            )
        elif node.op == ca.OP_INPUT:
            values[index] = inputs[node.source[0]][:, node.source[1]]
        elif node.op in table:
            values[index] = table[node.op](*(values[a] for a in node.args))
        else:
            message = f"{program.name}: operation {node.op} has no torch translation"
            raise CompilationError(message)
    outputs = [
        torch.stack([values[i] for i in entries], dim=-1)
        if entries
        else reference.new_zeros((batch, 0))
        for entries in program.outputs
    ]
    return outputs, values


def torch_rollout(
    stage: Program,
    terminal: Program,
    x0: Tensor,
    params: Tensor,
    controls: Tensor,
    noise: Tensor,
) -> tuple[Tensor, Tensor]:
    """Roll out ``N x M`` trajectories in torch, on the inputs' device and dtype.

    Parameters
    ----------
    stage, terminal : Program
        The programs of :func:`~rs3kit.compile.graph.rollout_programs`.
    x0 : torch.Tensor of shape (M, nx)
        Initial states.
    params : torch.Tensor of shape (M, n_params)
        Parameters per scenario.
    controls : torch.Tensor of shape (N, T, block)
        The policy's parameters per candidate and step.
    noise : torch.Tensor of shape (M, T, nu) or (N, M, T, nu)
        Additive control noise, shared by the candidates or one per candidate.

    Returns
    -------
    costs : torch.Tensor of shape (N, M)
        Trajectory costs, ``+inf`` where the cost or the final state is not finite.
    violations : torch.Tensor of shape (N, M, n_constraints)
        The worst value of each constraint (``+inf`` where diverged).
    """
    import torch

    table = torch_operations()
    n, horizon, _ = controls.shape
    m, nx = x0.shape
    size = n * m
    x = x0.expand(n, m, nx).reshape(size, nx)
    p = params.expand(n, m, params.shape[1]).reshape(size, -1)
    if noise.dim() == 3:
        w_all = noise.expand(n, *noise.shape).reshape(size, horizon, -1)
    else:
        w_all = noise.reshape(size, horizon, -1)
    constant = stage.constant_in_loop((0, 1, 2))
    hoisted: dict[int, Tensor] | None = None
    total = x.new_zeros(size)
    worst = x.new_full((size, len(stage.outputs[3])), -float("inf"))
    for t in range(horizon):
        v = controls[:, t].repeat_interleave(m, dim=0)
        (x, running, _, limits), values = torch_evaluate(
            stage, [x, v, w_all[:, t], p], hoisted, operations=table
        )
        if hoisted is None:
            hoisted = {i: values[i] for i, c in enumerate(constant) if c}
        total = total + running[:, 0]
        worst = torch.where(limits > worst, limits, worst)
    final = torch_evaluate(terminal, [x, p], operations=table)[0][0][:, 0]
    total = total + final
    diverged = ~torch.isfinite(total) | ~torch.isfinite(x).all(dim=1)
    infinity = torch.full_like(total, float("inf"))
    costs = torch.where(diverged, infinity, total).reshape(n, m)
    violations = torch.where(diverged[:, None], float("inf"), worst).reshape(n, m, -1)
    return costs, violations
