"""RS3 in receding horizon: the risk-sensitive, sampling-based MPC of the paper's Algorithm 1."""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import (
    as_array,
    check_cost_dimensions,
    check_finite,
    check_model_dimensions,
    check_noise_model,
    check_positive_int,
)
from rs3kit.compile import (
    COMPILE_MODES,
    ConstrainedRollout,
    IterationDraw,
    KernelIteration,
    RecordingRollout,
    Rollout,
    TorchDraw,
    TorchIteration,
    TorchRollout,
    Tube,
    compile_rollout,
    kernel_iteration,
)
from rs3kit.costs.base import Cost
from rs3kit.dynamics.base import Dynamics
from rs3kit.exceptions import ShapeError, TailWarning
from rs3kit.feedback import AncillaryLQR
from rs3kit.policies.base import Policy
from rs3kit.risk.base import RiskMeasure
from rs3kit.risk.constraint import RiskConstraint
from rs3kit.risk.measures import CVaR
from rs3kit.sampling.base import SamplingDistribution, TimeIndexedDistribution, shift_blocks
from rs3kit.scenarios import GaussianNoiseScenarios, ScenarioSource
from rs3kit.search import (
    ConstantSchedule,
    SearchConfig,
    SearchIteration,
    StepSchedule,
    _Draw,
    candidates,
    search_loop,
)
from rs3kit.shape.base import ShapeFunction

