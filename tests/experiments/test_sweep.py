"""Sweeps: the same costs on any executor, resumption, failures, and reports from the store."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from rs3kit.cli import main
from rs3kit.experiments.report import summarise, write_report
from rs3kit.experiments.sweep import (
    EpisodeTask,
    ResultStore,
    bootstrap_interval,
    run_sweep,
    run_task,
    table1_tasks,
)
from rs3kit.risk import CVaR, VaR

TASKS = table1_tasks(2, cells=[("pendulum", 1.0)])


def _costs(store: ResultStore) -> dict[str, float]:
    return {result["key"]: result["cost"] for result in store.results()}


def test_process_pool_and_dask_cluster_give_identical_costs(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    from rs3kit.experiments.sweep import dask_executor

    pool = ResultStore(tmp_path / "pool")
    assert run_sweep(TASKS, pool).completed == len(TASKS)  # spawned process pool
    dask = ResultStore(tmp_path / "dask")
    with dask_executor(workers=2) as executor:  # a real LocalCluster on loopback
        assert run_sweep(TASKS, dask, executor=executor).completed == len(TASKS)
    assert _costs(pool) == _costs(dask)
    # And the same as running every task here, in order.
    assert _costs(pool) == {task.key: run_task(task)["cost"] for task in TASKS}
    assert len(set(_costs(pool).values())) == len(TASKS)  # distinct episodes


class _Flaky:
    """Fails a chosen task a number of times, counts every call."""

    def __init__(self, failing: str, failures: int) -> None:
        self.failing, self.failures, self.calls = failing, failures, []

    def __call__(self, task: EpisodeTask) -> dict:
        self.calls.append(task.key)
        if task.key == self.failing and self.calls.count(task.key) <= self.failures:
            message = f"injected failure of {task.key}"
            raise RuntimeError(message)
        return run_task(task)


def test_an_interrupted_sweep_resumes_without_recomputing(tmp_path: Path) -> None:
    store = ResultStore(tmp_path / "sweep", {"episodes": 2})
    with ThreadPoolExecutor(1) as executor:
        first = run_sweep(TASKS[:4], store, executor=executor)  # the run is cut short
        assert (first.completed, first.skipped) == (4, 0)
        stamps = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "sweep" / "done").iterdir()}
        counter = _Flaky("", 0)
        second = run_sweep(TASKS, store, executor=executor, function=counter)
    assert (second.completed, second.skipped, second.failed) == (2, 4, 0)
    assert sorted(counter.calls) == sorted(task.key for task in TASKS[4:])
    done = sorted(p.name for p in (tmp_path / "sweep" / "done").iterdir())
    assert done == sorted(f"{task.key}.json" for task in TASKS)  # no duplicates
    for name, stamp in stamps.items():
        assert (tmp_path / "sweep" / "done" / name).stat().st_mtime_ns == stamp
    assert _costs(store) == {task.key: run_task(task)["cost"] for task in TASKS}


def test_failing_tasks_are_retried_then_recorded_and_never_stop_the_others(
    tmp_path: Path,
) -> None:
    store = ResultStore(tmp_path / "sweep")
    target = TASKS[1].key
    with ThreadPoolExecutor(2) as executor:
        recovered = run_sweep(TASKS, store, executor=executor, function=_Flaky(target, 2))
        assert (recovered.completed, recovered.failed) == (len(TASKS), 0)  # 2 retries suffice
    store = ResultStore(tmp_path / "again")
    flaky = _Flaky(target, 99)
    with ThreadPoolExecutor(2) as executor:
        summary = run_sweep(TASKS, store, executor=executor, retries=2, function=flaky)
    assert (summary.completed, summary.failed) == (len(TASKS) - 1, 1)
    assert flaky.calls.count(target) == 3
    (failure,) = store.failures()
    assert failure["attempts"] == 3
    assert "injected failure" in failure["error"]
    # Re-running with a working function finishes only the failed task.
    counter = _Flaky("", 0)
    with ThreadPoolExecutor(1) as executor:
        rerun = run_sweep(TASKS, store, executor=executor, function=counter)
    assert (rerun.completed, rerun.skipped) == (1, len(TASKS) - 1)
    assert counter.calls == [target]
    assert store.failures() == []


def test_the_report_equals_statistics_recomputed_from_the_stored_costs(tmp_path: Path) -> None:
    store = ResultStore(tmp_path / "sweep")
    with ThreadPoolExecutor(1) as executor:
        run_sweep(TASKS, store, executor=executor)
    report = write_report(tmp_path / "sweep")
    rows = json.loads((tmp_path / "sweep" / "report.json").read_text())
    for row in rows:
        files = sorted(
            (tmp_path / "sweep" / "done").glob(
                f"pendulum_1.0_{row['method'].replace(' ', '-')}_*.json"
            )
        )
        costs = np.array([json.loads(f.read_text())["cost"] for f in files])
        assert row["episodes"] == costs.shape[0] == 2
        assert row["mean"] == pytest.approx(costs.mean(), rel=1e-12)
        assert row["var"] == pytest.approx(VaR(0.9)(costs[None])[0], rel=1e-12)
        assert row["cvar"] == pytest.approx(CVaR(0.9)(costs[None])[0], rel=1e-12)
        assert row["mean_ci"][0] <= row["mean"] <= row["mean_ci"][1]
        assert f"{row['cvar']:.1f}" in report.read_text()
    assert len(summarise(store)) == 3
    assert list((tmp_path / "sweep").glob("costs_*.png"))


def test_bootstrap_interval_covers_the_mean_of_a_normal_sample() -> None:
    costs = np.random.default_rng(0).normal(10.0, 1.0, size=400)
    low, high = bootstrap_interval(costs, lambda c: float(c.mean()), level=0.9)
    assert low < 10.0 < high
    assert high - low == pytest.approx(2 * 1.645 / np.sqrt(400), rel=0.15)


def test_report_command_on_an_empty_folder_is_a_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["report", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert error.startswith(f"rs3kit: error: {tmp_path} holds no stored results (done/*.json)")
    assert error.count("\n") == 1


def test_reproduce_table1_and_report_end_to_end(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert (
        main(["reproduce", "table1", "--episodes", "1", "--settings", "hand", "--out", str(out)])
        == 0
    )
    printed = capsys.readouterr().out
    assert "RS3 feedback" in printed
    assert "21 episodes run, 0 already stored, 0 failed" in printed
    folder = out / "table1" / "hand-clipped"
    assert len(list((folder / "done").glob("*.json"))) == 21
    # Running it again finds everything stored.
    assert (
        main(["reproduce", "table1", "--episodes", "1", "--settings", "hand", "--out", str(out)])
        == 0
    )
    assert "0 episodes run, 21 already stored" in capsys.readouterr().out
    (folder / "report.md").unlink()
    assert main(["report", str(folder)]) == 0
    assert "| cartpole | 2.0 | MPPI | 1 |" in (folder / "report.md").read_text()
    # The other noise model is another sweep, in its own folder.
    command = ["reproduce", "table1", "--episodes", "1", "--settings", "hand", "--out", str(out)]
    assert main([*command, "--noise-model", "unclipped"]) == 0
    assert "21 episodes run, 0 already stored" in capsys.readouterr().out
    records = sorted((out / "table1" / "hand-unclipped" / "done").glob("*.json"))
    assert len(records) == 21
    assert json.loads(records[0].read_text())["noise_model"] == "unclipped"


def _crash_once(task: EpisodeTask) -> dict:
    """Kill the worker process the first time a marked task runs (a crash, not a raise)."""
    import os

    marker = Path(os.environ["RS3KIT_TEST_MARKER"])
    if task.seed == 1001 and task.method == "MPPI" and not marker.exists():
        marker.write_text("crashed")
        os._exit(1)
    return {
        "key": task.key,
        "system": task.system,
        "noise": task.noise,
        "method": task.method,
        "seed": task.seed,
        "cost": float(task.seed),
        "final_state": [0.0, 0.0],
    }


def test_a_crashed_worker_is_replaced_and_its_tasks_rerun(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    from rs3kit.experiments import sweep

    # fork: the workers inherit this test module, so _crash_once pickles by reference.
    monkeypatch.setattr(
        sweep,
        "_process_pool",
        lambda workers: ProcessPoolExecutor(2, mp_context=get_context("fork")),
    )
    monkeypatch.setenv("RS3KIT_TEST_MARKER", str(tmp_path / "marker"))
    store = ResultStore(tmp_path / "sweep")
    summary = run_sweep(TASKS, store, function=_crash_once)
    assert (tmp_path / "marker").exists()  # a worker really died
    assert (summary.completed, summary.failed) == (len(TASKS), 0)
    assert sorted(_costs(store)) == sorted(task.key for task in TASKS)


def test_reproduce_risk_compares_rs3_and_mppi_on_the_same_seeds(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    command = ["reproduce", "risk", "--episodes", "2", "--settings", "hand", "--out", str(out)]
    assert main(command) == 0
    printed = capsys.readouterr().out
    assert "Risk sensitivity: RS3 (CVaR 0.9) against MPPI (mean), 2 episodes" in printed
    assert "pend 3.0" in printed
    assert "cart 2.0" in printed
    assert "8 episodes run" in printed
    folder = out / "risk" / "hand-clipped"
    saved = json.loads((folder / "risk.json").read_text())
    assert [(d["system"], d["noise"], d["episodes"]) for d in saved] == [
        ("pendulum", 3.0, 2),
        ("cartpole", 2.0, 2),
    ]
    for d in saved:
        assert d["cvar_difference"] == pytest.approx(d["cvar_rs3"] - d["cvar_baseline"])
    methods = {json.loads(p.read_text())["method"] for p in (folder / "done").glob("*.json")}
    assert methods == {"RS3", "MPPI"}
