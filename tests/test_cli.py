"""The ``rs3kit`` command."""

import json
import subprocess
import sys
import tomllib

import pytest

from rs3kit import __version__
from rs3kit.cli import main


def test_demo_prints_both_answers_next_to_the_grid(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    rows = {
        line.split()[0]: line.split()
        for line in out.splitlines()
        if line.startswith(("CVaR", "Expectation"))
    }
    cvar_answer, cvar_grid = float(rows["CVaR(gamma=0.9)"][1]), float(rows["CVaR(gamma=0.9)"][2])
    mean_answer, mean_grid = float(rows["Expectation()"][1]), float(rows["Expectation()"][2])
    assert abs(cvar_answer - cvar_grid) < 0.02
    assert abs(mean_answer - mean_grid) < 0.02
    assert cvar_answer - mean_answer > 0.5


def test_version_and_usage_errors(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert __version__ in capsys.readouterr().out
    with pytest.raises(SystemExit) as exit_info:
        main([])
    assert exit_info.value.code == 2


def test_module_entry_point() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "rs3kit", "--version"], capture_output=True, text=True, check=True
    )
    assert done.stdout.strip() == f"rs3kit {__version__}"


def test_run_end_to_end_on_a_tiny_budget(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    out = tmp_path / "out"
    assert (
        main(
            [
                "run",
                "pendulum",
                "--episodes",
                "2",
                "--steps",
                "15",
                "--noise",
                "0.5",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "system",
        "noise",
        "gamma",
        "episodes",
        "costs",
        "mean",
        "VaR",
        "CVaR",
        "wall_time_s",
        "upright",
        "config",
    ):
        assert key in summary
    assert summary["system"] == "pendulum"
    assert summary["episodes"] == 2
    assert len(summary["costs"]) == 2
    assert summary["config"] == "config.toml"
    for figure in ("trajectories.png", "costs.png", "success.png"):
        assert (out / figure).stat().st_size > 1000
    assert (out / "episode_001.npz").exists()
    printed = capsys.readouterr().out
    assert "CVaR 0.9" in printed
    assert printed.splitlines()[-1] == (
        f"wrote {out}: summary.json, config.toml, 2 episodes (episode_000.npz, "
        "episode_001.npz), figures trajectories.png, costs.png, success.png"
    )


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "--noise", "-1"],
        ["run", "bogus"],
        ["run", "--episodes", "0"],
        ["run", "--risk", "median"],
        ["fly"],
    ],
)
def test_bad_arguments_give_one_line_and_exit_code_2(
    argv, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1
    assert error.startswith("rs3kit")


def test_table1_layout_and_paper_rows() -> None:
    from rs3kit.experiments import PAPER_TABLE1, Table1Row, format_table1

    rows = [
        Table1Row("pendulum", 1.0, "RS3", 173.0, 176.0, 177.0, 10),
        Table1Row("pendulum", 1.0, "RS3 (paper)", *PAPER_TABLE1["pendulum"]["RS3"][1.0], 0),
    ]
    table = format_table1(rows).splitlines()
    assert "pend 1.0" in table[0]
    assert any(line.startswith("RS3 ") and "173.0" in line for line in table)
    assert any("CVaR" in line and "177.6" in line for line in table)  # the paper's CVaR at s = 1


def _one_line_error(capsys: pytest.CaptureFixture[str], code: int, status: int) -> str:
    """The single stderr line of a failed command (and no traceback)."""
    captured = capsys.readouterr()
    assert code == status
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("rs3kit"), lines[0]
    assert "Traceback" not in captured.err
    return lines[0]


def _exit_code(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as stop:  # argparse's usage errors, sys.exit("message")
        return stop.code if isinstance(stop.code, int) else 1


@pytest.mark.parametrize(
    ("argv", "status", "match"),
    [
        (["demo", "--gamma", "1.5"], 2, "--gamma: must be a risk level in [0, 1)"),
        (["demo", "--gamma", "nan"], 2, "--gamma"),
        (["run", "--episodes", "0"], 2, "--episodes"),
        (["run", "--noise", "-1"], 2, "--noise"),
        (["reproduce", "table1", "--scheduler", "localhost"], 2, "--scheduler"),
        (["reproduce", "belief"], 2, "NAME"),
        (["reproduce", "table1", "extra"], 2, "takes no NAME"),
        (["reproduce", "risk", "extra"], 2, "reproduce risk TASK needs one of field, track"),
        (["reproduce", "risk", "field", "--settings", "hand"], 2, "--settings, --noise-model"),
        (["run", "--settings", "hnad"], 2, "'hnad' is neither packaged settings"),
        (["run", "--noise-model", "after"], 2, "--noise-model: invalid choice: 'after'"),
        (["run", "--policy", "neural"], 2, "--policy: invalid choice"),
        (["reproduce", "belief", "all", "--settings", "hand"], 2, "options of reproduce table1"),
        (["reproduce", "belief", "all", "--noise-model", "clipped"], 2, "options of reproduce"),
        (["tune", "pendulum", "--noise", "1"], 2, "--storage"),
        (["tune", "pendulum", "--noise", "1", "--storage", "x.db"], 2, "sqlite:///FILE"),
        (
            ["tune", "--report", "--export", "f.toml", "--storage", "sqlite:///t.db"],
            2,
            "not allowed",
        ),
        (
            ["tune", "pendulum", "--noise", "1", "--minutes", "0", "--storage", "sqlite:///t.db"],
            2,
            "--minutes",
        ),
    ],
)
def test_usage_errors_are_one_line_with_status_2(capsys, argv, status, match) -> None:
    assert match in _one_line_error(capsys, _exit_code(argv), status)


def test_run_takes_the_policy_settings_and_noise_model(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    argv = ["run", "--episodes", "1", "--steps", "3", "--no-figures", "--out", str(out)]
    argv += ["--policy", "linear_feedback", "--settings", "hand", "--noise-model", "unclipped"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "noise s = 1 (unclipped), 1 episode of 3 steps" in printed
    assert "linear-feedback policy, settings hand" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"] == "hand"
    assert summary["policy"] == "linear_feedback"
    config = tomllib.loads((out / "config.toml").read_text())
    assert config["controller"]["policy"] == "linear_feedback"
    assert config["task"]["noise_model"] == "unclipped"
    assert config["controller"]["gain_variance"] == 0.1  # the hand feedback cell


def test_report_on_a_file_or_an_empty_folder_is_one_line(tmp_path, capsys) -> None:
    file = tmp_path / "table1.json"
    file.write_text("[]")
    assert "is not a folder" in _one_line_error(capsys, _exit_code(["report", str(file)]), 2)
    assert "no stored results" in _one_line_error(capsys, _exit_code(["report", str(tmp_path)]), 2)
    assert not (tmp_path / "done").exists()  # reading a folder creates nothing in it


def test_an_unwritable_output_folder_fails_before_any_work(tmp_path, capsys) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    for argv in (
        ["run", "--out", str(blocker / "out")],
        ["reproduce", "table1", "--out", str(blocker / "out")],
        ["reproduce", "belief", "all", "--out", str(blocker / "out")],
    ):
        line = _one_line_error(capsys, _exit_code(argv), 2)  # a usage error: nothing ran
        assert "cannot write to the output folder" in line


def test_run_refuses_an_earlier_run_unless_overwrite(tmp_path, capsys) -> None:
    out = tmp_path / "out"
    tiny = ["run", "--steps", "3", "--no-figures", "--out", str(out)]
    assert main([*tiny, "--episodes", "2"]) == 0
    capsys.readouterr()
    assert "--overwrite" in _one_line_error(capsys, _exit_code([*tiny, "--episodes", "1"]), 2)
    assert len(list(out.glob("episode_*.npz"))) == 2  # nothing touched
    (out / "notes.txt").write_text("mine")
    assert main([*tiny, "--episodes", "1", "--overwrite"]) == 0
    assert [path.name for path in out.glob("episode_*.npz")] == ["episode_000.npz"]
    assert (out / "notes.txt").read_text() == "mine"  # only the run's own files go


def test_dask_errors_are_one_line(tmp_path, capsys, monkeypatch) -> None:
    distributed = pytest.importorskip("distributed")

    monkeypatch.setitem(sys.modules, "distributed", None)  # not installed
    argv = ["reproduce", "table1", "--episodes", "1", "--out", str(tmp_path)]
    line = _one_line_error(capsys, _exit_code([*argv, "--workers", "2"]), 1)
    assert "pip install 'rs3kit[dask]'" in line
    monkeypatch.setitem(sys.modules, "distributed", distributed)

    def refuse(*args, **kwargs):
        raise OSError("Timed out trying to connect to tcp://10.9.9.9:8786 after 10 s")

    monkeypatch.setattr(distributed, "Client", refuse)
    line = _one_line_error(capsys, _exit_code([*argv, "--scheduler", "tcp://10.9.9.9:8786"]), 1)
    assert "cannot connect to the Dask scheduler tcp://10.9.9.9:8786" in line


def test_debug_shows_the_traceback_and_bugs_say_so(tmp_path, capsys, monkeypatch) -> None:
    file = tmp_path / "file"
    file.write_text("")
    from rs3kit.cli._common import UsageError

    with pytest.raises(UsageError, match="is not a folder"):
        main(["--debug", "report", str(file)])
    import rs3kit.cli as cli

    def broken(args):
        raise RuntimeError("boom")

    monkeypatch.setattr(cli, "_demo", broken)
    line = _one_line_error(capsys, main(["demo"]), 1)
    assert line == "rs3kit: error: boom (RuntimeError; rerun with --debug for the traceback)"

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_demo", interrupted)
    assert _one_line_error(capsys, main(["demo"]), 130) == "rs3kit: interrupted"
