"""A whole search iteration on the torch device: candidates, noise, rollouts, risks, weights.

The torch counterpart of :class:`~rs3kit.compile.KernelIteration`, for a
:class:`~rs3kit.compile.TorchRollout`: per iteration the sampling
distribution's box (four ``(D,)`` vectors) and the ``M`` initial states and
parameters go to the device; there the candidates are drawn (a truncated
Gaussian by the inverse CDF, in float64), the control noise is drawn, the
rollouts run, each candidate's costs are reduced to its risk (the built-in
measures under uniform scenario weights) and an
:class:`~rs3kit.shape.Exponential` shape weights them. The candidates
``(N, D)``, the risks ``(N,)`` and the weights ``(N,)`` come back for the
distribution's update, which stays in numpy (the reference); the costs, the
noise and the violations come back only when read (:class:`TorchDraw`).

The random numbers come from a ``torch.Generator`` on the device, seeded per
iteration with 63 bits from the controller's :class:`numpy.random.Generator`:
a seed gives the same run on a given device (CPU and CUDA generators
differ). Their distribution is the numpy path's, not their values.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rs3kit._quantile import CUMULATIVE_WEIGHT_TOL, _rank
from rs3kit._validation import as_array, check_finite, check_std
from rs3kit.compile.iteration import normal_box
from rs3kit.compile.protocol import Tube
from rs3kit.compile.rollout import scenario_inputs
from rs3kit.compile.torch_backend import TorchRollout, import_torch
from rs3kit.exceptions import ShapeError
from rs3kit.risk.base import RiskMeasure
from rs3kit.risk.measures import CVaR, Expectation, VaR, WorstCase
from rs3kit.sampling.base import SamplingDistribution
from rs3kit.shape.base import ShapeFunction
from rs3kit.shape.functions import Exponential

__all__ = ["TorchDraw", "TorchIteration", "torch_risk", "truncated_normal"]

FloatArray = NDArray[np.float64]
Tensor = Any  # torch.Tensor (torch is optional)

# Uniform variates are kept inside (0, 1): the inverse CDF of 0 or 1 is infinite.
_U_LOW, _U_HIGH = 2.0**-60, 1.0 - 2.0**-53


def truncated_normal(
    loc: Tensor, scale: Tensor, lower: Tensor, upper: Tensor, n: int, generator: Any
) -> Tensor:
    """Independent normals truncated to a box, by the inverse CDF, on the tensors' device.

    Parameters
    ----------
    loc, scale : torch.Tensor of shape (D,)
        Location and scale of each coordinate's normal (float64).
    lower, upper : torch.Tensor of shape (D,)
        The box (``-inf``/``+inf``: unbounded).
    n : int
        Samples.
    generator : torch.Generator
        The random stream (on the tensors' device).

    Returns
    -------
    torch.Tensor of shape (n, D)
        The samples, inside the box. A coordinate whose interval lies mostly
        above the location (``a + b > 0`` in standard units, as in the C
        kernel) is drawn from the mirrored interval, whose CDF values lie
        below one half, so that far tails keep their precision.
    """
    torch = import_torch()
    a = (lower - loc) / scale
    b = (upper - loc) / scale
    flip = (a + b) > 0  # the interval lies mostly above the location (NaN: unbounded)
    low = torch.where(flip, -b, a)
    high = torch.where(flip, -a, b)
    # Phi through erfc: torch.special.ndtr goes through erf and underflows to
    # zero below about 1e-17, where the mirrored tails live.
    p_low, p_high = (0.5 * torch.special.erfc(-v * math.sqrt(0.5)) for v in (low, high))
    u = torch.rand((n, loc.shape[0]), generator=generator, dtype=loc.dtype, device=loc.device)
    u = u.clamp_(_U_LOW, _U_HIGH)
    z = torch.special.ndtri(p_low + u * (p_high - p_low))
    z = torch.maximum(torch.minimum(z, high), low)  # rounding at the ends
    samples = loc + scale * torch.where(flip, -z, z)
    # The last-bit rounding of the affine map, as the C kernel and numpy clip it.
    return torch.maximum(torch.minimum(samples, upper), lower)


def torch_risk(risk: RiskMeasure, costs: Tensor) -> Tensor | None:
    """The risk of each row of costs in torch, for the built-in measures under uniform weights.

    Parameters
    ----------
    risk : RiskMeasure
        An :class:`~rs3kit.risk.Expectation`, :class:`~rs3kit.risk.VaR`,
        :class:`~rs3kit.risk.CVaR` or :class:`~rs3kit.risk.WorstCase` (exact
        types: a subclass may redefine the measure).
    costs : torch.Tensor of shape (N, M)
        Costs (float64, ``+inf`` for diverged rollouts, no NaN).

    Returns
    -------
    torch.Tensor of shape (N,) or None
        The risks (the measures' definitions, see :mod:`rs3kit.risk`);
        ``None`` for any other measure (reduce the costs in numpy).
    """
    torch = import_torch()
    kind = type(risk)
    m = costs.shape[1]
    if kind is Expectation:
        return costs.mean(dim=1)
    if kind is WorstCase:
        return costs.max(dim=1).values
    if kind not in (VaR, CVaR):
        return None
    gamma = float(risk.gamma)  # type: ignore[attr-defined]
    ordered = torch.sort(costs, dim=1).values
    if kind is VaR:
        return ordered[:, _rank(gamma, m, CUMULATIVE_WEIGHT_TOL)]
    # CVaR: Kolla's estimator, its VaR without tolerance (CVaR._kolla).
    var = ordered[:, _rank(gamma, m, 0.0)]
    excess = (ordered - var[:, None]).clamp_(min=0.0).sum(dim=1)
    value = var + excess / (m * (1.0 - gamma))
    return torch.where(torch.isinf(ordered[:, -1]), math.inf, value)


def _exponential_weights(kappa: float, risks: Tensor) -> Tensor | None:
    """Normalised ``exp(-kappa (r - min r))``, 0 for ``+inf`` (None: no finite risk)."""
    torch = import_torch()
    finite = torch.isfinite(risks)
    best = torch.where(finite, risks, math.inf).min()
    if not bool(torch.isfinite(best)):
        return None
    weights = torch.where(finite, torch.exp(-kappa * (risks - best)), 0.0)
    return weights / weights.sum()


class TorchDraw:
    """What one torch iteration drew and scored (the fields of an ``IterationDraw``).

    The candidates, risks and weights are numpy arrays; the costs, the
    noise and the violations stay on the device until read (each property
    copies once).

    Parameters
    ----------
    eta : ndarray of shape (N, D)
        The candidates.
    risks : ndarray of shape (N,)
        Each candidate's risk.
    weights : ndarray of shape (N,) or None
        The Exponential shape's normalised weights, when computed here.
    costs : torch.Tensor of shape (N, M)
        Trajectory costs (``+inf``: diverged).
    noise : torch.Tensor of shape (M, T, nu) or (N, M, T, nu)
        The control noise the rollouts used.
    violations : torch.Tensor of shape (N, M, n_constraints)
        Each trajectory's worst constraint values.
    """

    def __init__(
        self,
        eta: FloatArray,
        risks: FloatArray,
        weights: FloatArray | None,
        costs: Tensor,
        noise: Tensor,
        violations: Tensor,
    ) -> None:
        self.eta = eta
        self.risks = risks
        self.weights = weights
        self._tensors = {"costs": costs, "noise": noise, "violations": violations}

    def _host(self, name: str) -> FloatArray:
        return self._tensors[name].to("cpu", dtype=import_torch().float64).numpy()

    @functools.cached_property
    def costs(self) -> FloatArray:
        """Ndarray of shape (N, M): the trajectory costs."""
        return self._host("costs")

    @functools.cached_property
    def noise(self) -> FloatArray:
        """Ndarray of shape (M, T, nu) or (N, M, T, nu): the control noise."""
        return self._host("noise")

    def shared_noise(self) -> FloatArray:
        """The noise of the first candidate (all of it when shared), copied alone.

        Returns
        -------
        ndarray of shape (M, T, nu)
            What the controller scores its plan on.
        """
        noise = self._tensors["noise"]
        first = noise if noise.dim() == 3 else noise[0]
        return first.to("cpu", dtype=import_torch().float64).numpy()

    @functools.cached_property
    def violations(self) -> FloatArray:
        """Ndarray of shape (N, M, n_constraints): the worst constraint values."""
        return self._host("violations")


class TorchIteration:
    """Draw candidates and noise, roll out, reduce to risks and weight, on the torch device.

    Made by :func:`~rs3kit.compile.kernel_iteration` for a
    :class:`~rs3kit.compile.TorchRollout`; the same calls as
    :class:`~rs3kit.compile.KernelIteration`, so
    :class:`~rs3kit.RS3Controller` uses either unchanged.

    Parameters
    ----------
    rollout : TorchRollout
        The torch rollout.
    risk : RiskMeasure
        The risk measure (the built-ins reduce on the device, others in numpy).
    noise_std : ndarray of shape (nu,)
        Standard deviation of the additive Gaussian control noise.
    per_candidate : bool
        Independent noise per candidate ``(N, M, T, nu)`` instead of shared
        ``(M, T, nu)``.
    shape : ShapeFunction, optional
        An :class:`~rs3kit.shape.Exponential` (exact type) weights on the
        device too; others are left to the search loop.
    """

    def __init__(
        self,
        rollout: TorchRollout,
        risk: RiskMeasure,
        noise_std: FloatArray,
        *,
        per_candidate: bool,
        shape: ShapeFunction | None = None,
    ) -> None:
        if not isinstance(rollout, TorchRollout):
            message = f"a TorchIteration needs a TorchRollout, got {type(rollout).__name__}"
            raise TypeError(message)
        self._torch = import_torch()
        self.rollout = rollout
        self.risk = risk
        self.noise_std = check_std(noise_std, rollout.nu, "noise_std")
        self._noise_std = rollout.tensor(self.noise_std)
        self.per_candidate = per_candidate
        self._kappa = float(shape.kappa) if type(shape) is Exponential else None  # type: ignore[attr-defined]
        self._generator = self._torch.Generator(device=rollout.device)

    def cache_moments(self, distribution: SamplingDistribution) -> None:
        """Nothing to do: the distribution computes its own moments (the kernel's hook).

        Parameters
        ----------
        distribution : SamplingDistribution
            The distribution.
        """

    def _blocks(self, eta: Tensor) -> Tensor:
        """Candidates ``(N, D)`` as the rollout's ``(N, T, block)``, in its dtype."""
        rollout, policy = self.rollout, self.rollout.policy
        n = eta.shape[0]
        blocks = eta.to(rollout.torch_dtype)
        if policy is None or policy.time_indexed:
            return blocks.reshape(n, rollout.horizon, rollout.block)
        return blocks[:, None, :].expand(n, rollout.horizon, rollout.block)

    def _scenarios(self, x0: FloatArray, params: FloatArray) -> tuple[Tensor, Tensor]:
        """The scenarios on the device, checked as a rollout checks them."""
        d = self.rollout.dynamics
        m = np.shape(x0)[0] if np.ndim(x0) == 2 else -1
        if np.shape(x0) != (m, d.nx) or np.shape(params) != (m, d.n_params):
            message = (
                f"x0 and params must have shapes (M, nx) and (M, n_params) with nx = {d.nx}, "
                f"n_params = {d.n_params}, got {np.shape(x0)} and {np.shape(params)}"
            )
            raise ShapeError(message)
        if not (np.isfinite(x0).all() and np.isfinite(params).all()):
            message = "x0 and params must be finite (the scenario source returned NaN or inf)"
            raise ValueError(message)
        return self.rollout.tensor(x0), self.rollout.tensor(params)

    def _risks(self, costs: Tensor, weights: FloatArray | None) -> tuple[Tensor | None, FloatArray]:
        """Risks on the device when it reduces them (and as numpy), else numpy's."""
        torch = self._torch
        wide = costs.to(torch.float64)
        device_risks = None if weights is not None else torch_risk(self.risk, wide)
        if device_risks is None:
            return None, self.risk(wide.cpu().numpy(), weights)
        risks = device_risks.cpu().numpy()
        # +inf from an overflowing sum of finite costs: the measure rescales those rows.
        redo = np.isinf(risks) & torch.isfinite(wide).all(dim=1).cpu().numpy()
        if redo.any():
            risks[redo] = self.risk(wide[torch.as_tensor(redo, device=wide.device)].cpu().numpy())
            device_risks = self.rollout.tensor(risks, dtype=torch.float64)
        return device_risks, risks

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
    ) -> TorchDraw:
        """Run one iteration.

        Parameters
        ----------
        distribution : SamplingDistribution
            The sampling distribution (one :func:`~rs3kit.compile.normal_box` accepts).
        n : int
            ``N``, the number of candidates.
        x0 : ndarray of shape (M, nx)
            Initial states of the scenarios (finite).
        params : ndarray of shape (M, n_params)
            Their model parameters (finite).
        weights : ndarray of shape (M,) or None
            Scenario probabilities (``None``: uniform, reduced on the device).
        include_mean : bool
            Make the first candidate the distribution's mean.
        rng : numpy.random.Generator
            Gives the 63-bit seed of this iteration's device generator (one draw).
        carried : ndarray of shape (E, D), optional
            Candidates that take the next rows (after the mean).
        tube : Tube, optional
            Closed-loop scenario prediction (:class:`~rs3kit.compile.Tube`).

        Returns
        -------
        TorchDraw
            Candidates, risks and weights (numpy), costs, noise and violations
            (copied when read).

        Raises
        ------
        TypeError
            If the distribution is not one this iteration samples.
        ShapeError
            If ``carried`` or the scenarios have the wrong shape.
        """
        torch = self._torch
        box = normal_box(distribution)
        if box is None:
            message = f"the torch iteration cannot sample a {type(distribution).__name__}"
            raise TypeError(message)
        rollout = self.rollout
        x0_t, params_t = self._scenarios(x0, params)
        m = x0_t.shape[0]
        first = [distribution.mean[None]] if include_mean else []
        if carried is not None and carried.shape[0]:
            if carried.shape[0] + len(first) > n or carried.shape[1:] != (distribution.dim,):
                message = (
                    f"carried must be (E, {distribution.dim}) with E + include_mean <= {n}, "
                    f"got {carried.shape}"
                )
                raise ShapeError(message)
            first.append(carried)
        self._generator.manual_seed(int(rng.integers(2**63)))
        loc, scale, lower, upper = (rollout.tensor(v, dtype=torch.float64) for v in box)
        eta = truncated_normal(loc, scale, lower, upper, n, self._generator)
        if first:
            fixed = np.concatenate(first)
            eta[: fixed.shape[0]] = rollout.tensor(fixed, dtype=torch.float64)
        lead = (n, m) if self.per_candidate else (m,)
        noise = torch.randn(
            (*lead, rollout.horizon, rollout.nu),
            generator=self._generator,
            dtype=rollout.torch_dtype,
            device=rollout.device,
        )
        noise = noise * self._noise_std
        blocks = self._blocks(eta)
        costs, violations, _, _ = rollout.run(
            x0_t, params_t, blocks, noise, feedback=rollout.feedback(blocks, tube)
        )
        device_risks, risks = self._risks(costs, weights)
        shape_weights = None
        if self._kappa is not None and weights is None and device_risks is not None:
            found = _exponential_weights(self._kappa, device_risks)
            shape_weights = None if found is None else found.cpu().numpy()
        return TorchDraw(eta.cpu().numpy(), risks, shape_weights, costs, noise, violations)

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
            Closed-loop scenario prediction (:class:`~rs3kit.compile.Tube`).

        Returns
        -------
        risks : ndarray of shape (N,)
            The risks.
        violations : ndarray of shape (N, M, n_constraints)
            The worst value of each constraint along each trajectory.

        Raises
        ------
        ShapeError
            If an array has the wrong shape.
        ValueError
            If an input is not finite.
        """
        torch = self._torch
        rollout = self.rollout
        policy = rollout.policy
        dim = rollout.block * (
            1 if policy is not None and not policy.time_indexed else rollout.horizon
        )
        candidates = as_array(eta, "eta", ndim=2, shape=(None, dim))
        check_finite(candidates, "eta")
        x0_c, params_c, noise_c = scenario_inputs(
            rollout.dynamics, rollout.horizon, candidates.shape[0], x0, params, noise
        )
        if noise_c is None:
            message = "noise is required: the (M, T, nu) or (N, M, T, nu) the candidates ran with"
            raise ValueError(message)
        x0_t, params_t = self._scenarios(x0_c, params_c)
        eta_t = rollout.tensor(candidates, dtype=torch.float64)
        blocks = self._blocks(eta_t)
        costs, violations, _, _ = rollout.run(
            x0_t, params_t, blocks, rollout.tensor(noise_c), feedback=rollout.feedback(blocks, tube)
        )
        risks = self._risks(costs, weights)[1]
        return risks, violations.to("cpu", dtype=torch.float64).numpy()

    def score(
        self,
        eta: FloatArray,
        x0: FloatArray,
        params: FloatArray,
        weights: FloatArray | None,
        noise: FloatArray,
    ) -> FloatArray:
        """The risks of given candidates on given scenarios (see :meth:`evaluate`).

        Parameters
        ----------
        eta : ndarray of shape (N, D)
            Candidates.
        x0 : ndarray of shape (M, nx)
            Initial states.
        params : ndarray of shape (M, n_params)
            Model parameters.
        weights : ndarray of shape (M,) or None
            Scenario probabilities.
        noise : ndarray of shape (M, T, nu) or (N, M, T, nu)
            The control noise.

        Returns
        -------
        ndarray of shape (N,)
            The risks.
        """
        return self.evaluate(eta, x0, params, weights, noise)[0]
