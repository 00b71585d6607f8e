"""Run configurations: TOML round trips, overrides and errors that name the key."""

import tomllib
from dataclasses import replace

import numpy as np
import pytest

from rs3kit.experiments import (
    RunConfig,
    load_run_config,
    load_settings,
    read_run_config,
    run_config_toml,
    with_overrides,
)
from rs3kit.search import ConstantSchedule, PowerSchedule


@pytest.mark.parametrize(
    ("settings", "system", "noise", "policy"),
    [
        ("tuned", "pendulum", 3.0, "open_loop"),
        ("tuned", "cartpole", 0.0, "open_loop"),
        ("hand", "cartpole", 2.0, "linear_feedback"),
    ],
)
def test_every_packaged_cell_round_trips(settings, system, noise, policy) -> None:
    setup = load_settings(settings).setup(system, noise, policy)
    config = RunConfig(setup, episodes=7, seed=3, risk="mean", settings=settings)
    text = run_config_toml(config)
    assert read_run_config(text) == config
    assert text.startswith("# rs3kit run configuration")


def test_schedules_none_values_and_floats_round_trip_exactly(tmp_path) -> None:
    setup = load_settings("hand").setup("pendulum", 1.0)
    for schedule in (PowerSchedule(0.7, offset=2.0, power=0.75), ConstantSchedule(1 / 3)):
        controller = replace(
            setup.controller, step_size=schedule, first_iterations=None, polyak_from=None
        )
        config = RunConfig(replace(setup, controller=controller, noise=0.1 + 0.2))
        path = tmp_path / "config.toml"
        path.write_text(run_config_toml(config))
        back = load_run_config(path)
        assert back == config
        assert back.setup.noise == 0.1 + 0.2  # 0.30000000000000004, not 0.3
        assert back.setup.controller.first_iterations is None
        assert "first_iterations" not in tomllib.loads(path.read_text())["controller"]


def test_overrides_replace_only_what_is_given() -> None:
    config = RunConfig(load_settings("tuned").setup("pendulum", 2.0))
    changed = with_overrides(config, episodes=4, n_samples=64, gamma=0.5, horizon=None)
    assert changed.episodes == 4
    assert changed.setup.controller.n_samples == 64
    assert changed.setup.gamma == 0.5
    assert changed.setup.horizon == config.setup.horizon
    assert changed.setup.controller.n_iterations == config.setup.controller.n_iterations


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (("\n[run]\n", "\n[runs]\n"), "unknown tables \\['runs'\\]"),
        (("n_samples = ", "n_sample = "), "\\[controller\\] has unknown keys \\['n_sample'\\]"),
        (("episodes = 10\n", "episodes = 0\n"), "\\[run\\] episodes = 0: episodes must be"),
        (('risk = "cvar"', 'risk = "median"'), "risk must be one of"),
        (('schedule = "constant"', 'schedule = "cosine"'), "schedule must be 'constant' or"),
        (("gamma = 0.9", "gamma = 1.5"), "gamma"),
        (('system = "pendulum"', 'system = "acrobot"'), "system must be one of"),
        (("seed = 1000", "seed = -1"), "seed"),
        (("\n[task]\n", "\n[task\n"), "is not valid TOML"),
    ],
)
def test_bad_files_name_the_table_and_key(edit, match) -> None:
    text = run_config_toml(RunConfig(load_settings("hand").setup("pendulum", 1.0)))
    old, new = edit
    assert old in text
    with pytest.raises(ValueError, match=match):
        read_run_config(text.replace(old, new, 1), origin="my.toml")


def test_a_file_written_before_newer_settings_reads_with_their_defaults() -> None:
    config = RunConfig(load_settings("hand").setup("pendulum", 1.0))
    text = run_config_toml(config)
    newer = ("backend", "device", "dtype", "torch_compile", "keep_elites", "sample_decay")
    lines = [line for line in text.splitlines() if line.split(" = ")[0] not in newer]
    assert len(lines) == len(text.splitlines()) - len(newer)
    assert read_run_config("\n".join(lines) + "\n") == config


def test_a_missing_file_is_a_clear_error(tmp_path) -> None:
    with pytest.raises(ValueError, match="does not exist"):
        load_run_config(tmp_path / "none.toml")


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (("x0 = [-3.141592653589793, 0.0]", "x0 = [1.0]"), "x0 must be 2 finite numbers"),
        (("x0 = [-3.141592653589793, 0.0]", "x0 = [nan, 0.0]"), "x0 must be 2 finite numbers"),
        (("q = [3.0, 0.01]", "q = [3.0]"), "q must be 2 finite numbers"),
        (("r = [0.01]", "r = [-0.01]"), "non-negative"),
        (("angles = [0]", "angles = []"), "angles must name"),
        (("angles = [0]", "angles = [0.0]"), "angles must name"),
        (("angles = [0]", "angles = [2]"), "angles must name"),
    ],
)
def test_task_values_are_checked_against_the_system(edit, match) -> None:
    text = run_config_toml(RunConfig(load_settings("hand").setup("pendulum", 1.0)))
    old, new = edit
    assert old in text
    with pytest.raises(ValueError, match=match):
        read_run_config(text.replace(old, new, 1))


def test_numpy_values_are_written_as_toml_numbers() -> None:
    import numpy as np

    setup = load_settings("hand").setup("pendulum", 1.0)
    config = RunConfig(replace(setup, noise=np.float64(0.3), steps=np.int64(40)), episodes=3)
    back = read_run_config(run_config_toml(config))
    assert back.setup.noise == 0.3
    assert type(back.setup.noise) is float
    assert back.setup.steps == 40


def test_colored_plans_are_a_setting_of_clipped_open_loop_sampling() -> None:
    from rs3kit.experiments import make_controller
    from rs3kit.sampling import colored_noise_covariance

    setup = load_settings("tuned").setup("pendulum", 2.0)
    assert setup.sampling == "clipped"
    colored = replace(setup, sampling_beta=2.0)
    distribution = make_controller(colored)._initial_distribution
    horizon = colored.horizon
    expected = colored.sampling_variance * (
        colored_noise_covariance(horizon, 2.0) + 1e-9 * np.eye(horizon)
    )
    np.testing.assert_allclose(distribution._cov, expected, rtol=1e-12)
    assert read_run_config(run_config_toml(RunConfig(colored))).setup.sampling_beta == 2.0
    with pytest.raises(ValueError, match="sampling_beta > 0"):
        replace(colored, sampling="truncated")
    with pytest.raises(ValueError, match="sampling_beta > 0"):
        replace(colored, policy="linear_feedback")
