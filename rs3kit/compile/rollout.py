"""Compiled rollouts and steps: the public entry points of :mod:`rs3kit.compile`."""

from __future__ import annotations

import ctypes
import os
import warnings
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import (
    as_array,
    check_cost_dimensions,
    check_finite,
    check_model_dimensions,
    check_noise_model,
    check_positive_int,
    real_array,
)
from rs3kit.compile.build import (
    BuildFailure,
    CompilerUnavailable,
    load_library,
    vector_math_available,
)
from rs3kit.compile.codegen import rollout_source, step_source
from rs3kit.compile.graph import Program, rollout_programs, step_program
from rs3kit.compile.numpy_backend import numpy_rollout, numpy_step
from rs3kit.compile.protocol import RecordingRollout, RolloutResult, Tube
from rs3kit.costs.base import Cost
from rs3kit.costs.symbolic import SymbolicCost
from rs3kit.dynamics.base import Dynamics
from rs3kit.dynamics.symbolic import SymbolicDynamics
from rs3kit.exceptions import FallbackWarning, ShapeError
from rs3kit.policies.base import Policy
from rs3kit.policies.symbolic import SymbolicPolicy

__all__ = ["CompiledRollout", "CompiledStep", "compile_rollout", "compile_step"]

FloatArray = NDArray[np.float64]
Backend = Literal["auto", "c", "numpy", "torch"]

_DOUBLE_P = ctypes.POINTER(ctypes.c_double)
_warned_fallback = False

# Work per thread, in instruction-sample-steps (sample-steps times the
# program's instructions), below which another thread costs more than it
# saves. Measured on the 2-core development machine (benchmarks/threads.py):
# one and two threads break even near 1e6 (about 0.1 ms on one core: the
# pendulum at 10 000 sample-steps, the cart-pole at 3 000); at 1.5e6 the
# second thread gains about 20 %.
_PARALLEL_MIN_WORK = 1_500_000


def _pointer(array: FloatArray | None) -> ctypes._Pointer | None:  # type: ignore[type-arg]
    """A ``double *`` into a C-contiguous float64 array (``NULL`` for ``None``)."""
    return None if array is None else array.ctypes.data_as(_DOUBLE_P)


