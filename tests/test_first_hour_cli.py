"""The first hour at the command line (issue 31): exit codes, partial configurations,
unusable records, foreign episode files, the figures and the warm-step times.

Each test states the behaviour a new user expects and fails on the code
before the fix (see the note of each).
"""

import json
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rs3kit.cli import main
from rs3kit.sim import Trajectory
from tests.test_cli import _exit_code, _one_line_error

TINY = ["--steps", "3", "--episodes", "1", "--no-figures"]
SMALL = ["--samples", "16", "--scenarios", "2", "--iterations", "1", "--horizon", "5"]


# --------------------------------------------------------------------------
# 1. Exit codes: every bad argument or bad input is a usage error, status 2.
# --------------------------------------------------------------------------


@pytest.fixture
def inputs(tmp_path: Path) -> dict[str, str]:
    """Bad inputs: a file, a missing path, an empty folder, a broken settings file."""
    file = tmp_path / "a-file"
    file.write_text("not a folder")
    empty = tmp_path / "empty"
    empty.mkdir()
    broken = tmp_path / "settings.toml"
    broken.write_text('noise_model = "clipped"\n')  # no name, no cells
    return {
        "FILE": str(file),
        "BELOW_FILE": str(file / "out"),
        "MISSING": str(tmp_path / "no" / "such" / "folder"),
        "EMPTY": str(empty),
        "BROKEN": str(broken),
        "NODIR": str(tmp_path / "no-dir" / "tuned.toml"),
        "STORAGE": f"sqlite:///{tmp_path / 'study.db'}",
    }


# (argv with placeholders, what the one line must say). Before the fix each
# of these exited 1 (report, --out, --settings FILE, tune's storage errors).
USAGE_ERRORS = [
    (["report", "MISSING"], "is not a folder (missing"),
    (["report", "FILE"], "is not a folder (a file"),
    (["report", "EMPTY"], "holds no stored results"),
    (["run", *TINY, "--out", "FILE"], "cannot write to the output folder"),
    (["run", *TINY, "--out", "BELOW_FILE"], "is a file, not a folder"),
    (["reproduce", "table1", "--out", "FILE"], "cannot write to the output folder"),
    (["reproduce", "risk", "field", "--out", "FILE"], "cannot write to the output folder"),
    (["reproduce", "belief", "all", "--out", "FILE"], "cannot write to the output folder"),
    (["run", "--settings", "BROKEN"], "argument --settings: "),
    (["reproduce", "table1", "--settings", "BROKEN"], "argument --settings: "),
    (["tune", "--export", "NODIR", "--storage", "STORAGE"], "--export: the folder"),
]


@pytest.mark.parametrize(
    ("argv", "match"), USAGE_ERRORS, ids=[" ".join(a) for a, _ in USAGE_ERRORS]
)
def test_bad_input_exits_2_with_one_line_before_any_work(
    argv, match, inputs, capsys, monkeypatch
) -> None:
    import rs3kit.cli.reproduce as reproduce
    import rs3kit.experiments as experiments

    def ran(*args, **kwargs):
        pytest.fail("the command started its work")

    monkeypatch.setattr(experiments, "run_setup", ran)
    monkeypatch.setattr("rs3kit.experiments.sweep.run_sweep", ran)
    monkeypatch.setattr("rs3kit.experiments.risk_tasks.run_risk_method", ran)
    monkeypatch.setattr("rs3kit.experiments.belief.run_belief", ran)
    monkeypatch.setattr(reproduce, "_sdpg", ran)
    line = _one_line_error(capsys, _exit_code([inputs.get(a, a) for a in argv]), 2)
    assert match in line, line


def test_tune_storage_errors_are_usage_errors(inputs, capsys) -> None:
    pytest.importorskip("optuna")
    storage = inputs["STORAGE"]
    report = ["tune", "--report", "--storage", storage, "--study", "nosuch"]
    assert "holds no study named" in _one_line_error(
        capsys, _exit_code([*report, "--out", inputs["EMPTY"]]), 2
    )
    start = ["tune", "pendulum", "--noise", "1", "--storage", storage, "--start-from", "nosuch"]
    # Before: "'Record does not exist.' (KeyError; rerun with --debug ...)", status 1.
    line = _one_line_error(capsys, _exit_code([*start, "--trials", "1"]), 2)
    assert line == f"rs3kit: error: --start-from: {storage} holds no study named 'nosuch'"


