"""The composable core: numeric and symbolic models, policies and costs under one controller.

The references are independent of the code under test: a pendulum written in
numpy by hand against the CasADi model compiled to C, a feedback law written
in numpy against the symbolic one fused into the kernel, the search loop run
by :class:`StochasticSearch` on the controller's own problem.
"""

import numpy as np
import pytest

from rs3kit import (
    CVaR,
    Exponential,
    LinearFeedbackPolicy,
    OpenLoopPolicy,
    Policy,
    RS3Config,
    RS3Controller,
    SearchConfig,
    ShapeError,
    StochasticSearch,
    TruncatedGaussian,
)
from rs3kit.compile import (
    CompiledRollout,
    RecordingRollout,
    Rollout,
    SteppedRollout,
    compile_rollout,
)
from rs3kit.costs import Cost, QuadraticCost
from rs3kit.dynamics import Dynamics
from rs3kit.scenarios import ControlNoise
from rs3kit.search import ConstantSchedule, SearchIteration
from rs3kit.sim import episode_streams, simulate
from rs3kit.systems import Pendulum
from rs3kit.testing import check_dynamics, check_policy

COST = QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,))


class NumpyPendulum(Dynamics):
    """Gymnasium's pendulum, semi-implicit Euler, written in numpy (no CasADi)."""

    def __init__(self) -> None:
        super().__init__(
            state_names=("theta", "theta_dot"),
            control_names=("torque",),
            parameters={"g": 10.0, "m": 1.0, "l": 1.0},
            dt=0.05,
            control_lower=[-10.0],
            control_upper=[10.0],
            uncertain=("m",),
        )

    def _step(self, x, u, p):
        g, m, length = p[:, 0], p[:, 1], p[:, 2]
        acceleration = 3 * g / (2 * length) * np.sin(x[:, 0]) + 3.0 / (m * length**2) * u[:, 0]
        speed = x[:, 1] + self.dt * acceleration
        return np.column_stack([x[:, 0] + self.dt * speed, speed])


class NumpyFeedback(Policy):
    """u_t = K_t (wrap(x) - 0) + v_t in numpy: LinearFeedbackPolicy(angles=(0,)) by hand."""

    parameter_shape = property(lambda self: (self.horizon, self.nu * self.nx + self.nu))
    time_indexed = property(lambda self: True)

    def act_batch(self, x, eta_t):
        error = x.copy()
        error[..., 0] = (error[..., 0] + np.pi) % (2 * np.pi) - np.pi
        gains = eta_t[:, : self.nx].reshape(-1, 1, self.nx)
        return (gains * error).sum(axis=-1, keepdims=True) + eta_t[:, None, self.nx :]


class NumpyQuadratic(Cost):
    """COST written in numpy only."""

    def _running(self, x, u):
        theta = (x[:, 0] + np.pi) % (2 * np.pi) - np.pi
        return 3.0 * theta**2 + 0.01 * x[:, 1] ** 2 + 0.01 * u[:, 0] ** 2

    def _terminal(self, x):
        theta = (x[:, 0] + np.pi) % (2 * np.pi) - np.pi
        return 3.0 * theta**2 + 0.01 * x[:, 1] ** 2


def _inputs(rng, n=16, m=5, horizon=12):
    x0 = np.column_stack([rng.uniform(-np.pi, np.pi, m), rng.normal(size=m)])
    params = np.tile([10.0, 1.0, 1.0], (m, 1))
    params[:, 1] = rng.uniform(0.5, 2.0, m)  # an uncertain mass per scenario
    controls = rng.normal(0.0, 6.0, size=(n, horizon, 1))  # beyond the bounds too
    return x0, params, controls


def test_the_numpy_model_passes_its_contract() -> None:
    check_dynamics(NumpyPendulum(), rng=np.random.default_rng(0))


