"""Pareto fronts: the points of both families, the reading of RS3 against the risk-neutral front."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from rs3kit.cli import main
from rs3kit.experiments.risk_front import (
    FRONT_GAMMAS,
    FRONT_LEVELS,
    FRONT_WEIGHTS,
    front_comparison,
    front_points,
)
from rs3kit.experiments.risk_tasks import RISK_TASKS, risk_controller


def test_both_families_sweep_their_settings_at_the_tasks_budget() -> None:
    task = RISK_TASKS["field"]
    points = front_points(task)
    neutral = [p for p in points if p.family == "risk-neutral"]
    rs3 = [p for p in points if p.family == "RS3"]
    assert len(neutral) == len(FRONT_WEIGHTS) >= 5
    assert len(rs3) == len(FRONT_GAMMAS) * len(FRONT_LEVELS)
    assert len({p.label for p in points}) == len(points)
    weights = sorted(p.controller_task.penalty_weight for p in neutral)
    assert weights == sorted(f * task.penalty_weight for f in FRONT_WEIGHTS)
    for point in neutral:
        controller = risk_controller(point.controller_task, point.method)
        assert controller.cost.weight == point.controller_task.penalty_weight
        assert type(controller.risk).__name__ == "Expectation"
    settings = set()
    for point in rs3:
        controller = risk_controller(point.controller_task, point.method)
        level = None if controller.constraint is None else controller.constraint.level
        settings.add((controller.risk.gamma, level))
        assert controller.cost.weight == task.penalty_weight
    assert settings == {(g, c) for g in FRONT_GAMMAS for c in FRONT_LEVELS}


def _point(family: str, label: str, mean: float, rate: float, half: float) -> dict:
    return {
        "family": family,
        "label": label,
        "mean": mean,
        "mean_ci": [mean - 1.0, mean + 1.0],
        "violation_rate": rate,
        "violation_rate_ci": [rate - half, rate + half],
    }


def test_the_comparison_reads_each_rs3_point_against_the_interpolated_front() -> None:
    points = [
        _point("risk-neutral", "w1", 100.0, 0.40, 0.05),
        _point("risk-neutral", "w2", 110.0, 0.20, 0.05),
        _point("risk-neutral", "w3", 120.0, 0.10, 0.05),
        _point("risk-neutral", "w4", 130.0, 0.15, 0.05),  # dominated: not on the front
        _point("RS3", "below", 105.0, 0.10, 0.05),  # the front: 0.30 [0.25, 0.35]
        _point("RS3", "on", 115.0, 0.18, 0.05),  # the front: 0.15 [0.10, 0.20]
        _point("RS3", "above", 110.0, 0.40, 0.05),  # the front: 0.20 [0.15, 0.25]
        _point("RS3", "far", 150.0, 0.0, 0.01),
    ]
    rows = {r["label"]: r for r in front_comparison(points)}
    assert rows["below"]["neutral_rate"] == pytest.approx(0.30)
    assert rows["below"]["neutral_rate_ci"] == pytest.approx([0.25, 0.35])
    assert rows["on"]["neutral_rate"] == pytest.approx(0.15)
    assert [rows[k]["verdict"] for k in ("below", "on", "above", "far")] == [
        "below",
        "on",
        "above",
        "unmatched",
    ]
    assert rows["far"]["neutral_rate"] is None
    with pytest.raises(ValueError, match="no risk-neutral points"):
        front_comparison([p for p in points if p["family"] == "RS3"])


def test_the_command_writes_the_front(tmp_path, capsys, monkeypatch) -> None:
    import rs3kit.experiments.risk_front as risk_front
    import rs3kit.experiments.risk_tasks as risk_tasks

    tiny = replace(
        risk_tasks.RISK_TASKS["field"],
        steps=6,
        horizon=4,
        n_samples=20,
        n_scenarios=4,
        first_iterations=2,
        recommended_scenarios=8,
        n_particles=50,
    )
    monkeypatch.setitem(risk_tasks.RISK_TASKS, "field", tiny)
    monkeypatch.setattr(risk_front, "FRONT_WEIGHTS", (0.5, 1.0))
    monkeypatch.setattr(risk_front, "FRONT_GAMMAS", (0.9,))
    monkeypatch.setattr(risk_front, "FRONT_LEVELS", (None, 0.9))
    argv = ["reproduce", "risk", "field", "--front", "--episodes", "2", "--workers", "1"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "MPPI-A w=0.5x" in printed
    assert "RS3 g=0.9 c=0.9" in printed
    folder = tmp_path / "risk" / "field"
    document = json.loads((folder / "front.json").read_text())
    assert [p["label"] for p in document["points"]] == [
        "MPPI-A w=0.5x",
        "MPPI-A w=1x",
        "RS3 g=0.9 no c",
        "RS3 g=0.9 c=0.9",
    ]
    assert [p["settings"]["constraint_level"] for p in document["points"]] == [
        None,
        None,
        None,
        0.9,
    ]
    assert len(document["comparison"]) == 2
    assert (folder / "front.png").stat().st_size > 10_000
    # Resumed: a second run reads the stored points and writes the same numbers.
    assert main([*argv, "--out", str(tmp_path)]) == 2  # the outputs exist: refused
    assert main([*argv, "--out", str(tmp_path), "--overwrite"]) == 0
    again = json.loads((folder / "front.json").read_text())
    assert np.allclose(
        [p["mean"] for p in again["points"]], [p["mean"] for p in document["points"]]
    )


def test_front_needs_a_task(capsys) -> None:
    assert main(["reproduce", "table1", "--front", "--quick"]) == 2
    assert "--front needs a risk task" in capsys.readouterr().err