def test_a_failure_while_running_keeps_status_1(tmp_path, capsys, monkeypatch) -> None:
    import rs3kit.experiments as experiments

    def diverged(*args, **kwargs):
        raise ValueError("every risk value is +inf (all candidates diverged)")

    monkeypatch.setattr(experiments, "run_setup", diverged)
    line = _one_line_error(capsys, _exit_code(["run", *TINY, "--out", str(tmp_path)]), 1)
    assert line == "rs3kit: error: every risk value is +inf (all candidates diverged)"


def test_the_help_says_what_each_exit_status_means(capsys) -> None:
    for argv in (["--help"], ["run", "--help"], ["report", "--help"]):
        with pytest.raises(SystemExit):
            main(argv)
        text = " ".join(capsys.readouterr().out.split())
        assert "exit status: 0 done" in text
        assert "2 the command cannot run as given, nothing ran" in text
        assert "1 a failure while running" in text


# --------------------------------------------------------------------------
# 2. A partial configuration file: the rest from its settings cell; a bad
#    value named by table, key and value.
# --------------------------------------------------------------------------


def _from_the_command_line(argv: list[str]):
    """The RunConfig `rs3kit run ARGV` (without --config) would run."""
    from rs3kit.cli import _parser
    from rs3kit.cli.run import run_config

    return run_config(_parser().parse_args(["run", *argv]))


def test_a_partial_file_is_the_cell_it_names_with_its_values(tmp_path) -> None:
    from rs3kit.experiments import load_run_config

    path = tmp_path / "mine.toml"
    path.write_text(
        '[run]\nepisodes = 3\nsettings = "hand"\n'
        '[task]\nsystem = "cartpole"\nnoise = 2.0\ngamma = 0.8\n'
        "[controller]\nn_samples = 64\nhorizon = 7\n"
    )
    # Before: "mine.toml: [run] lacks ['seed', 'risk']".
    config = load_run_config(path)
    expected = _from_the_command_line(
        [
            *("cartpole", "--settings", "hand", "--noise", "2", "--episodes", "3"),
            *("--gamma", "0.8", "--samples", "64", "--horizon", "7"),
        ]
    )
    assert config == expected
    assert (config.seed, config.risk) == (1000, "cvar")  # RunConfig's defaults
    # Nothing named: the default cell, as `rs3kit run` alone.
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    assert load_run_config(empty) == _from_the_command_line([])


def test_a_partial_step_size_keeps_the_cells_schedule_kind() -> None:
    from rs3kit.experiments import load_settings, read_run_config
    from rs3kit.experiments.config import _schedule_table

    cell = load_settings("hand").setup("pendulum", 1.0).controller.step_size
    table = _schedule_table(cell)
    key = next(k for k in table if k != "schedule")
    text = f'[run]\nsettings = "hand"\n[controller.step_size]\n{key} = 0.123\n'
    schedule = read_run_config(text).setup.controller.step_size
    assert schedule == type(cell)(
        **{k: v for k, v in table.items() if k != "schedule"} | {key: 0.123}
    )


def test_a_complete_file_needs_no_settings_file_and_keeps_none_values(tmp_path) -> None:
    from rs3kit.experiments import RunConfig, load_settings, read_run_config, run_config_toml

    setup = load_settings("hand").setup("pendulum", 1.0)
    controller = replace(setup.controller, first_iterations=None)
    config = RunConfig(replace(setup, controller=controller), settings=str(tmp_path / "gone.toml"))
    text = run_config_toml(config)
    assert "first_iterations" not in tomllib.loads(text)["controller"]  # None: left out
    assert read_run_config(text) == config  # read as written, the settings file not needed


