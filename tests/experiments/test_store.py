"""The result store survives damaged records and kills at every stage of a write."""

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from rs3kit import __version__
from rs3kit.exceptions import StoreWarning
from rs3kit.experiments.report import write_report
from rs3kit.experiments.sweep import (
    EpisodeTask,
    ResultStore,
    bootstrap_interval,
    run_sweep,
    table1_tasks,
)

TASKS = table1_tasks(2, cells=[("pendulum", 1.0)])


def _result(task: EpisodeTask) -> dict:
    """What run_task returns, without running an episode."""
    return {
        "system": task.system,
        "noise": task.noise,
        "method": task.method,
        "seed": task.seed,
        "key": task.key,
        "cost": 100.0 + task.seed % 7,
        "final_state": [0.0, 0.0],
        "seconds": 0.0,
    }


class Counting:
    """A task runner that counts which tasks ran."""

    def __init__(self) -> None:
        self.ran: list[str] = []

    def __call__(self, task: EpisodeTask) -> dict:
        self.ran.append(task.key)
        return _result(task)


class Inline:
    """An executor that runs each task at once, in this process."""

    def submit(self, function, task):
        from concurrent.futures import Future

        future: Future = Future()
        future.set_result(function(task))
        return future


def _stored(tmp_path: Path) -> ResultStore:
    store = ResultStore(tmp_path / "sweep", {"sweep": "test"})
    for task in TASKS:
        store.record(task.key, _result(task))
    return store


def _damage(store: ResultStore, task: EpisodeTask, kind: str) -> None:
    path = store.directory / "done" / f"{task.key}.json"
    good = json.loads(path.read_text())
    if kind == "truncated":
        path.write_text(path.read_text()[:40])
    elif kind == "empty":
        path.write_text("")
    elif kind == "binary":
        path.write_bytes(b"\xff\xfe\x00garbage")
    elif kind == "a list":
        path.write_text("[1, 2, 3]")
    elif kind == "foreign":
        path.write_text(json.dumps({"name": "someone else's file", "cost": 1.0}))
    elif kind == "wrong version":
        path.write_text(json.dumps({**good, "version": "0.0.1"}))
    elif kind == "another task":
        other = TASKS[-1] if task != TASKS[-1] else TASKS[0]
        path.write_text(json.dumps({**good, **_result(other)}))
    elif kind == "bad cost":
        path.write_text(json.dumps({**good, "cost": "cheap"}))
    elif kind == "unknown system":
        path.write_text(json.dumps({**good, "system": "pendulm"}))
    else:
        raise AssertionError(kind)


KINDS = [
    "truncated",
    "empty",
    "binary",
    "a list",
    "foreign",
    "wrong version",
    "another task",
    "bad cost",
    "unknown system",
]


