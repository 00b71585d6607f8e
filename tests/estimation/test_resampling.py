"""Resampling schemes: equivalence with filterpy under the same uniforms, counts, ESS."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.monte_carlo import resampling as filterpy_resampling

from rs3kit.estimation import (
    RESAMPLERS,
    effective_sample_size,
    multinomial_resample,
    normalize_log_weights,
    residual_resample,
    stratified_resample,
    systematic_resample,
)
from rs3kit.exceptions import ShapeError


def _weights(rng: np.random.Generator, size: int) -> np.ndarray:
    w = rng.exponential(size=size) ** 3
    return w / w.sum()


class _Uniforms:
    """Stands in for filterpy's global ``random``: replays one Generator's draws."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, size: int | None = None) -> float | np.ndarray:
        return self.rng.random() if size is None else self.rng.random(size)


@pytest.mark.parametrize(
    ("ours", "theirs"),
    [
        (systematic_resample, filterpy_resampling.systematic_resample),
        (stratified_resample, filterpy_resampling.stratified_resample),
        (multinomial_resample, filterpy_resampling.multinomial_resample),
    ],
)
@pytest.mark.parametrize("size", [1, 7, 100, 1000])
def test_equals_filterpy_under_the_same_uniforms(
    ours: object, theirs: object, size: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    for seed in range(5):
        weights = _weights(np.random.default_rng(100 + seed), size)
        monkeypatch.setattr(filterpy_resampling, "random", _Uniforms(seed))
        expected = theirs(weights)  # type: ignore[operator]
        got = ours(weights, rng=np.random.default_rng(seed))  # type: ignore[operator]
        np.testing.assert_array_equal(got, expected)


def _textbook_residual(weights: np.ndarray, uniforms: np.ndarray) -> np.ndarray:
    """Liu & Chen (1998), written as a plain loop."""
    size = len(weights)
    out = []
    for i in range(size):
        out += [i] * int(np.floor(size * weights[i]))
    residual = np.array([size * w - np.floor(size * w) for w in weights])
    residual /= residual.sum()
    cumulative = np.cumsum(residual)
    cumulative[-1] = 1.0
    for u in uniforms[: size - len(out)]:
        out.append(int(np.searchsorted(cumulative, u)))
    return np.array(out)


@pytest.mark.parametrize("size", [3, 50, 999])
def test_residual_is_the_textbook_algorithm(size: int) -> None:
    for seed in range(5):
        weights = _weights(np.random.default_rng(seed), size)
        uniforms = np.random.default_rng(seed).random(size)
        got = residual_resample(weights, rng=np.random.default_rng(seed))
        np.testing.assert_array_equal(got, _textbook_residual(weights, uniforms))


def test_residual_is_unbiased_unlike_filterpys() -> None:
    weights = np.array([0.55, 0.3, 0.15])  # P w = 1.65, 0.9, 0.45
    rng = np.random.default_rng(0)
    counts = np.zeros(3)
    runs = 20000
    for _ in range(runs):
        counts += np.bincount(residual_resample(weights, rng=rng), minlength=3)
    np.testing.assert_allclose(counts / runs, 3 * weights, atol=0.02)


@pytest.mark.parametrize("size", [1, 5, 64, 1000])
def test_systematic_counts_lie_within_floor_and_ceil(size: int) -> None:
    rng = np.random.default_rng(size)
    for _ in range(50):
        weights = _weights(rng, size)
        counts = np.bincount(systematic_resample(weights, rng=rng), minlength=size)
        assert counts.sum() == size
        assert (counts >= np.floor(size * weights) - 1e-9).all()
        assert (counts <= np.ceil(size * weights) + 1e-9).all()


@pytest.mark.parametrize("name", sorted(RESAMPLERS))
def test_every_scheme_preserves_expected_counts(name: str) -> None:
    weights = np.array([0.5, 0.25, 0.125, 0.0625, 0.0625])
    rng = np.random.default_rng(1)
    counts = np.zeros(5)
    runs = 4000
    for _ in range(runs):
        index = RESAMPLERS[name](weights, rng=rng)
        assert index.shape == (5,)
        assert index.dtype == np.int64
        counts += np.bincount(index, minlength=5)
    np.testing.assert_allclose(counts / runs, 5 * weights, atol=0.06)


@pytest.mark.parametrize("name", sorted(RESAMPLERS))
def test_zero_weights_are_never_drawn(name: str) -> None:
    weights = np.array([0.0, 0.5, 0.0, 0.5, 0.0])
    rng = np.random.default_rng(2)
    for _ in range(200):
        assert set(RESAMPLERS[name](weights, rng=rng).tolist()) <= {1, 3}


@pytest.mark.parametrize("name", sorted(RESAMPLERS))
def test_bad_weights_raise(name: str) -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="sum to 1"):
        RESAMPLERS[name](np.array([0.5, 0.6]), rng=rng)
    with pytest.raises(ValueError, match="non-negative"):
        RESAMPLERS[name](np.array([1.5, -0.5]), rng=rng)
    with pytest.raises(ShapeError):
        RESAMPLERS[name](np.ones((2, 2)) / 4, rng=rng)
    with pytest.raises(ValueError, match="finite"):
        RESAMPLERS[name](np.array([np.nan, 1.0]), rng=rng)


@pytest.mark.parametrize("shift", [0.0, 1000.0, -1000.0])
def test_effective_sample_size_matches_hand_values(shift: float) -> None:
    # w = (1/2, 1/4, 1/4): 1 / (1/4 + 1/16 + 1/16) = 8/3.
    log_w = np.log([2.0, 1.0, 1.0]) + shift
    assert effective_sample_size(log_w) == pytest.approx(8.0 / 3.0, rel=1e-12)
    assert effective_sample_size(np.full(10, shift)) == pytest.approx(10.0, rel=1e-12)
    one = np.array([shift, -np.inf, -np.inf])
    assert effective_sample_size(one) == pytest.approx(1.0, rel=1e-12)
    # w = (0.9, 0.1): 1 / 0.82.
    assert effective_sample_size(np.log([0.9, 0.1]) + shift) == pytest.approx(1 / 0.82, rel=1e-12)


def test_normalize_log_weights() -> None:
    weights, log_total = normalize_log_weights(np.array([1000.0, 1000.0 + np.log(3.0)]))
    np.testing.assert_allclose(weights, [0.25, 0.75], rtol=1e-12)
    assert log_total == pytest.approx(1000.0 + np.log(4.0), rel=1e-14)
    weights, log_total = normalize_log_weights(np.array([-np.inf, -np.inf]))
    assert log_total == -np.inf
    assert effective_sample_size(np.array([-np.inf, -np.inf])) == 0.0
    with pytest.raises(ValueError, match="NaN"):
        normalize_log_weights(np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match=r"\+inf"):
        normalize_log_weights(np.array([0.0, np.inf]))
