"""Compiled rollouts: agreement between backends, shapes, divergence, the cache."""

import warnings

import casadi as ca
import numpy as np
import pytest

import rs3kit.compile.rollout as rollout_module
from rs3kit import ShapeError
from rs3kit.compile import build, compile_rollout, compile_step
from rs3kit.costs import QuadraticCost, SymbolicCost
from rs3kit.dynamics import SymbolicDynamics
from rs3kit.exceptions import CompilationError, FallbackWarning
from rs3kit.systems import CartPole, DoubleIntegrator, Pendulum, Quadcopter

CASES = {
    "pendulum": (
        Pendulum(integrator="rk4"),
        QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,)),
    ),
    "pendulum-gym": (Pendulum.gym(), QuadraticCost([1.0, 0.1], [0.001], [0.0, 0.0], angles=(0,))),
    "cartpole": (
        CartPole(),
        QuadraticCost([0.01, 0.1, 1.0, 0.1], [0.001], np.zeros(4), angles=(2,)),
    ),
    "quadcopter": (
        Quadcopter(),
        QuadraticCost(np.ones(12), 0.01 * np.ones(4), [2, 2, 2] + [0.0] * 9, angles=(3, 4, 5)),
    ),
}


def _inputs(model, rng, n=5, m=7, horizon=12):
    x0 = 0.3 * rng.normal(size=(m, model.nx))
    params = np.tile(model.nominal_parameters, (m, 1)) * rng.uniform(0.8, 1.2, (m, model.n_params))
    span = np.where(np.isfinite(model.control_upper), model.control_upper, 1.0)
    if isinstance(model, Quadcopter):  # torques of 10 N m spin it up beyond float range
        span = np.array([20.0, 0.02, 0.02, 0.002])
    controls = rng.uniform(-1.2, 1.2, (n, horizon, model.nu)) * span  # some beyond the bounds
    noise = 0.5 * rng.normal(size=(m, horizon, model.nu))
    return x0, params, controls, noise


def _by_steps(model, cost, x0, params, controls, noise):
    """Reference: the public step, one time step at a time, and the cost by CasADi."""
    x = ca.SX.sym("x", model.nx)
    u = ca.SX.sym("u", model.nu)
    running = ca.Function("l", [x, u], [cost.symbolic_running(x, u)])
    terminal = ca.Function("g", [x], [cost.symbolic_terminal(x)])
    n, horizon, _ = controls.shape
    m = x0.shape[0]
    state = np.broadcast_to(x0, (n, m, model.nx)).copy()
    total = np.zeros((n, m))
    for t in range(horizon):
        applied = np.clip(
            controls[:, None, t] + noise[None, :, t], model.control_lower, model.control_upper
        )
        for i in range(n):
            for j in range(m):
                total[i, j] += float(running(state[i, j], applied[i, j]))
        state = model.step(state, applied, params)
    for i in range(n):
        for j in range(m):
            total[i, j] += float(terminal(state[i, j]))
    return total, state