def _threads(work: int, requested: int | None) -> int:
    """The OpenMP thread count for ``work`` instruction-sample-steps.

    Each thread gets at least ``_PARALLEL_MIN_WORK``, up to the cores this
    process may use; ``RS3KIT_NUM_THREADS`` caps it for the process (sweep
    workers set it to 1: their parallelism is across episodes). An explicit
    ``requested`` count wins.
    """
    if requested is not None:
        return requested
    if work < 2 * _PARALLEL_MIN_WORK:
        return 1  # whatever the cap: the common case of a control step, decided fast
    cap = os.environ.get("RS3KIT_NUM_THREADS")
    if cap is not None and cap.isdigit() and int(cap) > 0:
        limit = int(cap)
    else:
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
        limit = max(1, cores or 1)
    return max(1, min(limit, work // _PARALLEL_MIN_WORK))


def _rollout_kernel(library: ctypes.CDLL) -> Callable[..., int]:
    """The library's ``rs3_rollout`` with its argument types (see :func:`rollout_source`)."""
    kernel = library.rs3_rollout
    kernel.restype = ctypes.c_int
    pointer = ctypes.c_void_p
    kernel.argtypes = [
        *([ctypes.c_long] * 3),
        ctypes.c_int,
        *([pointer] * 4),
        ctypes.c_long,
        ctypes.c_long,
        *([pointer] * 6),
        ctypes.c_long,
    ]
    return kernel  # type: ignore[no-any-return]


def _resolve_backend(backend: Backend, build: object) -> tuple[str, object]:
    """Build the C kernel or fall back to numpy, as ``backend`` asks.

    Parameters
    ----------
    backend : {"auto", "c", "numpy"}
        The request.
    build : callable
        Builds and returns the C library (may raise :class:`CompilerUnavailable`).

    Returns
    -------
    name : str
        ``"c"`` or ``"numpy"``.
    library : ctypes.CDLL or None
        The library, for ``"c"``.
    """
    global _warned_fallback  # one warning per process
    if backend not in ("auto", "c", "numpy"):
        message = f"backend must be 'auto', 'c' or 'numpy', got {backend!r}"
        raise ValueError(message)
    if backend == "numpy":
        return "numpy", None
    try:
        return "c", build()  # type: ignore[operator]
    except (CompilerUnavailable, BuildFailure) as error:
        if backend == "c":
            raise
        if not _warned_fallback:
            _warned_fallback = True
            reason = str(error).splitlines()[0]
            message = (
                f"{reason}; rollouts use the numpy backend, which is much slower. "
                "Install gcc with OpenMP (or set RS3KIT_CC) for compiled kernels."
            )
            warnings.warn(message, FallbackWarning, stacklevel=4)
        return "numpy", None


def scenario_inputs(
    dynamics: Dynamics,
    horizon: int,
    n: int,
    x0: ArrayLike,
    params: ArrayLike | None,
    noise: ArrayLike | None,
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """Validate a rollout's scenario inputs and lay them out C-contiguous.

    Parameters
    ----------
    dynamics : Dynamics
        The model.
    horizon : int
        ``T``.
    n : int
        ``N``, the number of candidates.
    x0 : array_like of shape (M, nx)
        Initial states.
    params : array_like of shape (M, n_params) or None
        Parameters (nominal when ``None``).
    noise : array_like of shape (M, T, nu) or (N, M, T, nu), or None
        Additive control noise.

    Returns
    -------
    x0 : ndarray of shape (M, nx)
        Initial states.
    params : ndarray of shape (M, n_params)
        Parameters.
    noise : ndarray of shape (M, T, nu) or (N, M, T, nu), or None
        The noise.

    Raises
    ------
    ShapeError
        If a shape is wrong.
    ValueError
        If an input is not finite.
    """
    d = dynamics
    x0_array = as_array(x0, "x0", ndim=2, shape=(None, d.nx))
    m = x0_array.shape[0]
    if params is None:
        params = np.broadcast_to(d.nominal_parameters, (m, d.n_params))
    params_array = as_array(params, "params", ndim=2, shape=(m, d.n_params), min_size=0)
    arrays = [("x0", x0_array), ("params", params_array)]
    noise_array = None
    if noise is not None:
        noise_array = real_array(noise, "noise")
        if noise_array.shape not in ((m, horizon, d.nu), (n, m, horizon, d.nu)):
            message = (
                f"noise must have shape (M, T, nu) = {(m, horizon, d.nu)} or "
                f"(N, M, T, nu) = {(n, m, horizon, d.nu)}, got {noise_array.shape}"
            )
            raise ShapeError(message)
        arrays.append(("noise", noise_array))
    for name, array in arrays:
        check_finite(array, name)
    return (
        np.ascontiguousarray(x0_array),
        np.ascontiguousarray(params_array),
        None if noise_array is None else np.ascontiguousarray(noise_array),
    )


class BatchedRollout(ABC):
    """What the built-in rollouts share: the validated call and the record path.

    Subclasses set ``dynamics``, ``cost``, ``horizon``, ``policy``, ``nx``,
    ``nu``, ``block`` and ``noise_model`` and implement ``_run``; :meth:`__call__` returns
    the costs, :meth:`trajectories` the states and controls too (the
    :class:`~rs3kit.compile.RecordingRollout` protocol).
    """

    dynamics: Dynamics
    cost: Cost
    horizon: int
    policy: Policy | None
    nx: int
    nu: int
    block: int
    noise_model: str

    def _inputs(
        self, x0: ArrayLike, params: ArrayLike | None, blocks: ArrayLike, noise: ArrayLike | None
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
        """Validate and lay out the inputs as C-contiguous float64 arrays."""
        blocks_array = as_array(blocks, "blocks", ndim=3, shape=(None, self.horizon, self.block))
        check_finite(blocks_array, "blocks")
        x0_array, params_array, noise_array = scenario_inputs(
            self.dynamics, self.horizon, blocks_array.shape[0], x0, params, noise
        )
        return x0_array, params_array, np.ascontiguousarray(blocks_array), noise_array

    #: The rollout takes ``tube=`` (closed-loop scenario prediction, :class:`Tube`).
    accepts_tube = True

    @abstractmethod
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
        """Validate and run; return costs, when recording states and controls, and violations.

        The violations are ``(N, M, n_constraints)``: each trajectory's worst
        value of each of the cost's constraints (``+inf`` if it diverged).
        With a ``tube`` the scenarios run under its feedback around each
        candidate's nominal trajectory (:meth:`nominal_states`).
        """

    def nominal_states(self, blocks: ArrayLike, tube: Tube) -> FloatArray:
        """Each candidate's nominal trajectory: from the tube's ``x0`` and ``params``, no noise.

        Parameters
        ----------
        blocks : array_like of shape (N, T, block_size)
            Each candidate's policy parameters.
        tube : Tube
            The nominal initial state and parameters (its gains are not used:
            the nominal run has no deviation to feed back).

        Returns
        -------
        ndarray of shape (N, T + 1, nx)
            The states, C-contiguous.
        """
        tube = self._checked_tube(tube)
        states = self._run(tube.x0[None], tube.params[None], blocks, None, record=True)[1]
        if states is None:  # pragma: no cover - every backend records
            message = "the backend did not record the nominal trajectories"
            raise RuntimeError(message)
        return np.ascontiguousarray(states[:, 0])

    def _checked_tube(self, tube: Tube | None) -> Tube | None:
        """``tube`` checked against this rollout's dimensions (``None`` passes)."""
        if tube is None:
            return None
        if not isinstance(tube, Tube):
            message = f"tube must be a Tube, got {type(tube).__name__}"
            raise TypeError(message)
        return tube.check(self.horizon, self.nx, self.nu, self.dynamics.n_params)

    def __call__(
        self,
        x0: ArrayLike,
        params: ArrayLike | None,
        blocks: ArrayLike,
        noise: ArrayLike | None = None,
        *,
        tube: Tube | None = None,
    ) -> FloatArray:
        """Trajectory costs of every candidate in every scenario.

        Parameters
        ----------
        x0 : array_like of shape (M, nx)
            Initial state of each scenario.
        params : array_like of shape (M, n_params) or None
            Model parameters of each scenario (``None``: nominal).
        blocks : array_like of shape (N, T, block_size)
            Each candidate's policy parameters laid out by
            :meth:`Policy.blocks <rs3kit.policies.Policy.blocks>`; open loop
            (no policy), the planned controls ``(N, T, nu)``.
        noise : array_like of shape (M, T, nu) or (N, M, T, nu), optional
            Additive control noise: shared by all candidates (common random
            numbers) or one per candidate and scenario. None: no noise.
        tube : Tube, optional
            Closed-loop scenario prediction: every scenario runs under the
            tube's feedback around its candidate's nominal trajectory,
            ``u_t = clip(pi(x_t, eta_t) + K_t (x_t - xbar_t) + w_t)``.

        Returns
        -------
        ndarray of shape (N, M)
            ``g(x_T) + sum_t l(x_t, u_t)`` with the applied controls
            ``u_t = clip(pi(x_t, eta_t) + w_t)``; ``+inf`` where the
            trajectory diverged (a non-finite cost or state).

        Raises
        ------
        ShapeError
            If a shape is wrong.
        ValueError
            If an input holds NaN or inf.
        """
        return self._run(x0, params, blocks, noise, record=False, tube=tube)[0]

    @property
    def n_constraints(self) -> int:
        """The number of constraints of the cost (``cost.n_constraints``)."""
        return int(self.cost.n_constraints)

    def costs_and_violations(
        self,
        x0: ArrayLike,
        params: ArrayLike | None,
        blocks: ArrayLike,
        noise: ArrayLike | None = None,
        *,
        tube: Tube | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        r"""Trajectory costs and the worst value of each constraint along each trajectory.

        Parameters
        ----------
        x0 : array_like of shape (M, nx)
            Initial state of each scenario.
        params : array_like of shape (M, n_params) or None
            Model parameters of each scenario (``None``: nominal).
        blocks : array_like of shape (N, T, block_size)
            Each candidate's policy parameters (see :meth:`__call__`).
        noise : array_like of shape (M, T, nu) or (N, M, T, nu), optional
            Additive control noise (see :meth:`__call__`).
        tube : Tube, optional
            Closed-loop scenario prediction (see :meth:`__call__`).

        Returns
        -------
        costs : ndarray of shape (N, M)
            As :meth:`__call__`.
        violations : ndarray of shape (N, M, n_constraints)
            :math:`\max_{t=0}^{T-1} g_c(x_{t+1}, u_t)` for each of the cost's
            constraints (positive: violated somewhere); ``+inf`` where the
            trajectory diverged.
        """
        costs, _, _, violations = self._run(x0, params, blocks, noise, record=False, tube=tube)
        return costs, violations

    def trajectories(
        self,
        x0: ArrayLike,
        params: ArrayLike | None,
        blocks: ArrayLike,
        noise: ArrayLike | None = None,
        *,
        tube: Tube | None = None,
    ) -> RolloutResult:
        """Costs, states and applied controls of every rollout.

        Parameters
        ----------
        x0 : array_like of shape (M, nx)
            Initial state of each scenario.
        params : array_like of shape (M, n_params) or None
            Model parameters of each scenario (``None``: nominal).
        blocks : array_like of shape (N, T, block_size)
            Each candidate's policy parameters (see :meth:`__call__`).
        noise : array_like of shape (M, T, nu) or (N, M, T, nu), optional
            Additive control noise (see :meth:`__call__`).
        tube : Tube, optional
            Closed-loop scenario prediction (see :meth:`__call__`).

        Returns
        -------
        RolloutResult
            Costs ``(N, M)``, states ``(N, M, T + 1, nx)``, applied
            controls ``(N, M, T, nu)`` and the constraints' worst values
            ``(N, M, n_constraints)``.
        """
        costs, states, applied, violations = self._run(
            x0, params, blocks, noise, record=True, tube=tube
        )
        if states is None or applied is None:
            message = "the backend did not record the trajectories"
            raise RuntimeError(message)
        return RolloutResult(costs=costs, states=states, controls=applied, violations=violations)


class CompiledRollout(BatchedRollout):
    """The fused rollout: a symbolic model, cost and policy in one generated kernel.

    Made by :func:`compile_rollout`; call it to get costs ``(N, M)`` or use
    :meth:`trajectories` for the states too (a
    :class:`~rs3kit.compile.RecordingRollout`).

    Parameters
    ----------
    dynamics : SymbolicDynamics
        The model.
    cost : SymbolicCost
        The trajectory cost.
    horizon : int
        The number of steps ``T``.
    backend : {"c", "numpy"}
        The resolved backend.
    stage, terminal : Program
        The programs the backend runs.
    library : ctypes.CDLL or None
        The compiled kernel, for the ``"c"`` backend.
    num_threads : int or None
        OpenMP threads (``None``: chosen per call from the work, see
        :func:`compile_rollout`).
    policy : SymbolicPolicy or None
        The control law in the loop (``None``: open loop).
    dtype : {"float64", "float32"}, default "float64"
        What the C kernel computes in (inputs are converted, costs and
        trajectories returned as float64).
    noise_model : {"clipped", "unclipped"}, default "clipped"
        Where the noise enters the stage program (see :func:`compile_rollout`).
    tube_build : callable, optional
        Returns the stage program with the tube's feedback and, on the C
        backend, its library (:func:`compile_rollout` passes one); called
        on the first rollout with a :class:`~rs3kit.compile.Tube`.

    Attributes
    ----------
    instructions : int
        Operations of one time step of the program (the work measure of the
        thread count).
    """

    def __init__(
        self,
        dynamics: SymbolicDynamics,
        cost: SymbolicCost,
        horizon: int,
        backend: str,
        stage: Program,
        terminal: Program,
        library: ctypes.CDLL | None,
        num_threads: int | None,
        policy: SymbolicPolicy | None = None,
        dtype: str = "float64",
        noise_model: str = "clipped",
        tube_build: Callable[[], tuple[Program, ctypes.CDLL | None]] | None = None,
    ) -> None:
        self.noise_model = noise_model
        self._tube_build = tube_build
        self._tube: tuple[Program, Callable[..., int] | None, ctypes.CDLL | None] | None = None
        self.dynamics = dynamics
        self.cost = cost
        self.horizon = horizon
        self.policy = policy
        self.nx, self.nu = dynamics.nx, dynamics.nu
        self.block = dynamics.nu if policy is None else policy.block_size
        self.backend = backend
        self.dtype = dtype if library is not None else "float64"
        self.num_threads = num_threads
        self._stage = stage
        self._terminal = terminal
        self.instructions = len(stage.nodes)
        self._library = library
        self._kernel = None if library is None else _rollout_kernel(library)

    @property
    def tube_library(self) -> ctypes.CDLL | None:
        """The C library with the tube's feedback compiled in (built on first use; C only)."""
        return self._tube_parts()[2]

    def _tube_parts(self) -> tuple[Program, Callable[..., int] | None, ctypes.CDLL | None]:
        """The feedback stage program and its kernel (``None`` on the numpy backend)."""
        if self._tube is None:
            if self._tube_build is None:
                message = (
                    "this CompiledRollout was made without its tube build: make it with "
                    "compile_rollout for closed-loop scenario prediction"
                )
                raise ValueError(message)
            stage, library = self._tube_build()
            kernel = None if library is None else _rollout_kernel(library)
            self._tube = (stage, kernel, library)  # type: ignore[assignment]
        return self._tube  # type: ignore[return-value]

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
        """Run the backend; return costs, states and controls (when recording), violations."""
        tube = self._checked_tube(tube)
        x0_c, params_c, blocks_c, noise_c = self._inputs(x0, params, blocks, noise)
        n, horizon, _ = blocks_c.shape
        nu = self.dynamics.nu
        m, nx = x0_c.shape
        shared = noise_c is None or noise_c.ndim == 3
        if noise_c is None:
            noise_c = np.zeros((1, horizon, nu))
            strides = (0, 0)
        else:
            strides = (0, 1) if shared else (m, 1)
        stage, kernel = self._stage, self._kernel
        feedback: tuple[FloatArray, FloatArray] | None = None
        if tube is not None:
            stage, kernel, _ = self._tube_parts()
            feedback = (tube.gains, self.nominal_states(blocks_c, tube))
        if kernel is None:
            if noise_c.shape[0] == 1 and m > 1 and strides == (0, 0):
                noise_c = np.broadcast_to(noise_c, (m, horizon, nu))
            return numpy_rollout(
                stage,
                self._terminal,
                x0_c,
                params_c,
                blocks_c,
                noise_c,
                shared_noise=shared,
                record=record,
                feedback=feedback,
            )
        real = np.dtype(self.dtype)
        if real != np.float64 and max(n * horizon * self.block, n * m * horizon * nu) >= 2**31:
            message = (
                f"a float32 kernel indexes with 32-bit offsets: N * T * block = "
                f"{n * horizon * self.block} and N * M * T * nu = {n * m * horizon * nu} must be "
                "below 2**31 (split the batch or use float64)"
            )
            raise ValueError(message)
        arrays = (x0_c, params_c, blocks_c, noise_c, *(() if feedback is None else feedback))
        inputs = [np.ascontiguousarray(a, dtype=real) for a in arrays]
        costs = np.empty((n, m), dtype=real)
        states = np.empty((n, m, horizon + 1, nx), dtype=real) if record else None
        applied = np.empty((n, m, horizon, nu), dtype=real) if record else None
        n_c = self.n_constraints
        violations = np.empty((n, m, n_c), dtype=real)
        kernel(
            n,
            m,
            horizon,
            _threads(n * m * horizon * self.instructions, self.num_threads),
            *(a.ctypes.data for a in inputs[:4]),
            strides[0],
            strides[1],
            costs.ctypes.data,
            None if states is None else states.ctypes.data,
            None if applied is None else applied.ctypes.data,
            violations.ctypes.data if n_c else None,
            *(
                (None, None, 0)
                if feedback is None
                else (inputs[4].ctypes.data, inputs[5].ctypes.data, 1)
            ),
        )
        if real != np.float64:
            costs = costs.astype(np.float64)
            states = None if states is None else states.astype(np.float64)
            applied = None if applied is None else applied.astype(np.float64)
            violations = violations.astype(np.float64)
        return costs, states, applied, violations

    def __repr__(self) -> str:
        """Summarise the rollout."""
        return (
            f"CompiledRollout({self.dynamics!r}, horizon={self.horizon}, backend={self.backend!r})"
        )


def compile_rollout(
    dynamics: Dynamics,
    cost: Cost,
    horizon: int,
    *,
    backend: Backend = "auto",
    strict: bool = False,
    num_threads: int | None = None,
    policy: Policy | None = None,
    stepped: bool = False,
    dtype: str = "float64",
    noise_model: str = "clipped",
    device: str = "cpu",
    torch_compile: str = "none",
) -> RecordingRollout:
    """Build the fastest batched rollout of a model, a cost and a policy.

    A :class:`~rs3kit.dynamics.SymbolicDynamics` with a
    :class:`~rs3kit.costs.SymbolicCost` and a
    :class:`~rs3kit.policies.SymbolicPolicy` (or no policy: open loop) get
    the fused kernel, :class:`CompiledRollout`: the whole closed loop in
    generated C. Anything else gets a :class:`~rs3kit.compile.SteppedRollout`,
    which runs the time loop in Python with one batched call per step of the
    policy's ``act_batch``, the cost and the model (a symbolic model through
    its compiled step kernel, a numeric one through its ``_step``). Both
    follow the :class:`~rs3kit.compile.Rollout` protocol.

    Parameters
    ----------
    dynamics : Dynamics
        The model.
    cost : Cost
        The trajectory cost.
    horizon : int
        Steps per rollout ``T``; the policy's horizon when a policy is given
        (the fused kernel itself takes ``T`` at run time, so rollouts of other
        horizons reuse the same build).
    backend : {"auto", "c", "numpy", "torch"}, default "auto"
        For a symbolic model: ``"c"``, generated C compiled with the system
        compiler (error if there is none); ``"numpy"``, the vectorised numpy
        translation of the same graph; ``"auto"``, C when a compiler builds
        it, else numpy with one :class:`~rs3kit.exceptions.FallbackWarning`
        (an untranslated operation is an error with every backend);
        ``"torch"``, the same graph as torch code on ``device``
        (:class:`~rs3kit.compile.TorchRollout`: a symbolic model and cost,
        any policy; torch must be installed). A numeric model runs its own
        code whatever the backend, except ``"torch"``, which refuses it.
    strict : bool, default False
        Build without FMA contraction and with scalar libm, so that the C
        kernel rounds exactly like the numpy backend: bit-identical for
        models made of arithmetic, ``sqrt``, ``sin``, ``cos``, ``floor``,
        ``fabs``, comparisons and ``if_else`` (the built-in systems).
        numpy's own SIMD ``exp``, ``log``, ``pow``, ``tan``, ``tanh``,
        inverse trigonometric and hyperbolic functions may differ from libm
        in the last bit. Slower.
    num_threads : int, optional
        OpenMP threads of the fused kernel. By default each call chooses from
        its work (``N M T`` times the instructions per step): one thread
        below about 1.5 million instruction-sample-steps per thread (the
        break-even point measured on a 2-core machine), more above, up to the
        cores available or ``RS3KIT_NUM_THREADS``. Idle threads wait
        passively (``OMP_WAIT_POLICY=PASSIVE`` unless set), so a busy machine
        does not make a step slower than one thread would.
    policy : Policy, optional
        The control law in the loop, ``u_t = clip(pi(x_t, eta_t) + w_t)``;
        open loop by default.
    stepped : bool, default False
        Build the stepped rollout even when everything is symbolic (the same
        costs as the fused kernel, to rounding).
    dtype : {"float64", "float32"}, default "float64"
        What the fused C kernel computes in. ``"float32"`` holds twice as
        many samples per vector register (16 with AVX-512, 8 with AVX2) and
        uses the float versions of the math functions: about twice the
        throughput, at a
        relative error near ``1e-6`` per step in the costs (see the guide's
        accuracy study). It needs the C backend (``backend="numpy"`` is an
        error; ``"auto"`` without a compiler falls back to the float64 numpy
        backend, with the warning), and the controller's in-kernel
        iteration is float64 only (a float32 rollout draws with numpy).
    noise_model : {"clipped", "unclipped"}, default "clipped"
        Where the noise ``w_t`` enters: ``u_t = clip(pi(x_t, eta_t) + w_t)``
        (the noise stays inside the bounds) or ``u_t = clip(pi(x_t, eta_t))
        + w_t`` (it adds to the bounded control, as a disturbance after the
        actuator's limit would). It must be the scenario source's
        (:attr:`~rs3kit.scenarios.ScenarioSource.noise_model`) and, for a
        faithful model, the plant's (:func:`~rs3kit.sim.simulate`).
    device : str, default "cpu"
        Where the torch backend computes: ``"cpu"``, ``"cuda"`` or
        ``"cuda:K"`` (the other backends run on the CPU only).
    torch_compile : {"none", "step", "rollout", "graph"}, default "none"
        For ``backend="torch"``: ``torch.compile`` the time step or the
        whole rollout, or replay the compiled steps as one CUDA graph (see
        :class:`~rs3kit.compile.TorchRollout` and the guide's section on the
        torch backend); ``"none"`` runs eagerly.

    Returns
    -------
    CompiledRollout, SteppedRollout or TorchRollout
        Call it with ``(x0, params, blocks, noise)``.

    Raises
    ------
    TypeError
        If an argument is not a Dynamics, Cost or Policy.
    ShapeError
        If the policy's or the cost's dimensions are not the model's.
    ValueError
        If the policy's horizon is not ``horizon``.
    CompilationError
        If the model uses an untranslated operation or the C build fails.

    Notes
    -----
    The compiled library is cached per user under a hash of the generated
    source (see :mod:`rs3kit.compile.build`): a second call with the same
    model and cost loads it in milliseconds.
    """
    for name, value, kind in (("dynamics", dynamics, Dynamics), ("cost", cost, Cost)):
        if not isinstance(value, kind):
            message = f"{name} must be a {kind.__name__}, got {type(value).__name__}"
            raise TypeError(message)
    check_cost_dimensions(cost, dynamics)
    horizon = check_positive_int(horizon, "horizon")
    if dtype not in ("float64", "float32"):
        message = f"dtype must be 'float64' or 'float32', got {dtype!r}"
        raise ValueError(message)
    if backend not in ("auto", "c", "numpy", "torch"):
        message = f"backend must be 'auto', 'c', 'numpy' or 'torch', got {backend!r}"
        raise ValueError(message)
    if backend != "torch" and (device != "cpu" or torch_compile != "none"):
        message = (
            f"device={device!r} and torch_compile={torch_compile!r} apply to backend='torch' "
            f"only, got backend={backend!r}"
        )
        raise ValueError(message)
    if backend == "torch" and (strict or stepped):
        message = "strict and stepped apply to the C and numpy backends, not to backend='torch'"
        raise ValueError(message)
    if dtype == "float32" and backend == "numpy":
        message = "dtype='float32' needs the C backend (the numpy backend computes in float64)"
        raise ValueError(message)
    if dtype == "float32" and strict:
        message = "strict=True rounds like the float64 numpy backend: it needs dtype='float64'"
        raise ValueError(message)
    if num_threads is not None:
        num_threads = check_positive_int(num_threads, "num_threads")
    check_noise_model(noise_model)
    if policy is not None:
        if not isinstance(policy, Policy):
            message = f"policy must be a Policy, got {type(policy).__name__}"
            raise TypeError(message)
        check_model_dimensions("policy", policy, dynamics)
        if policy.horizon != horizon:
            message = f"horizon={horizon} is not the policy's horizon {policy.horizon}"
            raise ValueError(message)
    if backend == "torch":
        from rs3kit.compile.torch_backend import torch_rollout_of

        return torch_rollout_of(
            dynamics,
            cost,
            horizon,
            policy,
            device=device,
            dtype=dtype,
            torch_compile=torch_compile,
            noise_model=noise_model,
        )
    fused = (
        isinstance(dynamics, SymbolicDynamics)
        and isinstance(cost, SymbolicCost)
        and (policy is None or isinstance(policy, SymbolicPolicy))
        and not stepped
    )
    if not fused:
        if dtype != "float64":
            message = (
                f"dtype={dtype!r} needs the fused C kernel (a symbolic model, cost and policy) "
                "or backend='torch'; the stepped rollout of a numeric component computes in "
                "float64"
            )
            raise ValueError(message)
        from rs3kit.compile.stepped import SteppedRollout
        from rs3kit.policies.open_loop import OpenLoopPolicy

        law = OpenLoopPolicy(dynamics.nx, dynamics.nu, horizon) if policy is None else policy
        step = None
        if isinstance(dynamics, SymbolicDynamics):
            step = compile_step(dynamics, backend=backend, strict=strict, clip=False)
        return SteppedRollout(dynamics, cost, horizon, law, step, noise_model=noise_model)
    stage, terminal = rollout_programs(  # type: ignore[arg-type]
        dynamics, cost, policy, noise_model=noise_model
    )

    def build(program: Program = stage) -> ctypes.CDLL:
        vector = not strict and vector_math_available()
        source = rollout_source(
            program, terminal, vector_math=vector, dtype=dtype, inline_trig=not strict
        )
        return load_library(source, strict=strict)

    name, library = _resolve_backend(backend, build)

    def tube_build() -> tuple[Program, ctypes.CDLL | None]:
        """The stage program with the tube's feedback, and its C build (on the C backend)."""
        feedback, _ = rollout_programs(  # type: ignore[arg-type]
            dynamics, cost, policy, noise_model=noise_model, feedback=True
        )
        return feedback, (build(feedback) if name == "c" else None)

    return CompiledRollout(
        dynamics,  # type: ignore[arg-type]
        cost,  # type: ignore[arg-type]
        horizon,
        name,
        stage,
        terminal,
        library,  # type: ignore[arg-type]
        num_threads,
        policy,  # type: ignore[arg-type]
        dtype,
        noise_model,
        tube_build,
    )


class CompiledStep:
    """The batched one-step map of a model, ``(B, nx), (B, nu), (B, n_params) -> (B, nx)``.

    Made by :func:`compile_step`; :meth:`SymbolicDynamics.step` uses one.

    Parameters
    ----------
    dynamics : SymbolicDynamics
        The model.
    backend : {"c", "numpy"}
        The resolved backend.
    program : Program
        The step program.
    library : ctypes.CDLL or None
        The compiled kernel, for ``"c"``.
    """

    def __init__(
        self,
        dynamics: SymbolicDynamics,
        backend: str,
        program: Program,
        library: ctypes.CDLL | None,
    ) -> None:
        self.dynamics = dynamics
        self.backend = backend
        self._program = program
        self._kernel = None
        if library is not None:
            kernel = library.rs3_step
            kernel.restype = ctypes.c_int
            kernel.argtypes = [ctypes.c_long, ctypes.c_int, *([_DOUBLE_P] * 4)]
            self._kernel = kernel

    def __call__(self, x: FloatArray, u: FloatArray, params: FloatArray) -> FloatArray:
        """Advance a batch by one step (controls are clipped inside).

        Parameters
        ----------
        x : ndarray of shape (B, nx)
            States.
        u : ndarray of shape (B, nu)
            Controls.
        params : ndarray of shape (B, n_params)
            Parameters.

        Returns
        -------
        ndarray of shape (B, nx)
            The next states.
        """
        d = self.dynamics
        x_c = np.ascontiguousarray(as_array(x, "x", ndim=2, shape=(None, d.nx), min_size=0))
        batch = x_c.shape[0]
        u_c = np.ascontiguousarray(as_array(u, "u", ndim=2, shape=(batch, d.nu), min_size=0))
        p_c = np.ascontiguousarray(
            as_array(params, "params", ndim=2, shape=(batch, d.n_params), min_size=0)
        )
        for name, array in (("x", x_c), ("u", u_c), ("params", p_c)):
            check_finite(array, name)
        if batch == 0:
            return np.empty((0, d.nx))
        return self.apply(x_c, u_c, p_c)

    def apply(self, x: FloatArray, u: FloatArray, params: FloatArray) -> FloatArray:
        """Advance C-contiguous float64 rows without checks (NaN passes through).

        Parameters
        ----------
        x : ndarray of shape (B, nx)
            States, ``B >= 1``.
        u : ndarray of shape (B, nu)
            Controls.
        params : ndarray of shape (B, n_params)
            Parameters.

        Returns
        -------
        ndarray of shape (B, nx)
            The next states (non-finite where an input was).
        """
        if self._kernel is None:
            return numpy_step(self._program, x, u, params)
        out = np.empty((x.shape[0], self.dynamics.nx))
        self._kernel(
            x.shape[0],
            _threads(x.shape[0] * len(self._program.nodes), None),
            _pointer(x),
            _pointer(u),
            _pointer(params),
            _pointer(out),
        )
        return out


def compile_step(
    dynamics: SymbolicDynamics,
    *,
    backend: Backend = "auto",
    strict: bool = False,
    clip: bool = True,
) -> CompiledStep:
    """Compile a model's one-step map for batches of samples.

    Parameters
    ----------
    dynamics : SymbolicDynamics
        The model.
    backend : {"auto", "c", "numpy"}, default "auto"
        As for :func:`compile_rollout`.
    strict : bool, default False
        As for :func:`compile_rollout`.
    clip : bool, default True
        Clip the controls to the model's bounds first (``False``: the
        caller has placed them; :meth:`Dynamics.step` and the stepped
        rollout clip before they call it).

    Returns
    -------
    CompiledStep
        ``step(x (B, nx), u (B, nu), params (B, n_params)) -> (B, nx)``.
    """
    program = step_program(dynamics, clip=clip)

    def build() -> ctypes.CDLL:
        vector = not strict and vector_math_available()
        return load_library(step_source(program, vector_math=vector), strict=strict)

    name, library = _resolve_backend(backend, build)
    return CompiledStep(dynamics, name, program, library)  # type: ignore[arg-type]
