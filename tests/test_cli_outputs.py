"""What ``rs3kit`` commands write: configurations, output folders, progress, what they print."""

import json
import os
import subprocess
import sys
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np

from rs3kit.cli import main
from tests.test_cli import _exit_code, _one_line_error

TINY = ["--steps", "4", "--episodes", "2", "--no-figures"]


def _costs(folder: Path) -> list[float]:
    return json.loads((folder / "summary.json").read_text())["costs"]


def test_run_config_repeats_the_run_bit_for_bit(tmp_path, capsys) -> None:
    first = tmp_path / "first"
    argv = ["run", "cartpole", "--noise", "0.7", "--seed", "7", "--horizon", "6"]
    argv += ["--samples", "32", "--scenarios", "3", "--iterations", "2", "--gamma", "0.8"]
    assert main([*argv, *TINY, "--out", str(first)]) == 0
    config = tomllib.loads((first / "config.toml").read_text())
    assert config["run"] == {"episodes": 2, "seed": 7, "risk": "cvar", "settings": "tuned"}
    assert config["task"]["system"] == "cartpole"
    assert config["task"]["noise"] == 0.7
    assert config["task"]["gamma"] == 0.8
    assert config["task"]["steps"] == 4
    controller = config["controller"]
    assert (controller["horizon"], controller["n_samples"]) == (6, 32)
    assert (controller["n_scenarios"], controller["n_iterations"]) == (3, 2)
    again = tmp_path / "again"
    assert main(["run", "--config", str(first / "config.toml"), "--out", str(again)]) == 0
    assert _costs(again) == _costs(first)  # JSON floats: bit for bit
    for index in range(2):
        a = np.load(first / f"episode_{index:03d}.npz")
        b = np.load(again / f"episode_{index:03d}.npz")
        np.testing.assert_array_equal(a["states"], b["states"])
    assert (again / "config.toml").read_text() == (first / "config.toml").read_text()
    # An option beside --config overrides the file's value, and the new file says so.
    more = tmp_path / "more"
    assert (
        main(["run", "--config", str(first / "config.toml"), "--episodes", "3", "--out", str(more)])
        == 0
    )
    assert _costs(more)[:2] == _costs(first)
    assert tomllib.loads((more / "config.toml").read_text())["run"]["episodes"] == 3
    capsys.readouterr()


def test_run_config_is_refused_beside_options_that_pick_a_cell(tmp_path, capsys) -> None:
    folder = tmp_path / "run"
    assert main(["run", *TINY, "--out", str(folder)]) == 0
    capsys.readouterr()
    config = str(folder / "config.toml")
    for extra, named in ((["cartpole"], "SYSTEM"), (["--settings", "hand"], "--settings")):
        line = _one_line_error(capsys, _exit_code(["run", *extra, "--config", config]), 2)
        assert named in line
        assert "--config" in line
    line = _one_line_error(capsys, _exit_code(["run", "--config", str(tmp_path / "no.toml")]), 2)
    assert "does not exist" in line
    broken = tmp_path / "broken.toml"
    text = (folder / "config.toml").read_text()
    broken.write_text(text.replace("\nn_samples =", "\nn_sample ="))
    line = _one_line_error(capsys, _exit_code(["run", "--config", str(broken)]), 2)
    assert "[controller] has unknown keys ['n_sample']" in line


