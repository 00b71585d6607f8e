"""The in-kernel search iteration: Philox streams, the normal quantile, sampling, risks.

References are independent of the kernel: Random123's published Philox
known-answer vectors, a numpy Philox written out here, scipy's ``ndtri``
and ``truncnorm``, and the library's own numpy risk measures.
"""

import ctypes
from dataclasses import replace

import mpmath as mp
import numpy as np
import pytest
from scipy import special, stats

from rs3kit.compile import KernelIteration, compile_rollout, kernel_iteration, normal_box
from rs3kit.costs import QuadraticCost
from rs3kit.exceptions import ShapeError
from rs3kit.experiments import make_controller, pendulum_setup
from rs3kit.mpc import RS3Controller
from rs3kit.policies import OpenLoopPolicy
from rs3kit.risk import CVaR, Entropic, Expectation, MeanVariance, VaR, WorstCase
from rs3kit.sampling import AdaptiveGaussian, Gaussian, TruncatedGaussian
from rs3kit.scenarios import GaussianNoiseScenarios
from rs3kit.shape import Exponential, Sigmoid
from rs3kit.systems import Pendulum

U32 = ctypes.POINTER(ctypes.c_uint32)
F64 = ctypes.POINTER(ctypes.c_double)
HORIZON = 10


@pytest.fixture(scope="module")
def rollout():
    model = Pendulum()
    cost = QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,))
    return compile_rollout(model, cost, HORIZON, policy=OpenLoopPolicy(2, 1, HORIZON), backend="c")


@pytest.fixture(scope="module")
def library(rollout):
    lib = rollout._library
    long, u32, i32 = ctypes.c_long, ctypes.c_uint32, ctypes.c_int
    lib.rs3_philox4x32.argtypes = [U32, U32, U32]
    lib.rs3_sample_normal.argtypes = [long, long, u32, u32, u32, F64, F64, i32]
    lib.rs3_sample_truncnorm.argtypes = [long, long, u32, u32, u32, F64, F64, F64, F64, F64, i32]
    lib.rs3_reduce_risk.argtypes = [long, long, i32, long, ctypes.c_double, F64, F64, i32]
    lib.rs3_reduce_risk.restype = ctypes.c_long
    return lib


def _ptr(array, kind=F64):
    return array.ctypes.data_as(kind)


def _philox(library, counter, key):
    out = np.zeros(4, dtype=np.uint32)
    library.rs3_philox4x32(
        _ptr(np.array(counter, dtype=np.uint32), U32),
        _ptr(np.array(key, dtype=np.uint32), U32),
        _ptr(out, U32),
    )
    return [int(v) for v in out]


def _numpy_philox(counter, key):
    """Philox4x32-10 in numpy uint64 arithmetic: counters (K, 4), key (2,)."""
    c = counter.astype(np.uint64)
    mask = np.uint64(0xFFFFFFFF)
    k0, k1 = np.uint64(key[0]), np.uint64(key[1])
    for _ in range(10):
        p0 = np.uint64(0xD2511F53) * c[:, 0]
        p1 = np.uint64(0xCD9E8D57) * c[:, 2]
        c = np.stack(
            [
                (p1 >> np.uint64(32)) ^ c[:, 1] ^ k0,
                p1 & mask,
                (p0 >> np.uint64(32)) ^ c[:, 3] ^ k1,
                p0 & mask,
            ],
            axis=1,
        )
        k0 = (k0 + np.uint64(0x9E3779B9)) & mask
        k1 = (k1 + np.uint64(0xBB67AE85)) & mask
    return c