@pytest.mark.parametrize(
    ("text", "line"),
    [
        ("[task]\ngamma = 1.5\n", "[task] gamma = 1.5: gamma must be finite and in [0.0, 1.0)"),
        ('[run]\nepisodes = "ten"\n', '[run] episodes = "ten": episodes must be an integer'),
        ('[run]\nrisk = "median"\n', '[run] risk = "median": risk must be one of'),
        ("[controller]\nn_samples = 0\n", "[controller] n_samples = 0: n_samples must be >= 1"),
        ("[task]\nx0 = [1.0]\n", "[task] x0 = [1.0]: x0 must be 2 finite numbers"),
        ('[run]\nsettings = "nosuch"\n', "[run] settings = \"nosuch\": settings 'nosuch' are"),
        ("[run]\nsettings = 5\n", "[run] settings = 5: settings must be a string"),
        ('[task]\nsystem = "acrobot"\n', '[task] system = "acrobot": '),
    ],
)
def test_a_bad_value_is_named_by_table_key_and_value(tmp_path, capsys, text, line) -> None:
    path = tmp_path / "mine.toml"
    path.write_text(text)
    error = _one_line_error(capsys, _exit_code(["run", "--config", str(path)]), 2)
    assert error.startswith(f"rs3kit: error: {path}: {line}"), error


def test_a_bad_value_of_a_complete_file_is_named_too() -> None:
    from rs3kit.experiments import RunConfig, load_settings, read_run_config, run_config_toml

    text = run_config_toml(RunConfig(load_settings("hand").setup("pendulum", 1.0)))
    assert "gamma = 0.9\n" in text
    with pytest.raises(ValueError, match=r"^my.toml: \[task\] gamma = -0.5: gamma must be"):
        read_run_config(text.replace("gamma = 0.9\n", "gamma = -0.5\n"), origin="my.toml")


def test_a_partial_file_runs_and_its_config_repeats_the_run(tmp_path, capsys) -> None:
    path = tmp_path / "mine.toml"
    path.write_text(
        "[run]\nepisodes = 1\nseed = 4\n[task]\nsteps = 3\n"
        "[controller]\nn_samples = 16\nn_scenarios = 2\nn_iterations = 1\nhorizon = 5\n"
    )
    first, again = tmp_path / "first", tmp_path / "again"
    assert main(["run", "--config", str(path), "--no-figures", "--out", str(first)]) == 0
    written = tomllib.loads((first / "config.toml").read_text())
    assert written["run"] == {"episodes": 1, "seed": 4, "risk": "cvar", "settings": "tuned"}
    assert written["controller"]["n_samples"] == 16
    assert "kappa" in written["controller"]  # every value, from the cell
    config = str(first / "config.toml")
    assert main(["run", "--config", config, "--no-figures", "--out", str(again)]) == 0
    costs = [json.loads((f / "summary.json").read_text())["costs"] for f in (first, again)]
    assert costs[0] == costs[1]
    capsys.readouterr()


# --------------------------------------------------------------------------
# 3. rs3kit report on a store with unusable records: a warning on stderr.
# --------------------------------------------------------------------------


def _store(tmp_path: Path) -> Path:
    from rs3kit.experiments.sweep import ResultStore, table1_tasks

    store = ResultStore(tmp_path / "sweep", {"sweep": "test"})
    for task in table1_tasks(3, cells=[("pendulum", 1.0)]):
        record = {
            "system": task.system,
            "noise": task.noise,
            "method": task.method,
            "seed": task.seed,
            "key": task.key,
            "cost": 100.0 + task.seed % 7,
            "final_state": [0.0, 0.0],
            "seconds": 0.0,
        }
        store.record(task.key, record)
    return store.directory


def test_report_warns_of_unusable_records_and_still_exits_0(tmp_path, capsys) -> None:
    folder = _store(tmp_path)
    records = sorted((folder / "done").glob("*.json"))
    truncated, foreign = records[0], records[1]
    truncated.write_text(truncated.read_text()[:30])
    foreign.write_text(json.dumps({"name": "someone else's file"}))
    assert main(["report", str(folder)]) == 0
    captured = capsys.readouterr()
    assert captured.out.strip() == f"wrote {folder / 'report.md'}"
    lines = captured.err.strip().splitlines()
    # Before: nothing on stderr, the count only inside report.md.
    assert len(lines) == 1, captured.err
    names = ", ".join(sorted([truncated.name, foreign.name]))
    assert lines[0].startswith(
        f"rs3kit: warning: {folder}: 2 unusable records in done/ left out of the report ({names}; "
    )
    assert "2 unusable records skipped" in (folder / "report.md").read_text()
    # A store without such records: silent.
    clean = _store(tmp_path / "clean")
    assert main(["report", str(clean)]) == 0
    assert capsys.readouterr().err == ""