@pytest.mark.parametrize("shared", [True, False])
def test_a_numpy_model_rolls_out_as_its_casadi_twin(shared: bool) -> None:
    rng = np.random.default_rng(1)
    x0, params, controls = _inputs(rng)
    lead = (5,) if shared else (16, 5)
    noise = rng.normal(size=(*lead, 12, 1))
    numeric = compile_rollout(NumpyPendulum(), COST, 12)
    fused = compile_rollout(Pendulum(), COST, 12)
    assert isinstance(numeric, SteppedRollout)
    assert isinstance(fused, CompiledRollout)
    ours = numeric.trajectories(x0, params, controls, noise)
    theirs = fused.trajectories(x0, params, controls, noise)
    np.testing.assert_allclose(ours.costs, theirs.costs, rtol=1e-9)
    np.testing.assert_allclose(ours.states, theirs.states, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(ours.controls, theirs.controls)
    # The same costs through the public numeric evaluation of the cost.
    running = COST.running(ours.states[:, :, :-1], ours.controls).sum(axis=-1)
    np.testing.assert_allclose(
        ours.costs, running + COST.terminal(ours.states[:, :, -1]), rtol=1e-12
    )


def test_a_diverging_numpy_rollout_costs_inf() -> None:
    rollout = compile_rollout(NumpyPendulum(), COST, 5)
    x0 = np.array([[0.0, 1e308], [0.1, 0.0]])
    costs = rollout(x0, None, np.zeros((2, 5, 1)))
    assert np.isposinf(costs[:, 0]).all()
    assert np.isfinite(costs[:, 1]).all()


def _controller(model, policy, distribution, cost=COST, kernel_sampling=True, **keywords):
    return RS3Controller(
        model,
        cost,
        policy,
        distribution,
        Exponential(1.0),
        CVaR(0.9),
        ControlNoise(std=[1.0], params=model.nominal_parameters),
        RS3Config(
            n_samples=64,
            n_scenarios=8,
            n_iterations=3,
            first_iterations=12,
            kernel_sampling=kernel_sampling,
        ),
        **keywords,
    )


def _open_loop(horizon=8):
    return OpenLoopPolicy(2, 1, horizon), TruncatedGaussian(
        np.zeros(horizon), np.full(horizon, 4.0), np.full(horizon, -10.0), np.full(horizon, 10.0)
    )


def _episode(controller, seed=3, steps=40):
    plant_rng, controller_seed = episode_streams(seed)
    return simulate(
        Pendulum(),
        controller,
        COST,
        np.array([np.pi - 0.3, 0.0]),
        steps,
        rng=plant_rng,
        control_noise=[1.0],
        seed=controller_seed,
    )


def test_a_numpy_model_and_its_casadi_twin_control_the_same_closed_loop() -> None:
    risks = {}
    episodes = {}
    for name, model in (("numpy", NumpyPendulum()), ("casadi", Pendulum())):
        seen = []
        # numpy's sampling on both: the fused kernel would draw its own streams.
        controller = _controller(
            model, *_open_loop(), kernel_sampling=False, callback=seen.append
        )
        episodes[name] = _episode(controller)
        risks[name] = np.array([report.best_risk for report in seen])
    np.testing.assert_allclose(risks["numpy"], risks["casadi"], rtol=1e-9)
    np.testing.assert_allclose(episodes["numpy"].states, episodes["casadi"].states, atol=1e-6)
    assert episodes["numpy"].total_cost == pytest.approx(episodes["casadi"].total_cost, rel=1e-9)


def test_a_numeric_policy_rolls_out_as_the_equivalent_symbolic_one() -> None:
    rng = np.random.default_rng(4)
    x0, params, _ = _inputs(rng, horizon=10)
    symbolic = LinearFeedbackPolicy(2, 1, 10, angles=(0,))
    numeric = NumpyFeedback(2, 1, 10)
    check_policy(numeric, rng=np.random.default_rng(0))
    eta = rng.normal(0.0, 0.5, size=(16, symbolic.dim))
    noise = rng.normal(size=(5, 10, 1))
    fused = compile_rollout(Pendulum(), COST, 10, policy=symbolic)
    stepped = compile_rollout(Pendulum(), COST, 10, policy=numeric)
    by_hand = compile_rollout(NumpyPendulum(), NumpyQuadratic(), 10, policy=numeric)
    assert isinstance(fused, CompiledRollout)
    assert isinstance(stepped, SteppedRollout)
    expected = fused(x0, params, symbolic.blocks(eta), noise)
    np.testing.assert_allclose(stepped(x0, params, numeric.blocks(eta), noise), expected, rtol=1e-9)
    np.testing.assert_allclose(by_hand(x0, params, numeric.blocks(eta), noise), expected, rtol=1e-9)
    # Every single control agrees too.
    for t in (0, 9):
        np.testing.assert_allclose(
            numeric.act(x0[0], eta[0], t), symbolic.act(x0[0], eta[0], t), rtol=1e-12
        )


def test_a_numeric_cost_serves_the_controller() -> None:
    episodes = [
        # numpy's sampling on both: the fused kernel would draw its own streams.
        _episode(_controller(Pendulum(), *_open_loop(), cost=cost, kernel_sampling=False))
        for cost in (COST, NumpyQuadratic())
    ]
    np.testing.assert_allclose(episodes[0].states, episodes[1].states, atol=1e-6)


def test_the_search_and_the_controller_run_the_same_iterations() -> None:
    model = Pendulum()
    policy, distribution = _open_loop()
    scenarios = ControlNoise(std=[1.0], params=model.nominal_parameters)
    seen = []
    controller = _controller(
        model, policy, distribution, kernel_sampling=False, callback=seen.append
    )
    state = np.array([np.pi, 0.0])
    controller.reset(11)
    controller.act(state)
    # The same problem as a static search: one generator for candidates and scenarios.
    rng = np.random.default_rng(11)
    rollout = compile_rollout(model, COST, policy.horizon, policy=policy)

    def evaluate(eta):
        drawn = scenarios.sample(state, 8, policy.horizon, rng=rng)
        return rollout(drawn.x0, drawn.params, policy.blocks(eta), drawn.noise)

    reports = []
    config = SearchConfig(
        n_samples=64,
        n_iterations=12,
        step_size=ConstantSchedule(1.0),
        polyak_from=0.5,
        include_mean=True,
    )
    search = StochasticSearch(distribution, CVaR(0.9), Exponential(1.0), config)
    result = search.minimize(evaluate, rng=rng, callback=reports.append)
    assert len(seen) == len(reports) == 12
    for ours, theirs in zip(seen, reports, strict=True):
        assert ours.iteration == theirs.iteration
        np.testing.assert_array_equal(
            ours.distribution.natural_parameters, theirs.distribution.natural_parameters
        )
        assert (ours.best_risk, ours.median_risk, ours.worst_risk) == (
            theirs.best_risk,
            theirs.median_risk,
            theirs.worst_risk,
        )
    np.testing.assert_array_equal(controller.plan_, result.averaged.mean)


def test_the_callback_reports_every_iteration() -> None:
    seen: list[SearchIteration] = []
    controller = _controller(Pendulum(), *_open_loop(), callback=seen.append)
    controller.act(np.array([np.pi, 0.0]))
    controller.act(np.array([np.pi, 0.0]))
    assert [report.iteration for report in seen] == list(range(12)) + list(range(3))
    for report in seen:
        assert report.best_risk <= report.median_risk <= report.worst_risk
        assert report.step_size == 1.0
        assert report.distribution.dim == 8


class CountingRollout:
    """A user's rollout: wraps a built-in and counts its calls (the Rollout protocol only)."""

    def __init__(self, inner) -> None:
        self.inner, self.calls = inner, 0
        self.horizon, self.nx, self.nu = inner.horizon, inner.nx, inner.nu

    def __call__(self, x0, params, blocks, noise=None):
        self.calls += 1
        return self.inner(x0, params, blocks, noise)


def test_the_controller_takes_a_rollout_a_user_built() -> None:
    policy, distribution = _open_loop()
    rollout = CountingRollout(compile_rollout(NumpyPendulum(), COST, 8, policy=policy))
    assert isinstance(rollout, Rollout)
    assert not isinstance(rollout, RecordingRollout)
    assert isinstance(compile_rollout(Pendulum(), COST, 8), RecordingRollout)
    controller = _controller(Pendulum(), policy, distribution, rollout=rollout)
    controller.act(np.array([np.pi, 0.0]))
    assert rollout.calls == 12 + 1  # the iterations, then the plan's risk
    assert controller.rollout is rollout


def test_compile_rollout_rejects_a_mismatched_policy() -> None:
    with pytest.raises(ValueError, match="not the policy's horizon 8"):
        compile_rollout(NumpyPendulum(), COST, 10, policy=OpenLoopPolicy(2, 1, 8))
    with pytest.raises(TypeError, match="policy must be a Policy"):
        compile_rollout(NumpyPendulum(), COST, 10, policy=object())
    with pytest.raises(TypeError, match="cost must be a Cost"):
        compile_rollout(NumpyPendulum(), object(), 10)


class MixesCandidates(NumpyFeedback):
    """Uses the first candidate's gains for every candidate."""

    def act_batch(self, x, eta_t):
        return super().act_batch(x, np.broadcast_to(eta_t[:1], eta_t.shape))


class ModifiesStates(NumpyFeedback):
    """Wraps the angle in place."""

    def act_batch(self, x, eta_t):
        x[..., 0] = (x[..., 0] + np.pi) % (2 * np.pi) - np.pi
        return super().act_batch(x, eta_t)


class WrongShape(NumpyFeedback):
    """Returns one control per candidate, not per state."""

    def act_batch(self, x, eta_t):
        return super().act_batch(x, eta_t)[:, 0]


@pytest.mark.parametrize(
    ("policy", "message"),
    [
        (MixesCandidates(2, 1, 4), "candidate 1 alone"),
        (ModifiesStates(2, 1, 4), "modified its input"),
        (WrongShape(2, 1, 4), "returned shape"),
    ],
    ids=lambda value: type(value).__name__ if not isinstance(value, str) else value,
)
def test_check_policy_catches_broken_numeric_policies(policy: Policy, message: str) -> None:
    with pytest.raises(AssertionError, match=message):
        check_policy(policy, rng=np.random.default_rng(0), scale=4.0)


def test_a_numeric_policy_needs_only_three_members() -> None:
    class Saturated(Policy):
        parameter_shape = property(lambda self: (self.nu,))
        time_indexed = property(lambda self: False)

        def act_batch(self, x, eta_t):
            return np.tanh(eta_t[:, None, :] * x[..., :1])

    policy = Saturated(2, 1, 6)
    check_policy(policy, rng=np.random.default_rng(0))
    np.testing.assert_allclose(policy.act(np.array([0.5, 0.0]), np.array([2.0]), 3), np.tanh([1.0]))
    with pytest.raises(TypeError, match="abstract"):
        type("Incomplete", (Policy,), {})(2, 1, 6)


class ColumnCost(NumpyQuadratic):
    """Returns the stage costs as a column (B, 1)."""

    def _running(self, x, u):
        return super()._running(x, u)[:, None]


class FlatStep(NumpyPendulum):
    """Returns the next states flattened."""

    def _step(self, x, u, p):
        return super()._step(x, u, p).ravel()


def test_the_stepped_rollout_names_a_cost_or_model_of_the_wrong_shape() -> None:
    x0, params, controls = _inputs(np.random.default_rng(0), horizon=4)
    with pytest.raises(ShapeError, match=r"ColumnCost\._running returned shape \(80, 1\)"):
        compile_rollout(NumpyPendulum(), ColumnCost(), 4)(x0, params, controls)
    with pytest.raises(ShapeError, match=r"FlatStep\._step returned shape \(160,\)"):
        compile_rollout(FlatStep(), COST, 4)(x0, params, controls)


class HalfStep(NumpyPendulum):
    """Returns only the angle: (B, 1) for (B, 2) states."""

    def _step(self, x, u, p):
        return super()._step(x, u, p)[:, :1]


def test_step_and_check_dynamics_name_a_model_of_the_wrong_shape() -> None:
    x = np.random.default_rng(0).normal(size=(16, 2))
    u = np.zeros((16, 1))
    with pytest.raises(ShapeError, match=r"^HalfStep\._step returned shape \(16, 1\) in step, "):
        HalfStep().step(x, u)
    with pytest.raises(ShapeError, match=r"expected \(16, 2\)$"):
        HalfStep().step(x, u)
    # A flat result of the right size used to be reshaped silently.
    with pytest.raises(ShapeError, match=r"^FlatStep\._step returned shape \(32,\) in step"):
        FlatStep().step(x, u)
    flat = r"^FlatStep\._step returned shape \(12,\) in step, expected \(6, 2\)$"
    with pytest.raises(ShapeError, match=flat):
        FlatStep().step(x.reshape(2, 8, 2)[:, :3], np.zeros(1))  # leading axes (2, 3): 6 rows
    for model in (HalfStep(), FlatStep()):
        with pytest.raises((AssertionError, ShapeError), match=r"\._step returned shape"):
            check_dynamics(model, rng=np.random.default_rng(0))
    # The good model's step is unchanged: the hand-written step, row by row.
    model = NumpyPendulum()
    nominal = model.nominal_parameters[None, :]
    expected = np.stack([model._step(x[i : i + 1], u[i : i + 1], nominal)[0] for i in range(16)])
    np.testing.assert_allclose(model.step(x, u), expected, rtol=1e-15)
