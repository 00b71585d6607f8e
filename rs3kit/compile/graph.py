"""CasADi SX graphs as flat programs that the backends translate.

A :class:`Program` is the instruction list of a CasADi SX ``Function`` in
static single-assignment form: every node is computed once from earlier
nodes, inputs or constants. Both backends -- generated C and vectorised
numpy -- execute the same program, node for node and in the same order, so
they agree to rounding (bit for bit in the strict C build, for the
operations whose numpy and libm implementations coincide).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from rs3kit._validation import check_noise_model
from rs3kit.costs.symbolic import SymbolicCost
from rs3kit.dynamics.symbolic import SymbolicDynamics
from rs3kit.exceptions import CompilationError, ShapeError
from rs3kit.policies.symbolic import SymbolicPolicy

__all__ = ["OPS", "Node", "Operation", "Program", "rollout_programs", "step_program"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Operation:
    """How one CasADi operation is written in C and computed in numpy.

    Parameters
    ----------
    name : str
        The CasADi name (without ``OP_``).
    arity : int
        Number of operands, 1 or 2.
    c : str
        A C expression template with ``{0}`` and ``{1}`` for the operands.
    numpy : callable
        The elementwise numpy function of the operands.
    """

    name: str
    arity: int
    c: str
    numpy: Callable[..., FloatArray]


def _where(condition: FloatArray, value: FloatArray) -> FloatArray:
    return np.where(condition != 0, value, 0.0)


def _select(compare: Callable[..., NDArray[np.bool_]]) -> Callable[..., FloatArray]:
    def apply(a: FloatArray, b: FloatArray) -> FloatArray:
        return np.where(compare(a, b), a, b)

    return apply


def _boolean(function: Callable[..., NDArray[np.bool_]]) -> Callable[..., FloatArray]:
    def apply(*operands: FloatArray) -> FloatArray:
        return function(*operands).astype(np.float64)

    return apply


OPS: dict[int, Operation] = {
    ca.OP_ASSIGN: Operation("ASSIGN", 1, "{0}", lambda a: a),
    ca.OP_ADD: Operation("ADD", 2, "({0} + {1})", np.add),
    ca.OP_SUB: Operation("SUB", 2, "({0} - {1})", np.subtract),
    ca.OP_MUL: Operation("MUL", 2, "({0} * {1})", np.multiply),
    ca.OP_DIV: Operation("DIV", 2, "({0} / {1})", np.divide),
    ca.OP_NEG: Operation("NEG", 1, "(-{0})", np.negative),
    ca.OP_TWICE: Operation("TWICE", 1, "({0} + {0})", lambda a: a + a),
    ca.OP_SQ: Operation("SQ", 1, "({0} * {0})", lambda a: a * a),
    ca.OP_INV: Operation("INV", 1, "(1.0 / {0})", lambda a: 1.0 / a),
    ca.OP_SQRT: Operation("SQRT", 1, "sqrt({0})", np.sqrt),
    ca.OP_EXP: Operation("EXP", 1, "exp({0})", np.exp),
    ca.OP_LOG: Operation("LOG", 1, "log({0})", np.log),
    ca.OP_POW: Operation("POW", 2, "pow({0}, {1})", np.power),
    ca.OP_CONSTPOW: Operation("CONSTPOW", 2, "pow({0}, {1})", np.power),
    ca.OP_SIN: Operation("SIN", 1, "sin({0})", np.sin),
    ca.OP_COS: Operation("COS", 1, "cos({0})", np.cos),
    ca.OP_TAN: Operation("TAN", 1, "tan({0})", np.tan),
    ca.OP_ASIN: Operation("ASIN", 1, "asin({0})", np.arcsin),
    ca.OP_ACOS: Operation("ACOS", 1, "acos({0})", np.arccos),
    ca.OP_ATAN: Operation("ATAN", 1, "atan({0})", np.arctan),
    ca.OP_ATAN2: Operation("ATAN2", 2, "atan2({0}, {1})", np.arctan2),
    ca.OP_SINH: Operation("SINH", 1, "sinh({0})", np.sinh),
    ca.OP_COSH: Operation("COSH", 1, "cosh({0})", np.cosh),
    ca.OP_TANH: Operation("TANH", 1, "tanh({0})", np.tanh),
    ca.OP_FABS: Operation("FABS", 1, "fabs({0})", np.fabs),
    ca.OP_FLOOR: Operation("FLOOR", 1, "floor({0})", np.floor),
    ca.OP_CEIL: Operation("CEIL", 1, "ceil({0})", np.ceil),
    ca.OP_FMOD: Operation("FMOD", 2, "fmod({0}, {1})", np.fmod),
    # As comparisons, not fmin/fmax calls: those block vectorisation. Both
    # backends return the second operand when the comparison fails (NaN).
    ca.OP_FMIN: Operation("FMIN", 2, "(({0}) < ({1}) ? ({0}) : ({1}))", _select(np.less)),
    ca.OP_FMAX: Operation("FMAX", 2, "(({0}) > ({1}) ? ({0}) : ({1}))", _select(np.greater)),
    ca.OP_HYPOT: Operation("HYPOT", 2, "hypot({0}, {1})", np.hypot),
    ca.OP_COPYSIGN: Operation("COPYSIGN", 2, "copysign({0}, {1})", np.copysign),
    ca.OP_SIGN: Operation(
        "SIGN",
        1,
        "(({0}) > 0.0 ? 1.0 : (({0}) < 0.0 ? -1.0 : ({0})))",
        lambda a: np.where(a > 0, 1.0, np.where(a < 0, -1.0, a)),  # keeps -0.0 and NaN
    ),
    ca.OP_LT: Operation("LT", 2, "(double)({0} < {1})", _boolean(np.less)),
    ca.OP_LE: Operation("LE", 2, "(double)({0} <= {1})", _boolean(np.less_equal)),
    ca.OP_EQ: Operation("EQ", 2, "(double)({0} == {1})", _boolean(np.equal)),
    ca.OP_NE: Operation("NE", 2, "(double)({0} != {1})", _boolean(np.not_equal)),
    ca.OP_NOT: Operation("NOT", 1, "(double)(!({0}))", _boolean(lambda a: a == 0)),
    ca.OP_AND: Operation(
        "AND", 2, "(double)(({0}) && ({1}))", _boolean(lambda a, b: (a != 0) & (b != 0))
    ),
    ca.OP_OR: Operation(
        "OR", 2, "(double)(({0}) || ({1}))", _boolean(lambda a, b: (a != 0) | (b != 0))
    ),
    ca.OP_IF_ELSE_ZERO: Operation("IF_ELSE_ZERO", 2, "(({0}) ? ({1}) : 0.0)", _where),
}

# Vector versions of these exist in glibc's libmvec.
VECTOR_MATH = ("sin", "cos", "exp", "log")


@dataclass(frozen=True)
class Node:
    """One value of a :class:`Program`.

    Parameters
    ----------
    op : int
        A CasADi ``OP_*`` code: ``OP_INPUT``, ``OP_CONST`` or a key of :data:`OPS`.
    args : tuple of int
        Indices of the operand nodes (earlier in the program).
    value : float
        The constant, for ``OP_CONST``.
    source : tuple of int
        ``(input index, entry)`` for ``OP_INPUT``.
    """

    op: int
    args: tuple[int, ...] = ()
    value: float = 0.0
    source: tuple[int, int] = (-1, -1)


@dataclass(frozen=True)
class Program:
    """A straight-line program: nodes in evaluation order and the output nodes.

    Parameters
    ----------
    name : str
        The function's name.
    nodes : tuple of Node
        The values, each computed from earlier ones.
    outputs : tuple of tuple of int
        For each output, the node of each entry.
    input_sizes : tuple of int
        The length of each input vector.
    """

    name: str
    nodes: tuple[Node, ...]
    outputs: tuple[tuple[int, ...], ...]
    input_sizes: tuple[int, ...]

    @classmethod
    def from_function(cls, function: ca.Function) -> Program:
        """Read a CasADi SX function's instruction list.

        Parameters
        ----------
        function : casadi.Function
            An SX function with dense vector inputs and outputs.

        Returns
        -------
        Program
            The same computation in single-assignment form.

        Raises
        ------
        CompilationError
            If the function uses an operation without a translation, or holds
            a NaN constant.
        """
        nodes: list[Node] = []
        slots: dict[int, int] = {}
        outputs = [[-1] * function.nnz_out(i) for i in range(function.n_out())]
        names = {getattr(ca, n): n for n in dir(ca) if n.startswith("OP_")}
        for k in range(function.n_instructions()):
            op = function.instruction_id(k)
            operands = list(function.instruction_input(k))
            results = list(function.instruction_output(k))
            if op == ca.OP_OUTPUT:
                outputs[results[0]][results[1]] = slots[operands[0]]
                continue
            if op == ca.OP_CONST:
                value = float(function.instruction_constant(k))
                if value != value:  # NaN
                    message = (
                        f"{function.name()}: the expression holds a NaN constant, so every "
                        "result would be NaN (check the model's and the cost's parameters)"
                    )
                    raise CompilationError(message)
                node = Node(op, value=value)
            elif op == ca.OP_INPUT:
                node = Node(op, source=(operands[0], operands[1]))
            elif op in OPS:
                arity = OPS[op].arity
                node = Node(op, args=tuple(slots[a] for a in operands[:arity]))
            else:
                message = (
                    f"{function.name()}: the operation {names.get(op, op)} has no "
                    "translation in rs3kit.compile"
                )
                raise CompilationError(message)
            slots[results[0]] = len(nodes)
            nodes.append(node)
        for entries in outputs:
            for position, node_index in enumerate(entries):
                if node_index < 0:  # a structural zero
                    entries[position] = len(nodes)
                    nodes.append(Node(ca.OP_CONST, value=0.0))
        return cls(
            name=function.name(),
            nodes=tuple(nodes),
            outputs=tuple(tuple(entries) for entries in outputs),
            input_sizes=tuple(function.nnz_in(i) for i in range(function.n_in())),
        )

    def constant_in_loop(self, loop_inputs: Sequence[int]) -> tuple[bool, ...]:
        """Which nodes do not depend on the given inputs (hoistable out of a loop).

        Parameters
        ----------
        loop_inputs : sequence of int
            Inputs that change inside the loop.

        Returns
        -------
        tuple of bool
            For each node, whether its value is the same on every iteration.
        """
        varying = set(loop_inputs)
        constant: list[bool] = []
        for node in self.nodes:
            if node.op == ca.OP_INPUT:
                constant.append(node.source[0] not in varying)
            else:
                constant.append(all(constant[a] for a in node.args))
        return tuple(constant)

    def uses(self) -> set[str]:
        """The C function names the program calls.

        Returns
        -------
        set of str
            For instance ``{"sin", "cos"}``.
        """
        called = set()
        for node in self.nodes:
            if node.op in OPS:
                template = OPS[node.op].c
                if "(" in template and template[0].isalpha():
                    called.add(template.split("(")[0])
        return called


def _function(name: str, inputs: Sequence[ca.SX], outputs: Sequence[ca.SX]) -> ca.Function:
    """An SX function with common subexpressions eliminated and dense outputs.

    Parameters
    ----------
    name : str
        Its name.
    inputs : sequence of casadi.SX
        Symbolic input columns.
    outputs : sequence of casadi.SX
        Output expressions.

    Returns
    -------
    casadi.Function
        The function.
    """
    dense = [ca.cse(ca.densify(ca.SX(expression))) for expression in outputs]
    return ca.Function(name, list(inputs), dense)


def _clip(u: ca.SX, lower: FloatArray, upper: FloatArray) -> ca.SX:
    """Clip each control to its (finite) bounds.

    Parameters
    ----------
    u : casadi.SX of shape (nu, 1)
        Symbolic controls.
    lower, upper : ndarray of shape (nu,)
        Bounds; infinite ones are skipped.

    Returns
    -------
    casadi.SX of shape (nu, 1)
        The clipped controls.
    """
    clipped = ca.SX(u)
    for i in range(u.shape[0]):
        if np.isfinite(lower[i]):
            clipped[i] = ca.fmax(clipped[i], lower[i])
        if np.isfinite(upper[i]):
            clipped[i] = ca.fmin(clipped[i], upper[i])
    return clipped


def step_function(dynamics: SymbolicDynamics, *, clip: bool = True) -> ca.Function:
    """The one-step map ``x_next = F(x, clip(u), p)`` as a CasADi function.

    Parameters
    ----------
    dynamics : SymbolicDynamics
        The model.
    clip : bool, default True
        Clip the control to the model's bounds first; ``False`` gives
        ``F(x, u, p)`` for controls that are already where they should be
        (clipped by the caller, or carried past the bounds on purpose by
        unclipped noise).

    Returns
    -------
    casadi.Function
        ``step(x (nx), u (nu), p (n_params)) -> x_next (nx)``; differentiate
        it with CasADi (``jacobian``) for linearisations.
    """
    x = ca.SX.sym("x", dynamics.nx)
    u = ca.SX.sym("u", dynamics.nu)
    p = ca.SX.sym("p", dynamics.n_params)
    applied = _clip(u, dynamics.control_lower, dynamics.control_upper) if clip else u
    return _function("step", [x, u, p], [dynamics.symbolic_step(x, applied, p)])


def step_program(dynamics: SymbolicDynamics, *, clip: bool = True) -> Program:
    """The program of :func:`step_function`.

    Parameters
    ----------
    dynamics : SymbolicDynamics
        The model.
    clip : bool, default True
        As for :func:`step_function`.

    Returns
    -------
    Program
        Inputs ``(x, u, p)``, output ``x_next``.
    """
    return Program.from_function(step_function(dynamics, clip=clip))


def rollout_programs(
    dynamics: SymbolicDynamics,
    cost: SymbolicCost,
    policy: SymbolicPolicy | None = None,
    *,
    noise_model: str = "clipped",
    feedback: bool = False,
) -> tuple[Program, Program]:
    """The stage and terminal programs of a closed-loop rollout.

    Parameters
    ----------
    dynamics : SymbolicDynamics
        The model.
    cost : SymbolicCost
        The trajectory cost.
    policy : SymbolicPolicy, optional
        The control law ``pi(x, eta_t)``; open loop (``u = eta_t``) by default.
    noise_model : {"clipped", "unclipped"}, default "clipped"
        Where the noise enters: the applied control is
        ``u = clip(pi(x, eta_t) + w)`` or ``u = clip(pi(x, eta_t)) + w``.
    feedback : bool, default False
        Add the ancillary feedback of closed-loop scenario prediction
        (:class:`~rs3kit.compile.Tube`): the planned control becomes
        ``pi(x, eta_t) + K_t (x - xbar_t)``, with two more inputs.

    Returns
    -------
    stage : Program
        Inputs ``(x, eta_t, w, p)`` -- state, the policy's parameters at this
        step, additive noise, parameters -- and with ``feedback`` also
        ``(K_t, xbar_t)``: the gain ``(nu, nx)`` row-major (entry ``i * nx +
        j`` is ``K_t[i, j]``) and the nominal state ``(nx,)``; outputs
        ``(x_next, l, u, g)`` with
        the applied control ``u``, the stage cost ``l(x, u)`` and the
        constraints ``g(x_next, u)`` of the state reached
        ``(n_constraints,)``.
    terminal : Program
        Inputs ``(x, p)``, output the terminal cost ``g(x)``.

    Raises
    ------
    ShapeError
        If the cost does not return scalars.
    """
    x = ca.SX.sym("x", dynamics.nx)
    v = ca.SX.sym("v", dynamics.nu if policy is None else policy.block_size)
    w = ca.SX.sym("w", dynamics.nu)
    p = ca.SX.sym("p", dynamics.n_params)
    planned = v if policy is None else ca.SX(policy.symbolic_control(x, v))
    if planned.shape != (dynamics.nu, 1):
        message = f"the policy's control must be an SX column of {dynamics.nu}, got {planned.shape}"
        raise ShapeError(message)
    inputs = [x, v, w, p]
    if feedback:
        gain = ca.SX.sym("k", dynamics.nu * dynamics.nx)
        nominal = ca.SX.sym("xbar", dynamics.nx)
        matrix = ca.reshape(gain, dynamics.nx, dynamics.nu).T  # row-major (nu, nx)
        planned = planned + ca.mtimes(matrix, x - nominal)
        inputs += [gain, nominal]
    lower, upper = dynamics.control_lower, dynamics.control_upper
    if check_noise_model(noise_model) == "clipped":
        applied = _clip(planned + w, lower, upper)
    else:
        applied = _clip(planned, lower, upper) + w
    running = ca.SX(cost.symbolic_running(x, applied))
    terminal = ca.SX(cost.symbolic_terminal(x))
    for name, value in (("running", running), ("terminal", terminal)):
        if value.shape != (1, 1):
            message = (
                f"{type(cost).__name__}.symbolic_{name} must return a scalar, "
                f"got shape {value.shape}"
            )
            raise ShapeError(message)
    x_next = ca.SX(dynamics.symbolic_step(x, applied, p))
    constraints = ca.SX(cost.symbolic_constraints(x_next, applied))
    n_constraints = cost.n_constraints
    if constraints.shape != (n_constraints, 1) and not (
        n_constraints == 0 and constraints.numel() == 0
    ):
        message = (
            f"{type(cost).__name__}.symbolic_constraints must return shape "
            f"(n_constraints, 1) = ({n_constraints}, 1), got {constraints.shape}"
        )
        raise ShapeError(message)
    stage = _function("stage", inputs, [x_next, running, applied, ca.densify(constraints)])
    final = _function("terminal", [x, p], [terminal])
    return Program.from_function(stage), Program.from_function(final)