def test_report_warns_per_sweep_under_a_folder_and_names_the_first_three(tmp_path, capsys) -> None:
    folder = _store(tmp_path / "a")
    records = sorted((folder / "done").glob("*.json"))
    for record in records[:4]:
        record.write_text("{")
    assert main(["report", str(tmp_path)]) == 0
    (line,) = capsys.readouterr().err.strip().splitlines()
    shown = ", ".join(r.name for r in records[:3])
    assert f"4 unusable records in done/ left out of the report ({shown}, ...; " in line
    assert f"{records[0].name} does not parse" in line


def test_a_store_of_only_unusable_records_is_a_usage_error(tmp_path, capsys) -> None:
    folder = _store(tmp_path)
    for record in (folder / "done").glob("*.json"):
        record.write_text("[]")
    line = _one_line_error(capsys, _exit_code(["report", str(folder)]), 2)
    assert "holds no usable results" in line


# --------------------------------------------------------------------------
# 4. Trajectory.load of a file that is not an episode.
# --------------------------------------------------------------------------


def _episode() -> Trajectory:
    return Trajectory(np.zeros((3, 2)), np.zeros((2, 1)), np.zeros(2), 0.0, 1.5, np.zeros(2))


def test_loading_an_npz_of_object_arrays_names_the_file_and_the_array(tmp_path) -> None:
    path = tmp_path / "objects.npz"
    arrays = {k: v for k, v in _episode().__dict__.items() if v is not None}
    arrays["states"] = np.array([{"x": 1}, None], dtype=object)
    np.savez(path, **arrays)
    # Before: numpy's "Object arrays cannot be loaded when allow_pickle=False".
    with pytest.raises(ValueError, match="is not an episode") as error:
        Trajectory.load(path)
    message = str(error.value)
    assert message == (
        f"{path} is not an episode (a Trajectory.save file): "
        "its array 'states' holds Python objects, not numbers"
    )
    assert "pickle" not in message


def test_loading_an_npz_of_other_arrays_names_what_is_missing(tmp_path) -> None:
    path = tmp_path / "other.npz"
    np.savez(path, x=np.zeros(3), states=np.zeros((3, 2)))
    # Before: KeyError "controls is not a file in the archive".
    with pytest.raises(ValueError, match="is not an episode") as error:
        Trajectory.load(path)
    assert str(error.value) == (
        f"{path} is not an episode (a Trajectory.save file): it lacks ['controls', "
        "'running_costs', 'terminal_cost', 'total_cost', 'solve_times'] (it holds "
        "['states', 'x'])"
    )


def test_loading_a_file_that_is_no_archive_names_the_file(tmp_path) -> None:
    text = tmp_path / "notes.npz"
    text.write_text("an episode, I promise")
    # Before: "This file contains pickled (object) data ... allow_pickle".
    with pytest.raises(ValueError, match=r"notes.npz is not an episode .*: not an .npz archive$"):
        Trajectory.load(text)
    single = tmp_path / "one.npy"
    np.save(single, np.zeros(3))
    with pytest.raises(ValueError, match=r"one\.npy is not an episode .*a single array"):
        Trajectory.load(single)
    with pytest.raises(FileNotFoundError):
        Trajectory.load(tmp_path / "missing.npz")
    good = tmp_path / "good.npz"
    _episode().save(good)
    assert Trajectory.load(good).total_cost == 1.5


# --------------------------------------------------------------------------
# 5. The figures: angles drawn from one start; the CVaR of few episodes said.
# --------------------------------------------------------------------------




