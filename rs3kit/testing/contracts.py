"""Contract checks for risk measures, shape functions and sampling distributions."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from rs3kit._validation import check_rng
from rs3kit.risk.base import RiskMeasure
from rs3kit.sampling.base import SamplingDistribution, TimeIndexedDistribution
from rs3kit.shape.base import ShapeFunction

__all__ = ["check_risk_measure", "check_sampling_distribution", "check_shape_function"]

FloatArray = NDArray[np.float64]
Result = TypeVar("Result")

# Marks the AssertionErrors the checks raise themselves, so that a guard
# (:func:`_guard`) passes them on and wraps only what the checked code raised.
_CONTRACT = "_rs3kit_contract_failure"


def _fail(owner: object, message: str) -> AssertionError:
    """An ``AssertionError`` naming the checked object's class (and its summary, if it has one).

    Parameters
    ----------
    owner : object
        The object under test.
    message : str
        What broke.

    Returns
    -------
    AssertionError
        The error to raise.
    """
    name = type(owner).__name__
    summary = repr(owner)
    if " object at 0x" in summary or not summary.startswith(name):
        summary = name
    error = AssertionError(f"{summary}: {message}")
    setattr(error, _CONTRACT, True)
    return error


@contextmanager
def _guard(owner: object, checking: str, given: str, *, strict: bool = False) -> Iterator[None]:
    """Turn an exception of the checked code into an ``AssertionError`` naming the property.

    Parameters
    ----------
    owner : object
        The object under test.
    checking : str
        The property being checked (``"that +inf costs give no NaN"``).
    given : str
        The input the checked code was called with.
    strict : bool, default False
        Raise numpy's floating-point errors (overflow, invalid value,
        division by zero) inside the block, as the property requires.

    Raises
    ------
    AssertionError
        ``"<owner>: raised <type> (<message>) while checking <property>, on
        <input>"``, chained to the original exception; the checks' own
        failures pass unchanged.
    """
    try:
        if strict:
            with np.errstate(over="raise", invalid="raise", divide="raise"):
                yield
        else:
            yield
    except Exception as error:
        if getattr(error, _CONTRACT, False):
            raise
        floating = " (numpy floating-point errors are raised here)" if strict else ""
        message = (
            f"raised {type(error).__name__} ({error}) while checking {checking}, "
            f"on {given}{floating}"
        )
        raise _fail(owner, message) from error


def _call(
    owner: object, checking: str, given: str, call: Callable[[], Result], *, strict: bool = False
) -> Result:
    """``call()`` inside :func:`_guard`.

    Parameters
    ----------
    owner : object
        The object under test.
    checking : str
        The property being checked.
    given : str
        The input of the call.
    call : callable
        The call into the checked code.
    strict : bool, default False
        Raise numpy's floating-point errors inside the call.

    Returns
    -------
    object
        What the call returned.
    """
    with _guard(owner, checking, given, strict=strict):
        return call()
    raise AssertionError  # pragma: no cover - the guard returns or raises


def _require(condition: bool, owner: object, message: str) -> None:
    """Raise ``AssertionError`` for ``owner`` unless ``condition`` holds.

    Parameters
    ----------
    condition : bool
        The property that must hold.
    owner : object
        The object under test.
    message : str
        What broke if it does not.
    """
    if not condition:
        raise _fail(owner, message)


def _rejects(owner: object, call: object, argument: object, what: str) -> None:
    """Check that ``call(argument)`` raises ``ValueError`` (``ShapeError`` included).

    Parameters
    ----------
    owner : object
        The object under test.
    call : callable
        The call to try.
    argument : object
        Its argument.
    what : str
        A description of the bad input.

    Raises
    ------
    AssertionError
        If the call returns, or raises anything but ``ValueError`` (chained
        to that exception).
    """
    try:
        call(argument)  # type: ignore[operator]
    except ValueError:
        return
    except Exception as error:
        if getattr(error, _CONTRACT, False):
            raise
        message = (
            f"raised {type(error).__name__} ({error}) for {what} instead of ValueError "
            "(ShapeError for a bad shape)"
        )
        raise _fail(owner, message) from error
    raise _fail(owner, f"accepted {what} instead of raising ValueError")


def check_risk_measure(measure: RiskMeasure, *, rng: np.random.Generator) -> None:
    """Check a :class:`~rs3kit.risk.RiskMeasure` against its contract.

    Checks the output shape ``(N,)`` and finiteness, determinism, invariance
    to the order of the scenarios, translation equivariance, the risk of a
    constant, that uniform weights equal no weights, that weights are
    honoured (a zero-weight scenario is ignored), that ``+inf`` costs give no
    NaN, that bad input is rejected and that the inputs are not modified.

    Parameters
    ----------
    measure : RiskMeasure
        The instance to check.
    rng : numpy.random.Generator
        Draws the test costs.

    Raises
    ------
    AssertionError
        If a property fails; the message says which.
    """
    check_rng(rng)
    n, m = 7, 40
    costs = rng.lognormal(size=(n, m))
    weights = rng.dirichlet(np.ones(m))
    costs_copy, weights_copy = costs.copy(), weights.copy()
    given = f"lognormal costs of shape {(n, m)}"
    weighted_given = f"{given} with Dirichlet weights of shape {(m,)}"

    def risk_of(checking: str, what: str, *arguments: FloatArray) -> FloatArray:
        return _call(measure, checking, what, lambda: measure(*arguments))

    risk = risk_of("the output shape (N,)", given, costs)
    _require(risk.shape == (n,), measure, f"returned shape {risk.shape}, expected {(n,)}")
    _require(bool(np.isfinite(risk).all()), measure, "gave non-finite risk for finite costs")
    again = risk_of("determinism", given, costs)
    _require(bool(np.array_equal(again, risk)), measure, "is not deterministic")
    order = rng.permutation(m)
    permuted = risk_of(
        "the invariance to the order of the scenarios",
        f"{given}, scenarios permuted",
        costs[:, order],
    )
    _require(
        bool(np.allclose(permuted, risk, rtol=1e-12, atol=1e-12)),
        measure,
        "depends on the order of the scenarios",
    )
    weighted = risk_of("weighted scenarios", weighted_given, costs, weights)
    weighted_permuted = risk_of(
        "the invariance to the order of weighted scenarios",
        f"{weighted_given}, scenarios and weights permuted",
        costs[:, order],
        weights[order],
    )
    _require(
        bool(np.allclose(weighted_permuted, weighted, rtol=1e-12, atol=1e-12)),
        measure,
        "depends on the order of weighted scenarios",
    )
    uniform = risk_of(
        "that uniform weights equal no weights",
        f"{given} with uniform weights 1/{m}",
        costs,
        np.full(m, 1.0 / m),
    )
    _require(
        bool(np.allclose(uniform, risk, rtol=1e-12, atol=1e-12)),
        measure,
        "gives other values with uniform weights than with none",
    )
    shift = 3.5
    shifted = risk_of(
        "translation equivariance (risk(J + c) = risk(J) + c)",
        f"{given} plus {shift}",
        costs + shift,
    )
    _require(
        bool(np.allclose(shifted, risk + shift, rtol=1e-10, atol=1e-10)),
        measure,
        "is not translation-equivariant (risk(J + c) != risk(J) + c)",
    )
    constant = risk_of(
        "the risk of a constant cost", f"costs of shape {(2, m)}, all 2.25", np.full((2, m), 2.25)
    )
    _require(
        bool(np.allclose(constant, 2.25, rtol=1e-12, atol=1e-12)),
        measure,
        "gives a constant cost c a risk other than c",
    )
    # A scenario of weight 0 does not count, whatever its cost.
    dropped = np.concatenate([weights[:-1], [0.0]])
    dropped /= dropped.sum()
    moved = costs.copy()
    moved[:, -1] = 1e6
    zero_given = f"{weighted_given}, the last scenario's weight 0"
    ignored = risk_of(
        "that a scenario of weight 0 does not count", f"{zero_given}, its cost 1e6", moved, dropped
    )
    reference = risk_of("that a scenario of weight 0 does not count", zero_given, costs, dropped)
    _require(
        bool(np.allclose(ignored, reference, rtol=1e-12, atol=1e-12)),
        measure,
        "is affected by a scenario of weight 0",
    )
    diverged = costs.copy()
    diverged[0, 0] = np.inf
    diverged[1] = np.inf
    risk_diverged = _call(
        measure,
        "that +inf costs (diverged rollouts) give no NaN",
        f"{given}, cost [0, 0] and every cost of row 1 +inf",
        lambda: measure(diverged),
        strict=True,
    )
    _require(not bool(np.isnan(risk_diverged).any()), measure, "gave NaN for +inf costs")
    _require(bool(np.isposinf(risk_diverged[1])), measure, "gave a finite risk for all-inf costs")
    _require(
        bool(np.array_equal(costs, costs_copy) and np.array_equal(weights, weights_copy)),
        measure,
        "modified its input",
    )
    bad_nan = costs.copy()
    bad_nan[0, 0] = np.nan
    _rejects(measure, measure, bad_nan, "NaN costs")
    _rejects(measure, measure, costs[0], "1-D costs")
    _rejects(measure, lambda w: measure(costs, w), weights[:-1], "weights of the wrong length")
    _rejects(measure, lambda w: measure(costs, w), 2 * weights, "weights summing to 2")


def check_shape_function(shape: ShapeFunction, *, rng: np.random.Generator) -> None:
    """Check a :class:`~rs3kit.shape.ShapeFunction` against its contract.

    Checks that the weights are ``(N,)``, finite, non-negative and sum to 1,
    that they are monotone (lower risk, no smaller weight) and permutation
    equivariant, deterministic, that ``+inf`` risks get weight 0, that risks
    spanning 600 orders of magnitude give finite weights, that all ``+inf``
    and NaN are rejected, and that the input is not modified.

    Parameters
    ----------
    shape : ShapeFunction
        The instance to check.
    rng : numpy.random.Generator
        Draws the test risks.

    Raises
    ------
    AssertionError
        If a property fails; the message says which.
    """
    check_rng(rng)
    n = 50
    values = rng.normal(10.0, 3.0, size=n)
    values_copy = values.copy()
    given = f"risks of shape {(n,)} drawn from N(10, 3^2)"

    def weights_of(checking: str, what: str, risks: FloatArray) -> FloatArray:
        return _call(shape, checking, what, lambda: shape(risks))

    weights = weights_of("that the weights are a probability vector", given, values)

    def is_distribution(w: FloatArray) -> bool:
        return bool(
            w.shape == (n,) and np.isfinite(w).all() and (w >= 0).all() and abs(w.sum() - 1) < 1e-12
        )

    _require(is_distribution(weights), shape, "weights are not a probability vector of shape (N,)")
    again = weights_of("determinism", given, values)
    _require(bool(np.array_equal(again, weights)), shape, "is not deterministic")
    order = np.argsort(values)
    _require(
        bool((np.diff(weights[order]) <= 1e-15).all()),
        shape,
        "gives a lower risk a smaller weight (not monotone)",
    )
    permutation = rng.permutation(n)
    permuted = weights_of("permutation equivariance", f"{given}, permuted", values[permutation])
    _require(
        bool(np.allclose(permuted, weights[permutation], rtol=1e-12, atol=1e-15)),
        shape,
        "is not permutation-equivariant",
    )
    diverged = values.copy()
    diverged[:5] = np.inf
    weights_diverged = weights_of(
        "that +inf risks (diverged candidates) get weight 0", f"{given}, the first 5 +inf", diverged
    )
    _require(
        is_distribution(weights_diverged), shape, "weights with +inf risks are not a distribution"
    )
    _require(bool((weights_diverged[:5] == 0).all()), shape, "gives +inf risks a positive weight")
    spread = np.concatenate(
        [[-1e300, -1.0, 0.0, 1e-300], rng.normal(size=n - 8), [1.0, 1e10, 1e300, 1.7e308]]
    )
    weights_spread = _call(
        shape,
        "that risks spanning 1e-300..1e308 give finite weights",
        f"risks of shape {(n,)} from -1e300 to 1.7e308",
        lambda: shape(spread),
        strict=True,
    )
    _require(
        is_distribution(weights_spread),
        shape,
        "weights are not finite for risks spanning 1e-300..1e308",
    )
    _require(
        bool((np.diff(weights_spread[np.argsort(spread)]) <= 1e-15).all()),
        shape,
        "is not monotone for risks spanning 1e-300..1e308",
    )
    _require(bool(np.array_equal(values, values_copy)), shape, "modified its input")
    _rejects(shape, shape, np.full(n, np.inf), "all +inf risks")
    _rejects(shape, shape, np.array([1.0, np.nan]), "NaN risks")
    _rejects(shape, shape, values[None, :], "2-D risks")


def _close(a: FloatArray, b: FloatArray, rtol: float, atol: float) -> bool:
    """``np.allclose`` for arrays of one shape (``False`` if the shapes differ)."""
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=rtol, atol=atol))


def check_sampling_distribution(
    distribution: SamplingDistribution,
    *,
    rng: np.random.Generator,
    n_samples: int = 20_000,
    time_steps: int | None = None,
) -> None:
    r"""Check a :class:`~rs3kit.sampling.SamplingDistribution` against its contract.

    Checks the shapes of samples ``(n, D)``, statistics ``(n, S)``, natural
    and mean parameters ``(S,)`` and the Fisher information ``(S,)`` or
    ``(S, S)``; that sampling is reproducible from a seed and uses only the
    given generator; that the sample average of :math:`T(\eta)` matches
    :attr:`mean_statistics` within 6 standard errors, and the sample
    covariance of :math:`T(\eta)` matches :attr:`fisher_information`
    (within 6 standard errors of each entry); that the natural parameters
    round-trip; that :meth:`step` is the natural-gradient step -- a small
    step moves :math:`\theta` by :math:`\alpha F^{-1} g` and the mean
    statistics by :math:`\alpha g` to first order, a zero step or gradient
    changes nothing, the family is kept -- and the stepped distribution's
    samples match its own moments; that :meth:`update` equals :meth:`step`
    applied to :meth:`gradient`; for a
    :class:`~rs3kit.sampling.TimeIndexedDistribution`, that :meth:`shift`
    moves block ``t + tau`` to ``t`` and refills the last ``tau`` blocks
    from the initial distribution -- in the mean and, when ``S`` is a
    multiple of ``D`` (one statistic per coordinate and kind, as in the
    built-ins), in every group of ``D`` mean statistics -- and that
    ``shift(0)`` changes nothing; and that the inputs are not modified.

    Parameters
    ----------
    distribution : SamplingDistribution
        The instance to check, as constructed (a shift re-initialises blocks
        to it).
    rng : numpy.random.Generator
        Seeds the checks.
    n_samples : int, default 20000
        Samples for the moment checks.
    time_steps : int, optional
        For a time-indexed family: the number of blocks ``T`` of the shift
        check, a divisor of ``D``. By default 1: a full shift, which must
        give back the initial distribution. Give the policy's horizon, on an
        instance whose fixed parts (bounds, fixed variances) are the same in
        every block, to check that the blocks move.

    Raises
    ------
    AssertionError
        If a property fails; the message names the class and says what broke.
    """
    check_rng(rng)
    d, s = distribution.dim, distribution.n_statistics
    seed = int(rng.integers(2**32))
    drawn = f"{n_samples} samples (a seeded generator)"
    with _guard(distribution, "sampling (shape, finiteness, reproducibility)", drawn):
        samples = distribution.sample(n_samples, rng=np.random.default_rng(seed))
        _require(
            samples.shape == (n_samples, d), distribution, f"samples have shape {samples.shape}"
        )
        _require(bool(np.isfinite(samples).all()), distribution, "drew non-finite samples")
        again = distribution.sample(n_samples, rng=np.random.default_rng(seed))
        _require(
            bool(np.array_equal(samples, again)), distribution, "is not reproducible from a seed"
        )
        # NumPy's global state must be untouched by sampling.
        before = np.random.get_state()  # noqa: NPY002
        distribution.sample(3, rng=np.random.default_rng(seed))
        after = np.random.get_state()  # noqa: NPY002
    _require(
        all(np.array_equal(a, b) for a, b in zip(before, after, strict=True)),
        distribution,
        "used NumPy's global random state",
    )
    samples_copy = samples.copy()
    _check_moments(distribution, samples, f"its own {drawn}")
    with _guard(distribution, "that the natural parameters round-trip", "natural_parameters"):
        theta = distribution.natural_parameters
        _require(np.shape(theta) == (s,), distribution, "natural_parameters is not (S,)")
        rebuilt = distribution.with_natural_parameters(theta)
        _require(
            _close(rebuilt.natural_parameters, theta, 1e-10, 1e-12),
            distribution,
            "with_natural_parameters does not round-trip",
        )
    weights = rng.dirichlet(np.ones(64))
    candidates = samples[:64]
    with _guard(
        distribution, "the gradient", "64 of its samples with Dirichlet weights of shape (64,)"
    ):
        gradient = distribution.gradient(candidates, weights)
        _require(np.shape(gradient) == (s,), distribution, "gradient is not (S,)")
    _check_step(distribution, gradient)
    with _guard(
        distribution,
        "that update equals step applied to gradient",
        "64 of its samples with Dirichlet weights, step size 0.3",
    ):
        updated = distribution.update(candidates, weights, 0.3)
        stepped = distribution.step(gradient, 0.3)
        _require(
            _close(updated.natural_parameters, stepped.natural_parameters, 1e-8, 1e-10),
            distribution,
            "update(eta, w, alpha) differs from step(gradient(eta, w), alpha)",
        )
    # A step to the farthest candidate moves the distribution by about one
    # spread: its samples must follow its own (moved) moments.
    farthest = np.zeros(64)
    farthest[int(np.argmax(np.abs(candidates - distribution.mean).sum(axis=1)))] = 1.0
    with _guard(
        distribution,
        "the moments after a large step",
        f"a step of size 0.5 to its farthest sample, then {drawn}",
    ):
        big = distribution.step(distribution.gradient(candidates, farthest), 0.5)
        big_samples = big.sample(n_samples, rng=np.random.default_rng(seed + 1))
    _check_moments(big, big_samples, f"{drawn} after a step of size 0.5 to its farthest sample")
    _require(bool(np.array_equal(samples, samples_copy)), distribution, "modified its input")
    if isinstance(distribution, TimeIndexedDistribution):
        _check_shift(distribution, stepped, 1 if time_steps is None else time_steps)


def _check_moments(distribution: SamplingDistribution, samples: FloatArray, given: str) -> None:
    """The sample mean and covariance of ``T(eta)`` against ``mean_statistics`` and ``F``."""
    checking = "the moments of T(eta) against mean_statistics and fisher_information"
    with _guard(distribution, checking, given):
        _moments(distribution, samples)


def _moments(distribution: SamplingDistribution, samples: FloatArray) -> None:
    """The body of :func:`_check_moments`."""
    n, d, s = samples.shape[0], distribution.dim, distribution.n_statistics
    statistics = distribution.sufficient_statistics(samples)
    _require(
        statistics.shape == (n, s), distribution, f"statistics have shape {statistics.shape}"
    )
    mean_statistics = np.asarray(distribution.mean_statistics)
    _require(mean_statistics.shape == (s,), distribution, "mean_statistics is not (S,)")
    _require(np.asarray(distribution.mean).shape == (d,), distribution, "mean is not (D,)")
    standard_error = statistics.std(axis=0) / np.sqrt(n)
    deviation = np.abs(statistics.mean(axis=0) - mean_statistics)
    _require(
        bool((deviation <= 6 * standard_error + 1e-12).all()),
        distribution,
        "the sample average of T(eta) does not match mean_statistics (grad A)",
    )
    fisher = np.asarray(distribution.fisher_information, dtype=np.float64)
    _require(
        fisher.shape in ((s,), (s, s)),
        distribution,
        f"fisher_information has shape {fisher.shape}, not (S,) or (S, S)",
    )
    matrix = np.diag(fisher) if fisher.ndim == 1 else fisher
    centred = statistics - mean_statistics
    products = centred[:, :, None] * centred[:, None, :]
    covariance = products.mean(axis=0)
    error = products.std(axis=0) / np.sqrt(n)
    scale = np.sqrt(np.outer(np.diag(covariance), np.diag(covariance)))
    _require(
        bool((np.abs(covariance - matrix) <= 6 * error + 1e-9 * scale + 1e-12).all()),
        distribution,
        "fisher_information does not match the covariance of T(eta) (the Hessian of A)",
    )


def _check_step(distribution: SamplingDistribution, gradient: FloatArray) -> None:
    """A step is the natural-gradient step, to first order in the step size."""
    checking = "that step is the natural-gradient step"
    with _guard(distribution, checking, "its gradient at 64 of its samples, steps 0 to 0.5"):
        _step(distribution, gradient)


def _step(distribution: SamplingDistribution, gradient: FloatArray) -> None:
    """The body of :func:`_check_step`."""
    theta = distribution.natural_parameters
    s = theta.shape[0]
    unchanged = distribution.step(gradient, 0.0)
    _require(
        _close(unchanged.natural_parameters, theta, 1e-12, 1e-12),
        distribution,
        "a zero step changed the distribution",
    )
    still = distribution.step(np.zeros(s), 0.5)
    _require(
        _close(still.natural_parameters, theta, 1e-12, 1e-12),
        distribution,
        "a zero gradient changed the distribution",
    )
    moved = distribution.step(gradient, 0.1)
    _require(
        type(moved) is type(distribution) and moved.dim == distribution.dim,
        distribution,
        "step changed the family",
    )
    fisher = np.asarray(distribution.fisher_information, dtype=np.float64)
    matrix = np.diag(fisher) if fisher.ndim == 1 else fisher
    expected = np.linalg.solve(matrix, gradient)
    # First order: a tiny step, compared with F^-1 g; the error is O(alpha).
    scale = float(np.abs(gradient).max()) or 1.0
    for alpha in (1e-5 / scale, 1e-4 / scale):
        small = distribution.step(gradient, alpha)
        direction = (small.natural_parameters - theta) / alpha
        shift = np.asarray(small.mean_statistics) - distribution.mean_statistics
        moved_statistics = shift / alpha
        if _close(direction, expected, 1e-3, 1e-6 * (np.abs(expected).max() + 1.0)) and _close(
            moved_statistics, gradient, 1e-3, 1e-6 * scale
        ):
            return
    raise _fail(
        distribution,
        "step is not the natural-gradient step: a small step must move theta by "
        "alpha F^-1 g (F = fisher_information) and the mean statistics by alpha g",
    )


def _check_shift(
    distribution: TimeIndexedDistribution, moved: SamplingDistribution, time_steps: int
) -> None:
    """``shift`` moves the blocks forward and refills the tail from the initial distribution."""
    checking = "that shift moves the blocks and refills the tail"
    given = f"the distribution after one step, time_steps={time_steps}"
    with _guard(distribution, checking, given):
        _shift(distribution, moved, time_steps)


def _shift(
    distribution: TimeIndexedDistribution, moved: SamplingDistribution, time_steps: int
) -> None:
    """The body of :func:`_check_shift`."""
    d, s = distribution.dim, distribution.n_statistics
    _require(d % time_steps == 0, distribution, f"time_steps={time_steps} does not divide D={d}")
    if not isinstance(moved, TimeIndexedDistribution):  # pragma: no cover - checked by step
        raise _fail(distribution, "step changed the family")
    theta = moved.natural_parameters
    _require(
        moved.shift(0, time_steps).natural_parameters.tolist() == theta.tolist(),
        distribution,
        "shift(0) changed the distribution",
    )
    block = d // time_steps
    steps = 1 if time_steps < 3 else 2
    shifted = moved.shift(steps, time_steps)
    _require(
        type(shifted) is type(distribution) and shifted.dim == d,
        distribution,
        "shift changed the family or the dimension",
    )
    keep = d - steps * block
    # The instance checked is as constructed: it is its own initial distribution.
    views = [("mean", shifted.mean, moved.mean, distribution.mean)]
    if s % d == 0:
        views.append(
            (
                "mean statistics",
                shifted.mean_statistics,
                moved.mean_statistics,
                distribution.mean_statistics,
            )
        )
    for what, ours, before, start in views:
        _require(
            np.asarray(ours).shape == np.asarray(before).shape == np.asarray(start).shape,
            distribution,
            f"shift changed the shape of the {what}",
        )
        groups = np.asarray(ours).size // d
        ours_g = np.asarray(ours).reshape(groups, d)
        before_g = np.asarray(before).reshape(groups, d)
        start_g = np.asarray(start).reshape(groups, d)
        _require(
            _close(ours_g[:, :keep], before_g[:, steps * block :], 1e-9, 1e-12),
            distribution,
            f"shift({steps}) does not move block t + {steps} of the {what} to block t",
        )
        _require(
            _close(ours_g[:, keep:], start_g[:, keep:], 1e-9, 1e-12),
            distribution,
            f"shift({steps}) does not refill the tail of the {what} from the initial "
            "distribution's last blocks",
        )
