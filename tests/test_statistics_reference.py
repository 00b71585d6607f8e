"""Every statistic rs3kit reports, on 20 and more samples, against a computation written here.

The references below use plain Python (sorted lists, ``math.fsum``) and none
of rs3kit's helpers, so that a wrong operator, statistic or index in the
library (``var = costs.max()``, a CVaR over the wrong tail, an off-by-one
quantile) gives a different number. On 2 or 3 samples VaR(0.9), CVaR(0.9) and
the worst case are all the maximum, so every test here uses at least 20,
with levels where the three differ.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

from rs3kit.experiments.report import (
    baseline_difference,
    risk_differences,
    summarise,
    write_report,
)
from rs3kit.experiments.sweep import ResultStore, bootstrap_interval, table1_tasks
from rs3kit.risk import CVaR, Entropic, Expectation, MeanVariance, VaR, WorstCase
from rs3kit.sim import Trajectory, ends_upright, evaluate, smoothness

# -- the references ------------------------------------------------------------

_TOLERANCE = 1e-10  # the documented slack of the cumulative weight below gamma


def _pairs(costs: Sequence[float], weights: Sequence[float] | None) -> list[tuple[float, float]]:
    """(cost, weight) pairs of the support (positive weight), by increasing cost."""
    size = len(costs)
    w = [1.0 / size] * size if weights is None else [float(x) for x in weights]
    return sorted((float(c), x) for c, x in zip(costs, w, strict=True) if x > 0)


def reference_var(
    costs: Sequence[float], gamma: float, weights: Sequence[float] | None = None
) -> float:
    """``inf{x : F(x) >= gamma}`` of the (weighted) empirical distribution, by a sorted scan."""
    pairs = _pairs(costs, weights)
    cumulative: list[float] = []
    for value, weight in pairs:
        cumulative.append(weight)
        if math.fsum(cumulative) >= gamma - _TOLERANCE:
            return value
    return pairs[-1][0]


def reference_cvar(
    costs: Sequence[float], gamma: float, weights: Sequence[float] | None = None
) -> float:
    """Kolla's estimator: ``VaR + sum_m w_m (J_m - VaR)^+ / (1 - gamma)``."""
    pairs = _pairs(costs, weights)
    var = reference_var(costs, gamma, weights)
    return var + math.fsum(w * max(c - var, 0.0) for c, w in pairs) / (1.0 - gamma)


def tail_mean(
    costs: Sequence[float], gamma: float, weights: Sequence[float] | None = None
) -> float:
    """The mean of the worst ``1 - gamma`` of the mass (an atom cut in part): CVaR another way."""
    left, parts = 1.0 - gamma, []
    for value, weight in reversed(_pairs(costs, weights)):
        taken = min(weight, left)
        parts.append(taken * value)
        left -= taken
        if left <= 0.0:
            break
    return math.fsum(parts) / (1.0 - gamma)


def reference_mean(costs: Sequence[float], weights: Sequence[float] | None = None) -> float:
    """The (weighted) mean."""
    return math.fsum(c * w for c, w in _pairs(costs, weights))


def reference_bootstrap(
    costs: np.ndarray, statistic, *, level: float = 0.9, resamples: int = 2000, seed: int = 0
) -> tuple[float, float]:
    """The documented percentile bootstrap: rows resampled with ``default_rng(seed)``."""
    draws = np.random.default_rng(seed).integers(0, costs.shape[0], size=(resamples, len(costs)))
    values = sorted(statistic(costs[row]) for row in draws)

    def quantile(q: float) -> float:  # numpy's default (linear) quantile, by hand
        position = q * (len(values) - 1)
        low = math.floor(position)
        high = min(low + 1, len(values) - 1)
        return values[low] + (position - low) * (values[high] - values[low])

    tail = (1.0 - level) / 2.0
    return quantile(tail), quantile(1.0 - tail)


