"""A whole search iteration in one kernel call: candidates, noise, rollouts, risks.

The RS3 controller spends most of an iteration outside the rollout when the
rollout is fast: drawing ``N`` truncated-Gaussian candidates, the control
noise and reducing ``N x M`` costs to ``N`` risks take longer in numpy than
the pendulum's ``256 x 8 x 10`` rollouts in C. :class:`KernelIteration`
does all of it inside the fused kernel (``rs3_iteration`` of the generated
source, with the model-independent parts in ``runtime.h``):

- the candidates are inverse-CDF samples of the sampling distribution's
  independent normals truncated to their box, and the noise Gaussian, both
  from the counter-based Philox4x32-10 generator keyed by 64 bits drawn from
  the controller's :class:`numpy.random.Generator`: a seed gives the same
  run, and draw ``i`` does not depend on which thread computes it, so the
  thread count never changes a result;
- each candidate's ``M`` costs are reduced to its risk in the kernel for the
  built-in measures (:class:`~rs3kit.risk.Expectation`,
  :class:`~rs3kit.risk.VaR`, :class:`~rs3kit.risk.CVaR`,
  :class:`~rs3kit.risk.WorstCase`) under uniform scenario weights and up to
  32 scenarios; any other measure, weighted or more scenarios, gets the
  costs reduced in numpy;
- an :class:`~rs3kit.shape.Exponential` shape weights the candidates in the
  kernel too, and the truncated moments of the update come from its C code.

The random streams differ from the numpy path's (``distribution.sample``
and ``rng.standard_normal``) but have the same distribution (tested
statistically in ``tests/compile/test_iteration.py``).
"""

from __future__ import annotations

import ctypes
import functools
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from rs3kit._quantile import CUMULATIVE_WEIGHT_TOL, _rank
from rs3kit._validation import check_std
from rs3kit.compile.protocol import Tube
from rs3kit.compile.rollout import CompiledRollout, _threads
from rs3kit.exceptions import ShapeError
from rs3kit.risk.base import RiskMeasure
from rs3kit.risk.measures import CVaR, Expectation, VaR, WorstCase
from rs3kit.sampling.base import SamplingDistribution
from rs3kit.sampling.gaussian import AdaptiveGaussian, Gaussian
from rs3kit.sampling.truncated import TruncatedGaussian
from rs3kit.shape.base import ShapeFunction
from rs3kit.shape.functions import Exponential

if TYPE_CHECKING:
    from rs3kit.compile.torch_iteration import TorchIteration

__all__ = ["IterationDraw", "KernelIteration", "kernel_iteration", "normal_box"]

FloatArray = NDArray[np.float64]

# The kernel's risk codes (runtime.h). Exact types: a subclass may redefine
# the measure, so it is reduced in numpy by its own _evaluate.
_RISK_CODES: dict[type, int] = {Expectation: 1, VaR: 2, CVaR: 3, WorstCase: 4}
# Rows longer than this are reduced in numpy: the kernel sorts each row by
# insertion, O(M^2), which loses to numpy's sort beyond a few dozen scenarios
# (measured, N = 256: 25 us against 96 at M = 8, 376 against 224 at M = 64,
# 49 ms against 2 ms at M = 1024).
_KERNEL_RISK_MAX_SCENARIOS = 32


@functools.cache
def _unbounded(dim: int) -> tuple[FloatArray, FloatArray]:
    """``(-inf, +inf)`` bounds of ``dim`` coordinates (read-only, shared)."""
    upper = np.full(dim, np.inf)
    upper.flags.writeable = False
    return -upper, upper


