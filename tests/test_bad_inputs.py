# ruff: noqa: E501  (one case per line: the tables read better unwrapped)
"""Bad input across the public API: each case raises a clear error naming its argument.

One table per subpackage; every row is ``(case, call, exception, pattern)``,
where ``pattern`` must match the message and names the offending argument
(or states the documented rule). The command line has its own table of
arguments, each ending in one line on stderr and status 2 (usage) or 1
(runtime). ``python -m pytest tests/test_bad_inputs.py -q`` prints the count.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import rs3kit
from rs3kit import ShapeError
from rs3kit.compile import compile_rollout, compile_step
from rs3kit.costs import QuadraticCost
from rs3kit.dynamics import SymbolicDynamics
from rs3kit.estimation import (
    FullStateMeasurement,
    KalmanFilter,
    LinearMeasurement,
    ParticleFilter,
    UnscentedKalmanFilter,
    effective_sample_size,
    gaussian_prior,
    normalize_log_weights,
    systematic_resample,
)
from rs3kit.experiments import cartpole_setup, pendulum_setup
from rs3kit.experiments.sweep import EpisodeTask, bootstrap_interval, table1_tasks
from rs3kit.mpc import PolicyController, RS3Config
from rs3kit.policies import LinearFeedbackPolicy, OpenLoopPolicy
from rs3kit.risk import CVaR, Entropic, Expectation, MeanVariance, VaR, WorstCase
from rs3kit.sampling import AdaptiveGaussian, Gaussian, TruncatedGaussian, shift_blocks
from rs3kit.scenarios import ControlNoise
from rs3kit.search import ConstantSchedule, PowerSchedule, SearchConfig, polyak_average
from rs3kit.shape import Exponential, Identity, Sigmoid
from rs3kit.sim import evaluate, simulate
from rs3kit.systems import CartPole, DoubleIntegrator, Pendulum, Quadcopter

Case = tuple[str, Callable[[], object], type[BaseException], str]
RNG = np.random.default_rng(0)
COSTS = np.ones((3, 4))


def _cases(prefix: str, rows: list[Case]) -> list:
    return [pytest.param(call, error, pattern, id=f"{prefix}: {case}") for case, call, error, pattern in rows]


RISK: list[Case] = [
    ("CVaR gamma 1", lambda: CVaR(1.0), ValueError, "gamma"),
    ("CVaR gamma -0.1", lambda: CVaR(-0.1), ValueError, "gamma"),
    ("CVaR gamma nan", lambda: CVaR(float("nan")), ValueError, "gamma"),
    ("CVaR gamma string", lambda: CVaR("0.9"), TypeError, "gamma"),
    ("VaR gamma 1.5", lambda: VaR(1.5), ValueError, "gamma"),
    ("Entropic theta 0", lambda: Entropic(0.0), ValueError, "theta"),
    ("MeanVariance beta nan", lambda: MeanVariance(float("nan")), ValueError, "beta"),
    ("costs 1-D", lambda: CVaR(0.9)(np.ones(4)), ShapeError, "costs"),
    ("costs NaN", lambda: Expectation()(np.array([[1.0, np.nan]])), ValueError, "costs"),
    ("costs -inf", lambda: WorstCase()(np.array([[1.0, -np.inf]])), ValueError, "costs"),
    ("costs complex", lambda: Expectation()(COSTS + 1j), TypeError, "costs"),
    ("costs empty", lambda: CVaR(0.9)(np.ones((2, 0))), ShapeError, "costs"),
    ("weights wrong length", lambda: CVaR(0.9)(COSTS, np.ones(3) / 3), ShapeError, "weights"),
    ("weights negative", lambda: CVaR(0.9)(COSTS, [0.5, 0.5, 0.5, -0.5]), ValueError, "weights"),
    ("weights not summing to 1", lambda: CVaR(0.9)(COSTS, np.ones(4)), ValueError, "weights"),
]

SHAPE: list[Case] = [
    ("Exponential kappa 0", lambda: Exponential(0.0), ValueError, "kappa"),
    ("Exponential kappa inf", lambda: Exponential(float("inf")), ValueError, "kappa"),
    ("Sigmoid elite fraction 0", lambda: Sigmoid(1.0, 0.0), ValueError, "elite_fraction"),
    ("Sigmoid elite fraction 1.5", lambda: Sigmoid(1.0, 1.5), ValueError, "elite_fraction"),
    ("Identity bound nan", lambda: Identity(float("nan")), ValueError, "upper_bound"),
    ("values 2-D", lambda: Exponential(1.0)(np.ones((2, 2))), ShapeError, "values"),
    ("values NaN", lambda: Exponential(1.0)(np.array([1.0, np.nan])), ValueError, "values"),
    ("values complex", lambda: Exponential(1.0)(np.array([1.0 + 1j])), TypeError, "values"),
]

SAMPLING: list[Case] = [
    ("Gaussian cov negative", lambda: Gaussian([0.0], [-1.0]), ValueError, "cov"),
    ("Gaussian cov subnormal", lambda: Gaussian([0.0], [1e-320]), ValueError, "cov"),
    ("Gaussian cov complex", lambda: Gaussian([0.0], [[1 + 1j]]), TypeError, "cov"),
    ("Gaussian cov not symmetric", lambda: Gaussian([0, 0], [[1, 0.5], [0, 1]]), ValueError, "cov"),
    ("Gaussian cov not PD", lambda: Gaussian([0, 0], [[1, 2], [2, 1]]), ValueError, "cov"),
    ("Gaussian mean NaN", lambda: Gaussian([np.nan], [1.0]), ValueError, "mean"),
    ("Gaussian mean 2-D", lambda: Gaussian([[0.0]], [1.0]), ShapeError, "mean"),
    ("Gaussian mean complex", lambda: Gaussian([1j], [1.0]), TypeError, "mean"),
    ("Adaptive variance 0", lambda: AdaptiveGaussian([0.0], [0.0]), ValueError, "variance"),
    ("Truncated variance 0", lambda: TruncatedGaussian([0], [0], [-1], [1]), ValueError, "variance"),
    ("Truncated variance subnormal", lambda: TruncatedGaussian([0], [1e-320], [-1], [1]), ValueError, "variance"),
    ("Truncated box reversed", lambda: TruncatedGaussian([0], [1], [1], [-1]), ValueError, "lower"),
    ("Truncated box 1e-300 wide", lambda: TruncatedGaussian([0], [1], [0], [1e-300]), ValueError, "upper - lower"),
    ("Truncated bound NaN", lambda: TruncatedGaussian([0], [1], [np.nan], [1]), ValueError, "lower"),
    ("Truncated loc far outside", lambda: TruncatedGaussian([100], [1], [-1], [1]), ValueError, "loc"),
    ("Truncated loc wrong length", lambda: TruncatedGaussian([0, 0], [1], [-1], [1]), ShapeError, "variance"),
    ("sample n 0", lambda: Gaussian([0.0], [1.0]).sample(0, rng=RNG), ValueError, "n"),
    ("sample rng missing", lambda: Gaussian([0.0], [1.0]).sample(3, rng=None), TypeError, "rng"),
    ("gradient eta wrong width", lambda: Gaussian([0.0], [1.0]).gradient(np.ones((3, 2)), np.ones(3) / 3), ShapeError, "eta"),
    ("step negative size", lambda: Gaussian([0.0], [1.0]).step(np.zeros(1), -1.0), ValueError, "step_size"),
    ("step gradient NaN", lambda: Gaussian([0.0], [1.0]).step(np.array([np.nan]), 1.0), ValueError, "gradient"),
    ("Adaptive step overflowing", lambda: AdaptiveGaussian([0.0], [1.0]).update(np.array([[1e200], [-1e200]]), np.array([0.5, 0.5]), 1.0), ValueError, "eta"),
    ("shift_blocks steps > T", lambda: shift_blocks(np.zeros(4), np.zeros(4), 5, 4), ValueError, "steps"),
]

SEARCH: list[Case] = [
    ("ConstantSchedule negative", lambda: ConstantSchedule(-1.0), ValueError, "step_size"),
    ("PowerSchedule scale 0", lambda: PowerSchedule(0.0), ValueError, "scale"),
    ("PowerSchedule power nan", lambda: PowerSchedule(1.0, power=float("nan")), ValueError, "power"),
    ("SearchConfig n_samples 0", lambda: SearchConfig(n_samples=0), ValueError, "n_samples"),
    ("SearchConfig n_iterations -1", lambda: SearchConfig(n_iterations=-1), ValueError, "n_iterations"),
    ("SearchConfig polyak_from 1.5", lambda: SearchConfig(polyak_from=1.5), ValueError, "polyak_from"),
    ("polyak_average count -1", lambda: polyak_average(None, np.zeros(2), -1), ValueError, "count"),
    ("polyak_average shapes differ", lambda: polyak_average(np.zeros(3), np.zeros(2), 1), ShapeError, "average"),
]

DYNAMICS: list[Case] = [
    ("Pendulum dt 0", lambda: Pendulum(dt=0.0), ValueError, "dt"),
    ("Pendulum mass negative", lambda: Pendulum(m=-1.0), ValueError, "m"),
    ("Pendulum torque NaN", lambda: Pendulum(max_torque=float("nan")), ValueError, "max_torque"),
    ("CartPole length 0", lambda: CartPole(length=0.0), ValueError, "length"),
    ("Quadcopter mass 0", lambda: Quadcopter(mass=0.0), ValueError, "mass"),
    ("DoubleIntegrator dim 0", lambda: DoubleIntegrator(dim=0), ValueError, "dim"),
    ("step x wrong width", lambda: Pendulum().step(np.zeros(3), np.zeros(1)), ShapeError, "x"),
    ("step u wrong width", lambda: Pendulum().step(np.zeros(2), np.zeros(2)), ShapeError, "u"),
    ("step x complex", lambda: Pendulum().step(np.zeros(2) + 1j, np.zeros(1)), TypeError, "x"),
    ("step params wrong width", lambda: Pendulum().step(np.zeros(2), np.zeros(1), np.zeros(7)), ShapeError, "params"),
    ("model parameter complex", lambda: DoubleIntegrator(mass=1 + 2j), TypeError, "mass"),
    ("model parameter text", lambda: Pendulum(g="ten"), TypeError, "g"),
    ("equations returning a string", lambda: _Text().step(np.zeros(1), np.zeros(1)), TypeError, "equations must return"),
    ("parameter_index unknown", lambda: Pendulum().parameter_index("mass"), KeyError, "mass"),
]

COSTS_TABLE: list[Case] = [
    ("Q wrong size", lambda: QuadraticCost([1.0], [1.0], [0.0, 0.0]), ShapeError, "Q"),
    ("Q negative", lambda: QuadraticCost([-1.0, 1.0], [1.0], [0.0, 0.0]), ValueError, "Q"),
    ("R NaN", lambda: QuadraticCost([1.0, 1.0], [np.nan], [0.0, 0.0]), ValueError, "R"),
    ("target inf", lambda: QuadraticCost([1.0, 1.0], [1.0], [0.0, np.inf]), ValueError, "target"),
    ("angles out of range", lambda: QuadraticCost([1.0, 1.0], [1.0], [0, 0], angles=(5,)), ValueError, "angles"),
    ("running x wrong width", lambda: QuadraticCost([1.0, 1.0], [1.0], [0, 0]).running(np.zeros(3), np.zeros(1)), ShapeError, "x"),
]

POLICIES: list[Case] = [
    ("OpenLoop nu 0", lambda: OpenLoopPolicy(2, 0, 5), ValueError, "nu"),
    ("OpenLoop horizon 0", lambda: OpenLoopPolicy(2, 1, 0), ValueError, "horizon"),
    ("OpenLoop lower above upper", lambda: OpenLoopPolicy(2, 1, 5, lower=[1.0], upper=[-1.0]), ValueError, "lower"),
    ("act t past horizon", lambda: OpenLoopPolicy(2, 1, 5).act(np.zeros(2), np.zeros(5), 5), ValueError, "t"),
    ("act eta wrong size", lambda: OpenLoopPolicy(2, 1, 5).act(np.zeros(2), np.zeros(4), 0), ShapeError, "eta"),
    ("act x NaN", lambda: OpenLoopPolicy(2, 1, 5).act([np.nan, 0.0], np.zeros(5), 0), ValueError, "x"),
    ("act_batch x 2-D", lambda: OpenLoopPolicy(2, 1, 5).act_batch(np.zeros((3, 2)), np.zeros((3, 1))), ShapeError, "x"),
    ("act_batch eta rows differ", lambda: OpenLoopPolicy(2, 1, 5).act_batch(np.zeros((3, 4, 2)), np.zeros((2, 1))), ShapeError, "eta_t"),
    ("act_batch eta wrong width", lambda: LinearFeedbackPolicy(2, 1, 5).act_batch(np.zeros((3, 4, 2)), np.zeros((3, 1))), ShapeError, "eta_t"),
    ("act_batch x complex", lambda: LinearFeedbackPolicy(2, 1, 5).act_batch(np.zeros((3, 4, 2)) + 1j, np.zeros((3, 3))), TypeError, "x"),
    ("LinearFeedback gain NaN", lambda: LinearFeedbackPolicy(2, 1, 5).initial_distribution(gain_variance=1.0, feedforward_variance=1.0, gain=[[np.nan, 0.0]]), ValueError, "gain"),
    ("act_batch eta NaN", lambda: OpenLoopPolicy(2, 1, 5).act_batch(np.zeros((2, 4, 2)), np.full((2, 1), np.nan)), ValueError, "eta_t"),
    ("NeuralPolicy of another input size", lambda: _neural(3), ShapeError, "nx=2"),
    ("NeuralPolicy of another output size", lambda: _neural(2, outputs=2), ShapeError, "network returned shape"),
    ("LinearFeedback reference wrong size", lambda: LinearFeedbackPolicy(2, 1, 5, reference=[0.0]), ShapeError, "reference"),
]

COMPILE: list[Case] = [
    ("horizon 0", lambda: compile_rollout(Pendulum(), QuadraticCost([1, 1], [1], [0, 0]), 0), ValueError, "horizon"),
    ("backend unknown", lambda: compile_rollout(Pendulum(), QuadraticCost([1, 1], [1], [0, 0]), 3, backend="gpu"), ValueError, "backend"),
    ("dtype unknown", lambda: compile_rollout(Pendulum(), QuadraticCost([1, 1], [1], [0, 0]), 3, dtype="float16"), ValueError, "dtype"),
    ("cost of another size", lambda: compile_rollout(Pendulum(), QuadraticCost([1, 1, 1], [1], [0, 0, 0]), 3), ValueError, "cost"),
    ("rollout x0 wrong width", lambda: _rollout()(np.zeros((2, 3)), None, np.zeros((4, 3, 1))), ShapeError, "x0"),
    ("rollout controls wrong horizon", lambda: _rollout()(np.zeros((2, 2)), None, np.zeros((4, 5, 1))), ShapeError, "controls|blocks"),
    ("rollout controls complex", lambda: _rollout()(np.zeros((2, 2)), None, np.zeros((4, 3, 1)) + 1j), TypeError, "^blocks must be real"),
    ("rollout noise complex", lambda: _rollout()(np.zeros((2, 2)), None, np.zeros((4, 3, 1)), np.zeros((2, 3, 1)) + 1j), TypeError, "noise"),
    ("rollout x0 NaN", lambda: _rollout()(np.full((2, 2), np.nan), None, np.zeros((4, 3, 1))), ValueError, "x0"),
    ("rollout noise wrong shape", lambda: _rollout()(np.zeros((2, 2)), None, np.zeros((4, 3, 1)), np.zeros((3, 3, 1))), ShapeError, "noise"),
    ("step kernel x NaN", lambda: compile_step(Pendulum())(np.full((1, 2), np.nan), np.zeros((1, 1)), np.ones((1, 3))), ValueError, "x"),
    ("step kernel u complex", lambda: compile_step(Pendulum())(np.zeros((1, 2)), np.zeros((1, 1)) + 1j, np.ones((1, 3))), TypeError, "u"),
]

ESTIMATION: list[Case] = [
    ("prior state mean NaN", lambda: gaussian_prior(Pendulum(), [np.nan, 0.0], [1.0, 1.0]), ValueError, "state_mean"),
    ("prior params NaN", lambda: gaussian_prior(Pendulum(), [0.0, 0.0], [1.0, 1.0], params=[np.nan] * 3), ValueError, "params"),
    ("prior params of zero length", lambda: gaussian_prior(Pendulum(), [0.0, 0.0], [1.0, 1.0], params=[10.0, 1.0, 0.0]), ValueError, "'l' must be positive"),
    ("prior parameter mean NaN", lambda: gaussian_prior(Pendulum(), [0, 0], [1, 1], {"m": (np.nan, 0.1)}), ValueError, r"parameters\['m'\] mean"),
    ("prior parameter not a pair", lambda: gaussian_prior(Pendulum(), [0, 0], [1, 1], {"m": 1.0}), TypeError, r"parameters\['m'\]"),
    ("prior covariance not PSD", lambda: gaussian_prior(Pendulum(), [0, 0], [[1, 2], [2, 1]]), ValueError, "state_covariance"),
    ("Kalman singular sensor", lambda: KalmanFilter(np.eye(2), np.zeros((2, 1)), LinearMeasurement(np.eye(2), [1.0, 0.0]), gaussian_prior(DoubleIntegrator(), [0, 0], [1, 1])), ValueError, "measurement covariance"),
    ("Kalman sensor of another kind", lambda: KalmanFilter(np.eye(2), np.zeros((2, 1)), object(), gaussian_prior(DoubleIntegrator(), [0, 0], [1, 1])), TypeError, "LinearMeasurement"),
    ("UKF model not a Dynamics", lambda: UnscentedKalmanFilter(object(), FullStateMeasurement([1.0, 1.0]), gaussian_prior(Pendulum(), [0, 0], [1, 1])), TypeError, "dynamics"),
    ("UKF prior of a known state", lambda: UnscentedKalmanFilter(Pendulum(), FullStateMeasurement([1.0, 1.0]), gaussian_prior(Pendulum(), [0, 0], [0.0, 1.0])), ValueError, "prior covariance"),
    ("prior of a non-model", lambda: gaussian_prior(object(), [0.0], [1.0]), TypeError, "dynamics"),
    ("UKF singular sensor", lambda: UnscentedKalmanFilter(Pendulum(), FullStateMeasurement([0.0, 1.0]), gaussian_prior(Pendulum(), [0, 0], [1, 1])), ValueError, "measurement covariance"),
    ("particles 0", lambda: ParticleFilter(Pendulum(), FullStateMeasurement([1.0, 1.0]), gaussian_prior(Pendulum(), [0, 0], [1, 1]), 0), ValueError, "n_particles"),
    ("Belief sample without rng", lambda: gaussian_prior(Pendulum(), [0, 0], [1, 1]).sample(3, rng=None), TypeError, "rng"),
    ("filter reset without rng", lambda: ParticleFilter(Pendulum(), FullStateMeasurement([1.0, 1.0]), gaussian_prior(Pendulum(), [0, 0], [1, 1]), 10).reset(rng=None), TypeError, "rng"),
    ("sensor covariance complex", lambda: FullStateMeasurement(np.array([0.1 + 1j, 0.1])), TypeError, "covariance"),
    ("sensor covariance text", lambda: FullStateMeasurement(["a", "b"]), TypeError, "covariance"),
    ("sensor covariance negative", lambda: FullStateMeasurement([-1.0, 1.0]), ValueError, "covariance"),
    ("resample weights negative", lambda: systematic_resample([0.5, -0.5, 1.0], rng=RNG), ValueError, "weights"),
    ("log weights +inf", lambda: normalize_log_weights([np.inf, 0.0]), ValueError, "log_weights"),
    ("ESS log weights NaN", lambda: effective_sample_size([np.nan, 0.0]), ValueError, "log_weights"),
]

SCENARIOS_MPC_SIM: list[Case] = [
    ("ControlNoise std negative", lambda: ControlNoise([-1.0], params=[10.0, 1.0, 1.0]), ValueError, "std"),
    ("ControlNoise params NaN", lambda: ControlNoise([1.0], params=[np.nan, 1.0, 1.0]), ValueError, "params"),
    ("RS3Config n_samples 0", lambda: RS3Config(n_samples=0), ValueError, "n_samples"),
    ("RS3Config n_scenarios -1", lambda: RS3Config(n_scenarios=-1), ValueError, "n_scenarios"),
    ("RS3Config steps_per_solve 0", lambda: RS3Config(steps_per_solve=0), ValueError, "steps_per_solve"),
    ("controller noise of 1 for 4 controls", lambda: _quadcopter_controller(std=[1.0]), ShapeError, "scenarios.std"),
    ("controller noise of 6 for 4 controls", lambda: _quadcopter_controller(std=[1.0] * 6), ShapeError, "scenarios.std"),
    ("controller cost of another model", lambda: _quadcopter_controller(cost=QuadraticCost([1.0, 1.0], [1.0], [0, 0])), ShapeError, "cost"),
    ("RS3Config common_random_numbers text", lambda: RS3Config(common_random_numbers="yes"), TypeError, "common_random_numbers"),
    ("polyak_average theta NaN", lambda: polyak_average(np.zeros(2), np.array([np.nan, 0.0]), 1), ValueError, "theta"),
    ("PolicyController wrong size", lambda: PolicyController(OpenLoopPolicy(2, 1, 5), np.zeros(4)), ShapeError, "parameters"),
    ("simulate noise negative", lambda: _simulate(control_noise=[-1.0]), ValueError, "control_noise"),
    ("simulate noise NaN", lambda: _simulate(control_noise=[np.nan]), ValueError, "control_noise"),
    ("simulate params NaN", lambda: _simulate(params=[np.nan, 1.0, 1.0]), ValueError, "params"),
    ("simulate negative mass", lambda: _simulate(params=[10.0, -1.0, 1.0]), ValueError, "'m' must be positive"),
    ("simulate x0 wrong size", lambda: _simulate(x0=[0.0]), ShapeError, "x0"),
    ("simulate steps 0", lambda: _simulate(steps=0), ValueError, "steps"),
    ("simulate controller of 2 controls", lambda: _simulate(controller=_Fixed([0.0, 0.0])), ShapeError, "controller.act"),
    ("simulate controller of complex", lambda: _simulate(controller=_Fixed([1j])), TypeError, "control of controller.act must be real"),
    ("simulate controller of NaN", lambda: _simulate(controller=_Fixed([np.nan])), ValueError, "controller.act"),
    ("simulate act without info", lambda: _simulate(controller=_Bare()), TypeError, r"\(control, info\)"),
    ("simulate rng missing", lambda: _simulate(rng=None), TypeError, "rng"),
    ("simulate plant not a model", lambda: _simulate(plant=object()), TypeError, "plant"),
    ("simulate cost of another model", lambda: _simulate(cost=QuadraticCost([1.0] * 3, [1.0], [0.0] * 3)), ShapeError, "cost"),
    ("simulate no controller", lambda: _simulate(controller=object()), TypeError, "controller"),
    ("evaluate of a non-Trajectory", lambda: evaluate(lambda seed: 1.0, 2), TypeError, "run_episode must return a Trajectory"),
    ("ControlNoise sample NaN state", lambda: ControlNoise([1.0], params=[10.0, 1.0, 1.0]).sample(np.array([np.nan, 0.0]), 3, 4, rng=RNG), ValueError, "state"),
    ("evaluate episodes 0", lambda: evaluate(lambda seed: None, 0), ValueError, "episodes"),
]

EXPERIMENTS: list[Case] = [
    ("pendulum_setup noise -1", lambda: pendulum_setup(-1.0), ValueError, "noise"),
    ("cartpole_setup noise nan", lambda: cartpole_setup(float("nan")), ValueError, "noise"),
    ("table1_tasks 0 episodes", lambda: table1_tasks(0), ValueError, "episodes"),
    ("table1_tasks negative seed", lambda: table1_tasks(1, seed=-1), ValueError, "seed"),
    ("EpisodeTask misspelt system", lambda: EpisodeTask("pendulm", 1.0, "RS3", 0), ValueError, "system"),
    ("EpisodeTask unknown method", lambda: EpisodeTask("pendulum", 1.0, "PPO", 0), ValueError, "method"),
    ("EpisodeTask negative noise", lambda: EpisodeTask("pendulum", -1.0, "RS3", 0), ValueError, "noise"),
    ("bootstrap empty", lambda: bootstrap_interval(np.array([]), np.mean), ValueError, "costs"),
    ("bootstrap NaN cost", lambda: bootstrap_interval(np.array([1.0, np.nan]), np.mean), ValueError, "costs"),
    ("bootstrap complex costs", lambda: bootstrap_interval(np.array([1.0 + 1j]), np.mean), TypeError, "costs"),
    ("pendulum_setup complex noise", lambda: pendulum_setup(1 + 1j), TypeError, "noise"),
    ("cartpole_setup text noise", lambda: cartpole_setup("1.0"), TypeError, "noise"),
    ("histogram of complex costs", lambda: _histogram(np.array([1.0 + 1j])), TypeError, "costs"),
    ("histogram of no costs", lambda: _histogram(np.array([])), ShapeError, "costs"),
    ("bootstrap level 0", lambda: bootstrap_interval(np.ones(3), np.mean, level=0.0), ValueError, "level"),
]


def _histogram(costs):
    import tempfile

    from rs3kit.plotting import plot_cost_histogram

    with tempfile.TemporaryDirectory() as folder:
        return plot_cost_histogram(costs, f"{folder}/h.png", gamma=0.9)


def _neural(inputs: int, outputs: int = 1):
    torch = pytest.importorskip("torch")
    from rs3kit.policies import NeuralPolicy

    return NeuralPolicy(torch.nn.Linear(inputs, outputs), nx=2, nu=1, horizon=3)


class _Text(SymbolicDynamics):
    """A model whose equations return text."""

    def __init__(self) -> None:
        super().__init__(state_names=("x",), control_names=("u",), parameters={}, dt=0.1)

    def equations(self, x, u, p):
        return "x + u"


class _Bare:
    """A controller whose act returns the control alone."""

    def reset(self, seed=None) -> None:
        """Nothing to reset."""

    def act(self, state):
        return np.zeros(1)


def _quadcopter_controller(*, std=(1.0,) * 4, cost=None):
    from rs3kit.mpc import RS3Controller

    model = Quadcopter()
    horizon = 3
    policy = OpenLoopPolicy(model.nx, model.nu, horizon)
    return RS3Controller(
        model,
        cost or QuadraticCost(np.ones(12), np.ones(4), np.zeros(12)),
        policy,
        Gaussian(np.zeros(policy.dim), np.ones(policy.dim)),
        Exponential(1.0),
        CVaR(0.9),
        ControlNoise(list(std), params=model.nominal_parameters),
        RS3Config(n_samples=8, n_scenarios=2, n_iterations=1, first_iterations=1),
    )


class _Fixed:
    """A controller that always returns the same control."""

    def __init__(self, control: list) -> None:
        self.control = np.array(control)

    def reset(self, seed=None) -> None:
        """Nothing to reset."""

    def act(self, state):
        return self.control, None


def _simulate(**overrides):
    arguments = {
        "plant": Pendulum(),
        "controller": _Fixed([0.0]),
        "cost": QuadraticCost([1.0, 1.0], [1.0], [0.0, 0.0]),
        "x0": [0.1, 0.0],
        "steps": 3,
        "rng": np.random.default_rng(0),
    }
    arguments.update(overrides)
    return simulate(
        arguments.pop("plant"),
        arguments.pop("controller"),
        arguments.pop("cost"),
        arguments.pop("x0"),
        arguments.pop("steps"),
        **arguments,
    )


_ROLLOUT = []


def _rollout():
    if not _ROLLOUT:
        _ROLLOUT.append(compile_rollout(Pendulum(), QuadraticCost([1, 1], [1], [0, 0]), 3))
    return _ROLLOUT[0]


TABLES = {
    "risk": RISK,
    "shape": SHAPE,
    "sampling": SAMPLING,
    "search": SEARCH,
    "dynamics/systems": DYNAMICS,
    "costs": COSTS_TABLE,
    "policies": POLICIES,
    "compile": COMPILE,
    "estimation": ESTIMATION,
    "scenarios/mpc/sim": SCENARIOS_MPC_SIM,
    "experiments": EXPERIMENTS,
}


@pytest.mark.parametrize(
    ("call", "error", "pattern"),
    [case for prefix, rows in TABLES.items() for case in _cases(prefix, rows)],
)
def test_bad_input_raises_a_clear_error(call, error, pattern) -> None:
    with pytest.raises(error, match=_as_word(pattern)) as raised:
        call()
    # rs3kit's own check raised it, not numpy, CasADi or the interpreter from
    # deep inside a computation that the bad value reached.
    where = raised.traceback[-1].path
    assert Path(where).is_relative_to(_PACKAGE), f"raised in {where}, not by rs3kit's checks"


_PACKAGE = Path(rs3kit.__file__).parent


def _as_word(pattern: str) -> str:
    """A bare argument name must appear as a word ("m", not the m of "must")."""
    if re.fullmatch(r"[A-Za-z_]\w*", pattern):
        return rf"(?<![\w.]){pattern}(?!\w)"
    return pattern


CLI: list[tuple[str, list[str], int, str]] = [
    ("run unknown system", ["run", "acrobot"], 2, "invalid choice"),
    ("run episodes 0", ["run", "--episodes", "0"], 2, "--episodes"),
    ("run episodes text", ["run", "--episodes", "ten"], 2, "--episodes"),
    ("run noise nan", ["run", "--noise", "nan"], 2, "--noise"),
    ("run steps -5", ["run", "--steps", "-5"], 2, "--steps"),
    ("run seed -1", ["run", "--seed", "-1"], 2, "--seed"),
    ("run unknown risk", ["run", "--risk", "entropic"], 2, "--risk"),
    ("reproduce unknown experiment", ["reproduce", "table2"], 2, "invalid choice"),
    ("reproduce belief unknown name", ["reproduce", "belief", "acrobot"], 2, "NAME"),
    ("reproduce workers 0", ["reproduce", "table1", "--workers", "0"], 2, "--workers"),
    ("reproduce workers and scheduler", ["reproduce", "table1", "--workers", "2", "--scheduler", "tcp://a:1"], 2, "not allowed with"),
    ("reproduce scheduler malformed", ["reproduce", "table1", "--scheduler", "a:b"], 2, "--scheduler"),
    ("demo gamma 1", ["demo", "--gamma", "1"], 2, "--gamma"),
    ("demo gamma -0.5", ["demo", "--gamma", "-0.5"], 2, "--gamma"),
    ("report missing folder", ["report", "/nonexistent/rs3kit-sweep"], 2, "is not a folder"),  # a bad argument (issue 31)
    ("no command", [], 2, "required"),
]


@pytest.mark.parametrize(
    ("argv", "status", "pattern"),
    [pytest.param(argv, status, pattern, id=f"cli: {case}") for case, argv, status, pattern in CLI],
)
def test_bad_command_lines_end_in_one_line_and_a_status(capsys, argv, status, pattern) -> None:
    from rs3kit.cli import main

    try:
        code = main(argv)
    except SystemExit as stop:
        code = stop.code
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == status
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err
    assert re.search(pattern, lines[0]), lines[0]