@pytest.mark.parametrize("name", CASES)
def test_backends_and_the_step_path_agree(name: str) -> None:
    model, cost = CASES[name]
    x0, params, controls, noise = _inputs(model, np.random.default_rng(0))
    horizon = controls.shape[1]
    compiled = compile_rollout(model, cost, horizon, backend="c")
    fallback = compile_rollout(model, cost, horizon, backend="numpy")
    strict = compile_rollout(model, cost, horizon, backend="c", strict=True)
    costs = compiled(x0, params, controls, noise)
    reference, final = _by_steps(model, cost, x0, params, controls, noise)
    np.testing.assert_allclose(costs, reference, rtol=1e-9)
    np.testing.assert_allclose(fallback(x0, params, controls, noise), costs, rtol=1e-9)
    # The strict build rounds exactly like the numpy backend.
    np.testing.assert_array_equal(
        strict(x0, params, controls, noise), fallback(x0, params, controls, noise)
    )
    result = compiled.trajectories(x0, params, controls, noise)
    assert result.states.shape == (5, 7, horizon + 1, model.nx)
    assert result.controls.shape == (5, 7, horizon, model.nu)
    np.testing.assert_allclose(result.states[:, :, -1], final, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(result.costs, costs)
    np.testing.assert_array_equal(result.states[:, :, 0], np.broadcast_to(x0, (5, 7, model.nx)))
    applied = np.clip(controls[:, None] + noise[None], model.control_lower, model.control_upper)
    np.testing.assert_array_equal(result.controls, applied)
    strict_states = strict.trajectories(x0, params, controls, noise).states
    np.testing.assert_array_equal(
        strict_states, fallback.trajectories(x0, params, controls, noise).states
    )


def test_shared_noise_equals_independent_copies_and_none_equals_zero() -> None:
    model, cost = CASES["pendulum"]
    x0, params, controls, noise = _inputs(model, np.random.default_rng(1))
    rollout = compile_rollout(model, cost, controls.shape[1])
    shared = rollout(x0, params, controls, noise)
    independent = rollout(x0, params, controls, np.broadcast_to(noise, (5, *noise.shape)))
    np.testing.assert_array_equal(shared, independent)
    np.testing.assert_array_equal(
        rollout(x0, params, controls), rollout(x0, params, controls, 0 * noise)
    )
    np.testing.assert_array_equal(
        rollout(x0, None, controls),
        rollout(x0, np.tile(model.nominal_parameters, (7, 1)), controls),
    )
    # Per-candidate noise is read per candidate: candidate n with noise[n]
    # costs what a shared rollout of that noise alone costs.
    other = np.random.default_rng(2).normal(size=(5, *noise.shape))
    costs = rollout(x0, params, controls, other)
    for n in range(5):
        np.testing.assert_allclose(
            costs[n], rollout(x0, params, controls[n : n + 1], other[n])[0], rtol=1e-14
        )


@pytest.mark.parametrize(("n", "m"), [(1, 1), (3, 5), (9, 8), (2, 17)])
def test_batch_sizes_that_do_not_fill_lane_blocks(n: int, m: int) -> None:
    model, cost = CASES["cartpole"]
    x0, params, controls, noise = _inputs(model, np.random.default_rng(3), n=n, m=m, horizon=4)
    compiled = compile_rollout(model, cost, 4)(x0, params, controls, noise)
    fallback = compile_rollout(model, cost, 4, backend="numpy")(x0, params, controls, noise)
    np.testing.assert_allclose(compiled, fallback, rtol=1e-9)


class Blowup(SymbolicDynamics):
    """x' = x**2 (+ u): finite-time blow-up from x0 > 0."""

    def __init__(self):
        super().__init__(state_names=("x",), control_names=("u",), parameters={}, dt=0.5)

    def equations(self, x, u, p):
        return x**2 + u


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_diverged_rollouts_cost_infinity_never_nan(backend: str) -> None:
    rollout = compile_rollout(Blowup(), QuadraticCost([1.0], [0.0], [0.0]), 40, backend=backend)
    x0 = np.array([[0.0], [1.0], [-0.1]])
    costs = rollout(x0, np.zeros((3, 0)), np.zeros((2, 40, 1)))
    assert not np.isnan(costs).any()
    np.testing.assert_array_equal(costs[:, 1], np.inf)
    assert np.isfinite(costs[:, 0]).all()
    assert np.isfinite(costs[:, 2]).all()


def test_bad_inputs_are_rejected() -> None:
    model, cost = CASES["pendulum"]
    rollout = compile_rollout(model, cost, 10)
    x0, params = np.zeros((4, 2)), np.tile(model.nominal_parameters, (4, 1))
    controls = np.zeros((3, 10, 1))
    with pytest.raises(ShapeError, match="blocks"):
        rollout(x0, params, np.zeros((3, 9, 1)))
    with pytest.raises(ShapeError, match="x0"):
        rollout(np.zeros((4, 3)), params, controls)
    with pytest.raises(ShapeError, match="params"):
        rollout(x0, params[:3], controls)
    with pytest.raises(ShapeError, match="noise"):
        rollout(x0, params, controls, np.zeros((4, 9, 1)))
    with pytest.raises(ValueError, match="finite"):
        rollout(x0, params, np.full((3, 10, 1), np.nan))
    with pytest.raises(ValueError, match="finite"):
        rollout(np.full((4, 2), np.inf), params, controls)
    with pytest.raises(ValueError, match="backend"):
        compile_rollout(model, cost, 10, backend="cuda")
    with pytest.raises(TypeError, match="dynamics must be a Dynamics"):
        compile_rollout(object(), cost, 10)


def test_untranslated_operations_are_a_clear_error() -> None:
    class Special(SymbolicDynamics):
        def __init__(self):
            super().__init__(state_names=("x",), control_names=("u",), parameters={}, dt=0.1)

        def equations(self, x, u, p):
            return ca.erfinv(x) + u

    with pytest.raises(CompilationError, match="ERFINV"):
        compile_rollout(Special(), QuadraticCost([1.0], [1.0], [0.0]), 3)


def test_compiled_kernels_are_cached_by_source(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("RS3KIT_CACHE_DIR", str(tmp_path))
    model = DoubleIntegrator(dim=3)
    cost = QuadraticCost(np.arange(1.0, 7.0), np.ones(3), np.zeros(6))
    compile_rollout(model, cost, 5)
    libraries = sorted(tmp_path.glob("kernel-*.so"))
    assert len(libraries) == 1
    assert not list(tmp_path.glob(".*.tmp"))  # written atomically, nothing left over
    stamp = libraries[0].stat().st_mtime_ns
    compile_rollout(DoubleIntegrator(dim=3), cost, 50)  # another horizon: same kernel
    assert sorted(tmp_path.glob("kernel-*.so")) == libraries
    assert libraries[0].stat().st_mtime_ns == stamp
    compile_rollout(model, QuadraticCost(np.ones(6), np.ones(3), np.zeros(6)), 5)
    assert len(list(tmp_path.glob("kernel-*.so"))) == 2


def test_fallback_without_a_compiler(monkeypatch) -> None:
    monkeypatch.setenv("RS3KIT_CC", "rs3kit-no-such-compiler")
    build.compiler.cache_clear()
    monkeypatch.setattr(rollout_module, "_warned_fallback", False)
    try:
        model, cost = CASES["pendulum"]
        with pytest.warns(FallbackWarning, match="numpy backend"):
            rollout = compile_rollout(model, cost, 6)
        assert rollout.backend == "numpy"
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # one warning per process, not per call
            again = compile_step(model)
        assert again.backend == "numpy"
        with pytest.raises(CompilationError, match="no C compiler"):
            compile_rollout(model, cost, 6, backend="c")
    finally:
        build.compiler.cache_clear()
        build.vector_math_available.cache_clear()


def test_step_kernel_matches_the_numpy_step() -> None:
    model = Quadcopter()
    rng = np.random.default_rng(5)
    x = 0.2 * rng.normal(size=(37, 12))
    u = rng.uniform(model.control_lower, model.control_upper, (37, 4))
    p = np.tile(model.nominal_parameters, (37, 1))
    np.testing.assert_allclose(
        compile_step(model, backend="c")(x, u, p),
        compile_step(model, backend="numpy")(x, u, p),
        rtol=1e-12,
    )
    np.testing.assert_array_equal(
        compile_step(model, backend="c", strict=True)(x, u, p),
        compile_step(model, backend="numpy")(x, u, p),
    )


class Counter(SymbolicDynamics):
    """x' = x + 1, a discrete map."""

    def __init__(self):
        super().__init__(
            state_names=("x",), control_names=("u",), parameters={}, dt=1.0, time="discrete"
        )

    def equations(self, x, u, p):
        return x + 1 + 0 * u


class StateCost(SymbolicCost):
    """l = x (a bare state entry), g = 0."""

    def symbolic_running(self, x, u):
        return x[0]

    def symbolic_terminal(self, x):
        return ca.SX(0.0)


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_running_cost_reads_the_current_state(backend: str) -> None:
    rollout = compile_rollout(Counter(), StateCost(), 3, backend=backend)
    # l(x_0) + l(x_1) + l(x_2) = 0 + 1 + 2
    np.testing.assert_array_equal(rollout(np.zeros((1, 1)), None, np.zeros((1, 3, 1))), [[3.0]])


class Signed(SymbolicDynamics):
    """x' = 1 / sign(x): the sign of zero matters."""

    def __init__(self):
        super().__init__(
            state_names=("x",), control_names=("u",), parameters={}, dt=1.0, time="discrete"
        )

    def equations(self, x, u, p):
        return 1 / ca.sign(x) + 0 * u


def test_sign_of_negative_zero_agrees_between_backends() -> None:
    cost = QuadraticCost([1.0], [1.0], [0.0])
    strict = compile_rollout(Signed(), cost, 1, backend="c", strict=True)
    fallback = compile_rollout(Signed(), cost, 1, backend="numpy")
    x0 = np.array([[-0.0], [0.0], [2.0]])
    states = strict.trajectories(x0, None, np.zeros((1, 1, 1))).states
    np.testing.assert_array_equal(
        states, fallback.trajectories(x0, None, np.zeros((1, 1, 1))).states
    )
    assert states[0, 0, 1, 0] == -np.inf


class CappedCost(SymbolicCost):
    """A running cost capped at 100: finite even when the state is not."""

    def symbolic_running(self, x, u):
        return ca.fmin(x[0] ** 2, 100.0)

    def symbolic_terminal(self, x):
        return ca.SX(0.0)


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_a_diverged_state_costs_infinity_even_under_a_capped_cost(backend: str) -> None:
    rollout = compile_rollout(Blowup(), CappedCost(), 40, backend=backend)
    costs = rollout(np.array([[1.0], [0.0]]), None, np.zeros((1, 40, 1)))
    assert costs[0, 0] == np.inf
    assert costs[0, 1] == 0.0


def test_step_kernel_rejects_non_finite_input_and_takes_empty_batches() -> None:
    model = Pendulum()
    step = compile_step(model)
    p = model.nominal_parameters[None]
    with pytest.raises(ValueError, match="finite"):
        step(np.zeros((1, 2)), np.array([[np.nan]]), p)
    with pytest.raises(ValueError, match="finite"):
        step(np.array([[np.inf, 0.0]]), np.zeros((1, 1)), p)
    assert step(np.zeros((0, 2)), np.zeros((0, 1)), np.zeros((0, 3))).shape == (0, 2)
    assert model.step(np.zeros((0, 2)), np.zeros((0, 1))).shape == (0, 2)


def test_fallback_when_the_compiler_cannot_build(monkeypatch, tmp_path) -> None:
    # `true` runs, accepts any arguments and writes nothing.
    monkeypatch.setenv("RS3KIT_CC", "true")
    monkeypatch.setenv("RS3KIT_CACHE_DIR", str(tmp_path))
    build.compiler.cache_clear()
    monkeypatch.setattr(rollout_module, "_warned_fallback", False)
    try:
        model = DoubleIntegrator(dim=5)
        cost = QuadraticCost(np.ones(10), np.ones(5), np.zeros(10))
        with pytest.warns(FallbackWarning, match="the C compiler failed"):
            rollout = compile_rollout(model, cost, 2)
        assert rollout.backend == "numpy"
        with pytest.raises(CompilationError, match="the C compiler failed"):
            compile_rollout(model, cost, 2, backend="c")
        assert not list(tmp_path.glob("*.tmp"))
    finally:
        build.compiler.cache_clear()
        build.vector_math_available.cache_clear()


@pytest.mark.parametrize("n", [4, 512])
def test_thread_counts_give_bit_identical_costs(n: int) -> None:
    model, cost = CASES["cartpole"]
    rng = np.random.default_rng(3)
    x0 = 0.1 * rng.normal(size=(8, model.nx))
    controls = rng.uniform(-15.0, 15.0, size=(n, 30, model.nu))
    noise = rng.normal(size=(n, 8, 30, model.nu))
    costs = [
        compile_rollout(model, cost, 30, num_threads=threads, backend="c").trajectories(
            x0, None, controls, noise
        )
        for threads in (1, 2, 3, None)
    ]
    for other in costs[1:]:
        np.testing.assert_array_equal(other.costs, costs[0].costs)
        np.testing.assert_array_equal(other.states, costs[0].states)


def test_the_thread_count_follows_the_work(monkeypatch) -> None:
    monkeypatch.delenv("RS3KIT_NUM_THREADS", raising=False)
    monkeypatch.setattr(rollout_module.os, "sched_getaffinity", lambda pid: {0, 1, 2, 3})
    minimum = rollout_module._PARALLEL_MIN_WORK
    assert rollout_module._threads(minimum - 1, None) == 1
    assert rollout_module._threads(2 * minimum, None) == 2
    assert rollout_module._threads(100 * minimum, None) == 4
    assert rollout_module._threads(1, 3) == 3  # an explicit count wins
    monkeypatch.setenv("RS3KIT_NUM_THREADS", "1")
    assert rollout_module._threads(100 * minimum, None) == 1
    monkeypatch.setenv("RS3KIT_NUM_THREADS", "2")
    assert rollout_module._threads(100 * minimum, None) == 2
    assert rollout_module._threads(minimum, None) == 1


FLOAT32_CASES = ("pendulum", "pendulum-gym", "cartpole", "quadcopter")


@pytest.mark.parametrize("name", FLOAT32_CASES)
def test_float32_rollouts_agree_with_float64(name) -> None:
    # Over 20 steps from the same inputs the float kernel (16 lanes, float
    # libmvec) stays within 1e-5 relative of the double one (measured at most
    # 1.7e-6; float rounds at 6e-8 a step, the dynamics amplify it).
    model, cost = CASES[name]
    rng = np.random.default_rng(12)
    x0, params, controls, noise = _inputs(model, rng, n=40, m=6, horizon=20)
    double = compile_rollout(model, cost, 20, backend="c")
    single = compile_rollout(model, cost, 20, backend="c", dtype="float32")
    assert single.dtype == "float32"
    expected = double.trajectories(x0, params, controls, noise)
    got = single.trajectories(x0, params, controls, noise)
    assert got.costs.dtype == got.states.dtype == np.float64
    finite = np.isfinite(expected.costs)
    np.testing.assert_array_equal(np.isfinite(got.costs), finite)
    np.testing.assert_allclose(got.costs[finite], expected.costs[finite], rtol=1e-5)


def test_float32_needs_the_c_backend_and_a_known_dtype() -> None:
    model, cost = CASES["pendulum"]
    with pytest.raises(ValueError, match="dtype must be"):
        compile_rollout(model, cost, 5, dtype="float16")
    with pytest.raises(ValueError, match="needs the C backend"):
        compile_rollout(model, cost, 5, dtype="float32", backend="numpy")
    with pytest.raises(ValueError, match="strict=True"):
        compile_rollout(model, cost, 5, dtype="float32", strict=True)


def test_float32_thread_counts_give_bit_identical_costs() -> None:
    model, cost = CASES["cartpole"]
    rng = np.random.default_rng(5)
    x0, params, controls, noise = _inputs(model, rng, n=300, m=8, horizon=15)
    costs = [
        compile_rollout(model, cost, 15, backend="c", dtype="float32", num_threads=threads)(
            x0, params, controls, noise
        )
        for threads in (1, 2)
    ]
    np.testing.assert_array_equal(costs[0], costs[1])


def test_interleave_renames_locals_and_offsets_the_lanes() -> None:
    from rs3kit.compile.codegen import _interleave

    lines = ["const double s1 = X[0][l] * s10;", "const double s10 = H[0][l];", "C[l] += s1;"]
    assert _interleave(lines, 1) == lines
    assert _interleave(lines, 2) == [
        "const double s1 = X[0][l] * s10;",
        "const double s1_1 = X[0][l + 1 * W] * s10_1;",
        "const double s10 = H[0][l];",
        "const double s10_1 = H[0][l + 1 * W];",
        "C[l] += s1;",
        "C[l + 1 * W] += s1_1;",
    ]


@pytest.mark.parametrize(("name", "chains"), [("pendulum", 2), ("cartpole", 2), ("quadcopter", 1)])
def test_short_time_steps_interleave_two_chains(monkeypatch, name: str, chains: int) -> None:
    from rs3kit.compile import codegen
    from rs3kit.compile.graph import rollout_programs

    model, cost = CASES[name]
    stage, terminal = rollout_programs(model, cost, None)
    source = codegen.rollout_source(stage, terminal, vector_math=True, inline_trig=True)
    assert f"#define L ({chains} * W)" in source
    # One chain computes the same costs, up to the contraction of a*b+c into
    # FMAs, which GCC may choose differently for the two codes.
    x0, params, controls, noise = _inputs(model, np.random.default_rng(4), n=9, m=5)
    interleaved = compile_rollout(model, cost, 12, backend="c")(x0, params, controls, noise)
    monkeypatch.setattr(codegen, "CHAINS", 1)
    single = compile_rollout(model, cost, 12, backend="c")(x0, params, controls, noise)
    np.testing.assert_allclose(single, interleaved, rtol=1e-13)


class NaNModel(SymbolicDynamics):
    """A model whose expression holds a NaN constant (a typo'd parameter)."""

    def __init__(self):
        super().__init__(state_names=("x",), control_names=("u",), parameters={}, dt=0.5)

    def equations(self, x, u, p):
        return float("nan") * x + u


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_a_nan_constant_in_a_model_is_a_compilation_error(backend: str) -> None:
    with pytest.raises(CompilationError, match="NaN constant"):
        compile_rollout(NaNModel(), QuadraticCost([1.0], [0.0], [0.0]), 4, backend=backend)
