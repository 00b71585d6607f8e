"""Contract check for :class:`~rs3kit.estimation.Estimator` subclasses."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from rs3kit._validation import check_rng
from rs3kit.estimation.base import Estimator
from rs3kit.estimation.belief import Belief
from rs3kit.testing.contracts import _require

__all__ = ["check_estimator"]


def _run(estimator: Estimator, x0: np.ndarray, steps: int, seed: int) -> list[np.ndarray]:
    """Reset, measure ``x0``, then ``steps`` predict/update pairs; the belief means."""
    rng = np.random.default_rng(seed)
    sensor_rng = np.random.default_rng(seed + 1)
    estimator.reset(rng=rng)
    estimator.update(estimator.measurement.sample(x0, rng=sensor_rng), rng=rng)
    means = [estimator.belief.mean.copy()]
    for _ in range(steps):
        estimator.predict(np.zeros(estimator.nu), rng=rng)
        state = estimator.belief.mean[: estimator.nx]
        estimator.update(estimator.measurement.sample(state, rng=sensor_rng), rng=rng)
        means.append(estimator.belief.mean.copy())
    return means


def _rejects_unchanged(estimator: Estimator, call: object, argument: object, what: str) -> None:
    """``call(argument)`` must raise ValueError and leave the belief unchanged."""
    before = estimator.belief
    try:
        call(argument, rng=np.random.default_rng(0))  # type: ignore[operator]
    except ValueError:
        after = estimator.belief
        _require(
            np.array_equal(before.mean, after.mean)
            and np.array_equal(before.covariance, after.covariance),
            estimator,
            f"rejected {what} but changed the belief",
        )
        return
    message = f"accepted {what} instead of raising ValueError"
    raise AssertionError(f"{estimator!r}: {message}")


def check_estimator(
    estimator: Estimator, x0: ArrayLike, *, rng: np.random.Generator, steps: int = 5
) -> None:
    """Check an estimator against the :class:`~rs3kit.estimation.Estimator` contract.

    Runs ``reset``, an update on a measurement of ``x0`` and ``steps``
    predict/update pairs (zero controls, measurements drawn from the
    estimator's own sensor model) and checks: the belief is a
    :class:`~rs3kit.estimation.Belief` with a finite mean of length
    ``d >= nx`` and a symmetric positive semi-definite ``(d, d)``
    covariance; it samples finite scenarios ``(M, nx)`` and
    ``(M, n_params)``; the same seeds give identical beliefs; the log
    likelihood is finite or NaN (never ``+inf``); and a control or
    measurement of the wrong size, or a NaN measurement, raises
    ``ValueError`` and leaves the belief unchanged.

    Parameters
    ----------
    estimator : Estimator
        The estimator to check (it is reset several times).
    x0 : array_like of shape (nx,)
        A state to measure first.
    rng : numpy.random.Generator
        Seeds the runs.
    steps : int, default 5
        Predict/update pairs per run.

    Raises
    ------
    AssertionError
        Naming the estimator and what broke.
    """
    check_rng(rng)
    state = np.asarray(x0, dtype=np.float64)
    _require(state.shape == (estimator.nx,), estimator, f"x0 must have shape ({estimator.nx},)")
    seed = int(rng.integers(2**31))
    means = _run(estimator, state, steps, seed)
    belief = estimator.belief
    _require(isinstance(belief, Belief), estimator, "belief is not a Belief")
    d = belief.dim
    _require(d >= estimator.nx, estimator, f"belief dimension {d} is below nx={estimator.nx}")
    for k, mean in enumerate(means):
        _require(np.isfinite(mean).all(), estimator, f"belief mean is not finite at step {k}")
    cov = belief.covariance
    _require(cov.shape == (d, d), estimator, f"covariance has shape {cov.shape}, not {(d, d)}")
    _require(np.allclose(cov, cov.T), estimator, "covariance is not symmetric")
    scale = max(float(np.abs(cov).max()), 1e-300)
    _require(np.linalg.eigvalsh(cov).min() >= -1e-9 * scale, estimator, "covariance is not PSD")
    x, params = belief.sample(7, rng=np.random.default_rng(seed))
    _require(x.shape == (7, estimator.nx), estimator, f"sampled states have shape {x.shape}")
    _require(params.shape == (7, belief.parameters.shape[0]), estimator, "bad parameter samples")
    _require(
        bool(np.isfinite(x).all() and np.isfinite(params).all()), estimator, "samples not finite"
    )
    _require(not np.isposinf(estimator.log_likelihood), estimator, "log_likelihood is +inf")
    again = _run(estimator, state, steps, seed)
    _require(
        all(np.array_equal(a, b) for a, b in zip(means, again, strict=True)),
        estimator,
        "the same seeds gave different beliefs",
    )
    nz = estimator.measurement.nz
    _rejects_unchanged(estimator, estimator.predict, np.zeros(estimator.nu + 1), "a long control")
    _rejects_unchanged(estimator, estimator.update, np.zeros(nz + 1), "a long measurement")
    _rejects_unchanged(estimator, estimator.update, np.full(nz, np.nan), "a NaN measurement")
    _rejects_unchanged(estimator, estimator.predict, np.full(estimator.nu, np.nan), "a NaN control")