def reference_wrap(angle: float) -> float:
    """An angle in ``(-pi, pi]``."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def reference_smoothness(controls: np.ndarray) -> float:
    """Mean ``|u_t - u_(t-1)|`` over steps and controls, in plain Python."""
    rows = controls.tolist()
    changes = [
        abs(b - a) for prev, row in itertools.pairwise(rows) for a, b in zip(prev, row, strict=True)
    ]
    return math.fsum(changes) / len(changes) if changes else 0.0


def _samples(seed: int, size: int, *, ties: bool = False) -> np.ndarray:
    """Heavy-tailed costs; with ties, rounded so that many repeat."""
    rng = np.random.default_rng(seed)
    costs = 150.0 + rng.lognormal(2.0, 1.0, size)
    return np.round(costs / 5.0) * 5.0 if ties else costs


# Sizes of 20 and more; levels where gamma * M is and is not an integer.
SIZES = (20, 23, 40, 57, 200)
LEVELS = (0.0, 0.5, 0.7, 0.75, 0.8, 0.9, 0.95)


def test_the_references_agree_with_each_other_and_with_hand_counts() -> None:
    costs = np.arange(1.0, 21.0)  # 1..20
    assert reference_var(costs, 0.9) == 18.0  # ceil(0.9 * 20) = 18th smallest
    assert reference_var(costs, 0.7) == 14.0
    assert reference_cvar(costs, 0.9) == pytest.approx(19.5)  # the mean of 19 and 20
    assert reference_cvar(costs, 0.75) == pytest.approx(18.0)  # the mean of the worst 5
    for seed in range(5):
        for size in SIZES:
            for gamma in LEVELS:
                sample = _samples(seed, size, ties=seed % 2 == 1)
                assert reference_cvar(sample, gamma) == pytest.approx(
                    tail_mean(sample, gamma), rel=1e-12
                )


# -- the risk measures ---------------------------------------------------------


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("ties", [False, True], ids=["distinct", "ties"])
def test_var_cvar_worst_and_mean_equal_the_references(size: int, ties: bool) -> None:
    for seed in range(4):
        costs = _samples(seed + 10 * size, size, ties=ties)
        rows = np.stack([costs, costs[::-1] + 7.0])  # two rows, each its own statistic
        for gamma in LEVELS:
            var, cvar = VaR(gamma)(rows), CVaR(gamma)(rows)
            for row, (v, c) in zip(rows, zip(var, cvar, strict=True), strict=True):
                assert v == reference_var(row, gamma)
                assert c == pytest.approx(reference_cvar(row, gamma), rel=1e-12)
                assert c == pytest.approx(tail_mean(row, gamma), rel=1e-12)
        worst, mean = WorstCase()(rows), Expectation()(rows)
        for index, row in enumerate(rows):
            assert worst[index] == max(row.tolist())
            assert mean[index] == pytest.approx(reference_mean(row), rel=1e-12)
        # At 0.9 the three tail statistics differ on 20 and more samples.
        if not ties:
            assert VaR(0.9)(rows)[0] < CVaR(0.9)(rows)[0] < WorstCase()(rows)[0]


@pytest.mark.parametrize("size", SIZES)
def test_the_weighted_statistics_equal_the_references(size: int) -> None:
    for seed in range(4):
        rng = np.random.default_rng(seed + size)
        costs = _samples(seed, size, ties=seed % 2 == 1)
        weights = rng.dirichlet(np.full(size, 0.7))
        weights[rng.integers(0, size, 3)] = 0.0  # outside the support
        weights /= weights.sum()
        for gamma in LEVELS:
            assert VaR(gamma)(costs[None], weights)[0] == reference_var(costs, gamma, weights)
            assert CVaR(gamma)(costs[None], weights)[0] == pytest.approx(
                reference_cvar(costs, gamma, weights), rel=1e-12
            )
            assert CVaR(gamma)(costs[None], weights)[0] == pytest.approx(
                tail_mean(costs, gamma, weights), rel=1e-10
            )
        support = [c for c, w in zip(costs, weights, strict=True) if w > 0]
        assert WorstCase()(costs[None], weights)[0] == max(support)
        mean = reference_mean(costs, weights)
        assert Expectation()(costs[None], weights)[0] == pytest.approx(mean, rel=1e-12)
        variance = math.fsum(w * (c - mean) ** 2 for c, w in zip(costs, weights, strict=True))
        assert MeanVariance(0.3)(costs[None], weights)[0] == pytest.approx(
            mean + 0.3 * variance, rel=1e-10
        )
        theta = 0.05
        entropic = math.log(
            math.fsum(w * math.exp(theta * c) for c, w in zip(costs, weights, strict=True))
        )
        assert Entropic(theta)(costs[None], weights)[0] == pytest.approx(
            entropic / theta, rel=1e-10
        )


# -- the Monte-Carlo evaluation --------------------------------------------------


def _trajectory(rng: np.random.Generator, steps: int = 12) -> Trajectory:
    """An episode with random states, controls and costs (no simulation needed)."""
    running = rng.exponential(3.0, steps)
    terminal = float(rng.exponential(10.0))
    return Trajectory(
        states=rng.normal(0.0, 2.5, (steps + 1, 2)),
        controls=rng.normal(0.0, 1.0, (steps, 1)),
        running_costs=running,
        terminal_cost=terminal,
        total_cost=float(running.sum() + terminal),
        solve_times=rng.uniform(1e-3, 2e-3, steps),
        planned_controls=rng.normal(0.0, 1.0, (steps, 1)),
    )


@pytest.mark.parametrize(("episodes", "gamma"), [(20, 0.9), (25, 0.8), (40, 0.75)])
def test_evaluate_gives_the_reference_statistics_of_its_episodes(
    episodes: int, gamma: float
) -> None:
    made: dict[int, Trajectory] = {}

    def episode(seed: int) -> Trajectory:
        made[seed] = _trajectory(np.random.default_rng(seed))
        return made[seed]

    result = evaluate(episode, episodes, seed=300, gamma=gamma)
    assert result.seeds.tolist() == list(range(300, 300 + episodes))
    costs = [made[s].total_cost for s in range(300, 300 + episodes)]
    assert result.costs.tolist() == costs
    assert result.mean == pytest.approx(reference_mean(costs), rel=1e-12)
    assert result.var == reference_var(costs, gamma)
    assert result.cvar == pytest.approx(reference_cvar(costs, gamma), rel=1e-12)
    assert result.gamma == gamma
    assert result.var < result.cvar < max(costs)
    saved = json.loads(result.to_json())
    assert saved["var"] == result.var
    assert saved["cvar"] == result.cvar
    assert saved["mean"] == result.mean


def test_smoothness_and_ends_upright_equal_the_references() -> None:
    rng = np.random.default_rng(4)
    for steps in [1, 2, 3, *rng.integers(4, 30, 27).tolist()]:  # the shortest episodes too
        trajectory = _trajectory(rng, steps=steps)
        assert smoothness(trajectory) == pytest.approx(
            reference_smoothness(trajectory.planned_controls), rel=1e-12
        )
        applied = Trajectory(
            trajectory.states,
            trajectory.controls,
            trajectory.running_costs,
            trajectory.terminal_cost,
            trajectory.total_cost,
            trajectory.solve_times,
        )  # no planned controls: the applied ones
        assert smoothness(applied) == pytest.approx(
            reference_smoothness(trajectory.controls), rel=1e-12
        )
    # Near-upright ends: angles around 0 and 2 pi k, some just outside the tolerance.
    upright = 0
    for _ in range(60):
        steps = int(rng.integers(10, 20))
        states = np.zeros((steps + 1, 2))
        states[:, 0] = 2 * np.pi * rng.integers(-2, 3) + rng.normal(0.0, 0.25, steps + 1)
        trajectory = Trajectory(
            states, np.zeros((steps, 1)), np.zeros(steps), 0.0, 0.0, np.zeros(steps)
        )
        for hold in (1, 5, 10, steps + 1):
            for tolerance in (0.3, 0.5):
                expected = all(
                    abs(reference_wrap(theta)) < tolerance for theta in states[-hold:, 0]
                )
                got = ends_upright(trajectory, 0, tolerance=tolerance, hold=hold)
                assert got == expected, (hold, tolerance, states[-hold:, 0])
                upright += got
    assert 0 < upright < 60 * 8  # both outcomes occur


# -- the sweep's report ------------------------------------------------------------


def _method_costs() -> dict[str, np.ndarray]:
    """30 episodes of each method, with different tails (so VaR, CVaR and the max differ)."""
    rng = np.random.default_rng(2024)
    base = 180.0 + rng.exponential(8.0, 30)
    return {
        "RS3": base - 2.0 + rng.normal(0.0, 1.0, 30),
        "RS3 feedback": 175.0 + rng.gamma(2.0, 3.0, 30),
        "MPPI": base + rng.exponential(6.0, 30),
    }


def _store(
    folder: Path, costs: dict[str, np.ndarray], smooth: dict[str, np.ndarray]
) -> ResultStore:
    store = ResultStore(folder)
    episodes = len(next(iter(costs.values())))
    tasks = table1_tasks(episodes, cells=[("pendulum", 2.0)], methods=tuple(costs))
    for task in tasks:
        index = task.seed - 1000
        store.record(
            task.key,
            {
                "system": task.system,
                "noise": task.noise,
                "method": task.method,
                "seed": task.seed,
                "key": task.key,
                "cost": float(costs[task.method][index]),
                "smoothness": float(smooth[task.method][index]),
                "final_state": [0.0, 0.0],
                "seconds": 0.0,
            },
        )
    return store


def _ref_cvar90(values: np.ndarray) -> float:
    return reference_cvar(values.tolist(), 0.9)


def _reference_row(values: np.ndarray) -> dict[str, object]:
    """The figures of one report row, computed here."""
    return {
        "mean": reference_mean(values),
        "var": reference_var(values, 0.9),
        "cvar": _ref_cvar90(values),
        "mean_ci": reference_bootstrap(values, lambda c: math.fsum(c) / len(c)),
        "cvar_ci": reference_bootstrap(values, _ref_cvar90),
    }


def test_the_report_rows_equal_the_references_of_the_stored_episodes(tmp_path: Path) -> None:
    costs = _method_costs()
    rng = np.random.default_rng(7)
    smooth = {method: rng.uniform(0.5, 3.0, 30) for method in costs}
    store = _store(tmp_path / "sweep", costs, smooth)
    expected = {method: _reference_row(values) for method, values in costs.items()}
    rows = summarise(store)
    assert [r.method for r in rows] == ["RS3", "RS3 feedback", "MPPI"]  # the table's order
    for row in rows:
        ref = expected[row.method]
        assert (row.system, row.noise, row.episodes) == ("pendulum", 2.0, 30)
        assert row.mean == pytest.approx(ref["mean"], rel=1e-12)
        assert row.var == ref["var"]
        assert row.cvar == pytest.approx(ref["cvar"], rel=1e-12)
        assert row.var < row.cvar < costs[row.method].max()
        assert row.mean_ci == pytest.approx(ref["mean_ci"], rel=1e-12)
        assert row.cvar_ci == pytest.approx(ref["cvar_ci"], rel=1e-12)
        assert row.smoothness == pytest.approx(reference_mean(smooth[row.method]), rel=1e-12)

    # What report.md and report.json print are those figures.
    report = write_report(store.directory).read_text()
    saved = json.loads((store.directory / "report.json").read_text())
    assert [s["method"] for s in saved] == ["RS3", "RS3 feedback", "MPPI"]
    table = [line for line in report.splitlines() if line.startswith("| pendulum | 2.0 |")]
    for method, line, record in zip(expected, table[:3], saved, strict=True):
        ref = expected[method]
        (low, high), (c_low, c_high) = ref["mean_ci"], ref["cvar_ci"]
        assert line == (
            f"| pendulum | 2.0 | {method} | 30 | {ref['mean']:.1f} [{low:.1f}, {high:.1f}] | "
            f"{ref['var']:.1f} | {ref['cvar']:.1f} [{c_low:.1f}, {c_high:.1f}] | "
            f"{reference_mean(smooth[method]):.2f} |"
        )
        for name in ("mean", "var", "cvar", "mean_ci", "cvar_ci"):
            assert record[name] == pytest.approx(ref[name], rel=1e-12), name
        assert record["smoothness"] == pytest.approx(reference_mean(smooth[method]), rel=1e-12)
    # The paper-layout table in the same report: Mean, VaR and CVaR rows per method.
    lines = report.split("```")[1].splitlines()
    for method, ref in expected.items():
        start = next(i for i, line in enumerate(lines) if line.startswith(f"{method:<14}Mean"))
        for k, name in enumerate(("mean", "var", "cvar")):
            label = method if k == 0 else ""
            assert lines[start + k].startswith(f"{label:<14}{('Mean', 'VaR', 'CVaR')[k]:<6}")
            assert lines[start + k].endswith(f"{ref[name]:11.1f}")


def test_the_risk_difference_equals_the_references_on_paired_seeds(tmp_path: Path) -> None:
    costs = _method_costs()
    smooth = {method: np.ones(30) for method in costs}
    store = _store(tmp_path / "sweep", {m: costs[m] for m in ("RS3", "MPPI")}, smooth)
    (difference,) = risk_differences(store)
    rs3, mppi = costs["RS3"], costs["MPPI"]
    paired = np.stack([rs3, mppi], axis=1)
    assert difference.episodes == 30
    assert difference.cvar_rs3 == pytest.approx(_ref_cvar90(rs3), rel=1e-12)
    assert difference.cvar_baseline == pytest.approx(_ref_cvar90(mppi), rel=1e-12)
    gap = _ref_cvar90(rs3) - _ref_cvar90(mppi)
    assert difference.cvar_difference == pytest.approx(gap, rel=1e-12)
    assert difference.mean_difference == pytest.approx(
        reference_mean(rs3) - reference_mean(mppi), rel=1e-12
    )
    assert difference.cvar_difference_ci == pytest.approx(
        reference_bootstrap(paired, lambda r: _ref_cvar90(r[:, 0]) - _ref_cvar90(r[:, 1])),
        rel=1e-12,
    )
    assert difference.mean_difference_ci == pytest.approx(
        reference_bootstrap(paired, lambda r: reference_mean(r[:, 0]) - reference_mean(r[:, 1])),
        rel=1e-12,
    )
    report = write_report(store.directory).read_text()
    line = next(line for line in report.splitlines() if line.startswith("| pendulum | 2.0 | 30 |"))
    assert f"| {_ref_cvar90(rs3):.1f} | {_ref_cvar90(mppi):.1f} | {gap:+.1f} [" in line
    # The seeds pair episodes: the baseline's costs by seed, shuffled, change the answer.
    by_seed = dict(enumerate(rs3.tolist()))
    shuffled = dict(enumerate(np.random.default_rng(0).permutation(mppi).tolist()))
    other = baseline_difference("pendulum", 2.0, by_seed, shuffled, "SDPG")
    assert other is not None
    assert other.cvar_difference == pytest.approx(gap, rel=1e-12)  # CVaR ignores the pairing
    assert other.cvar_difference_ci != pytest.approx(difference.cvar_difference_ci)


def test_the_bootstrap_interval_is_the_documented_percentile_bootstrap() -> None:
    for seed, size in ((0, 20), (1, 33), (2, 60)):
        costs = _samples(seed, size)
        for level in (0.8, 0.9):
            got = bootstrap_interval(costs, _ref_cvar90, level=level, resamples=500, seed=seed)
            assert got == pytest.approx(
                reference_bootstrap(costs, _ref_cvar90, level=level, resamples=500, seed=seed),
                rel=1e-12,
            )


def test_the_risk_task_summary_equals_the_references() -> None:
    from rs3kit.experiments.risk_tasks import RiskTaskResult, summarise_risk_result

    rng = np.random.default_rng(12)
    size = 30
    result = RiskTaskResult(
        task="obstacle",
        method="RS3",
        costs=_samples(3, size),
        violated=rng.random(size) < 0.3,
        succeeded=rng.random(size) < 0.6,
        smoothness=rng.uniform(0.1, 2.0, size),
        step_time=rng.uniform(1e-3, 5e-3, size),
        seeds=np.arange(size, dtype=np.int64),
    )
    for gamma in (0.9, 0.8):
        summary = summarise_risk_result(result, gamma=gamma)
        assert (summary["method"], summary["episodes"]) == ("RS3", size)
        costs = result.costs.tolist()

        def mean(values: np.ndarray) -> float:
            return math.fsum(values.tolist()) / len(values)

        columns = {
            "violation_rate": (result.violated.astype(float), mean),
            "success_rate": (result.succeeded.astype(float), mean),
            "mean": (result.costs, mean),
            "var": (result.costs, lambda c, g=gamma: reference_var(c.tolist(), g)),
            "cvar": (result.costs, lambda c, g=gamma: reference_cvar(c.tolist(), g)),
            "smoothness": (result.smoothness, mean),
            "warm_step_ms": (1e3 * result.step_time, mean),
        }
        for name, (values, statistic) in columns.items():
            assert summary[name] == pytest.approx(statistic(values), rel=1e-12), name
            assert summary[f"{name}_ci"] == pytest.approx(
                reference_bootstrap(values, statistic), rel=1e-12
            ), name
        assert summary["violation_rate"] == sum(result.violated) / size
        assert summary["success_rate"] == sum(result.succeeded) / size
        assert summary["var"] < summary["cvar"] < max(costs)