def test_angle_panels_start_every_episode_at_the_same_point(tmp_path, saved) -> None:
    from rs3kit.plotting import plot_trajectories, wrap_angle

    steps = 40
    s = np.linspace(0.0, 1.0, steps + 1)
    # Swing-ups from hanging down (-pi) to upright, half of them each way; one
    # starts a hair past -pi (its wrapped start is near +pi), and the states
    # are stored wrapped, as a plant that wraps its angle records them.
    starts = [-np.pi, -np.pi, -np.pi - 0.01, -np.pi + 0.01]
    ends = [0.0, -2 * np.pi, -2 * np.pi, 0.0]
    paths = [a + (b - a) * (3 * s**2 - 2 * s**3) for a, b in zip(starts, ends, strict=True)]
    episodes = [
        Trajectory(
            np.column_stack([wrap_angle(p), np.gradient(p)]),
            np.zeros((steps, 1)),
            np.zeros(steps),
            0.0,
            0.0,
            np.zeros(steps),
        )
        for p in paths
    ]
    plot_trajectories(
        episodes,
        tmp_path / "t.png",
        state_names=("theta", "omega"),
        control_names=("u",),
        dt=0.05,
        angles=(0,),
    )
    (figure,) = saved
    angle = figure.get_axes()[0]
    lines = angle.get_lines()
    assert len(lines) == len(paths)
    for line, path in zip(lines, paths, strict=True):
        # Before: the wrapped angle with NaN breaks, starting at +pi or -pi.
        np.testing.assert_allclose(line.get_xdata(), 0.05 * np.arange(steps + 1))
        np.testing.assert_allclose(line.get_ydata(), path, atol=1e-12)
    assert angle.get_ylabel() == "theta (unwrapped)"
    labels = [tick.get_text() for tick in angle.get_yticklabels()]
    assert labels == ["-2pi", "-pi", "0"]
    np.testing.assert_allclose(angle.get_yticks(), [-2 * np.pi, -np.pi, 0.0])
    # Another state is drawn as it is.
    np.testing.assert_array_equal(
        figure.get_axes()[1].get_lines()[0].get_ydata(), np.gradient(paths[0])
    )


def test_episodes_are_put_on_the_branch_of_the_first_start(tmp_path, saved) -> None:
    from rs3kit.plotting import plot_trajectories

    # The same motion recorded 2 pi and 4 pi apart: drawn on one branch, the
    # first episode's start taken in [-pi, pi).
    base = np.linspace(np.pi, 1.5 * np.pi, 6)  # starts at pi: drawn from -pi
    episodes = [
        Trajectory((base + shift)[:, None], np.zeros((5, 1)), np.zeros(5), 0.0, 0.0, np.zeros(5))
        for shift in (0.0, 2 * np.pi, -4 * np.pi)
    ]
    plot_trajectories(
        episodes,
        tmp_path / "t.png",
        state_names=("theta",),
        control_names=(),
        dt=1.0,
        angles=(0,),
    )
    for line in saved[0].get_axes()[0].get_lines():
        np.testing.assert_allclose(line.get_ydata(), base - 2 * np.pi, atol=1e-12)


def _tail_entry(axis) -> str:
    return [text.get_text() for text in axis.get_legend().get_texts()][3]


@pytest.mark.parametrize(
    ("episodes", "note"),
    [
        (10, "CVaR 0.9: the worst 1 of 10\nepisodes alone; too few\nfor a tail estimate (< 2)"),
        (5, "CVaR 0.9: the worst 1 of 5\nepisodes alone; too few\nfor a tail estimate (< 2)"),
        (
            15,
            "CVaR 0.9: the mean of the\nworst 1.5 of 15 episodes; too few\n"
            "for a tail estimate (< 2)",
        ),
        (20, "CVaR 0.9: the mean of\nthe worst 2 of 20 episodes"),
        (200, "CVaR 0.9: the mean of\nthe worst 20 of 200 episodes"),
    ],
)
def test_the_cost_figure_says_how_many_episodes_its_cvar_averages(
    tmp_path, saved, episodes, note
) -> None:
    from rs3kit.plotting import plot_cost_histogram

    costs = np.random.default_rng(episodes).gamma(2.0, size=episodes) + 100.0
    plot_cost_histogram(costs, tmp_path / "c.png", gamma=0.9)
    (axis,) = saved[0].get_axes()
    # Before: the legend held the mean, VaR and CVaR only.
    assert _tail_entry(axis) == note
    cvar = next(line for line in axis.get_lines() if line.get_label().startswith("CVaR"))
    tail = np.sort(costs)[::-1]
    k = 0.1 * episodes  # the mean of the worst k costs, the k-th in part
    whole = int(np.floor(k + 1e-9))
    expected = (tail[:whole].sum() + (k - whole) * tail[whole]) / k if k >= 1 else tail[0]
    assert cvar.get_xdata()[0] == pytest.approx(expected, rel=1e-12)


