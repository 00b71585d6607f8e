"""The report's risk-sensitivity section: RS3 minus MPPI, with a paired bootstrap."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rs3kit.experiments.report import baseline_difference, risk_differences, write_report
from rs3kit.experiments.sweep import ResultStore, bootstrap_interval, table1_tasks


def _cvar(costs: np.ndarray) -> float:
    """CVaR(0.9) of 40 costs: the mean of the worst four (0.1 * 40 = 4 exactly)."""
    return float(np.sort(costs)[-4:].mean())


def _store(tmp_path: Path, rs3: np.ndarray, mppi: np.ndarray) -> ResultStore:
    store = ResultStore(tmp_path / "sweep")
    tasks = table1_tasks(len(rs3), cells=[("pendulum", 3.0)], methods=("RS3", "MPPI"))
    for task in tasks:
        costs = rs3 if task.method == "RS3" else mppi
        store.record(
            task.key,
            {
                "system": task.system,
                "noise": task.noise,
                "method": task.method,
                "seed": task.seed,
                "key": task.key,
                "cost": float(costs[task.seed - 1000]),
                "final_state": [0.0, 0.0],
                "seconds": 0.0,
            },
        )
    return store


def test_the_difference_is_the_cvar_difference_with_a_paired_interval(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    common = 180.0 + rng.exponential(10.0, 40)  # what both methods share on a seed
    mppi = common + rng.normal(0.0, 0.5, 40)
    rs3 = common - 3.0  # better on every seed, by the same amount
    (difference,) = risk_differences(_store(tmp_path, rs3, mppi))
    assert difference.episodes == 40
    assert difference.cvar_rs3 == pytest.approx(_cvar(rs3))
    assert difference.cvar_baseline == pytest.approx(_cvar(mppi))
    assert difference.cvar_difference == pytest.approx(_cvar(rs3) - _cvar(mppi))
    assert difference.mean_difference == pytest.approx(rs3.mean() - mppi.mean())
    low, high = difference.mean_difference_ci
    assert low <= difference.mean_difference <= high
    assert high < 0  # a paired comparison sees the 3.0 through the shared spread
    unpaired = bootstrap_interval(rs3, np.mean)[1] - bootstrap_interval(rs3, np.mean)[0]
    assert high - low < 0.2 * unpaired


def test_the_report_has_the_section_and_risk_json(tmp_path: Path) -> None:
    costs = 200.0 + np.arange(40.0)
    store = _store(tmp_path, costs, costs)
    report = write_report(store.directory).read_text()
    assert "## Risk sensitivity: RS3 (CVaR) minus MPPI (mean), same seeds" in report
    assert "| pendulum | 3.0 | 40 | 237.5 | 237.5 | +0.0 [+0.0, +0.0] |" in report
    (saved,) = json.loads((store.directory / "risk.json").read_text())
    assert saved["cvar_difference"] == 0.0


def test_no_section_without_both_methods(tmp_path: Path) -> None:
    store = ResultStore(tmp_path / "sweep")
    assert risk_differences(store) == []
    with pytest.raises(ValueError, match=r"\(E,\) or \(E, k\)"):
        bootstrap_interval(np.zeros((2, 2, 2)), np.mean)


def test_a_baseline_difference_pairs_only_the_seeds_both_ran() -> None:
    rs3 = {1000 + i: 200.0 + i for i in range(40)}
    baseline = {1000 + i: 210.0 + i for i in range(5, 45)}  # seeds 1005-1044
    difference = baseline_difference("cartpole", 1.0, rs3, baseline, "SDPG")
    assert difference is not None
    assert (difference.baseline, difference.episodes) == ("SDPG", 35)  # seeds 1005-1039
    shared = np.arange(5.0, 40.0)
    assert difference.cvar_rs3 == pytest.approx(_cvar_of(200.0 + shared))
    assert difference.cvar_baseline == pytest.approx(_cvar_of(210.0 + shared))
    # The baseline is 10 worse on every shared seed: the paired intervals are exact.
    assert difference.cvar_difference == pytest.approx(-10.0)
    assert difference.cvar_difference_ci == pytest.approx((-10.0, -10.0))
    assert difference.mean_difference_ci == pytest.approx((-10.0, -10.0))
    assert baseline_difference("cartpole", 1.0, rs3, {5: 1.0}, "SDPG") is None


def _cvar_of(costs: np.ndarray) -> float:
    """CVaR(0.9) of 35 costs: the worst 3.5, the fourth worst at half weight."""
    worst = np.sort(costs)[::-1]
    return float((worst[:3].sum() + 0.5 * worst[3]) / 3.5)