def test_each_command_has_its_own_default_folder_and_a_used_one_is_refused(
    tmp_path, capsys, monkeypatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--noise", "0.5", *TINY]) == 0
    folder = Path("rs3kit-output/run-pendulum-s0.5")
    assert len(list(folder.glob("episode_*.npz"))) == 2
    assert capsys.readouterr().out.splitlines()[-1].startswith(f"wrote {folder}: summary.json")
    line = _one_line_error(capsys, _exit_code(["run", "--noise", "0.5", *TINY]), 2)
    assert str(folder) in line
    assert "--overwrite" in line
    assert main(["run", "--noise", "0.5", "--risk", "mean", *TINY]) == 0
    assert Path("rs3kit-output/run-pendulum-s0.5-mean/summary.json").is_file()
    capsys.readouterr()


def test_a_sweep_folder_holding_other_files_is_refused(tmp_path, capsys) -> None:
    folder = tmp_path / "table1" / "tuned-unclipped"
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text("{}")
    argv = ["reproduce", "table1", "--episodes", "1", "--out", str(tmp_path)]
    line = _one_line_error(capsys, _exit_code(argv), 2)
    assert "not a sweep's (summary.json)" in line
    assert "--overwrite" in line


def test_report_finds_the_sweeps_under_a_folder(tmp_path, capsys) -> None:
    from rs3kit.experiments import EpisodeTask, ResultStore

    for name in ("table1/hand-clipped", "risk/tuned-unclipped"):
        store = ResultStore(tmp_path / name, {"sweep": name})
        task = EpisodeTask("pendulum", 1.0, "RS3", 1000)
        result = {**task.__dict__, "cost": 170.0, "key": task.key, "final_state": [0.0, 0.0]}
        store.record(task.key, result)
    assert main(["report", str(tmp_path)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed == [
        f"wrote {tmp_path / 'risk/tuned-unclipped/report.md'}",
        f"wrote {tmp_path / 'table1/hand-clipped/report.md'}",
    ]


def test_progress_is_a_line_when_the_output_is_piped(tmp_path) -> None:
    command = [sys.executable, "-m", "rs3kit", "run", *TINY, "--out", str(tmp_path / "run")]
    done = subprocess.run(
        command, capture_output=True, text=True, check=True, env={**os.environ, "COLUMNS": "80"}
    )
    lines = [line for line in done.stderr.splitlines() if line.startswith("episodes:")]
    assert lines[0].startswith("episodes: 1/2 done, ")
    assert "left" in lines[0]
    assert lines[-1].startswith("episodes: 2/2 done, ")
    assert "\r" not in done.stderr  # no bar drawn into the pipe


def test_files_rs3kit_did_not_write_are_never_replaced(tmp_path, capsys) -> None:
    mine = tmp_path / "project"
    mine.mkdir()
    (mine / "config.toml").write_text("my own settings")
    for extra in ([], ["--overwrite"]):
        line = _one_line_error(capsys, _exit_code(["run", *TINY, "--out", str(mine), *extra]), 2)
        assert "did not write" in line
    assert (mine / "config.toml").read_text() == "my own settings"


def test_a_sweep_resumes_only_under_the_same_settings(tmp_path, capsys, monkeypatch) -> None:
    calls = []

    def no_sweep(*args, **kwargs):  # the folder checks come first: stop there
        calls.append(args)
        raise SystemExit(0)

    monkeypatch.setattr("rs3kit.experiments.sweep.run_sweep", no_sweep)
    folder = tmp_path / "table1" / "hand-clipped"
    folder.mkdir(parents=True)
    (folder / "config.json").write_text(
        json.dumps({"sweep": "table1", "settings_sha256": "0" * 64, "noise_model": "clipped"})
    )
    argv = ["reproduce", "table1", "--episodes", "1", "--settings", "hand"]
    argv += ["--noise-model", "clipped", "--out", str(tmp_path)]
    line = _one_line_error(capsys, _exit_code(argv), 2)
    assert "holds the episodes of another sweep (its settings_sha256 differs" in line
    assert not calls
    assert _exit_code([*argv, "--overwrite"]) == 0  # afresh: reaches the sweep
    assert calls
    assert json.loads((folder / "config.json").read_text())["settings_sha256"] != "0" * 64


def test_reproduce_risk_task_writes_its_table_results_and_fans(
    tmp_path, capsys, monkeypatch
) -> None:
    import rs3kit.experiments.risk_tasks as risk_tasks

    tiny = replace(
        risk_tasks.RISK_TASKS["field"],
        steps=10,
        horizon=6,
        n_samples=32,
        n_scenarios=4,
        first_iterations=3,
    )
    monkeypatch.setitem(risk_tasks.RISK_TASKS, "field", tiny)
    argv = [
        "reproduce",
        "risk",
        "field",
        "--episodes",
        "2",
        "--workers",
        "1",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    for method in risk_tasks.RISK_METHODS:
        assert f"field     {method:<7}" in printed
    folder = tmp_path / "risk" / "field"
    document = json.loads((folder / "results.json").read_text())
    assert [m["method"] for m in document["methods"]] == list(risk_tasks.RISK_METHODS)
    assert document["task"]["steps"] == 10
    for key in (
        "violation_rate",
        "success_rate",
        "mean",
        "var",
        "cvar",
        "smoothness",
        "warm_step_ms",
        "cvar_ci",
    ):
        assert key in document["methods"][0]
    assert (folder / "fans.png").stat().st_size > 10_000
    # A second run finds the earlier output and refuses it without --overwrite.
    assert _exit_code(argv) == 2
    assert "--overwrite" in capsys.readouterr().err
    # With --overwrite the stored episodes of the same settings are removed and run again.
    assert main([*argv, "--overwrite"]) == 0