@pytest.mark.parametrize("kind", KINDS)
def test_an_unusable_record_is_quarantined_and_rerun(tmp_path, kind) -> None:
    store = _stored(tmp_path)
    victim = TASKS[1]
    damaged = store.directory / "done" / f"{victim.key}.json"
    _damage(store, victim, kind)
    content = damaged.read_bytes()
    valid = {path.name: path.read_bytes() for path in (store.directory / "done").glob("*.json")}
    del valid[damaged.name]
    with pytest.warns(StoreWarning, match=f"{victim.key}.json .*moved to .*quarantine"):
        keys = store.done_keys()
    assert keys == {task.key for task in TASKS} - {victim.key}
    assert (store.directory / "quarantine" / damaged.name).read_bytes() == content
    # Nothing valid was lost or touched, and only the victim runs again.
    for name, data in valid.items():
        assert (store.directory / "done" / name).read_bytes() == data
    runner = Counting()
    summary = run_sweep(TASKS, store, executor=Inline(), function=runner)
    assert runner.ran == [victim.key]
    assert (summary.skipped, summary.completed) == (len(TASKS) - 1, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert store.done_keys() == {task.key for task in TASKS}


def test_results_and_the_report_skip_and_count_unusable_records(tmp_path) -> None:
    store = _stored(tmp_path)
    _damage(store, TASKS[0], "truncated")
    _damage(store, TASKS[2], "wrong version")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # reading moves nothing and warns nothing
        results = store.results()
        unusable = store.unusable()
        report = write_report(store.directory).read_text()
    assert len(results) == len(TASKS) - 2
    assert sorted(path.stem for path, _ in unusable) == sorted([TASKS[0].key, TASKS[2].key])
    assert any("does not parse" in why for _, why in unusable)
    assert any(f"not {__version__}" in why for _, why in unusable)
    assert "2 unusable records skipped" in report
    assert len(list((store.directory / "done").glob("*.json"))) == len(TASKS)


def test_a_second_quarantine_of_the_same_name_keeps_both(tmp_path) -> None:
    store = _stored(tmp_path)
    for text in ("{", "[]"):
        (store.directory / "done" / f"{TASKS[0].key}.json").write_text(text)
        with pytest.warns(StoreWarning):
            store.done_keys()
    kept = sorted(path.read_text() for path in (store.directory / "quarantine").iterdir())
    assert kept == ["[]", "{"]


def test_unreadable_failure_records_are_skipped(tmp_path) -> None:
    store = _stored(tmp_path)
    (store.directory / "failed" / "x.json").write_text("{trunc")
    store.fail("y", TASKS[0], "boom", 3)
    assert [record["error"] for record in store.failures()] == ["boom"]


_WRITER = """
import json, os, sys
from pathlib import Path
from rs3kit.experiments.sweep import EpisodeTask, ResultStore
stage, folder = sys.argv[1], sys.argv[2]
task = EpisodeTask("pendulum", 1.0, "RS3", 1000)
store = ResultStore(folder)
store.fail(task.key, task, "an earlier failure", 3)
real_fsync, real_replace = os.fsync, os.replace
def die(*args, **kwargs):
    os._exit(9)
if stage == "opened":  # the temporary file exists, nothing written
    json.dumps = die
elif stage == "partial":  # half of the record written, never flushed whole
    os.fsync = lambda fd: (os.ftruncate(fd, 25), die())
elif stage == "flushed":  # the whole record on disk under its temporary name
    os.fsync = lambda fd: (real_fsync(fd), die())
elif stage == "renamed":  # in place, the failure record not yet cleared
    Path.unlink = die
result = {"system": "pendulum", "noise": 1.0, "method": "RS3", "seed": 1000,
          "key": task.key, "cost": 170.0, "final_state": [0.0, 0.0], "seconds": 1.0}
store.record(task.key, result)
"""


@pytest.mark.parametrize("stage", ["opened", "partial", "flushed", "renamed"])
def test_a_kill_at_any_stage_of_a_write_leaves_a_usable_store(tmp_path, stage) -> None:
    folder = tmp_path / "sweep"
    done = subprocess.run([sys.executable, "-c", _WRITER, stage, str(folder)], check=False)
    assert done.returncode == 9  # it really died there
    store = ResultStore(folder)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no record is half written: none to quarantine
        keys = store.done_keys()
    task = EpisodeTask("pendulum", 1.0, "RS3", 1000)
    if stage == "renamed":
        assert keys == {task.key}
        assert store.results()[0]["cost"] == 170.0
        assert store.failures() == []  # the stale failure does not count
    else:
        assert keys == set()
        assert [record["error"] for record in store.failures()] == ["an earlier failure"]
    # The sweep resumes: the task runs again unless its result was in place.
    runner = Counting()
    run_sweep([task], store, executor=Inline(), function=runner)
    assert runner.ran == ([] if stage == "renamed" else [task.key])
    assert store.done_keys() == {task.key}


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        (("pendulm", 1.0, "RS3", 1), "system must be one of"),
        (("cartpole", 1.0, "PPO", 1), "method must be one of"),
        (("pendulum", -1.0, "RS3", 1), "noise"),
        (("pendulum", float("nan"), "RS3", 1), "noise"),
        (("pendulum", 1.0, "RS3", -1), "seed"),
    ],
)
def test_episode_tasks_check_their_fields(fields, match) -> None:
    with pytest.raises(ValueError, match=match):
        EpisodeTask(*fields)


def test_sweep_helpers_reject_empty_or_negative_sizes() -> None:
    with pytest.raises(ValueError, match="episodes must be >= 1"):
        table1_tasks(0)
    with pytest.raises(ValueError, match="episodes must be >= 1"):
        table1_tasks(-3)
    with pytest.raises(TypeError, match="seed must be an integer"):
        table1_tasks(1, seed=1.5)
    with pytest.raises(ValueError, match=r"non-empty \(E,\) or \(E, k\)"):
        bootstrap_interval(np.array([]), np.mean)
    with pytest.raises(ValueError, match="level"):
        bootstrap_interval(np.ones(3), np.mean, level=1.0)
