"""The compile layer's programs as torch code: batched rollouts on a CPU or a GPU.

The third translation of a :class:`~rs3kit.compile.graph.Program` (beside
the generated C and numpy): the program is emitted as the source of a Python
function of torch tensors, one statement per node in the program's order, so
the result agrees with the C kernel and the numpy backend to rounding in
float64 and runs on whatever device and dtype the tensors have. The batch is
laid out as ``(N, M)`` per state entry: a candidate's parameters are
``(N, 1)``, a scenario's parameters and shared noise ``(1, M)``, and
broadcasting pairs them, so nothing is repeated ``N x M`` times. Nodes that
depend only on the model parameters are computed once per rollout, outside
the time loop, as in C. :class:`TorchRollout` is the
:class:`~rs3kit.compile.Rollout` built by ``compile_rollout(...,
backend="torch")``. torch is imported only when a rollout is made: it stays
optional.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable, Sequence
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import check_noise_model
from rs3kit.compile.graph import OPS, Program, rollout_programs
from rs3kit.compile.protocol import Tube
from rs3kit.compile.rollout import BatchedRollout
from rs3kit.costs.symbolic import SymbolicCost
from rs3kit.dynamics.symbolic import SymbolicDynamics
from rs3kit.exceptions import CompilationError, ShapeError
from rs3kit.policies.base import Policy

__all__ = [
    "COMPILE_MODES",
    "TorchProgram",
    "TorchRollout",
    "import_torch",
    "torch_device",
    "torch_operations",
    "torch_rollout",
]

Tensor = Any  # torch.Tensor (torch is optional)
FloatArray = NDArray[np.float64]

_INSTALL = (
    "backend='torch' needs torch: install the CPU build with `pip install torch==2.13.0` "
    '(or `pip install "rs3kit[torch]"`), or a CUDA build for a GPU'
)

#: The values of ``torch_compile``: eager; the time step compiled; the whole
#: rollout compiled; the compiled step's loop captured as one CUDA graph.
COMPILE_MODES = ("none", "step", "rollout", "graph")

# CUDA graphs kept per rollout (one per input shape; each holds device memory).
_MAX_GRAPHS = 8

# Operations written as Python operators (the rest call a torch function).
_INFIX = {
    ca.OP_ASSIGN: "{0}",
    ca.OP_ADD: "({0} + {1})",
    ca.OP_SUB: "({0} - {1})",
    ca.OP_MUL: "({0} * {1})",
    ca.OP_DIV: "({0} / {1})",
    ca.OP_NEG: "(-{0})",
    ca.OP_TWICE: "({0} + {0})",
    ca.OP_SQ: "({0} * {0})",
    ca.OP_INV: "(1.0 / {0})",
}


def import_torch() -> Any:
    """Import torch, or say how to install it.

    Returns
    -------
    module
        The ``torch`` module.

    Raises
    ------
    ImportError
        If torch is not installed (the message names the CPU build's pin).
    """
    try:
        import torch
    except ImportError as error:
        raise ImportError(_INSTALL) from error
    return torch


def torch_device(device: str) -> Any:
    """Check a device name and return the ``torch.device``.

    Parameters
    ----------
    device : str
        ``"cpu"``, ``"cuda"`` or ``"cuda:K"``.

    Returns
    -------
    torch.device
        The device.

    Raises
    ------
    ValueError
        If the name is not a CPU or CUDA device, or CUDA is not available.
    """
    torch = import_torch()
    if not isinstance(device, str) or not (
        device == "cpu" or device == "cuda" or device.startswith("cuda:")
    ):
        message = f"device must be 'cpu', 'cuda' or 'cuda:K', got {device!r}"
        raise ValueError(message)
    try:
        resolved = torch.device(device)
    except RuntimeError as error:
        message = f"device must be 'cpu', 'cuda' or 'cuda:K', got {device!r}"
        raise ValueError(message) from error
    if resolved.type == "cuda":
        if not torch.cuda.is_available():
            message = (
                f"device={device!r} but torch finds no CUDA GPU (torch.cuda.is_available() is "
                f"False; this torch is {torch.__version__}): use device='cpu' or a CUDA build"
            )
            raise ValueError(message)
        index = 0 if resolved.index is None else resolved.index
        if index >= torch.cuda.device_count():
            message = f"device={device!r}: torch sees {torch.cuda.device_count()} CUDA device(s)"
            raise ValueError(message)
    return resolved


def torch_operations() -> dict[int, Callable[..., Tensor]]:
    """The elementwise torch function of every operation the compile layer translates.

    Each follows the numpy backend's semantics (:data:`~rs3kit.compile.graph.OPS`):
    ``fmin``/``fmax`` return the second operand when the comparison fails
    (NaN), ``sign`` keeps ``-0.0`` and NaN, comparisons give ``0.0``/``1.0``.
    Operands broadcast (a candidate's ``(N, 1)`` against a scenario's ``(1, M)``).

    Returns
    -------
    dict of int to callable
        CasADi operation code to a function of one or two tensors.

    Raises
    ------
    ImportError
        If torch is not installed.
    """
    torch = import_torch()

    def boolean(function: Callable[..., Tensor]) -> Callable[..., Tensor]:
        def apply(*operands: Tensor) -> Tensor:
            return function(*operands).to(operands[0].dtype)

        return apply

    def sign(a: Tensor) -> Tensor:
        return torch.where(a > 0, torch.ones_like(a), torch.where(a < 0, -torch.ones_like(a), a))

    return {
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


class TorchProgram:
    """A program emitted as Python source over torch tensors.

    The source defines ``make(torch, dtype, device)``, which returns two
    functions: ``prelude(*fixed)`` computes the nodes that depend only on the
    ``fixed`` inputs (the model parameters of a rollout), once, and
    ``body(*varying, *hoisted)`` the rest, one statement per node. Every
    argument is one entry of an input vector, a tensor broadcastable to the
    batch; ``body`` returns the outputs' entries flattened, in order.

    Parameters
    ----------
    program : Program
        The program.
    fixed : sequence of int, default ()
        The inputs that ``prelude`` reads; the others are ``body``'s.

    Attributes
    ----------
    source : str
        The generated Python source (readable: one line per node).
    output_sizes : tuple of int
        The length of each output of the program.

    Raises
    ------
    CompilationError
        If the program holds an operation without a torch translation.
    """

    def __init__(self, program: Program, fixed: Sequence[int] = ()) -> None:
        self.program = program
        self.fixed = tuple(fixed)
        self.output_sizes = tuple(len(entries) for entries in program.outputs)
        self.varying = tuple(i for i in range(len(program.input_sizes)) if i not in self.fixed)
        self.source = self._emit()
        self._made: dict[tuple[Any, Any], tuple[Callable[..., Any], Callable[..., Any]]] = {}

    def _emit(self) -> str:
        """The source of ``make``."""
        program = self.program
        nodes = program.nodes
        table = torch_operations()
        varying_inputs = self.varying
        constant = program.constant_in_loop(varying_inputs)
        names: dict[int, str] = {}
        literals: dict[int, str] = {}
        constants: list[str] = []
        prelude: list[str] = []
        body: list[str] = []
        order: list[int] = []  # the node of each body statement

        def operand(index: int, infix: bool) -> str:
            if index in literals and infix:
                return literals[index]
            return names[index]

        for index, node in enumerate(nodes):
            names[index] = f"v{index}"
            if node.op == ca.OP_CONST:
                names[index] = f"k{index}"
                constants.append(f"    k{index} = _constant({node.value!r})")
                if math.isfinite(node.value):
                    literals[index] = repr(node.value)
                continue
            if node.op == ca.OP_INPUT:
                names[index] = f"a{node.source[0]}_{node.source[1]}"
                continue
            if node.op in _INFIX:
                expression = _INFIX[node.op].format(*(operand(a, True) for a in node.args))
            elif node.op in table:
                arguments = ", ".join(operand(a, False) for a in node.args)
                expression = f"_{OPS[node.op].name.lower()}({arguments})"
            else:
                message = f"{program.name}: operation {node.op} has no torch translation"
                raise CompilationError(message)
            if constant[index]:
                prelude.append(f"        v{index} = {expression}")
            else:
                body.append(f"        v{index} = {expression}")
                order.append(index)
        # The prelude's values that the body or the outputs read.
        outputs = [i for entries in program.outputs for i in entries]
        body = self._with_deletions(body, order, set(outputs))
        read = {a for i, node in enumerate(nodes) if not constant[i] for a in node.args}
        hoisted = [
            names[i]
            for i in sorted(read | set(outputs))
            if constant[i] and nodes[i].op != ca.OP_CONST
        ]
        self.n_hoisted = len(hoisted)

        def arguments(inputs: Sequence[int]) -> list[str]:
            return [f"a{k}_{j}" for k in inputs for j in range(program.input_sizes[k])]

        returned = ", ".join(names[i] for i in outputs)
        lines = [
            "def make(torch, dtype, device):",
            "    def _constant(value):",
            "        return torch.tensor(value, dtype=dtype, device=device)",
            *constants,
            f"    def prelude({', '.join(arguments(self.fixed))}):",
            *prelude,
            f"        return ({', '.join(hoisted)}{',' if hoisted else ''})",
            f"    def body({', '.join(arguments(varying_inputs) + hoisted)}):",
            *body,
            f"        return ({returned}{',' if outputs else ''})",
            "    return prelude, body",
        ]
        return "\n".join(lines) + "\n"

    def _with_deletions(self, body: list[str], order: list[int], outputs: set[int]) -> list[str]:
        """The body's statements with each value deleted after its last use.

        A local lives until its function returns: without the deletions every
        node of a step would hold a batch-sized tensor at once (about 150
        per sample for the RK4 cart-pole), with them only those still needed.
        """
        position = {node: k for k, node in enumerate(order)}
        last = dict(position)
        for k, node in enumerate(order):
            for a in self.program.nodes[node].args:
                if a in position:
                    last[a] = k
        expiring: dict[int, list[str]] = {}
        for node, k in last.items():
            if node not in outputs:
                expiring.setdefault(k, []).append(f"v{node}")
        lines = []
        for k, statement in enumerate(body):
            lines.append(statement)
            if k in expiring:
                lines.append(f"        del {', '.join(sorted(expiring[k]))}")
        return lines

    def functions(
        self, dtype: Any, device: Any, *, compiled: bool = False
    ) -> tuple[Callable[..., Any], Callable[..., Any]]:
        """``(prelude, body)`` for one dtype and device (made once, then cached).

        Parameters
        ----------
        dtype : torch.dtype
            The dtype of the constants.
        device : torch.device
            Their device.
        compiled : bool, default False
            ``body`` through ``torch.compile`` (``fullgraph``; a second
            shape recompiles it for any size).

        Returns
        -------
        prelude, body : callable
            See the class.
        """
        key = (dtype, device, compiled)
        if key not in self._made:
            torch = import_torch()
            namespace: dict[str, Any] = {
                f"_{OPS[op].name.lower()}": f for op, f in torch_operations().items()
            }
            exec(compile(self.source, f"<rs3kit torch {self.program.name}>", "exec"), namespace)
            prelude, body = namespace["make"](torch, dtype, device)
            if compiled:
                body = torch.compile(body, fullgraph=True)
            self._made[key] = (prelude, body)
        return self._made[key]


def _entries(matrix: Tensor) -> list[Tensor]:
    """The entries of ``matrix`` along its last axis."""
    return list(matrix.unbind(dim=-1))


def _stacked(entries: Sequence[Tensor], shape: tuple[int, ...]) -> Tensor:
    """Entries broadcast to ``shape`` and stacked along a new last axis."""
    torch = import_torch()
    return torch.stack([entry.expand(shape) for entry in entries], dim=-1)


def torch_rollout(
    stage: TorchProgram,
    terminal: TorchProgram,
    x0: Tensor,
    params: Tensor,
    blocks: Tensor,
    noise: Tensor | None,
    *,
    policy: Policy | None = None,
    record: bool = False,
    compiled: bool = False,
    feedback: tuple[Tensor, Tensor] | None = None,
) -> tuple[Tensor, Tensor, Tensor | None, Tensor | None]:
    """Roll out ``N x M`` trajectories in torch, on the inputs' device and dtype.

    Parameters
    ----------
    stage : TorchProgram
        The stage program of :func:`~rs3kit.compile.graph.rollout_programs`
        (inputs ``x, eta_t, w, p``) with ``p`` fixed.
    terminal : TorchProgram
        The terminal program (inputs ``x, p``), nothing fixed.
    x0 : torch.Tensor of shape (M, nx)
        Initial states.
    params : torch.Tensor of shape (M, n_params)
        Parameters per scenario.
    blocks : torch.Tensor of shape (N, T, block)
        The policy's parameters per candidate and step (the planned controls
        of an open-loop plan).
    noise : torch.Tensor of shape (M, T, nu) or (N, M, T, nu), or None
        Additive control noise, shared by the candidates or one per candidate.
    policy : Policy, optional
        A numeric policy evaluated by :meth:`Policy.act_tensor
        <rs3kit.policies.Policy.act_tensor>` at every step, its controls fed
        to an open-loop stage program; ``None``: the policy (if any) is
        inside the stage program.
    record : bool, default False
        Also return the states and the applied controls.
    compiled : bool, default False
        Run the stage program's step through ``torch.compile``.
    feedback : tuple of torch.Tensor of shapes (T, nu, nx) and (N, T + 1, nx), optional
        The tube's gains and each candidate's nominal states, for a stage
        program built with ``feedback=True`` (its inputs 4 and 5).

    Returns
    -------
    costs : torch.Tensor of shape (N, M)
        Trajectory costs, ``+inf`` where the cost or the final state is not finite.
    violations : torch.Tensor of shape (N, M, n_constraints)
        The worst value of each constraint (``+inf`` where diverged).
    states : torch.Tensor of shape (N, M, T + 1, nx) or None
        When recording.
    applied : torch.Tensor of shape (N, M, T, nu) or None
        When recording.
    """
    torch = import_torch()
    dtype, device = x0.dtype, x0.device
    prelude, body = stage.functions(dtype, device, compiled=compiled)
    final_cost = terminal.functions(dtype, device)[1]
    n, horizon, _ = blocks.shape
    m = x0.shape[0]
    nx, _, nu, n_c = stage.output_sizes
    x = _entries(x0[None])  # (1, M) each
    p = _entries(params[None])
    hoisted = prelude(*p)
    if noise is None:
        zero = x0.new_zeros(())
        w_steps: Callable[[int], list[Tensor]] = lambda t: [zero] * nu  # noqa: E731
    elif noise.dim() == 3:
        w_steps = lambda t: _entries(noise[None, :, t])  # noqa: E731
    else:
        w_steps = lambda t: _entries(noise[:, :, t])  # noqa: E731
    total = x0.new_zeros((n, m))
    worst = [x0.new_full((n, m), -math.inf) for _ in range(n_c)]
    states: list[Tensor] = []
    applied_all: list[Tensor] = []
    for t in range(horizon):
        if policy is None:
            v = _entries(blocks[:, t, None])  # (N, 1) each
        else:
            planned = policy.act_tensor(_stacked(x, (n, m)), blocks[:, t])
            if tuple(planned.shape) != (n, m, nu):
                message = (
                    f"{type(policy).__name__}.act_tensor returned shape {tuple(planned.shape)}, "
                    f"expected {(n, m, nu)}"
                )
                raise ShapeError(message)
            v = _entries(planned)
        if record:
            states.append(_stacked(x, (n, m)))
        tube: list[Tensor] = []
        if feedback is not None:
            gains, nominal = feedback
            tube = list(gains[t].reshape(-1)) + _entries(nominal[:, None, t])
        out = body(*x, *v, *w_steps(t), *tube, *hoisted)
        x = list(out[:nx])
        total = total + out[nx]
        for c in range(n_c):
            limit = out[nx + 1 + nu + c]
            worst[c] = torch.where(limit > worst[c], limit, worst[c])
        if record:
            applied_all.append(_stacked(out[nx + 1 : nx + 1 + nu], (n, m)))
    total = total + final_cost(*x, *p)[0]
    x_final = _stacked(x, (n, m))
    diverged = ~torch.isfinite(total) | ~torch.isfinite(x_final).all(dim=-1)
    costs = torch.where(diverged, math.inf, total)
    limits = _stacked(worst, (n, m)) if n_c else x0.new_zeros((n, m, 0))
    violations = torch.where(diverged[..., None], math.inf, limits)
    if not record:
        return costs, violations, None, None
    states.append(x_final)
    return costs, violations, torch.stack(states, dim=2), torch.stack(applied_all, dim=2)


class _GraphedRollout:
    """:func:`torch_rollout` captured as one CUDA graph per input shape, then replayed.

    The first call of a shape runs the rollout twice on a side stream (which
    compiles the step), captures a third run into a graph with static input
    buffers, and keeps it; later calls copy their inputs into those buffers,
    replay, and return copies of the outputs (a replay overwrites the
    graph's own). The graphs share one memory pool; the least recently used
    is dropped beyond ``_MAX_GRAPHS`` shapes (a changing ``N``, as iCEM's
    decaying sample count gives, captures one per size).
    """

    def __init__(self) -> None:
        self._graphs: OrderedDict[tuple[Any, ...], tuple[Any, list[Tensor], tuple[Any, ...]]]
        self._graphs = OrderedDict()
        self._pool: Any = None

    def __call__(
        self,
        stage: TorchProgram,
        terminal: TorchProgram,
        x0: Tensor,
        params: Tensor,
        blocks: Tensor,
        noise: Tensor | None,
        **options: Any,
    ) -> tuple[Tensor | None, ...]:
        torch = import_torch()
        inputs = [x0, params, blocks] + ([] if noise is None else [noise])
        key = (tuple(tuple(t.shape) for t in inputs), tuple(sorted(options.items())))
        with torch.cuda.device(x0.device):
            entry = self._graphs.get(key)
            if entry is None:
                entry = self._capture(stage, terminal, inputs, noise is None, options)
                self._graphs[key] = entry
                if len(self._graphs) > _MAX_GRAPHS:
                    self._graphs.popitem(last=False)
            else:
                self._graphs.move_to_end(key)
            graph, static, outputs = entry
            for buffer, value in zip(static, inputs, strict=True):
                buffer.copy_(value)
            graph.replay()
            return tuple(None if t is None else t.clone() for t in outputs)

    def _capture(
        self,
        stage: TorchProgram,
        terminal: TorchProgram,
        inputs: list[Tensor],
        no_noise: bool,
        options: dict[str, Any],
    ) -> tuple[Any, list[Tensor], tuple[Any, ...]]:
        """Warm up on a side stream, then capture one rollout on static buffers."""
        torch = import_torch()
        static = [t.clone() for t in inputs]

        def call() -> tuple[Any, ...]:
            arguments = static + ([None] if no_noise else [])
            return torch_rollout(stage, terminal, *arguments, **options)

        side = torch.cuda.Stream()
        side.wait_stream(torch.cuda.current_stream())
        with torch.cuda.stream(side):
            for _ in range(2):
                call()
        torch.cuda.current_stream().wait_stream(side)
        if self._pool is None:
            self._pool = torch.cuda.graph_pool_handle()
        graph = torch.cuda.CUDAGraph()
        with torch.cuda.graph(graph, pool=self._pool):
            outputs = call()
        return graph, static, outputs


class TorchRollout(BatchedRollout):
    """The torch rollout: the compile layer's programs as torch code, on a CPU or a GPU.

    Made by ``compile_rollout(..., backend="torch")``. A symbolic policy is
    fused into the stage program, as in C; a numeric policy runs through its
    :meth:`~rs3kit.policies.Policy.act_tensor` on the device at every step
    (a :class:`~rs3kit.policies.NeuralPolicy` stays on it; others go through
    numpy and back). Call it with numpy arrays, as every
    :class:`~rs3kit.compile.Rollout`, or keep everything on the device with
    :meth:`run` (what :class:`~rs3kit.compile.TorchIteration` does).

    Parameters
    ----------
    dynamics : SymbolicDynamics
        The model.
    cost : SymbolicCost
        The trajectory cost.
    horizon : int
        The number of steps ``T``.
    stage, terminal : Program
        The programs (:func:`~rs3kit.compile.graph.rollout_programs`).
    policy : Policy or None
        The control law: fused when symbolic (the stage program's), stepped
        through ``act_tensor`` when numeric, ``None`` for open loop.
    fused : bool
        Whether the policy is inside the stage program.
    device : str, default "cpu"
        ``"cpu"``, ``"cuda"`` or ``"cuda:K"``.
    dtype : {"float64", "float32"}, default "float64"
        What the rollout computes in (costs come back as float64).
    torch_compile : {"none", "step", "rollout", "graph"}, default "none"
        ``"step"``: ``torch.compile`` the time step (the loop stays in
        Python; compiled in seconds; one fused kernel per step).
        ``"rollout"``: compile the whole unrolled rollout (one graph; minutes
        to compile a 100-step RK4 model). ``"graph"`` (CUDA, a symbolic
        policy): the compiled step's loop captured once per input shape as
        a CUDA graph and replayed, so a rollout costs one launch from
        Python. ``"none"`` runs eagerly.
    noise_model : {"clipped", "unclipped"}, default "clipped"
        Where the noise enters the stage program.

    Attributes
    ----------
    backend : str
        ``"torch"``.
    instructions : int
        Operations of one time step of the stage program.
    """

    backend = "torch"

    def __init__(
        self,
        dynamics: SymbolicDynamics,
        cost: SymbolicCost,
        horizon: int,
        stage: Program,
        terminal: Program,
        policy: Policy | None,
        *,
        fused: bool,
        device: str = "cpu",
        dtype: str = "float64",
        torch_compile: str = "none",
        noise_model: str = "clipped",
    ) -> None:
        torch = import_torch()
        if dtype not in ("float64", "float32"):
            message = f"dtype must be 'float64' or 'float32', got {dtype!r}"
            raise ValueError(message)
        if torch_compile not in COMPILE_MODES:
            message = (
                f"torch_compile must be 'none', 'step', 'rollout' or 'graph', got {torch_compile!r}"
            )
            raise ValueError(message)
        self.device = torch_device(device)
        self.dtype = dtype
        self.torch_dtype = getattr(torch, dtype)
        self.noise_model = check_noise_model(noise_model)
        self.dynamics = dynamics
        self.cost = cost
        self.horizon = horizon
        self.policy = policy
        self.fused = fused
        self.nx, self.nu = dynamics.nx, dynamics.nu
        self.block = dynamics.nu if policy is None else policy.block_size
        self.instructions = len(stage.nodes)
        self.torch_compile = torch_compile
        self._stage = TorchProgram(stage, fixed=(3,))
        self._tube: TorchProgram | None = None
        self._terminal = TorchProgram(terminal)
        self._rollout: Callable[..., Any] = torch_rollout
        if torch_compile == "rollout":
            self._rollout = torch.compile(torch_rollout)
        elif torch_compile == "graph":
            if self.device.type != "cuda" or not fused:
                message = (
                    "torch_compile='graph' captures CUDA graphs: it needs device='cuda' and a "
                    "symbolic (or no) policy, whose law stays in the captured kernels; got "
                    f"device={str(self.device)!r} and a {type(policy).__name__}"
                )
                raise ValueError(message)
            self._rollout = _GraphedRollout()
        self._compile_step = torch_compile in ("step", "graph")

    def tensor(self, array: ArrayLike, *, dtype: Any = None) -> Tensor:
        """An array on this rollout's device, in its dtype (or ``dtype``).

        Parameters
        ----------
        array : array_like
            Any shape.
        dtype : torch.dtype, optional
            Another dtype.

        Returns
        -------
        torch.Tensor
            The same shape.
        """
        torch = import_torch()
        chosen = self.torch_dtype if dtype is None else dtype
        # A copy: the caller's array (perhaps read-only) is never shared.
        return torch.tensor(np.ascontiguousarray(array), dtype=chosen, device=self.device)

    def run(
        self,
        x0: Tensor,
        params: Tensor,
        blocks: Tensor,
        noise: Tensor | None,
        *,
        record: bool = False,
        feedback: tuple[Tensor, Tensor] | None = None,
    ) -> tuple[Tensor, Tensor, Tensor | None, Tensor | None]:
        """Roll out tensors already on the device, in the rollout's dtype (no checks).

        Parameters
        ----------
        x0 : torch.Tensor of shape (M, nx)
            Initial states.
        params : torch.Tensor of shape (M, n_params)
            Parameters.
        blocks : torch.Tensor of shape (N, T, block)
            The policy's parameters per step.
        noise : torch.Tensor of shape (M, T, nu) or (N, M, T, nu), or None
            Additive control noise.
        record : bool, default False
            Also return states and applied controls.
        feedback : tuple of torch.Tensor of shapes (T, nu, nx) and (N, T + 1, nx), optional
            Closed-loop scenario prediction: the tube's gains and each
            candidate's nominal states (see :class:`~rs3kit.compile.Tube`).

        Returns
        -------
        costs : torch.Tensor of shape (N, M)
            Trajectory costs (``+inf``: diverged).
        violations : torch.Tensor of shape (N, M, n_constraints)
            The worst constraint values.
        states : torch.Tensor of shape (N, M, T + 1, nx) or None
            When recording.
        applied : torch.Tensor of shape (N, M, T, nu) or None
            When recording.
        """
        torch = import_torch()
        law = None if self.fused else self.policy
        stage, rollout = self._stage, self._rollout
        if feedback is not None:
            # Eager: the compiled and graphed rollouts are the plain stage's.
            stage, rollout = self._tube_stage(), torch_rollout
        with torch.no_grad():
            return rollout(  # type: ignore[no-any-return]
                stage,
                self._terminal,
                x0,
                params,
                blocks,
                noise,
                policy=law,
                record=record,
                compiled=self._compile_step and feedback is None,
                **({} if feedback is None else {"feedback": feedback}),
            )

    def feedback(self, blocks: Tensor, tube: Tube | None) -> tuple[Tensor, Tensor] | None:
        """The tube's gains and each candidate's nominal states, on the device.

        Parameters
        ----------
        blocks : torch.Tensor of shape (N, T, block)
            The candidates' policy parameters, on the device.
        tube : Tube or None
            The tube (checked against this rollout).

        Returns
        -------
        tuple of torch.Tensor of shapes (T, nu, nx) and (N, T + 1, nx), or None
            What :meth:`run` takes as ``feedback`` (``None`` without a tube).
        """
        tube = self._checked_tube(tube)
        if tube is None:
            return None
        x0, params = self.tensor(tube.x0[None]), self.tensor(tube.params[None])
        states = self.run(x0, params, blocks, None, record=True)[2]
        return self.tensor(tube.gains), states[:, 0].contiguous()  # type: ignore[index]

    def _tube_stage(self) -> TorchProgram:
        """The stage program with the tube's feedback (made on first use)."""
        if self._tube is None:
            law = self.policy if self.fused else None
            stage, _ = rollout_programs(
                self.dynamics,  # type: ignore[arg-type]
                self.cost,  # type: ignore[arg-type]
                law,  # type: ignore[arg-type]
                noise_model=self.noise_model,
                feedback=True,
            )
            self._tube = TorchProgram(stage, fixed=(3,))
        return self._tube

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
        """Move the validated inputs to the device, roll out, bring the results back."""
        arrays = self._inputs(x0, params, blocks, noise)
        x0_t, params_t, blocks_t = (self.tensor(a) for a in arrays[:3])
        noise_t = None if arrays[3] is None else self.tensor(arrays[3])
        feedback = self.feedback(blocks_t, tube)
        outputs = self.run(x0_t, params_t, blocks_t, noise_t, record=record, feedback=feedback)
        costs, violations, states, applied = (
            None if t is None else t.to("cpu", dtype=_float64()).numpy() for t in outputs
        )
        return costs, states, applied, violations  # type: ignore[return-value]

    def __repr__(self) -> str:
        """Summarise the rollout."""
        return (
            f"TorchRollout({self.dynamics!r}, horizon={self.horizon}, "
            f"device={str(self.device)!r}, dtype={self.dtype!r})"
        )


def _float64() -> Any:
    """``torch.float64``."""
    return import_torch().float64


def torch_rollout_of(
    dynamics: object,
    cost: object,
    horizon: int,
    policy: Policy | None,
    *,
    device: str,
    dtype: str,
    torch_compile: str,
    noise_model: str,
) -> TorchRollout:
    """The torch rollout of a symbolic model and cost (what ``compile_rollout`` builds).

    Parameters
    ----------
    dynamics : SymbolicDynamics
        The model.
    cost : SymbolicCost
        The cost.
    horizon : int
        ``T``.
    policy : Policy or None
        The law (symbolic: fused; numeric: ``act_tensor`` per step).
    device, dtype, torch_compile, noise_model
        As for :class:`TorchRollout`.

    Returns
    -------
    TorchRollout
        The rollout.

    Raises
    ------
    TypeError
        If the model or the cost is not symbolic.
    """
    from rs3kit.policies.symbolic import SymbolicPolicy

    if not isinstance(dynamics, SymbolicDynamics) or not isinstance(cost, SymbolicCost):
        message = (
            "backend='torch' runs the model's and the cost's CasADi programs: it needs a "
            f"SymbolicDynamics and a SymbolicCost, got {type(dynamics).__name__} and "
            f"{type(cost).__name__} (a numeric model runs with backend='auto')"
        )
        raise TypeError(message)
    fused = policy is None or isinstance(policy, SymbolicPolicy)
    law = policy if fused else None
    stage, terminal = rollout_programs(dynamics, cost, law, noise_model=noise_model)  # type: ignore[arg-type]
    return TorchRollout(
        dynamics,
        cost,
        horizon,
        stage,
        terminal,
        policy,
        fused=fused,
        device=device,
        dtype=dtype,
        torch_compile=torch_compile,
        noise_model=noise_model,
    )
