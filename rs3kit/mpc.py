"""RS3 in receding horizon: the risk-sensitive, sampling-based MPC of the paper's Algorithm 1."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import as_array, check_finite, check_positive_int, check_real
from rs3kit.compile import compile_rollout
from rs3kit.costs.base import Cost
from rs3kit.dynamics.symbolic import SymbolicDynamics
from rs3kit.exceptions import ShapeError
from rs3kit.policies.base import Policy
from rs3kit.risk.base import RiskMeasure
from rs3kit.sampling.base import SamplingDistribution
from rs3kit.scenarios import ScenarioSource
from rs3kit.search import ConstantSchedule, StepSchedule, polyak_average, search_step
from rs3kit.shape.base import ShapeFunction

__all__ = ["ActInfo", "PolicyController", "RS3Config", "RS3Controller"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class RS3Config:
    r"""Settings of :class:`RS3Controller`.

    Parameters
    ----------
    horizon : int, default 10
        Planning horizon ``T`` in steps.
    n_samples : int, default 256
        Candidates ``N`` per search iteration.
    n_scenarios : int, default 8
        Uncertainty scenarios ``M`` per candidate.
    iterations : int, default 4
        Search iterations ``K`` per control step.
    first_iterations : int or None, default 40
        Iterations of the first solve of an episode (a cold start needs
        more); ``None`` uses ``iterations``.
    steps_per_solve : int, default 1
        Control steps ``tau`` applied from one plan before the next solve.
    step_size : StepSchedule, default ``ConstantSchedule(1.0)``
        The step :math:`\alpha_k` of the search, restarted at every solve.
    polyak_from : float or None, default 0.5
        Average the natural parameters of the iterates after this fraction of
        a solve's iterations (the later ones); ``None`` turns averaging off.
    common_random_numbers : bool, default True
        Score every candidate on the same noise (``(M, T, nu)``); else draw
        independent noise per candidate (``(N, M, T, nu)``).
    include_mean : bool, default True
        Make the current plan the first candidate of every iteration.
    seed : int, default 0
        Seed of the controller's random generator.

    Examples
    --------
    >>> RS3Config(horizon=20, n_samples=512).n_scenarios
    8
    """

    horizon: int = 10
    n_samples: int = 256
    n_scenarios: int = 8
    iterations: int = 4
    first_iterations: int | None = 40
    steps_per_solve: int = 1
    step_size: StepSchedule = field(default_factory=lambda: ConstantSchedule(1.0))
    polyak_from: float | None = 0.5
    common_random_numbers: bool = True
    include_mean: bool = True
    seed: int = 0

    def __post_init__(self) -> None:
        """Validate the settings."""
        for name in ("horizon", "n_samples", "n_scenarios", "iterations", "steps_per_solve"):
            check_positive_int(getattr(self, name), name)
        if self.first_iterations is not None:
            check_positive_int(self.first_iterations, "first_iterations")
        if self.steps_per_solve > self.horizon:
            message = f"steps_per_solve={self.steps_per_solve} exceeds the horizon {self.horizon}"
            raise ValueError(message)
        if not isinstance(self.step_size, StepSchedule):
            message = "step_size must be a StepSchedule"
            raise TypeError(message)
        if self.polyak_from is not None:
            check_real(self.polyak_from, "polyak_from", low=0.0, high=1.0, high_open=True)
        check_positive_int(self.seed, "seed", minimum=0)


@dataclass(frozen=True)
class ActInfo:
    """Diagnostics of one :meth:`RS3Controller.act` call.

    Parameters
    ----------
    solved : bool
        Whether this call ran the search (else it applied a stored plan).
    iterations : int
        Search iterations run (0 when not solved).
    risk : float
        The risk of the plan on the last iteration's scenarios (NaN when
        not solved).
    solve_time : float
        Wall time of the call in seconds.
    """

    solved: bool
    iterations: int
    risk: float
    solve_time: float


class RS3Controller:
    """Risk-sensitive stochastic search as model predictive control.

    At each solve the controller draws ``N`` candidate policy parameters from
    its sampling distribution, scores each by the risk of its ``M`` scenario
    costs (rolled out by the compiled kernel), updates the distribution with
    the RS3 step and repeats ``K`` times; it applies the Polyak-averaged
    plan's first ``tau`` controls, shifts the distribution by ``tau`` with
    the tail re-initialised (the paper's shift operator), and warm-starts the
    next solve from it.

    Parameters
    ----------
    dynamics : SymbolicDynamics
        The controller's model.
    cost : Cost
        The trajectory cost over the horizon.
    policy : Policy
        The parameterised control law (its horizon must be the config's).
    distribution : SamplingDistribution
        The initial sampling distribution over the policy's parameters; for a
        time-indexed policy it must be time-indexed with the same horizon.
    shape : ShapeFunction
        Weights the candidates by their risk.
    risk : RiskMeasure
        Reduces each candidate's scenario costs.
    scenarios : ScenarioSource
        Draws initial states, parameters and noise.
    config : RS3Config, optional
        The settings.

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit import CVaR, Exponential, RS3Config, RS3Controller, TruncatedGaussian
    >>> from rs3kit.costs import QuadraticCost
    >>> from rs3kit.policies import OpenLoopPolicy
    >>> from rs3kit.scenarios import ControlNoise
    >>> from rs3kit.systems import Pendulum
    >>> model, config = Pendulum(), RS3Config(horizon=10, n_samples=64, first_iterations=4)
    >>> T = config.horizon
    >>> controller = RS3Controller(
    ...     model,
    ...     QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,)),
    ...     OpenLoopPolicy(2, 1, T),
    ...     TruncatedGaussian(
    ...         np.zeros(T), np.full(T, 4.0), np.full(T, -10.0), np.full(T, 10.0), time_steps=T
    ...     ),
    ...     Exponential(0.1),
    ...     CVaR(0.9),
    ...     ControlNoise(std=[1.0], params=model.nominal_parameters),
    ...     config,
    ... )
    >>> u, info = controller.act(np.array([np.pi, 0.0]))
    >>> u.shape, info.iterations
    ((1,), 4)
    """

    def __init__(
        self,
        dynamics: SymbolicDynamics,
        cost: Cost,
        policy: Policy,
        distribution: SamplingDistribution,
        shape: ShapeFunction,
        risk: RiskMeasure,
        scenarios: ScenarioSource,
        config: RS3Config | None = None,
    ) -> None:
        self.config = RS3Config() if config is None else config
        for name, value, kind in (
            ("policy", policy, Policy),
            ("distribution", distribution, SamplingDistribution),
            ("shape", shape, ShapeFunction),
            ("risk", risk, RiskMeasure),
            ("scenarios", scenarios, ScenarioSource),
        ):
            if not isinstance(value, kind):
                message = f"{name} must be a {kind.__name__}, got {type(value).__name__}"
                raise TypeError(message)
        if policy.horizon != self.config.horizon:
            message = (
                f"the policy's horizon {policy.horizon} is not the config's {self.config.horizon}"
            )
            raise ValueError(message)
        if distribution.dim != policy.dim:
            message = f"the distribution has dimension {distribution.dim}, the policy {policy.dim}"
            raise ShapeError(message)
        if policy.time_indexed and distribution.time_steps != policy.horizon:
            message = (
                f"a time-indexed policy needs a distribution with time_steps={policy.horizon}, "
                f"got {distribution.time_steps}"
            )
            raise ValueError(message)
        self.dynamics = dynamics
        self.cost = cost
        self.policy = policy
        self.shape = shape
        self.risk = risk
        self.scenarios = scenarios
        self._initial_distribution = distribution
        self._rollout = compile_rollout(dynamics, cost, self.config.horizon, policy=policy)
        self.reset()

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
        self._rng = np.random.default_rng(self.config.seed if seed is None else seed)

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
        solved, iterations, risk = False, 0, float("nan")
        if self.plan_ is None or self._since_solve >= self.config.steps_per_solve:
            if self.plan_ is not None and self.policy.time_indexed:
                self.distribution_ = self.distribution_.shift(self._since_solve)
            iterations, risk = self._solve(x)
            solved = True
            self._since_solve = 0
        control = self.policy.act(x, self._plan(), self._since_solve)
        self._since_solve += 1
        return control, ActInfo(solved, iterations, risk, time.perf_counter() - start)

    def _plan(self) -> FloatArray:
        """The current plan (set by the first solve)."""
        if self.plan_ is None:
            message = "the controller has no plan yet"
            raise RuntimeError(message)
        return self.plan_

    def _solve(self, x: FloatArray) -> tuple[int, float]:
        """Run the search from state ``x``; store the plan; return iterations and risk."""
        config = self.config
        iterations = config.iterations
        if self._solves == 0 and config.first_iterations is not None:
            iterations = config.first_iterations
        start_average = None if config.polyak_from is None else int(config.polyak_from * iterations)
        distribution = self.distribution_
        average, count = None, 0
        scenarios = None
        for k in range(iterations):
            eta = distribution.sample(config.n_samples, rng=self._rng)
            if config.include_mean:
                eta[0] = distribution.mean
            scenarios = self.scenarios.sample(
                x,
                config.n_scenarios,
                config.horizon,
                rng=self._rng,
                n_candidates=None if config.common_random_numbers else config.n_samples,
            )
            costs = self._rollout(
                scenarios.x0, scenarios.params, self.policy.blocks(eta), scenarios.noise
            )
            values = self.risk(costs, scenarios.weights)
            distribution = search_step(distribution, eta, values, self.shape, config.step_size(k))
            if start_average is not None and k >= start_average:
                average = polyak_average(average, distribution.natural_parameters, count)
                count += 1
        if average is not None:
            distribution = distribution.with_natural_parameters(average)
        self.distribution_ = distribution
        self.plan_ = distribution.mean.copy()
        self._solves += 1
        risk = float("nan")
        if scenarios is not None:
            noise = scenarios.noise if scenarios.noise.ndim == 3 else scenarios.noise[0]
            plan_costs = self._rollout(
                scenarios.x0, scenarios.params, self.policy.blocks(self.plan_[None]), noise
            )
            risk = float(self.risk(plan_costs, scenarios.weights)[0])
        return iterations, risk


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