def normal_box(
    distribution: SamplingDistribution,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None:
    """A distribution as independent normals truncated to a box, if it is one.

    Parameters
    ----------
    distribution : SamplingDistribution
        A sampling distribution.

    Returns
    -------
    tuple of four ndarrays of shape (D,), or None
        ``(loc, scale, lower, upper)``: coordinate ``d`` is ``N(loc,
        scale^2)`` truncated to ``[lower, upper]`` (infinite for an
        untruncated normal). ``None`` for any other family, a correlated
        Gaussian or a subclass (which may sample differently).
    """
    kind = type(distribution)
    if kind is TruncatedGaussian:
        truncated: TruncatedGaussian = distribution  # type: ignore[assignment]
        return truncated.loc, truncated._scale, truncated.lower, truncated.upper
    if kind is Gaussian:
        gaussian: Gaussian = distribution  # type: ignore[assignment]
        if gaussian._factor is not None:
            return None  # correlated
        return (gaussian.mean, gaussian._scale, *_unbounded(gaussian.dim))
    if kind is AdaptiveGaussian:
        adaptive: AdaptiveGaussian = distribution  # type: ignore[assignment]
        return (adaptive.mean, np.sqrt(adaptive.variance), *_unbounded(adaptive.dim))
    return None


class IterationDraw(NamedTuple):
    """What one kernel iteration drew and scored.

    Parameters
    ----------
    eta : ndarray of shape (N, D)
        The candidates.
    costs : ndarray of shape (N, M)
        Their trajectory costs on the ``M`` scenarios (``+inf``: diverged).
    risks : ndarray of shape (N,)
        Each candidate's risk.
    noise : ndarray of shape (M, T, nu) or (N, M, T, nu)
        The control noise the rollouts used.
    weights : ndarray of shape (N,) or None
        The shape function's normalised weights, when the kernel computed
        them (an :class:`~rs3kit.shape.Exponential` shape).
    violations : ndarray of shape (N, M, n_constraints)
        The worst value of each of the cost's constraints along each
        trajectory (``(N, M, 0)`` without constraints).
    """

    eta: FloatArray
    costs: FloatArray
    risks: FloatArray
    noise: FloatArray
    weights: FloatArray | None
    violations: FloatArray


class _Workspace:
    """The buffers of one ``(N, M)``: inputs gathered into one array, outputs.

    The kernel reads its small inputs from one preallocated array and writes
    into preallocated outputs, so a call converts no array to a pointer.
    """

    def __init__(
        self,
        n: int,
        m: int,
        dim: int,
        nx: int,
        n_params: int,
        noise_shape: tuple[int, ...],
        n_constraints: int = 0,
    ) -> None:
        sizes = {"box": 4 * dim, "first": n * dim, "x0": m * nx, "params": m * n_params}
        self.inputs = np.zeros(sum(sizes.values()))
        self.views: dict[str, FloatArray] = {}
        offsets: dict[str, int] = {}
        offset = 0
        for name, size in sizes.items():
            self.views[name] = self.inputs[offset : offset + size]
            offsets[name] = offset
            offset += size
        self.box = self.views["box"].reshape(4, dim)
        self.first = self.views["first"].reshape(n, dim)
        self.x0 = self.views["x0"].reshape(m, nx)
        self.params = self.views["params"].reshape(m, n_params)
        self.eta = np.empty((n, dim))
        self.noise = np.empty(noise_shape)
        self.costs = np.empty((n, m))
        self.violations = np.empty((n, m, n_constraints))
        horizon, nu = noise_shape[-2:]
        # The tube's inputs (gain, nominal x0 and params) and the nominal states.
        self.tube = np.zeros(horizon * nu * nx + nx + n_params)
        self.gain = self.tube[: horizon * nu * nx].reshape(horizon, nu, nx)
        self.nominal_x0 = self.tube[horizon * nu * nx : horizon * nu * nx + nx]
        self.nominal_params = self.tube[horizon * nu * nx + nx :]
        self.nominal = np.empty((n, horizon + 1, nx))
        self.risks = np.empty(n)
        self.moments = np.empty((2, dim))
        self.weights = np.empty(n)
        self.weighted = np.zeros(1, dtype=np.int64)
        base = self.inputs.ctypes.data
        step = self.inputs.itemsize
        self.address = {
            "loc": base,
            "scale": base + dim * step,
            "lower": base + 2 * dim * step,
            "upper": base + 3 * dim * step,
            "first": base + offsets["first"] * step,
            "x0": base + offsets["x0"] * step,
            "params": base + offsets["params"] * step,
            "eta": self.eta.ctypes.data,
            "noise": self.noise.ctypes.data,
            "costs": self.costs.ctypes.data,
            "risks": self.risks.ctypes.data,
            "weights": self.weights.ctypes.data,
            "weighted": self.weighted.ctypes.data,
            "violations": self.violations.ctypes.data if n_constraints else None,
            "mean": self.moments.ctypes.data,
            "variance": self.moments.ctypes.data + dim * step,
            "gain": self.tube.ctypes.data,
            "nominal_x0": self.tube.ctypes.data + self.gain.size * step,
            "nominal_params": self.tube.ctypes.data + (self.gain.size + nx) * step,
            "nominal": self.nominal.ctypes.data,
        }

    def set_tube(self, tube: Tube | None) -> tuple[int | None, ...]:
        """Copy a tube's arrays in; the four kernel arguments (``NULL`` without one)."""
        if tube is None:
            return (None, None, None, None)
        self.gain[:] = tube.gains
        self.nominal_x0[:] = tube.x0
        self.nominal_params[:] = tube.params
        address = self.address
        return (
            address["gain"],
            address["nominal_x0"],
            address["nominal_params"],
            address["nominal"],
        )


class KernelIteration:
    """Draw candidates and noise, roll out and reduce to risks in one kernel call.

    Made by :func:`kernel_iteration`, which checks that every component is
    one the kernel implements. The arrays of the returned
    :class:`IterationDraw` are buffers of this object: the next call with the
    same ``N`` and ``M`` overwrites them (copy what must outlive it). For the
    same reason one object serves one thread (a controller each).

    Parameters
    ----------
    rollout : CompiledRollout
        A fused rollout with the C backend.
    risk : RiskMeasure
        The risk measure.
    noise_std : ndarray of shape (nu,)
        Standard deviation of the additive Gaussian control noise.
    per_candidate : bool
        Independent noise per candidate ``(N, M, T, nu)`` instead of shared
        ``(M, T, nu)`` (common random numbers).
    shape : ShapeFunction, optional
        The search's shape function: an :class:`~rs3kit.shape.Exponential`
        (exact type) is applied in the kernel too, under uniform scenario
        weights; others are left to the search loop.
    tube : bool, default False
        Predict the scenarios in closed loop: every call then takes a
        :class:`~rs3kit.compile.Tube` and rolls each candidate's nominal
        trajectory first, in the same kernel call (the kernel with the
        tube's feedback, built on first use).
    """

    def __init__(
        self,
        rollout: CompiledRollout,
        risk: RiskMeasure,
        noise_std: FloatArray,
        *,
        per_candidate: bool,
        shape: ShapeFunction | None = None,
        tube: bool = False,
    ) -> None:
        library = rollout._library
        if library is None:
            message = "a KernelIteration needs a rollout with the C backend"
            raise ValueError(message)
        self.tube = bool(tube)
        if self.tube:
            library = rollout.tube_library
        kernel = library.rs3_iteration
        kernel.restype = ctypes.c_int
        pointer = ctypes.c_void_p
        kernel.argtypes = [
            ctypes.c_long,
            ctypes.c_long,
            ctypes.c_long,
            ctypes.c_int,
            ctypes.c_uint32,
            ctypes.c_uint32,
            *([pointer] * 7),
            ctypes.c_long,
            pointer,
            pointer,
            ctypes.c_int,
            pointer,
            pointer,
            ctypes.c_int,
            ctypes.c_long,
            ctypes.c_double,
            pointer,
            ctypes.c_double,
            pointer,
            pointer,
            pointer,
            *([pointer] * 4),  # the tube: gain, nominal x0 and params, nominal states
        ]
        self._kernel = kernel
        self._kappa = float(shape.kappa) if type(shape) is Exponential else 0.0
        evaluate = library.rs3_evaluate
        evaluate.restype = ctypes.c_int
        evaluate.argtypes = [
            ctypes.c_long,
            ctypes.c_long,
            ctypes.c_long,
            ctypes.c_int,
            *([pointer] * 4),
            ctypes.c_int,
            pointer,
            ctypes.c_int,
            ctypes.c_long,
            ctypes.c_double,
            pointer,
            pointer,
            *([pointer] * 4),  # the tube
        ]
        self._evaluate = evaluate
        moments = library.rs3_truncnorm_moments
        moments.restype = ctypes.c_long
        moments.argtypes = [ctypes.c_long, *([pointer] * 6)]
        self._moments = moments
        self.rollout = rollout
        self.risk = risk
        # The kernel reads nu of them through a pointer: check before it can.
        self.noise_std = check_std(noise_std, rollout.nu, "noise_std")
        self._noise_std_address = self.noise_std.ctypes.data
        self.per_candidate = per_candidate
        self._risk_code = _RISK_CODES.get(type(risk), 0)
        self._gamma = float(getattr(risk, "gamma", 0.0))
        # The VaR's order statistic as the measures define it (CVaR's without
        # tolerance, see CVaR._kolla).
        self._tolerance = 0.0 if isinstance(risk, CVaR) else CUMULATIVE_WEIGHT_TOL
        self._workspaces: dict[tuple[int, int, int], _Workspace] = {}

    def cache_moments(self, distribution: SamplingDistribution) -> None:
        """Give a truncated Gaussian its moments from the kernel's C code.

        A :class:`~rs3kit.sampling.TruncatedGaussian` computes its truncated
        mean and variance on first use, in numpy, in about thirty array
        operations on ``D`` values; the controller needs them for every
        iteration. The kernel library computes the same formulas in C (to
        about ``1e-12`` relative, tested); narrow intervals, which need the
        quadrature, are left to numpy. Other families are left alone.

        Parameters
        ----------
        distribution : SamplingDistribution
            The distribution.
        """
        if type(distribution) is TruncatedGaussian and "_moments" not in distribution.__dict__:
            box = normal_box(distribution)
            work = self._workspace(1, 1, distribution.dim)
            for row, values in zip(work.box, box, strict=True):  # type: ignore[arg-type]
                row[:] = values
            self._cache_moments(distribution, work)

    def _cache_moments(self, distribution: SamplingDistribution, work: _Workspace) -> None:
        """:meth:`cache_moments` with the box already in ``work``."""
        if type(distribution) is not TruncatedGaussian or "_moments" in distribution.__dict__:
            return
        address = work.address
        narrow = self._moments(
            distribution.dim,
            address["loc"],
            address["scale"],
            address["lower"],
            address["upper"],
            address["mean"],
            address["variance"],
        )
        if narrow == 0:
            truncated: TruncatedGaussian = distribution  # type: ignore[assignment]
            truncated._cache_moments(work.moments[0], work.moments[1])

    @functools.lru_cache(maxsize=8)  # noqa: B019 (one entry per M, the object lives long)
    def _rank(self, m: int) -> int:
        """The 0-based order statistic of the VaR among ``M`` costs."""
        return _rank(self._gamma, m, self._tolerance)

    def _workspace(self, n: int, m: int, dim: int) -> _Workspace:
        """The buffers for ``(N, M, D)`` (made on first use, kept for the last few)."""
        key = (n, m, dim)
        workspace = self._workspaces.get(key)
        if workspace is None:
            if len(self._workspaces) >= 4:
                self._workspaces.clear()
            rollout = self.rollout
            lead = (n, m) if self.per_candidate else (m,)
            workspace = _Workspace(
                n,
                m,
                dim,
                rollout.nx,
                rollout.dynamics.n_params,
                (*lead, rollout.horizon, rollout.nu),
                rollout.n_constraints,
            )
            self._workspaces[key] = workspace
        return workspace

    def __call__(
        self,
        distribution: SamplingDistribution,
        n: int,
        x0: FloatArray,
        params: FloatArray,
        weights: FloatArray | None,
        *,
        include_mean: bool,
        rng: np.random.Generator,
        carried: FloatArray | None = None,
        tube: Tube | None = None,
    ) -> IterationDraw:
        """Run one iteration.

        Parameters
        ----------
        distribution : SamplingDistribution
            The sampling distribution (one :func:`normal_box` accepts).
        n : int
            ``N``, the number of candidates.
        x0 : ndarray of shape (M, nx)
            Initial states of the scenarios (finite).
        params : ndarray of shape (M, n_params)
            Their model parameters (finite).
        weights : ndarray of shape (M,) or None
            Scenario probabilities (``None``: uniform, reduced in the kernel).
        include_mean : bool
            Make the first candidate the distribution's mean.
        rng : numpy.random.Generator
            Gives the 64-bit Philox key of this iteration (one draw).
        carried : ndarray of shape (E, D), optional
            Candidates that take the next rows (after the mean), as
            :func:`~rs3kit.search.candidates` places them.
        tube : Tube, optional
            Closed-loop scenario prediction; required when the iteration was
            made with ``tube=True``, refused otherwise.

        Returns
        -------
        IterationDraw
            Candidates, costs, risks and the noise (buffers, see the class).

        Raises
        ------
        TypeError
            If the distribution is not one the kernel samples.
        ValueError
            If ``tube`` is missing or unexpected.
        """
        box = normal_box(distribution)
        if box is None:
            message = f"the kernel cannot sample a {type(distribution).__name__}"
            raise TypeError(message)
        m = x0.shape[0]
        work = self._workspace(n, m, distribution.dim)
        self._set_scenarios(work, x0, params)
        tube_pointers = work.set_tube(self._checked_tube(tube))
        for row, values in zip(work.box, box, strict=True):
            row[:] = values
        self._cache_moments(distribution, work)
        n_first = int(include_mean)
        if include_mean:
            work.first[0] = distribution.mean
        if carried is not None and carried.shape[0]:
            if carried.shape[0] + n_first > n or carried.shape[1:] != (distribution.dim,):
                message = (
                    f"carried must be (E, {distribution.dim}) with E + include_mean <= {n}, "
                    f"got {carried.shape}"
                )
                raise ShapeError(message)
            work.first[n_first : n_first + carried.shape[0]] = carried
            n_first += carried.shape[0]
        # 64 raw bits of the controller's generator: its state moves on, so a
        # seed fixes every key.
        key = int(rng.bit_generator.random_raw())
        code = self._risk_code if weights is None and m <= _KERNEL_RISK_MAX_SCENARIOS else 0
        address = work.address
        rollout = self.rollout
        horizon = rollout.horizon
        overflowed = self._kernel(
            n,
            m,
            horizon,
            _threads(n * m * horizon * rollout.instructions, rollout.num_threads),
            key & 0xFFFFFFFF,
            key >> 32,
            address["x0"],
            address["params"],
            address["loc"],
            address["scale"],
            address["lower"],
            address["upper"],
            address["first"] if n_first else None,
            n_first,
            address["eta"],
            self._noise_std_address,
            int(self.per_candidate),
            address["noise"],
            address["costs"],
            code,
            self._rank(m),
            self._gamma,
            address["risks"],
            self._kappa,
            address["weights"],
            address["weighted"],
            address["violations"],
            *tube_pointers,
        )
        _check_status(overflowed)
        risks = self._finish(work, code, weights, overflowed)
        return IterationDraw(
            eta=work.eta,
            costs=work.costs,
            risks=risks,
            noise=work.noise,
            weights=work.weights if work.weighted[0] else None,
            violations=work.violations,
        )

    def score(
        self,
        eta: FloatArray,
        x0: FloatArray,
        params: FloatArray,
        weights: FloatArray | None,
        noise: FloatArray,
        tube: Tube | None = None,
    ) -> FloatArray:
        """The risks of given candidates on given scenarios (a plan after a solve).

        Parameters
        ----------
        eta : ndarray of shape (N, D)
            Candidates (finite).
        x0 : ndarray of shape (M, nx)
            Initial states.
        params : ndarray of shape (M, n_params)
            Model parameters.
        weights : ndarray of shape (M,) or None
            Scenario probabilities.
        noise : ndarray of shape (M, T, nu) or (N, M, T, nu)
            The control noise, shared or per candidate.
        tube : Tube, optional
            Closed-loop scenario prediction (as for :meth:`__call__`).

        Returns
        -------
        ndarray of shape (N,)
            The risks (a new array).
        """
        return self.evaluate(eta, x0, params, weights, noise, tube)[0]

    def evaluate(
        self,
        eta: FloatArray,
        x0: FloatArray,
        params: FloatArray,
        weights: FloatArray | None,
        noise: FloatArray,
        tube: Tube | None = None,
    ) -> tuple[FloatArray, FloatArray]:
        """The risks and constraint violations of given candidates on given scenarios.

        Parameters
        ----------
        eta : ndarray of shape (N, D)
            Candidates (finite).
        x0 : ndarray of shape (M, nx)
            Initial states.
        params : ndarray of shape (M, n_params)
            Model parameters.
        weights : ndarray of shape (M,) or None
            Scenario probabilities.
        noise : ndarray of shape (M, T, nu) or (N, M, T, nu)
            The control noise, shared or per candidate.
        tube : Tube, optional
            Closed-loop scenario prediction (as for :meth:`__call__`).

        Returns
        -------
        risks : ndarray of shape (N,)
            The risks (a new array).
        violations : ndarray of shape (N, M, n_constraints)
            The worst value of each constraint along each trajectory (a new array).
        """
        n, dim = eta.shape
        m = x0.shape[0]
        work = self._workspace(n, m, dim)
        work.eta[:] = eta
        self._set_scenarios(work, x0, params)
        tube_pointers = work.set_tube(self._checked_tube(tube))
        noise_c = np.ascontiguousarray(noise, dtype=np.float64)
        code = self._risk_code if weights is None and m <= _KERNEL_RISK_MAX_SCENARIOS else 0
        address = work.address
        rollout = self.rollout
        horizon = rollout.horizon
        overflowed = self._evaluate(
            n,
            m,
            horizon,
            _threads(n * m * horizon * rollout.instructions, rollout.num_threads),
            address["x0"],
            address["params"],
            address["eta"],
            noise_c.ctypes.data,
            int(noise_c.ndim == 4),
            address["costs"],
            code,
            self._rank(m),
            self._gamma,
            address["risks"],
            address["violations"],
            *tube_pointers,
        )
        _check_status(overflowed)
        risks = self._finish(work, code, weights, overflowed).copy()
        return risks, work.violations.copy()

    def _checked_tube(self, tube: Tube | None) -> Tube | None:
        """``tube`` checked: given exactly when the iteration was made with one."""
        if self.tube and tube is None:
            message = "this KernelIteration predicts in closed loop (tube=True): give a tube"
            raise ValueError(message)
        if not self.tube and tube is not None:
            message = "a tube was given to a KernelIteration made with tube=False"
            raise ValueError(message)
        return self.rollout._checked_tube(tube)

    def _set_scenarios(self, work: _Workspace, x0: FloatArray, params: FloatArray) -> None:
        """Copy the scenarios into the workspace, checking them as a rollout does.

        Raises
        ------
        ShapeError
            If ``x0`` is not ``(M, nx)`` or ``params`` not ``(M, n_params)``.
        ValueError
            If either holds NaN or inf.
        """
        expected = (work.x0.shape, work.params.shape)
        if (np.shape(x0), np.shape(params)) != expected:
            message = (
                f"x0 and params must have shapes (M, nx) = {expected[0]} and (M, n_params) = "
                f"{expected[1]}, got {np.shape(x0)} and {np.shape(params)}"
            )
            raise ShapeError(message)
        work.x0[:] = x0
        work.params[:] = params
        # x0 and params are the tail of the inputs: one check covers both.
        if not np.isfinite(work.inputs[-(work.x0.size + work.params.size) :]).all():
            message = "x0 and params must be finite (the scenario source returned NaN or inf)"
            raise ValueError(message)

    def _finish(
        self, work: _Workspace, code: int, weights: FloatArray | None, overflowed: int
    ) -> FloatArray:
        """The risks after a kernel call: numpy's where the kernel did not reduce."""
        if code == 0:
            return self.risk(work.costs, weights)
        risks = work.risks
        if overflowed:
            # +inf from a diverged rollout is right; +inf from an overflowing
            # sum of finite costs is not: the measure rescales those rows.
            redo = np.isinf(risks) & np.isfinite(work.costs).all(axis=1)
            risks[redo] = self.risk(work.costs[redo])
        return risks


def _check_status(status: int) -> None:
    """Raise for the kernel's negative return codes (see ``rs3_evaluate``)."""
    if status == -1:  # pragma: no cover - the Python side checks the tube first
        message = "the kernel and the tube disagree (a kernel built with or without it)"
        raise RuntimeError(message)
    if status < -1:
        message = "the kernel could not allocate the tube's nominal trajectories"
        raise MemoryError(message)


def kernel_iteration(
    rollout: object,
    distribution: SamplingDistribution,
    risk: RiskMeasure,
    noise_std: FloatArray | None,
    *,
    per_candidate: bool,
    shape: ShapeFunction | None = None,
    tube: bool = False,
) -> KernelIteration | TorchIteration | None:
    """The kernel iteration for these components, or ``None`` if one is not supported.

    Parameters
    ----------
    rollout : object
        The controller's rollout: a :class:`CompiledRollout` with the C
        backend in float64 (a :class:`KernelIteration`) or a
        :class:`~rs3kit.compile.TorchRollout` (a
        :class:`~rs3kit.compile.TorchIteration`, on its device).
    distribution : SamplingDistribution
        The sampling distribution: a :class:`~rs3kit.sampling.TruncatedGaussian`,
        a diagonal :class:`~rs3kit.sampling.Gaussian` or an
        :class:`~rs3kit.sampling.AdaptiveGaussian` (exact types).
    risk : RiskMeasure
        Any measure (the built-ins are reduced in the kernel).
    noise_std : ndarray of shape (nu,) or None
        The scenario source's Gaussian control noise; ``None`` when its noise
        is not Gaussian with a fixed standard deviation.
    per_candidate : bool
        Independent noise per candidate.
    shape : ShapeFunction, optional
        The shape function (an :class:`~rs3kit.shape.Exponential` is applied
        in the kernel).
    tube : bool, default False
        Closed-loop scenario prediction: the iteration takes a
        :class:`~rs3kit.compile.Tube` at every call.

    Returns
    -------
    KernelIteration, TorchIteration or None
        ``None`` when the numpy path must be used.
    """
    from rs3kit.compile.torch_backend import TorchRollout

    if isinstance(rollout, TorchRollout):
        if noise_std is None or normal_box(distribution) is None:
            return None
        from rs3kit.compile.torch_iteration import TorchIteration

        return TorchIteration(rollout, risk, noise_std, per_candidate=per_candidate, shape=shape)
    if not isinstance(rollout, CompiledRollout) or rollout._library is None:
        return None
    if rollout.dtype != "float64":
        return None  # the runtime and rs3_iteration are float64
    if noise_std is None or normal_box(distribution) is None:
        return None
    return KernelIteration(
        rollout, risk, noise_std, per_candidate=per_candidate, shape=shape, tube=tube
    )