__all__ = ["ActInfo", "PolicyController", "RS3Config", "RS3Controller"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class RS3Config:
    r"""Settings of :class:`RS3Controller`.

    The search settings have the names and meanings of
    :class:`~rs3kit.search.SearchConfig` (:attr:`search` gives one); the
    defaults differ where a warm-started solve of a few iterations wants
    other ones (a constant step, averaging, the plan among the candidates).
    The planning horizon is the policy's.

    Parameters
    ----------
    n_samples : int, default 256
        Candidates ``N`` per search iteration.
    n_scenarios : int, default 8
        Uncertainty scenarios ``M`` per candidate.
    n_iterations : int, default 4
        Search iterations ``K`` per solve.
    first_iterations : int or None, default 40
        Iterations of the first solve of an episode (a cold start needs
        more); ``None`` uses ``n_iterations``.
    steps_per_solve : int, default 1
        Control steps ``tau`` applied from one plan before the next solve
        (at most the policy's horizon).
    step_size : StepSchedule, default ``ConstantSchedule(1.0)``
        The step :math:`\alpha_k` of the search, restarted at every solve.
    polyak_from : float or None, default 0.5
        Average the natural parameters of the iterates ``k >=
        int(polyak_from * K)`` of a solve (the later ones); ``None`` turns
        averaging off.
    common_random_numbers : bool, default True
        Score every candidate on the same noise (``(M, T, nu)``); else draw
        independent noise per candidate (``(N, M, T, nu)``).
    include_mean : bool, default True
        Make the current plan the first candidate of every iteration.
    kernel_sampling : bool, default True
        Draw the candidates and the control noise inside the compiled kernel
        and reduce the risks there, one call per iteration, when the
        components allow it (a fused C rollout, a
        :class:`~rs3kit.sampling.TruncatedGaussian` or diagonal Gaussian,
        :class:`~rs3kit.scenarios.GaussianNoiseScenarios`; see
        :class:`~rs3kit.compile.KernelIteration`), or on the torch device
        with ``backend="torch"`` (:class:`~rs3kit.compile.TorchIteration`). Its random
        streams (Philox, keyed from the seed; torch's generator) differ from
        numpy's but have the same distribution; ``False`` draws with numpy's
        generator, as rs3kit 0.1 did.
    seed : int, default 0
        Seed of the controller's random generator.
    update : {"natural_gradient", "refit"}, default "natural_gradient"
        The distribution's update (see :class:`~rs3kit.search.SearchConfig`):
        RS3's natural-gradient step, or the moment refit of CEM.
    sample_decay : float, default 1.0
        iCEM's decaying sample count (see :class:`~rs3kit.search.SearchConfig`).
    min_samples : int, default 2
        Its floor.
    keep_elites : int, default 0
        iCEM's elite carry-over: the best candidates of each iteration join
        the next one's, and the last solve's, shifted by the steps applied
        (the tail refilled from the initial distribution's mean), join the
        next solve's first iteration.
    backend : {"auto", "c", "numpy", "torch"}, default "auto"
        The backend of the controller's own rollout
        (:func:`~rs3kit.compile.compile_rollout`): ``"torch"`` runs the
        model's programs as torch code on ``device`` and, with kernel
        sampling, the whole iteration there
        (:class:`~rs3kit.compile.TorchIteration`).
    device : str, default "cpu"
        The torch backend's device: ``"cpu"``, ``"cuda"`` or ``"cuda:K"``.
    dtype : {"float64", "float32"}, default "float64"
        What the rollouts compute in (the C kernel's iteration is float64
        only; the torch one takes either).
    torch_compile : {"none", "step", "rollout", "graph"}, default "none"
        The torch backend's ``torch.compile`` mode (see
        :class:`~rs3kit.compile.TorchRollout`).
    evaluation_scenarios : int, default 64
        Fresh scenarios drawn after every solve to measure the plan on: the
        risk in :class:`ActInfo`, and with a
        :class:`~rs3kit.risk.RiskConstraint` the ``h`` that moves its
        multiplier. The scenarios the search optimised on make the plan look
        better than it is (with ``M = 8``, CVaR 0.9 is the single worst
        scenario, and the search has pushed exactly that one down); these
        come from a generator of their own (spawned from the seed), so the
        search draws the same numbers with any count. ``0`` measures on the
        last iteration's scenarios instead (in sample, biased low).

    Examples
    --------
    >>> RS3Config(n_samples=512).search.n_iterations
    4
    """

    n_samples: int = 256
    n_scenarios: int = 8
    n_iterations: int = 4
    first_iterations: int | None = 40
    steps_per_solve: int = 1
    step_size: StepSchedule = field(default_factory=lambda: ConstantSchedule(1.0))
    polyak_from: float | None = 0.5
    common_random_numbers: bool = True
    include_mean: bool = True
    kernel_sampling: bool = True
    seed: int = 0
    update: str = "natural_gradient"
    sample_decay: float = 1.0
    min_samples: int = 2
    keep_elites: int = 0
    backend: str = "auto"
    device: str = "cpu"
    dtype: str = "float64"
    torch_compile: str = "none"
    evaluation_scenarios: int = 64

    def __post_init__(self) -> None:
        """Validate the settings (the search ones as :class:`SearchConfig` does)."""
        _ = self.search
        for name in ("common_random_numbers", "include_mean", "kernel_sampling"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                message = f"{name} must be True or False, got {getattr(self, name)!r}"
                raise TypeError(message)
        for name in ("n_scenarios", "steps_per_solve"):
            check_positive_int(getattr(self, name), name)
        if self.first_iterations is not None:
            check_positive_int(self.first_iterations, "first_iterations")
        check_positive_int(self.seed, "seed", minimum=0)
        check_positive_int(self.evaluation_scenarios, "evaluation_scenarios", minimum=0)
        choices = {
            "backend": ("auto", "c", "numpy", "torch"),
            "dtype": ("float64", "float32"),
            "torch_compile": COMPILE_MODES,
        }
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                quoted = ", ".join(repr(a) for a in allowed)
                message = f"{name} must be one of {quoted}, got {getattr(self, name)!r}"
                raise ValueError(message)
        if not isinstance(self.device, str):
            message = f"device must be a string ('cpu', 'cuda', 'cuda:K'), got {self.device!r}"
            raise TypeError(message)
        if self.backend != "torch" and (self.device != "cpu" or self.torch_compile != "none"):
            message = (
                f"device={self.device!r} and torch_compile={self.torch_compile!r} need "
                f"backend='torch', got backend={self.backend!r}"
            )
            raise ValueError(message)

    @property
    def search(self) -> SearchConfig:
        """The search settings of a solve after the first, as a :class:`SearchConfig`."""
        return SearchConfig(
            n_samples=self.n_samples,
            n_iterations=self.n_iterations,
            step_size=self.step_size,
            polyak_from=self.polyak_from,
            include_mean=self.include_mean,
            update=self.update,
            sample_decay=self.sample_decay,
            min_samples=self.min_samples,
            keep_elites=self.keep_elites,
        )


@dataclass(frozen=True)
class ActInfo:
    r"""Diagnostics of one :meth:`RS3Controller.act` call.

    Parameters
    ----------
    solved : bool
        Whether this call ran the search (else it applied a stored plan).
    iterations : int
        Search iterations run (0 when not solved).
    risk : float
        The risk measure of the plan ``plan_`` (the averaged search mean,
        whose first control is the one returned) on
        ``config.evaluation_scenarios`` fresh scenarios (out of sample; with
        ``evaluation_scenarios=0``, on the last iteration's, and without
        common random numbers on the first candidate's noise); NaN when not
        solved.
    solve_time : float
        Wall time of the call in seconds.
    violation_risk : float
        With a :class:`~rs3kit.risk.RiskConstraint`: the plan's
        :math:`h = \mathrm{CVaR}_\beta` of its worst constraint violation on
        the same scenarios as ``risk`` (``<= 0``: the constraint holds); NaN
        otherwise or when not solved.
    multiplier : float
        With a risk constraint: its multiplier after this solve; NaN otherwise.
    """

    solved: bool
    iterations: int
    risk: float
    solve_time: float
    violation_risk: float = float("nan")
    multiplier: float = float("nan")


class RS3Controller:
    """Risk-sensitive stochastic search as model predictive control.

    At each solve the controller runs the search loop
    (:func:`~rs3kit.search.search_loop`): it draws ``N`` candidate policy
    parameters from its sampling distribution, scores each by the risk of
    its ``M`` scenario costs (from the rollout), updates the distribution
    with the RS3 step and repeats ``K`` times; it applies the
    Polyak-averaged plan's first ``tau`` controls and, for a time-indexed
    policy, shifts the distribution by ``tau`` with the tail re-initialised
    (the paper's shift operator) to warm-start the next solve; a policy
    whose parameters are not time blocks may move them itself
    (:meth:`Policy.shift_parameters <rs3kit.policies.Policy.shift_parameters>`,
    a spline's knots), the distribution re-centred there.

    Parameters
    ----------
    dynamics : Dynamics
        The controller's model: symbolic (CasADi, compiled into fast
        kernels) or numeric (its ``_step`` called once per time step on all
        ``N x M`` states).
    cost : Cost
        The trajectory cost over the horizon.
    policy : Policy
        The parameterised control law; its horizon is the planning horizon.
    distribution : SamplingDistribution
        The initial sampling distribution over the policy's parameters; a
        :class:`~rs3kit.sampling.TimeIndexedDistribution` for a
        time-indexed policy (it must shift).
    shape : ShapeFunction
        Weights the candidates by their risk.
    risk : RiskMeasure
        Reduces each candidate's scenario costs.
    scenarios : ScenarioSource
        Draws initial states, parameters and noise.
    config : RS3Config, optional
        The settings.
    rollout : Rollout, optional
        The batched rollout to score candidates with (anything that follows
        the :class:`~rs3kit.compile.Rollout` protocol, with the policy's
        horizon and the scenario source's ``noise_model``); by default
        ``compile_rollout(dynamics, cost, policy.horizon, policy=policy,
        noise_model=scenarios.noise_model)``, the fastest built-in.
    callback : callable, optional
        Called with a :class:`~rs3kit.search.SearchIteration` after every
        search iteration of every solve.
    constraint : RiskConstraint, optional
        Bound the CVaR of each trajectory's worst constraint violation (the
        cost must declare constraints): every candidate's risk gets the
        augmented-Lagrangian term of its violation risk, and the multiplier
        is updated after every solve from the plan's, measured on fresh
        scenarios (``config.evaluation_scenarios``; reset per episode).
    feedback : AncillaryLQR, optional
        Predict the scenarios in closed loop: each runs under an LQR
        feedback around its candidate's nominal trajectory, the gains
        computed along the plan at every solve (:mod:`rs3kit.feedback`).
        The rollout must take a :class:`~rs3kit.compile.Tube` (every
        built-in does) and the scenario source define its
        :meth:`~rs3kit.scenarios.ScenarioSource.nominal`.

    Warns
    -----
    TailWarning
        When ``(1 - gamma) M < 2`` for a CVaR (or a risk constraint's level):
        its estimate over the ``M`` scenarios rests on less than two of them.

    Raises
    ------
    TypeError
        If a component is not of its kind, a time-indexed policy comes
        with a distribution that cannot shift, or ``feedback`` is given with
        a rollout that takes no tube.
    ShapeError
        If the dimensions of the model, policy, distribution or rollout
        disagree.
    ValueError
        If ``steps_per_solve`` exceeds the horizon, or the rollout's horizon
        or noise model is not the policy's or the scenario source's.

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit import CVaR, Exponential, RS3Config, RS3Controller, TruncatedGaussian
    >>> from rs3kit.costs import QuadraticCost
    >>> from rs3kit.policies import OpenLoopPolicy
    >>> from rs3kit.scenarios import ControlNoise
    >>> from rs3kit.systems import Pendulum
    >>> model, T = Pendulum(), 10
    >>> controller = RS3Controller(
    ...     model,
    ...     QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,)),
    ...     OpenLoopPolicy(2, 1, T),
    ...     TruncatedGaussian(np.zeros(T), np.full(T, 4.0), np.full(T, -10.0), np.full(T, 10.0)),
    ...     Exponential(0.1),
    ...     CVaR(0.9),
    ...     ControlNoise(std=[1.0], params=model.nominal_parameters),
    ...     RS3Config(n_samples=64, first_iterations=4),
    ... )
    >>> u, info = controller.act(np.array([np.pi, 0.0]))
    >>> u.shape, info.iterations
    ((1,), 4)
    """

    def __init__(
        self,
        dynamics: Dynamics,
        cost: Cost,
        policy: Policy,
        distribution: SamplingDistribution,
        shape: ShapeFunction,
        risk: RiskMeasure,
        scenarios: ScenarioSource,
        config: RS3Config | None = None,
        *,
        rollout: Rollout | None = None,
        callback: Callable[[SearchIteration], None] | None = None,
        constraint: RiskConstraint | None = None,
        feedback: AncillaryLQR | None = None,
    ) -> None:
        self.config = RS3Config() if config is None else config
        for name, value, kind in (
            ("dynamics", dynamics, Dynamics),
            ("cost", cost, Cost),
            ("policy", policy, Policy),
            ("distribution", distribution, SamplingDistribution),
            ("shape", shape, ShapeFunction),
            ("risk", risk, RiskMeasure),
            ("scenarios", scenarios, ScenarioSource),
            ("config", self.config, RS3Config),
        ):
            if not isinstance(value, kind):
                message = f"{name} must be a {kind.__name__}, got {type(value).__name__}"
                raise TypeError(message)
        check_model_dimensions("policy", policy, dynamics)
        check_cost_dimensions(cost, dynamics)
        if isinstance(scenarios, GaussianNoiseScenarios) and np.shape(scenarios.std) != (
            dynamics.nu,
        ):
            message = (
                f"scenarios.std must have one standard deviation per control, shape "
                f"({dynamics.nu},), got {np.shape(scenarios.std)}"
            )
            raise ShapeError(message)
        if distribution.dim != policy.dim:
            message = f"the distribution has dimension {distribution.dim}, the policy {policy.dim}"
            raise ShapeError(message)
        if policy.time_indexed and not isinstance(distribution, TimeIndexedDistribution):
            message = (
                f"a time-indexed policy needs a distribution that shifts (a "
                f"TimeIndexedDistribution), got {type(distribution).__name__}"
            )
            raise TypeError(message)
        if self.config.steps_per_solve > policy.horizon:
            message = (
                f"steps_per_solve={self.config.steps_per_solve} exceeds the policy's "
                f"horizon {policy.horizon}"
            )
            raise ValueError(message)
        noise_model = check_noise_model(
            getattr(scenarios, "noise_model", "clipped"), "scenarios.noise_model"
        )
        config = self.config
        backend_settings = (config.backend, config.device, config.dtype, config.torch_compile)
        if rollout is None:
            rollout = compile_rollout(
                dynamics,
                cost,
                policy.horizon,
                policy=policy,
                noise_model=noise_model,
                backend=config.backend,  # type: ignore[arg-type]
                device=config.device,
                dtype=config.dtype,
                torch_compile=config.torch_compile,
            )
        elif backend_settings != ("auto", "cpu", "float64", "none"):
            message = (
                "config.backend, device, dtype and torch_compile choose the controller's own "
                "rollout: with rollout= given, pass them to compile_rollout instead"
            )
            raise ValueError(message)
        elif not isinstance(rollout, Rollout):
            message = (
                "rollout must follow the Rollout protocol (a call (x0, params, blocks, "
                f"noise) -> costs and horizon, nx, nu), got {type(rollout).__name__}"
            )
            raise TypeError(message)
        if rollout.horizon != policy.horizon:
            message = (
                f"the rollout's horizon {rollout.horizon} is not the policy's {policy.horizon}"
            )
            raise ValueError(message)
        check_model_dimensions("rollout", rollout, dynamics)
        if getattr(rollout, "noise_model", "clipped") != noise_model:
            message = (
                f"the rollout's noise_model {getattr(rollout, 'noise_model', 'clipped')!r} is "
                f"not the scenario source's {noise_model!r}: compile it with "
                f"compile_rollout(..., noise_model={noise_model!r})"
            )
            raise ValueError(message)
        self.dynamics = dynamics
        self.cost = cost
        self.policy = policy
        self.shape = shape
        self.risk = risk
        self.scenarios = scenarios
        self.rollout = rollout
        self.callback = callback
        self.constraint = _checked_constraint(constraint, rollout)
        self.feedback = feedback
        self._lqr_weights = _checked_feedback(feedback, rollout, dynamics, cost)
        _warn_small_tail(risk, self.constraint, self.config)
        self._kernel: KernelIteration | TorchIteration | None = None
        moves = policy.shift_parameters(distribution.location, 0) is not None
        if moves and not policy.time_indexed:
            distribution.recentred(distribution.location)  # warm starts move it: fail now if not
        # The C kernel reads time blocks of the candidates; the torch
        # iteration also broadcasts the one block of a policy that is not
        # time-indexed (a network).
        on_device = isinstance(rollout, TorchRollout)
        kernel_blocks = policy.blocks_are_parameters and (policy.time_indexed or on_device)
        if (
            self.config.kernel_sampling
            and kernel_blocks
            and isinstance(scenarios, GaussianNoiseScenarios)
        ):
            self._kernel = kernel_iteration(
                rollout,
                distribution,
                risk,
                scenarios.std,
                per_candidate=not self.config.common_random_numbers,
                # The kernel's weights see the risks only: with a constraint
                # the loop weights the augmented values.
                shape=shape if constraint is None else None,
                tube=feedback is not None,
            )
        search = self.config.search
        first = self.config.first_iterations
        # The search settings of later solves and of the first one (index True).
        self._search_configs = {
            False: search,
            True: search if first is None else replace(search, n_iterations=first),
        }
        self._initial_distribution = distribution
        self.reset()

    @property
    def horizon(self) -> int:
        """The planning horizon ``T``: the policy's."""
        return self.policy.horizon

    def reset(self, seed: int | np.random.SeedSequence | None = None) -> None:
        """Start a new episode: the initial distribution, a fresh generator.

        Parameters
        ----------
        seed : int or numpy.random.SeedSequence, optional
            Seed of the generator (the config's by default). Give the plant a
            different stream (see :func:`rs3kit.sim.simulate`).
        """
        self.distribution_ = self._initial_distribution
        self.plan_: FloatArray | None = None
        self._since_solve = 0
        self._solves = 0
        self._elites = np.empty((0, self.policy.dim))
        self.multiplier_ = float("nan") if self.constraint is None else self.constraint.multiplier
        chosen = self.config.seed if seed is None else seed
        self._rng = np.random.default_rng(chosen)
        self._evaluation_rng = np.random.default_rng(_evaluation_seed(chosen))

    def act(self, state: ArrayLike) -> tuple[FloatArray, ActInfo]:
        """The control to apply now.

        Parameters
        ----------
        state : array_like of shape (nx,)
            The current state (estimate).

        Returns
        -------
        control : ndarray of shape (nu,)
            The planned control (the plant adds its noise and clips).
        info : ActInfo
            Whether it solved, how many iterations, the plan's risk and the
            wall time.

        Raises
        ------
        ShapeError
            If ``state`` is not ``(nx,)``.
        ValueError
            If ``state`` is not finite.
        """
        start = time.perf_counter()
        x = as_array(state, "state", ndim=1, shape=(self.dynamics.nx,))
        check_finite(x, "state")
        solved, iterations, risk, h = False, 0, float("nan"), float("nan")
        if self.plan_ is None or self._since_solve >= self.config.steps_per_solve:
            if self.plan_ is not None:
                self._warm_start(self._since_solve)
            iterations, risk, h = self._solve(x)
            solved = True
            self._since_solve = 0
        control = self.policy.act(x, self._plan(), self._since_solve)
        self._since_solve += 1
        elapsed = time.perf_counter() - start
        return control, ActInfo(solved, iterations, risk, elapsed, h, self.multiplier_)

    def _plan(self) -> FloatArray:
        """The current plan (set by the first solve)."""
        if self.plan_ is None:
            message = "the controller has no plan yet"
            raise RuntimeError(message)
        return self.plan_

    def _solve(self, x: FloatArray) -> tuple[int, float, float]:
        """Run the search from ``x``; store the plan; return iterations, risk and its ``h``."""
        search = self._search_configs[self._solves == 0]
        tube = self._tube(x)
        # The last iteration's scenarios (x0, params, weights, and what gives
        # its noise: read once, after the loop), to score the plan in sample.
        drawn: list[tuple[FloatArray, FloatArray, FloatArray | None, Callable[[], FloatArray]]]
        drawn = []
        if self._kernel is not None:
            draw = self._kernel_draw(x, drawn, tube)
        else:
            draw = self._numpy_draw(x, drawn, tube)
        result = search_loop(
            self.distribution_,
            draw,
            self.shape,
            search,
            callback=self.callback,
            carried=self._elites,
        )
        self._elites = result.elites
        if self._kernel is not None:
            self._kernel.cache_moments(result.averaged)
        self.distribution_ = result.averaged
        self.plan_ = result.averaged.mean.copy()
        self._solves += 1
        if self.config.evaluation_scenarios:
            fresh = self.scenarios.sample(
                x, self.config.evaluation_scenarios, self.horizon, rng=self._evaluation_rng
            )
            x0, params, weights, noise = fresh.x0, fresh.params, fresh.weights, fresh.noise
        else:
            x0, params, weights, last_noise = drawn[0]
            noise = last_noise()
            if noise.ndim == 4:
                noise = noise[0]
        risk, h = self._measure(x0, params, weights, noise, tube)
        if self.constraint is not None:
            self.multiplier_ = self.constraint.next_multiplier(self.multiplier_, h)
        return search.n_iterations, risk, h

    def _measure(
        self,
        x0: FloatArray,
        params: FloatArray,
        weights: FloatArray | None,
        noise: FloatArray,
        tube: Tube | None,
    ) -> tuple[float, float]:
        """The plan's risk and violation risk ``h`` (NaN without a constraint) on scenarios."""
        plan = self._plan()[None]
        if self._kernel is not None:
            risks, violations = self._kernel.evaluate(plan, x0, params, weights, noise, tube)
            risk = float(risks[0])
        else:
            plan_costs, violations = self._costs(x0, params, plan, noise, tube)
            risk = float(self.risk(plan_costs, weights)[0])
        h = float("nan")
        if self.constraint is not None:
            h = float(self.constraint.violation_risk(violations, weights)[0])
        return risk, h

    def _tube(self, x: FloatArray) -> Tube | None:
        """The solve's closed-loop prediction: LQR gains along the current plan's nominal run."""
        if self.feedback is None or self._lqr_weights is None:
            return None
        x0, params = self.scenarios.nominal(x)
        blocks = self.policy.blocks(self.distribution_.mean[None])
        recording: RecordingRollout = self.rollout  # type: ignore[assignment]
        nominal = recording.trajectories(x0[None], params[None], blocks, None)
        states, controls = nominal.states[0, 0], nominal.controls[0, 0]
        if not (np.isfinite(states).all() and np.isfinite(controls).all()):
            return Tube(np.zeros((self.horizon, self.dynamics.nu, self.dynamics.nx)), x0, params)
        return self.feedback.tube(self.dynamics, self._lqr_weights, states, controls, params)

    def _warm_start(self, steps: int) -> None:
        """Move the distribution and the carried elites ``steps`` steps on (the paper's shift).

        A time-indexed policy's blocks shift, the tail refilled from the
        initial distribution; another policy may move its parameters
        (:meth:`Policy.shift_parameters <rs3kit.policies.Policy.shift_parameters>`,
        the distribution re-centred there); else both stay.
        """
        policy, elites = self.policy, self._elites
        if policy.time_indexed:
            shiftable: TimeIndexedDistribution = self.distribution_  # type: ignore[assignment]
            self.distribution_ = shiftable.shift(steps, self.horizon)
            initial = self._initial_distribution.mean
            moved = [shift_blocks(elite, initial, steps, self.horizon) for elite in elites]
        else:
            location = policy.shift_parameters(self.distribution_.location, steps)
            if location is None:
                return
            self.distribution_ = self.distribution_.recentred(location)
            moved = [policy.shift_parameters(elite, steps) for elite in elites]
        if elites.shape[0]:
            self._elites = np.stack(moved)  # type: ignore[arg-type]

    def _costs(
        self,
        x0: FloatArray,
        params: FloatArray,
        eta: FloatArray,
        noise: FloatArray,
        tube: Tube | None = None,
    ) -> tuple[FloatArray, FloatArray | None]:
        """Costs ``(N, M)`` of candidates, and their violations when constrained."""
        blocks = self.policy.blocks(eta)
        extra = {} if tube is None else {"tube": tube}
        if self.constraint is None:
            return self.rollout(x0, params, blocks, noise, **extra), None
        constrained: ConstrainedRollout = self.rollout  # type: ignore[assignment]
        return constrained.costs_and_violations(x0, params, blocks, noise, **extra)

    def _constrained(
        self, risks: FloatArray, violations: FloatArray | None, weights: FloatArray | None
    ) -> FloatArray:
        """The risks plus the constraint's augmented-Lagrangian term (unchanged without one)."""
        if self.constraint is None or violations is None:
            return risks
        h = self.constraint.violation_risk(violations, weights)
        return risks + self.constraint.augmented(h, self.multiplier_)

    def _numpy_draw(self, x: FloatArray, drawn: list, tube: Tube | None) -> _Draw:
        """Draw with numpy: the distribution's sampler, the source's scenarios, the rollout."""
        config = self.config

        def draw(
            current: SamplingDistribution, n: int, carried: FloatArray
        ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
            eta = candidates(current, n, carried, include_mean=config.include_mean, rng=self._rng)
            scenarios = self.scenarios.sample(
                x,
                config.n_scenarios,
                self.horizon,
                rng=self._rng,
                n_candidates=None if config.common_random_numbers else n,
            )
            noise = scenarios.noise
            drawn[:] = [(scenarios.x0, scenarios.params, scenarios.weights, lambda: noise)]
            costs, violations = self._costs(
                scenarios.x0, scenarios.params, eta, scenarios.noise, tube
            )
            risks = self.risk(costs, scenarios.weights)
            return eta, self._constrained(risks, violations, scenarios.weights), None

        return draw

    def _kernel_draw(self, x: FloatArray, drawn: list, tube: Tube | None) -> _Draw:
        """Draw in the kernel: only the initial conditions come from numpy."""
        config = self.config
        kernel: KernelIteration | TorchIteration = self._kernel  # type: ignore[assignment]
        source: GaussianNoiseScenarios = self.scenarios  # type: ignore[assignment]

        def draw(
            current: SamplingDistribution, n: int, carried: FloatArray
        ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
            x0, params, weights = source.sample_initial(x, config.n_scenarios, rng=self._rng)
            result = kernel(
                current,
                n,
                x0,
                params,
                weights,
                include_mean=config.include_mean,
                rng=self._rng,
                carried=carried,
                tube=tube,
            )
            drawn[:] = [(x0, params, weights, lambda: _plan_noise(result))]
            if self.constraint is not None:
                risks = self._constrained(result.risks, result.violations, weights)
                return result.eta, risks, None
            return result.eta, result.risks, result.weights

        return draw


def _plan_noise(draw: IterationDraw | TorchDraw) -> FloatArray:
    """The noise a plan is scored on: the shared noise, or the first candidate's."""
    if isinstance(draw, TorchDraw):
        return draw.shared_noise()  # only that part leaves the device
    return draw.noise if draw.noise.ndim == 3 else draw.noise[0]


def _evaluation_seed(seed: int | np.random.SeedSequence) -> np.random.SeedSequence:
    """The seed of the evaluation scenarios' generator: a child of ``seed`` no one else uses."""
    base = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return np.random.SeedSequence(base.entropy, spawn_key=(*base.spawn_key, 0x65_76_61_6C))


def _warn_small_tail(
    risk: RiskMeasure, constraint: RiskConstraint | None, config: RS3Config
) -> None:
    """Warn where a CVaR over the scenarios rests on fewer than two of them."""
    levels = []
    if isinstance(risk, CVaR):
        levels.append(("risk=CVaR", risk.gamma))
    if constraint is not None:
        levels.append(("the constraint's CVaR", constraint.level))
    for what, level in levels:
        counts = ((config.n_scenarios, "n_scenarios"),)
        if config.evaluation_scenarios:
            counts += ((config.evaluation_scenarios, "evaluation_scenarios"),)
        for count, name in counts:
            tail = (1.0 - level) * count
            if tail < 2.0 - 1e-9:
                enough = int(np.ceil(2.0 / (1.0 - level) - 1e-9))
                message = (
                    f"{what}({level:g}) over {name}={count} scenarios averages the worst "
                    f"{tail:.2g} of them (below 2: close to their maximum, a noisy estimate); "
                    f"{name} >= {enough} puts two in the tail"
                )
                warnings.warn(message, TailWarning, stacklevel=3)


def _checked_feedback(
    feedback: AncillaryLQR | None, rollout: Rollout, dynamics: Dynamics, cost: Cost
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """The LQR weights of ``feedback``, checked against a rollout that must take a tube."""
    if feedback is None:
        return None
    if not isinstance(feedback, AncillaryLQR):
        message = f"feedback must be an AncillaryLQR, got {type(feedback).__name__}"
        raise TypeError(message)
    if not getattr(rollout, "accepts_tube", False) or not isinstance(rollout, RecordingRollout):
        message = (
            "feedback needs a rollout that predicts in closed loop (takes tube= and records "
            f"trajectories, as every built-in does), got {type(rollout).__name__}"
        )
        raise TypeError(message)
    return feedback.weights(dynamics, cost)


def _checked_constraint(
    constraint: RiskConstraint | None, rollout: Rollout
) -> RiskConstraint | None:
    """``constraint``, checked against a rollout that must report violations."""
    if constraint is None:
        return None
    if not isinstance(constraint, RiskConstraint):
        message = f"constraint must be a RiskConstraint, got {type(constraint).__name__}"
        raise TypeError(message)
    if not isinstance(rollout, ConstrainedRollout):
        message = (
            "a risk constraint needs a rollout that reports constraint violations "
            f"(costs_and_violations and n_constraints), got {type(rollout).__name__}"
        )
        raise TypeError(message)
    if rollout.n_constraints < 1:
        message = (
            "constraint was given but the cost declares no constraints (n_constraints = 0); "
            "declare them with n_constraints and symbolic_constraints (or _constraints)"
        )
        raise ValueError(message)
    return constraint


class PolicyController:
    """Apply a fixed policy with fixed parameters: no online optimisation.

    For a policy trained offline (a network found by the stochastic search):
    :meth:`act` evaluates the law at the current state. A time-indexed
    policy reads block ``t`` at the episode's step ``t`` and raises past its
    horizon.

    Parameters
    ----------
    policy : Policy
        The control law.
    parameters : array_like of shape (D,)
        Its flattened parameters.

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.policies import LinearFeedbackPolicy
    >>> controller = PolicyController(LinearFeedbackPolicy(2, 1, 1), [-1.0, -1.0, 0.0])
    >>> controller.reset()
    >>> controller.act(np.array([0.5, 0.5]))[0]
    array([-1.])
    """

    def __init__(self, policy: Policy, parameters: ArrayLike) -> None:
        if not isinstance(policy, Policy):
            message = f"policy must be a Policy, got {type(policy).__name__}"
            raise TypeError(message)
        self.policy = policy
        self.parameters = as_array(parameters, "parameters", ndim=1, shape=(policy.dim,)).copy()
        check_finite(self.parameters, "parameters")
        self._t = 0

    def reset(self, seed: int | np.random.SeedSequence | None = None) -> None:
        """Start an episode (the seed is unused: the controller is deterministic).

        Parameters
        ----------
        seed : int or numpy.random.SeedSequence, optional
            Ignored.
        """
        self._t = 0

    def act(self, state: ArrayLike) -> tuple[FloatArray, ActInfo]:
        """The policy's control at the current state.

        Parameters
        ----------
        state : array_like of shape (nx,)
            The current state.

        Returns
        -------
        control : ndarray of shape (nu,)
            The control.
        info : ActInfo
            ``solved=False``, no iterations, the wall time.
        """
        start = time.perf_counter()
        step = self._t if self.policy.time_indexed else 0
        control = self.policy.act(state, self.parameters, step)
        self._t += 1
        return control, ActInfo(False, 0, float("nan"), time.perf_counter() - start)