# --------------------------------------------------------------------------
# 6. Step times: the warm solve, the same quantity in run and in the risk tasks.
# --------------------------------------------------------------------------


def test_the_risk_tasks_step_time_is_the_mean_warm_solve(monkeypatch) -> None:
    import rs3kit.experiments.risk_tasks as risk_tasks

    tiny = replace(
        risk_tasks.RISK_TASKS["field"],
        steps=5,
        horizon=4,
        n_samples=16,
        n_scenarios=2,
        first_iterations=1,
    )
    # Recorded solve times (seconds): the first, cold one long; no real clock is read.
    solves = [[9.0, 0.002, 0.004, 0.006, 0.008], [7.0, 0.01, 0.01, 0.03, 0.05]]
    original = risk_tasks.simulate

    def recorded(*args, **kwargs):
        trajectory = original(*args, **kwargs)
        return replace(trajectory, solve_times=np.array(solves.pop(0)))

    def clock() -> float:  # before the fix the wall time of the whole episode
        pytest.fail("the step time must come from the solves, not a clock around the episode")

    monkeypatch.setattr(risk_tasks, "simulate", recorded)
    monkeypatch.setattr(
        risk_tasks, "time", type("clock", (), {"perf_counter": staticmethod(clock)}), raising=False
    )
    result = risk_tasks.run_risk_task(tiny, "MPPI", episodes=2, seed=2)
    np.testing.assert_allclose(result.step_time, [0.005, 0.025], rtol=1e-12)
    summary = risk_tasks.summarise_risk_result(result)
    assert summary["warm_step_ms"] == pytest.approx(15.0, rel=1e-12)
    assert "step_time_ms" not in summary


