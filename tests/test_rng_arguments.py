"""Every public call that draws random numbers takes a numpy Generator and says so."""

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest

from rs3kit.costs import QuadraticCost
from rs3kit.demo import solve_static_problem
from rs3kit.estimation import FullStateMeasurement, resampling
from rs3kit.risk import CVaR
from rs3kit.sampling import Gaussian
from rs3kit.scenarios import ControlNoise
from rs3kit.search import SearchConfig, StochasticSearch, run_search
from rs3kit.shape import Identity
from rs3kit.sim import simulate
from rs3kit.systems import Pendulum

WEIGHTS = np.full(4, 0.25)


class Still:
    def reset(self, seed=None) -> None:
        pass

    def act(self, state):
        return np.zeros(1), None


def _search() -> StochasticSearch:
    return StochasticSearch(
        Gaussian(np.zeros(2), np.ones(2)), CVaR(0.9), Identity(), SearchConfig()
    )


CALLS: dict[str, Callable[[object], object]] = {
    "SamplingDistribution.sample": lambda rng: Gaussian(np.zeros(2), np.ones(2)).sample(3, rng=rng),
    "ControlNoise.sample": lambda rng: ControlNoise(std=[1.0], params=[10.0, 1.0, 1.0]).sample(
        np.zeros(2), 2, 3, rng=rng
    ),
    "FullStateMeasurement.sample": lambda rng: FullStateMeasurement([0.7, 0.3]).sample(
        np.zeros(2), rng=rng
    ),
    "systematic_resample": lambda rng: resampling.systematic_resample(WEIGHTS, rng=rng),
    "stratified_resample": lambda rng: resampling.stratified_resample(WEIGHTS, rng=rng),
    "multinomial_resample": lambda rng: resampling.multinomial_resample(WEIGHTS, rng=rng),
    # Weights whose residual is not zero: with 4 x 0.25 there is nothing left to draw.
    "residual_resample": lambda rng: resampling.residual_resample(
        np.array([0.1, 0.2, 0.3, 0.4]), rng=rng
    ),
    "run_search": lambda rng: run_search(
        Gaussian(np.zeros(2), np.ones(2)),
        lambda eta: (eta**2, None),
        CVaR(0.9),
        Identity(),
        SearchConfig(),
        rng=rng,
    ),
    "StochasticSearch.minimize": lambda rng: _search().minimize(lambda eta: eta**2, rng=rng),
    "solve_static_problem": lambda rng: solve_static_problem(CVaR(0.9), rng=rng),
    "simulate": lambda rng: simulate(
        Pendulum(),
        Still(),
        QuadraticCost([1.0, 1.0], [1.0], [0.0, 0.0]),
        np.zeros(2),
        2,
        rng=rng,
    ),
}


@pytest.mark.parametrize("name", list(CALLS))
@pytest.mark.parametrize("bad", [0, None, np.random.RandomState(0)], ids=["int", "None", "legacy"])
def test_a_seed_or_a_legacy_generator_is_refused_by_name(name, bad) -> None:
    with pytest.raises(TypeError, match=r"rng must be a numpy\.random\.Generator") as error:
        CALLS[name](bad)
    if bad == 0:
        assert "numpy.random.default_rng(0)" in str(error.value)


def _numbers(value: object, depth: int = 0) -> list[np.ndarray]:
    """Every number in a result (arrays, dataclasses, tuples, a distribution's attributes)."""
    if isinstance(value, np.random.Generator) or depth > 4:
        return []
    if isinstance(value, (np.ndarray, np.generic, int, float)):
        return [np.asarray(value, dtype=float).ravel()]
    if isinstance(value, (tuple, list)):
        return [a for item in value for a in _numbers(item, depth + 1)]
    if dataclasses.is_dataclass(value):
        fields = dataclasses.fields(value)
        return [a for f in fields for a in _numbers(getattr(value, f.name), depth + 1)]
    if hasattr(value, "__dict__"):
        return [a for _, v in sorted(vars(value).items()) for a in _numbers(v, depth + 1)]
    return []


@pytest.mark.parametrize("name", list(CALLS))
def test_a_generator_is_taken_and_is_what_the_call_draws_from(name) -> None:
    legacy = np.random.get_state()  # noqa: NPY002 (checked untouched, not used)
    rng = np.random.default_rng(11)
    first = _numbers(CALLS[name](rng))
    assert first, "the call returned no numbers to compare"
    # It drew from the generator it was given ...
    untouched = np.random.default_rng(11).bit_generator.state
    assert rng.bit_generator.state != untouched
    # ... and only from it: the same seed gives the same result, bit for bit,
    again = _numbers(CALLS[name](np.random.default_rng(11)))
    assert len(again) == len(first)
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    # and numpy's global state is left alone.
    after = np.random.get_state()  # noqa: NPY002
    assert after[0] == legacy[0]
    np.testing.assert_array_equal(after[1], legacy[1])
    assert after[2:] == legacy[2:]