def _numpy_uniforms(count, stream, sub, key, chunk=256):
    """Uniform number i < count of sequence (stream, sub), as runtime.h documents it."""
    index = np.arange(count)
    start, h = (index // chunk) * chunk, index % chunk
    half = chunk // 2
    j = start // 2 + np.where(h < half, h, h - half)
    counters = np.stack(
        [j & 0xFFFFFFFF, j >> 32, np.full(count, stream), np.full(count, sub)], axis=1
    )
    words = _numpy_philox(counters, key)
    high = np.where(h < half, words[:, 0], words[:, 2])
    low = np.where(h < half, words[:, 1], words[:, 3])
    bits = ((high << np.uint64(32)) | low) >> np.uint64(12)
    return (bits.astype(np.float64) + 0.5) * 2.0**-52


@pytest.mark.parametrize(
    ("counter", "key", "expected"),
    [
        ([0, 0, 0, 0], [0, 0], [0x6627E8D5, 0xE169C58D, 0xBC57AC4C, 0x9B00DBD8]),
        ([0xFFFFFFFF] * 4, [0xFFFFFFFF] * 2, [0x408F276D, 0x41C83B0E, 0xA20BC7C6, 0x6D5451FD]),
        (
            [0x243F6A88, 0x85A308D3, 0x13198A2E, 0x03707344],
            [0xA4093822, 0x299F31D0],
            [0xD16CFE09, 0x94FDCCEB, 0x5001E420, 0x24126EA1],
        ),
    ],
)
def test_philox_matches_the_published_known_answers(library, counter, key, expected) -> None:
    assert _philox(library, counter, key) == expected
    assert _numpy_philox(np.array([counter]), key)[0].tolist() == expected


def test_normal_draws_are_the_quantiles_of_the_documented_uniforms(library) -> None:
    count, key = 1_000_000, (0x12345678, 0x9ABCDEF0)
    out = np.empty(count)
    library.rs3_sample_normal(count, 1, *key, 1, _ptr(np.ones(1)), _ptr(out), 1)
    reference = special.ndtri(_numpy_uniforms(count, 1, 0, key))
    # AS 241 against scipy's ndtri, over 10^6 quantiles reaching the 1e-7 tails.
    np.testing.assert_allclose(out, reference, rtol=1e-14, atol=1e-15)
    assert abs(out.mean()) < 5.0 / np.sqrt(count)
    assert abs(out.var() - 1.0) < 5.0 * np.sqrt(2.0 / count)
    assert stats.kstest(out, "norm").pvalue > 1e-3


def test_normal_quantile_is_accurate_deep_in_the_tails(library, rollout) -> None:
    # The quantile of Phi(lo) + u * mass for boxes far in a tail: sampled boxes
    # of width 1e-3 at -30 must give samples inside them, near their centre.
    n = 4096
    loc, scale = np.zeros(3), np.ones(3)
    lower, upper = np.array([-30.0, 5.0, -1e-3]), np.array([-29.999, 5.001, 1e-3])
    out = np.empty((n, 3))
    library.rs3_sample_truncnorm(
        n, 3, 7, 8, 0, _ptr(loc), _ptr(scale), _ptr(lower), _ptr(upper), _ptr(out), 1
    )
    assert np.all((out >= lower) & (out <= upper))
    np.testing.assert_allclose(out.mean(axis=0), (lower + upper) / 2, atol=1e-3 * 0.05)


BOXES = {
    "two-sided": (np.array([0.3]), np.array([2.0]), np.array([-1.0]), np.array([1.5])),
    "one-sided": (np.array([2.0]), np.array([1.0]), np.array([-np.inf]), np.array([1.0])),
    "upper tail": (np.array([-4.0]), np.array([0.5]), np.array([1.0]), np.array([np.inf])),
    "unbounded": (np.array([1.0]), np.array([3.0]), np.array([-np.inf]), np.array([np.inf])),
    "narrow": (np.array([0.0]), np.array([10.0]), np.array([2.0]), np.array([2.01])),
}


@pytest.mark.parametrize("box", sorted(BOXES))
def test_truncated_draws_have_the_right_moments_at_a_million(library, box) -> None:
    loc, scale, lower, upper = BOXES[box]
    n = 1_000_000
    out = np.empty((n, 1))
    library.rs3_sample_truncnorm(
        n, 1, 11, 12, 0, _ptr(loc), _ptr(scale), _ptr(lower), _ptr(upper), _ptr(out), 1
    )
    a, b = (lower - loc) / scale, (upper - loc) / scale
    law = stats.truncnorm(a[0], b[0], loc=loc[0], scale=scale[0])
    assert np.all((out >= lower) & (out <= upper))
    sd = law.std()
    assert abs(out.mean() - law.mean()) < 5.0 * sd / np.sqrt(n)
    # The variance of the sample variance is below (kurtosis + 2) sd^4 / n <= 5 sd^4 / n.
    assert abs(out.var() - law.var()) < 5.0 * np.sqrt(5.0 / n) * sd**2
    assert stats.kstest(out[:, 0], law.cdf).pvalue > 1e-3


def test_the_same_key_gives_the_same_draws_on_every_thread_count(library) -> None:
    n, dim = 50_000, 7
    rng = np.random.default_rng(0)
    loc, scale = rng.normal(size=dim), rng.uniform(0.5, 2.0, dim)
    lower, upper = loc - 1.0, np.full(dim, np.inf)
    draws = []
    for threads in (1, 2, 3):
        eta, noise = np.empty((n, dim)), np.empty(3 * n)
        library.rs3_sample_truncnorm(
            n, dim, 5, 6, 0, _ptr(loc), _ptr(scale), _ptr(lower), _ptr(upper), _ptr(eta), threads
        )
        library.rs3_sample_normal(3 * n, 3, 5, 6, 1, _ptr(scale[:3].copy()), _ptr(noise), threads)
        draws.append((eta, noise))
    for eta, noise in draws[1:]:
        np.testing.assert_array_equal(eta, draws[0][0])
        np.testing.assert_array_equal(noise, draws[0][1])
    # Row i of N rows is row i of 2N rows: a draw depends on its index only.
    shorter = np.empty((n // 2, dim))
    library.rs3_sample_truncnorm(
        n // 2, dim, 5, 6, 0, _ptr(loc), _ptr(scale), _ptr(lower), _ptr(upper), _ptr(shorter), 1
    )
    np.testing.assert_array_equal(shorter, draws[0][0][: n // 2])


RISKS = [Expectation(), CVaR(0.9), CVaR(0.5), CVaR(0.7), CVaR(0.0), VaR(0.9), VaR(0.7), WorstCase()]
CODES = {Expectation: 1, VaR: 2, CVaR: 3, WorstCase: 4}


@pytest.mark.parametrize("risk", RISKS, ids=repr)
@pytest.mark.parametrize("m", [1, 8, 10, 40])
def test_kernel_risks_equal_the_numpy_measures(library, rollout, risk, m) -> None:
    rng = np.random.default_rng(m)
    costs = rng.gamma(2.0, 50.0, size=(64, m))
    costs[3, 0] = np.inf  # a diverged rollout
    costs[5] = np.inf
    iteration = KernelIteration(rollout, risk, np.ones(1), per_candidate=False)
    values = np.empty(64)
    overflowed = library.rs3_reduce_risk(
        64,
        m,
        CODES[type(risk)],
        iteration._rank(m),
        getattr(risk, "gamma", 0.0),
        _ptr(costs),
        _ptr(values),
        1,
    )
    assert overflowed == 0
    np.testing.assert_allclose(values, risk(costs), rtol=1e-13)
    np.testing.assert_array_equal(np.isinf(values), np.isinf(risk(costs)))


def test_an_overflowing_sum_is_reported(library) -> None:
    costs = np.full((2, 4), 1e308)
    values = np.empty(2)
    assert library.rs3_reduce_risk(2, 4, 1, 0, 0.0, _ptr(costs), _ptr(values), 1) == 2


def _iteration_inputs(n_scenarios=8):
    rng = np.random.default_rng(4)
    x0 = np.column_stack([np.pi + 0.1 * rng.normal(size=n_scenarios), np.zeros(n_scenarios)])
    params = np.tile(Pendulum().nominal_parameters, (n_scenarios, 1))
    distribution = TruncatedGaussian(
        np.linspace(-3, 3, HORIZON),
        np.full(HORIZON, 4.0),
        np.full(HORIZON, -5.0),
        np.full(HORIZON, 5.0),
    )
    return x0, params, distribution


@pytest.mark.parametrize("per_candidate", [False, True])
def test_an_iteration_scores_its_own_draws(rollout, per_candidate) -> None:
    x0, params, distribution = _iteration_inputs()
    iteration = kernel_iteration(
        rollout, distribution, CVaR(0.9), np.array([0.7]), per_candidate=per_candidate
    )
    assert iteration is not None
    mean = TruncatedGaussian(
        distribution.loc, distribution.variance, distribution.lower, distribution.upper
    ).mean  # numpy's moments, on a twin that the kernel does not touch
    draw = iteration(
        distribution, 64, x0, params, None, include_mean=True, rng=np.random.default_rng(0)
    )
    np.testing.assert_allclose(draw.eta[0], mean, rtol=1e-12)
    assert np.all((draw.eta >= -5.0) & (draw.eta <= 5.0))
    assert draw.noise.shape == ((64, 8, HORIZON, 1) if per_candidate else (8, HORIZON, 1))
    costs = rollout(x0, params, draw.eta.reshape(64, HORIZON, 1), draw.noise)
    np.testing.assert_array_equal(draw.costs, costs)
    np.testing.assert_allclose(draw.risks, CVaR(0.9)(costs), rtol=1e-13)
    # The noise has the source's standard deviation.
    assert abs(draw.noise.std() - 0.7) < 0.1


def test_iterations_are_reproducible_and_independent_of_threads() -> None:
    model = Pendulum()
    cost = QuadraticCost([3.0, 0.01], [0.01], [0.0, 0.0], angles=(0,))
    x0, params, distribution = _iteration_inputs()
    results = []
    for threads in (1, 2):
        rollout = compile_rollout(
            model,
            cost,
            HORIZON,
            policy=OpenLoopPolicy(2, 1, HORIZON),
            backend="c",
            num_threads=threads,
        )
        iteration = kernel_iteration(
            rollout, distribution, CVaR(0.9), np.ones(1), per_candidate=True
        )
        draw = iteration(
            distribution, 300, x0, params, None, include_mean=False, rng=np.random.default_rng(9)
        )
        results.append([np.copy(array) for array in draw])
    for first, second in zip(*results, strict=True):
        np.testing.assert_array_equal(first, second)


def test_other_measures_and_weighted_scenarios_reduce_in_numpy(rollout) -> None:
    x0, params, distribution = _iteration_inputs()
    weights = np.linspace(1.0, 2.0, 8)
    weights /= weights.sum()
    for risk, scenario_weights in (
        (MeanVariance(0.5), None),
        (Entropic(0.01), None),
        (CVaR(0.9), weights),
    ):
        iteration = kernel_iteration(rollout, distribution, risk, np.ones(1), per_candidate=False)
        draw = iteration(
            distribution,
            32,
            x0,
            params,
            scenario_weights,
            include_mean=False,
            rng=np.random.default_rng(1),
        )
        np.testing.assert_array_equal(draw.risks, risk(draw.costs, scenario_weights))


def test_only_supported_components_get_a_kernel_iteration(rollout) -> None:
    _, _, distribution = _iteration_inputs()

    class Wider(TruncatedGaussian):
        pass  # a subclass may sample differently: not recognised

    wider = Wider(distribution.loc, distribution.variance, distribution.lower, distribution.upper)
    assert normal_box(wider) is None
    assert normal_box(Gaussian(np.zeros(2), np.eye(2))) is None  # correlated
    assert normal_box(Gaussian(np.zeros(2), np.ones(2))) is not None
    assert normal_box(AdaptiveGaussian(np.zeros(2), np.ones(2))) is not None
    assert kernel_iteration(rollout, wider, CVaR(0.9), np.ones(1), per_candidate=False) is None
    assert kernel_iteration(rollout, distribution, CVaR(0.9), None, per_candidate=False) is None
    numpy_rollout = compile_rollout(
        Pendulum(), rollout.cost, HORIZON, policy=OpenLoopPolicy(2, 1, HORIZON), backend="numpy"
    )
    assert (
        kernel_iteration(numpy_rollout, distribution, CVaR(0.9), np.ones(1), per_candidate=False)
        is None
    )
    single = compile_rollout(
        Pendulum(), rollout.cost, HORIZON, policy=OpenLoopPolicy(2, 1, HORIZON), dtype="float32"
    )
    assert (
        kernel_iteration(single, distribution, CVaR(0.9), np.ones(1), per_candidate=False) is None
    )


def test_the_controller_is_reproducible_from_its_seed_on_both_paths() -> None:
    setup = pendulum_setup(1.0, settings="hand")
    state = np.array(setup.x0)
    for kernel in (True, False):
        config = replace(setup.controller, kernel_sampling=kernel, first_iterations=5)
        runs = []
        for _ in range(2):
            controller = make_controller(replace(setup, controller=config))
            runs.append([controller.act(state)[0] for _ in range(3)])
        np.testing.assert_array_equal(runs[0], runs[1])
        assert (controller._kernel is not None) == kernel


def test_kernel_moments_agree_with_numpy(library, rollout) -> None:
    rng = np.random.default_rng(5)
    dim = 2000
    scale = rng.uniform(0.1, 3.0, dim)
    lower = rng.uniform(-5.0, 5.0, dim)
    upper = lower + rng.choice([1e-4, 0.05, 0.5, 3.0, 20.0, np.inf], dim) * scale
    lower[::7] = -np.inf
    # Locations up to 29 standard deviations outside the box on either side.
    loc = np.where(rng.random(dim) < 0.5, lower, np.where(np.isfinite(upper), upper, lower + 1))
    loc = loc + rng.uniform(-29.0, 29.0, dim) * scale
    loc = np.where(np.isfinite(loc), loc, rng.uniform(-5, 5, dim))
    twin = TruncatedGaussian(loc, scale**2, lower, upper)
    mean, variance = np.full(dim, np.nan), np.full(dim, np.nan)
    function = library.rs3_truncnorm_moments
    function.restype = ctypes.c_long
    function.argtypes = [ctypes.c_long] + [F64] * 6
    arrays = [np.ascontiguousarray(a) for a in (loc, scale, lower, upper)]
    narrow = function(dim, *(_ptr(a) for a in arrays), _ptr(mean), _ptr(variance))
    # Left to numpy's quadrature: exactly the narrow intervals.
    a, b = (lower - loc) / scale, (upper - loc) / scale
    low, high = np.minimum(a, -b), np.minimum(b, -a)
    with np.errstate(invalid="ignore"):
        narrow_box = np.isfinite(low) & (
            (high - low) * np.maximum(1.0, np.abs(low + high) / 2) < 1.0
        )
    closed = ~narrow_box
    assert narrow == np.count_nonzero(~closed) > 0
    assert np.isnan(mean[~closed]).all()
    # Against mpmath at 50 digits (an independent reference; numpy's closed
    # form is itself off by up to 2e-7 in the variance on boxes 28 sigma out):
    # within 1e-9 of the scale for the mean, 5e-9 relative for the variance
    # (the closed form's own cancellation on narrowish boxes far out).
    mp.mp.dps = 50
    for i in np.flatnonzero(closed)[::5]:
        lo, hi = mp.mpf(low[i]), mp.mpf(high[i])
        density = [mp.npdf(x) if mp.isfinite(x) else mp.mpf(0) for x in (lo, hi)]
        moment = [
            x * f if mp.isfinite(x) else mp.mpf(0) for x, f in zip((lo, hi), density, strict=True)
        ]
        mass = mp.ncdf(hi) - mp.ncdf(lo)
        m = (density[0] - density[1]) / mass
        v = 1 + (moment[0] - moment[1]) / mass - m * m
        sign = -1.0 if a[i] > -b[i] else 1.0
        exact_mean = float(loc[i] + scale[i] * sign * m)
        exact_variance = float(scale[i] ** 2 * v)
        assert abs(mean[i] - exact_mean) <= 1e-9 * (abs(exact_mean) + scale[i])
        assert abs(variance[i] - exact_variance) <= 5e-9 * exact_variance
    # And numpy's closed form, where it is accurate (both ends within 20).
    near = closed & (np.abs(high) < 20.0)
    np.testing.assert_allclose(mean[near], twin.mean[near], rtol=1e-12, atol=1e-11)
    np.testing.assert_allclose(variance[near], twin.truncated_variance[near], rtol=1e-10)
    # Through the iteration: a distribution of wide intervals takes the kernel's moments.
    wide = TruncatedGaussian(loc[closed], scale[closed] ** 2, lower[closed], upper[closed])
    iteration = KernelIteration(rollout, CVaR(0.9), np.ones(1), per_candidate=False)
    iteration.cache_moments(wide)
    np.testing.assert_array_equal(wide.__dict__["_moments"][0], mean[closed])
    narrow_only = TruncatedGaussian(
        loc[~closed], scale[~closed] ** 2, lower[~closed], upper[~closed]
    )
    iteration.cache_moments(narrow_only)
    assert "_moments" not in narrow_only.__dict__


@pytest.mark.parametrize("per_candidate", [False, True])
def test_scoring_given_candidates_matches_the_rollout_and_the_measure(rollout, per_candidate):
    x0, params, distribution = _iteration_inputs()
    rng = np.random.default_rng(6)
    eta = distribution.sample(5, rng=rng)
    noise = rng.normal(size=(5, 8, HORIZON, 1) if per_candidate else (8, HORIZON, 1))
    for risk in (CVaR(0.9), MeanVariance(0.5)):
        iteration = KernelIteration(rollout, risk, np.ones(1), per_candidate=per_candidate)
        costs = rollout(x0, params, eta.reshape(5, HORIZON, 1), noise)
        np.testing.assert_allclose(
            iteration.score(eta, x0, params, None, noise), risk(costs), rtol=1e-13
        )


def test_kernel_exponential_weights_equal_the_shape_function(library) -> None:
    function = library.rs3_weights_exponential
    function.restype = ctypes.c_long
    function.argtypes = [ctypes.c_long, ctypes.c_double, F64, F64]
    rng = np.random.default_rng(8)
    values = rng.gamma(3.0, 100.0, 256)
    values[[3, 70]] = np.inf
    for kappa in (1e-3, 0.1, 10.0):
        weights = np.empty(256)
        assert function(256, kappa, _ptr(values), _ptr(weights)) == 254
        np.testing.assert_allclose(weights, Exponential(kappa)(values), rtol=1e-13, atol=1e-300)
    assert function(2, 1.0, _ptr(np.full(2, np.inf)), _ptr(np.empty(2))) == 0


def test_an_iteration_weights_its_candidates_for_an_exponential_shape(rollout) -> None:
    x0, params, distribution = _iteration_inputs()
    for shape, weighted in ((Exponential(0.05), True), (Sigmoid(0.1, 0.2), False)):
        iteration = kernel_iteration(
            rollout, distribution, CVaR(0.9), np.ones(1), per_candidate=False, shape=shape
        )
        draw = iteration(
            distribution, 64, x0, params, None, include_mean=True, rng=np.random.default_rng(2)
        )
        assert (draw.weights is not None) == weighted
        if weighted:
            np.testing.assert_allclose(draw.weights, shape(draw.risks), rtol=1e-13)


def test_kernel_and_numpy_sampling_draw_the_same_law(library) -> None:
    # The two paths of the controller, side by side: a two-sample
    # Kolmogorov-Smirnov test per coordinate at 2 x 10^5 draws.
    distribution = TruncatedGaussian(
        [-12.0, 0.3, 9.0, 2.0],
        [4.0, 1.0, 9.0, 0.25],
        [-10.0, -1.0, -np.inf, 1.9],
        [10.0, 1.0, 10.0, 2.5],
    )
    n = 200_000
    loc, scale, lower, upper = (np.ascontiguousarray(a) for a in normal_box(distribution))
    kernel = np.empty((n, 4))
    library.rs3_sample_truncnorm(
        n, 4, 21, 22, 0, _ptr(loc), _ptr(scale), _ptr(lower), _ptr(upper), _ptr(kernel), 2
    )
    numpy = distribution.sample(n, rng=np.random.default_rng(3))
    for d in range(4):
        assert stats.ks_2samp(kernel[:, d], numpy[:, d]).pvalue > 1e-3
    error = np.abs(kernel.mean(axis=0) - distribution.mean)
    assert np.all(error < 5 * np.sqrt(distribution.truncated_variance / n))


def test_the_kernel_path_checks_what_a_scenario_source_returns() -> None:
    class Broken(GaussianNoiseScenarios):
        def __init__(self, x0):
            self.std = np.ones(1)
            self.x0 = x0

        def sample_initial(self, state, n_scenarios, *, rng):
            params = np.tile(Pendulum().nominal_parameters, (n_scenarios, 1))
            return self.x0[:n_scenarios], params, None

    setup = pendulum_setup(1.0, settings="hand")
    base = make_controller(setup)
    for x0, error in (
        (np.full((8, 2), np.nan), ValueError),
        (np.zeros((8, 3)), ShapeError),
    ):
        controller = RS3Controller(
            base.dynamics,
            base.cost,
            base.policy,
            base._initial_distribution,
            base.shape,
            base.risk,
            Broken(x0),
            replace(setup.controller, first_iterations=2),
        )
        assert controller._kernel is not None
        with pytest.raises(error, match="x0"):
            controller.act(np.array(setup.x0))


def test_many_scenarios_reduce_in_numpy(rollout) -> None:
    # Beyond 32 scenarios the kernel's insertion sort loses to numpy's: numpy reduces.
    x0, params, distribution = _iteration_inputs(n_scenarios=40)
    iteration = kernel_iteration(rollout, distribution, CVaR(0.9), np.ones(1), per_candidate=False)
    draw = iteration(
        distribution, 16, x0, params, None, include_mean=False, rng=np.random.default_rng(4)
    )
    np.testing.assert_array_equal(draw.risks, CVaR(0.9)(draw.costs))