def test_run_reports_the_mean_warm_solve_under_warm_ms(tmp_path, capsys, monkeypatch) -> None:
    import rs3kit.experiments as experiments

    original = experiments.run_setup
    solves = [[0.9, 0.010, 0.020], [0.7, 0.030, 0.060]]  # seconds; the first: cold

    def recorded(*args, **kwargs):
        evaluation, trajectories = original(*args, **kwargs)
        return evaluation, [
            replace(t, solve_times=np.array(s)) for t, s in zip(trajectories, solves, strict=True)
        ]

    monkeypatch.setattr(experiments, "run_setup", recorded)
    out = tmp_path / "run"
    argv = ["run", "--steps", "3", "--episodes", "2", "--no-figures", *SMALL, "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out.splitlines()
    header = next(i for i, line in enumerate(printed) if "warm ms" in line)
    assert printed[header].split()[-4:] == ["warm", "ms", "wall", "s"]
    values = printed[header + 1].split()
    assert values[-2] == "30.0"  # mean of 10, 20, 30, 60 ms: each episode's first left out
    assert printed[header + 2].startswith("warm ms: the mean wall time of a controller step")
    assert "the first took 800 ms, the model's time step is 50 ms" in printed[header + 2]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["warm_step_ms"] == pytest.approx(30.0, rel=1e-12)
    assert summary["warm_step_median_ms"] == pytest.approx(25.0, rel=1e-12)
    assert summary["first_step_ms"] == pytest.approx(800.0, rel=1e-12)
    assert "ms_per_step" not in summary  # before: the mean over every step, the first included


def test_a_run_of_one_step_episodes_has_no_warm_step_and_says_so(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    argv = ["run", "--steps", "1", "--episodes", "1", "--no-figures", *SMALL, "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out.splitlines()
    assert "1 episode of 1 step from seed" in printed[0]  # not "of 1 steps"
    header = next(i for i, line in enumerate(printed) if "warm ms" in line)
    assert printed[header + 1].split()[-2] == "-"  # no warm solve: not "nan"
    assert json.loads((out / "summary.json").read_text())["warm_step_ms"] is None


def test_the_risk_table_prints_warm_ms_and_says_what_it_is(tmp_path, capsys, monkeypatch) -> None:
    import rs3kit.experiments.risk_tasks as risk_tasks

    tiny = replace(
        risk_tasks.RISK_TASKS["track"],
        steps=3,
        horizon=4,
        n_samples=8,
        n_scenarios=2,
        first_iterations=1,
    )
    monkeypatch.setitem(risk_tasks.RISK_TASKS, "track", tiny)
    monkeypatch.setattr(risk_tasks, "RISK_METHODS", ("MPPI",))
    original = risk_tasks.simulate

    def recorded(*args, **kwargs):
        return replace(original(*args, **kwargs), solve_times=np.array([5.0, 0.004, 0.008]))

    monkeypatch.setattr(risk_tasks, "simulate", recorded)
    argv = ["reproduce", "risk", "track", "--episodes", "1", "--workers", "1"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out.splitlines()
    (header,) = [line for line in printed if line.startswith("task")]
    assert header.endswith("warm ms")
    (row,) = [line for line in printed if line.startswith("track")]
    assert row.split()[-1] == "6.0"
    assert any(line.startswith("warm ms: the mean wall time") for line in printed)
    document = json.loads((tmp_path / "risk" / "track" / "results.json").read_text())
    assert document["methods"][0]["warm_step_ms"] == pytest.approx(6.0, rel=1e-12)


def _timed_episode(times: list[float]) -> Trajectory:
    """An episode of ``len(times)`` steps whose controller took ``times`` seconds."""
    k = len(times)
    return Trajectory(
        np.zeros((k + 1, 1)), np.zeros((k, 1)), np.zeros(k), 0.0, 0.0, np.array(times)
    )


def test_the_warm_step_is_every_solve_but_each_first_pooled_over_episodes() -> None:
    import math
    import statistics

    from rs3kit.sim.closed_loop import warm_step_time

    rng = np.random.default_rng(31)
    lengths = [1, 2, 5, 9, 13]  # unequal: the pooled mean differs from the mean of the means
    solves = [[5.0 + rng.uniform(), *rng.uniform(1e-3, 9e-2, k - 1).tolist()] for k in lengths]
    episodes = [_timed_episode(times) for times in solves]
    warm = [s for times in solves for s in times[1:]]  # each episode's first is the cold solve
    assert len(warm) == 25
    assert warm_step_time(episodes) == pytest.approx(math.fsum(warm) / len(warm), rel=1e-12)
    assert warm_step_time(episodes, np.median) == pytest.approx(statistics.median(warm), rel=1e-12)
    means = [math.fsum(times[1:]) / (len(times) - 1) for times in solves[1:]]
    assert warm_step_time(episodes) != pytest.approx(math.fsum(means) / len(means), rel=1e-3)
    for times, episode in zip(solves[1:], episodes[1:], strict=True):  # one episode alone
        expected = math.fsum(times[1:]) / (len(times) - 1)
        assert warm_step_time(episode) == pytest.approx(expected, rel=1e-12)
        assert warm_step_time([episode]) == warm_step_time(episode)
    # No warm step at all: NaN, without numpy's empty-mean warning (an error under pytest).
    assert math.isnan(warm_step_time(episodes[0]))
    assert math.isnan(warm_step_time([episodes[0], episodes[0]], np.median))


@pytest.mark.parametrize(
    ("given", "error", "says"),
    [
        ([], ValueError, "trajectories must hold at least one episode"),
        (np.zeros(3), TypeError, "trajectories must be a Trajectory or a sequence of them"),
        ([_timed_episode([1.0, 2.0]), "episode"], TypeError, "got str at index 1"),
    ],
)
def test_the_warm_step_names_a_bad_argument(given, error, says) -> None:
    from rs3kit.sim.closed_loop import warm_step_time

    with pytest.raises(error, match=says):
        warm_step_time(given)
    with pytest.raises(TypeError, match="statistic must be callable, got str"):
        warm_step_time(_timed_episode([1.0, 2.0]), "mean")  # type: ignore[arg-type]
