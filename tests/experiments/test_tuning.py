"""rs3kit tune: Optuna studies that store, resume, prune and respect the real-time budget."""

from __future__ import annotations

import importlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

optuna = pytest.importorskip("optuna")

from rs3kit.cli import main  # noqa: E402
from rs3kit.experiments import (  # noqa: E402
    TuningStudy,
    best_cell,
    budget_curve,
    budget_ms,
    cell_params,
    export_settings,
    load_settings,
    measure_warm_step,
    pendulum_setup,
    settings_toml,
    suggest_cell,
    tune,
)
from rs3kit.experiments.tuning import (  # noqa: E402
    RULE,
    cheapest_within_best,
    tuning_report,
)
from rs3kit.risk import CVaR  # noqa: E402

# Two-step episodes keep a trial to about a second.
TINY = {"episodes": 2, "steps": 2}


def _study(**changes: object) -> TuningStudy:
    fields = {"system": "pendulum", "noise": 1.0, "policy": "open_loop"}
    fields.update({"noise_model": "unclipped", **TINY, **changes})
    return TuningStudy(**fields)  # type: ignore[arg-type]


def test_a_three_trial_study_stores_to_sqlite_and_resumes(tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    study = _study()
    first = tune(study, 2, storage, sampler_seed=0)
    assert len(first.trials) == 2
    # A new process would find the same file: load it afresh and add one trial.
    again = tune(study, 1, storage, sampler_seed=1)
    assert [t.number for t in again.trials] == [0, 1, 2]
    stored = optuna.load_study(study_name=study.name, storage=storage)
    assert len(stored.trials) == 3
    assert stored.user_attrs["noise_model"] == "unclipped"
    for trial in stored.trials:
        assert trial.state in (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
        assert trial.user_attrs["warm_step_ms"] > 0
        assert trial.user_attrs["budget_ms"] == 50.0
    # The first trial is the hand settings' cell, so the best is never worse on these seeds.
    assert stored.trials[0].params == cell_params(load_settings("hand").cell("pendulum", 1.0))
    complete = [t for t in stored.trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert complete
    for trial in complete:  # the objective is CVaR(0.9) of the two episodes' costs
        assert len(trial.intermediate_values) == 2
        assert trial.value == trial.intermediate_values[1]
        assert trial.value >= trial.user_attrs["mean"]
        # the episode costs are stored (the shipping rule bootstraps them); CVaR(0.9)
        # of two equally likely costs is the larger one
        costs = trial.user_attrs["costs"]
        assert len(costs) == 2
        assert trial.value == pytest.approx(max(costs))
        assert trial.user_attrs["mean"] == pytest.approx(sum(costs) / 2)


def test_a_study_can_start_from_another_studys_best(tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    hand = load_settings("hand").cell("pendulum", 2.0)
    first = replace(hand, horizon=8, n_samples=128)  # what another study might have found
    second = tune(_study(noise=2.0), 2, storage, sampler_seed=0, start_from=first)
    assert [t.params for t in second.trials] == [cell_params(hand), cell_params(first)]
    cart = load_settings("hand").cell("cartpole", 1.0)
    with pytest.raises(ValueError, match="start_from is a cartpole open_loop cell"):
        tune(_study(noise=3.0), 1, storage, start_from=cart)


def test_a_resumed_study_must_be_the_same_cell(tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    tune(_study(), 1, storage, name="shared", sampler_seed=0)
    with pytest.raises(ValueError, match=r"made for other settings.*'noise': \(1.0, 2.0\)"):
        tune(_study(noise=2.0), 1, storage, name="shared")


def test_an_over_budget_trial_is_infeasible(tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    study = _study(budget_ms=1e-6)  # no controller solves in a nanosecond
    result = tune(study, 2, storage, sampler_seed=0)
    for trial in result.trials:
        assert trial.state == optuna.trial.TrialState.PRUNED
        assert trial.user_attrs["feasible"] is False
        assert trial.user_attrs["warm_step_ms"] > 1e-6
        assert not trial.intermediate_values  # stopped before its first episode
        (constraint,) = trial.constraints.values()
        assert constraint == pytest.approx(trial.user_attrs["warm_step_ms"] - 1e-6)
    with pytest.raises(ValueError, match="no complete trial within its budget"):
        best_cell(result)
    with pytest.raises(ValueError, match="no study of unclipped noise with a feasible trial"):
        export_settings(storage)


def test_the_rules_trial_exports_to_settings_that_load_and_rebuild_it(tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    result = tune(_study(), 3, storage, sampler_seed=0)
    complete = optuna.trial.TrialState.COMPLETE
    done = [t for t in result.trials if t.state == complete and t.user_attrs["feasible"]]
    lowest = min(done, key=lambda t: t.value)
    (plain,) = export_settings(storage, rule=False).cells
    assert plain.provenance["trial"] == lowest.number
    assert plain.provenance["rule"] == "the lowest CVaR"
    settings = export_settings(storage, name="mine")
    (cell,) = settings.cells
    # Two episodes: a resampled CVaR(0.9) is the larger of two draws, the smaller cost
    # of the lowest trial with probability 1/4 and its larger with 3/4, so the 90 %
    # interval runs from one cost to the other; the rule ships the fastest inside it.
    low, high = min(lowest.user_attrs["costs"]), max(lowest.user_attrs["costs"])
    inside = [t for t in done if low <= t.value <= high]
    best = min(inside, key=lambda t: (t.user_attrs["warm_step_ms"], t.value))
    assert cell.provenance["trial"] == best.number
    assert cell.provenance["best_trial"] == lowest.number
    assert cell.provenance["best_interval_low"] == pytest.approx(low, abs=1e-3)
    assert cell.provenance["best_interval_high"] == pytest.approx(high, abs=1e-3)
    assert cell.provenance["within_interval"] == len(inside)
    assert cell.provenance["rule"] == RULE
    assert cell.provenance["trials"] == 3
    assert cell.provenance["tuning_seeds"] == "5000-5001"
    assert cell.provenance["objective_cvar"] == pytest.approx(best.value, abs=1e-3)
    assert cell.horizon == best.params["horizon"]
    assert cell.n_samples == best.params["n_samples"]
    assert cell.kappa == best.params["kappa"]
    path = tmp_path / "mine.toml"
    path.write_text(settings_toml(settings))
    loaded = load_settings(path)
    assert loaded == settings
    assert loaded.cells[0].provenance == cell.provenance
    setup = pendulum_setup(1.0, settings=path)
    assert setup.noise_model == "unclipped"
    assert setup.controller.n_scenarios == best.params["n_scenarios"]


def _two_valued(worst: float, count: int = 2, episodes: int = 20) -> np.ndarray:
    """``episodes - count`` costs of 100 and ``count`` of ``worst``, shuffled."""
    costs = np.array([100.0] * (episodes - count) + [worst] * count)
    return np.random.default_rng(count).permutation(costs)


def test_the_rule_ships_the_cheapest_inside_the_best_ones_interval() -> None:
    # 20 episodes: CVaR(0.9) is the mean of the two worst. The best candidate has
    # 18 costs of 100 and 2 of 200: CVaR 200. A resample holds k ~ Binomial(20, 0.1)
    # of the 200s, and its CVaR is 100 (k = 0, probability 0.122), 150 (k = 1,
    # 0.270) or 200 (k >= 2, 0.608): the 90 % interval is [100, 200].
    best = _two_valued(200.0)
    tie = _two_valued(200.0)[::-1]  # the same CVaR on other seeds' order
    close = np.array([100.0] * 18 + [150.0, 250.0])  # CVaR (150 + 250) / 2 = 200
    above = _two_valued(200.5)  # CVaR 200.5: just outside
    costs = np.stack([best, tie, close, above])
    expected = [np.sort(row)[-2:].mean() for row in costs]  # the mean of the two worst
    choice = cheapest_within_best(costs, [40.0, 10.0, 5.0, 1.0])
    np.testing.assert_allclose(choice.cvar, expected)
    assert choice.interval == pytest.approx((100.0, 200.0))
    assert choice.inside.tolist() == [True, True, True, False]
    assert choice.best == 0  # the first of the equal lowest
    assert choice.chosen == 2  # the fastest inside; the faster 200.5 is outside
    # Without the close candidate the tie (10 ms) is the cheapest inside.
    assert cheapest_within_best(costs[[0, 1, 3]], [40.0, 10.0, 1.0]).chosen == 1
    # A best whose episodes all cost the same has the interval of one point.
    flat = np.full((3, 24), 170.0)
    flat[1, 0] = 170.5
    flat[2, 3] = 169.0  # the lowest CVaR? no: one cheaper episode leaves CVaR(0.9) at 170
    choice = cheapest_within_best(flat, [3.0, 1.0, 2.0])
    assert choice.interval == pytest.approx((170.0, 170.0))
    assert choice.cvar[1] > 170.0
    assert choice.inside.tolist() == [True, False, True]
    assert choice.chosen == 2
    # Equal warm steps go to the lower CVaR: a best of CVaR 190 (its worst two 180
    # and 200) reaches 200 in the resamples that draw the 200 twice (probability
    # 0.26), so a candidate of CVaR 195 is inside, and loses the tie.
    lower = np.array([100.0] * 18 + [180.0, 200.0])
    higher = np.array([100.0] * 18 + [190.0, 200.0])
    choice = cheapest_within_best(np.stack([higher, lower]), [5.0, 5.0])
    assert choice.cvar.tolist() == pytest.approx([195.0, 190.0])
    assert choice.inside.tolist() == [True, True]
    assert choice.chosen == 1
    # Cheaper wins over a lower CVaR inside the interval: 195 at 1 ms against 190 at 5.
    assert cheapest_within_best(np.stack([higher, lower]), [1.0, 5.0]).chosen == 0


def test_the_rules_cvar_is_the_risk_measures_on_many_episodes() -> None:
    rng = np.random.default_rng(3)
    costs = 170.0 + rng.gamma(2.0, 3.0, size=(5, 40))
    choice = cheapest_within_best(costs, rng.uniform(1.0, 50.0, size=5))
    for row, value in zip(costs, choice.cvar, strict=True):
        assert value == pytest.approx(np.sort(row)[-4:].mean())  # 40 episodes: the worst 4
    np.testing.assert_allclose(choice.cvar, CVaR(0.9)(costs))
    low, high = choice.interval
    assert low < choice.cvar[choice.best] < high
    assert choice.chosen == int(np.argmin(np.where(choice.inside, choice.step_ms, np.inf)))


@pytest.mark.parametrize(
    ("costs", "steps", "match"),
    [
        (np.ones(4), [1.0], r"costs must be a non-empty \(C, E\) array"),
        (np.ones((2, 0)), [1.0, 1.0], "costs must be a non-empty"),
        (np.full((2, 3), np.nan), [1.0, 1.0], "costs"),
        (np.ones((2, 3)), [1.0], r"step_ms must have shape \(2,\)"),
        (np.ones((2, 3)), [1.0, 0.0], "step_ms must be positive"),
        (np.ones((2, 3)), [1.0, np.inf], "step_ms must be positive"),
    ],
)
def test_the_rule_refuses_bad_candidates(costs: object, steps: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        cheapest_within_best(costs, steps)


def test_export_prefers_the_study_with_more_tuning_episodes(tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    tune(_study(episodes=1), 2, storage, name="short", sampler_seed=0)
    tune(_study(episodes=3), 2, storage, name="long", sampler_seed=0)
    (cell,) = export_settings(storage).cells
    assert cell.provenance["study"] == "long"
    assert cell.provenance["tuning_seeds"] == "5000-5002"


def test_the_search_space_reaches_every_setting_and_validates() -> None:
    study = _study(policy="linear_feedback")
    seen = set()
    for seed in range(20):
        trial = optuna.trial.FixedTrial(
            {
                "horizon": 4 + seed,
                "n_iterations": 1 + seed % 12,
                "step_power": [0.0, 0.75, 1.0][seed % 3],
                "n_samples": 64,
                "n_scenarios": 4,
                "first_iterations": 10,
                "kappa": 10.0 ** (seed / 5 - 2),
                "sampling_variance": 4.0,
                "gain_variance": 0.01,
                "step_scale": 0.5,
                "polyak_from": 0.3,
            }
        )
        cell = suggest_cell(trial, study)
        seen.add(cell.schedule().__class__.__name__)
        assert cell.policy == "linear_feedback"
        assert cell.sampling == "truncated"
    assert seen == {"ConstantSchedule", "PowerSchedule"}


def test_budgets_are_the_time_steps_and_a_warm_step_is_measured() -> None:
    assert budget_ms("pendulum") == pytest.approx(50.0)
    assert budget_ms("cartpole") == pytest.approx(20.0)
    with pytest.raises(ValueError, match="system"):
        budget_ms("acrobot")
    milliseconds = measure_warm_step(pendulum_setup(1.0), solves=2)
    assert 0 < milliseconds < 1e4


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"system": "acrobot"}, "system"),
        ({"policy": "neural"}, "policy"),
        ({"noise": -1.0}, "noise"),
        ({"noise_model": "after"}, "noise_model"),
        ({"episodes": 0}, "episodes"),
        ({"budget_ms": 0.0}, "budget_ms"),
        ({"steps": 0}, "steps"),
    ],
)
def test_a_study_refuses_bad_fields(changes: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        _study(**changes)


def test_the_command_tunes_reports_and_exports(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    storage = f"sqlite:///{tmp_path / 'cli.db'}"
    command = ["tune", "pendulum", "--noise", "1", "--noise-model", "unclipped"]
    command += ["--episodes", "1", "--steps", "2", "--storage", storage]
    assert main([*command, "--trials", "2"]) == 0
    printed = capsys.readouterr().out
    assert "tuning pendulum-1.0-open_loop-unclipped: 2 trials of 1 episodes" in printed
    assert "study pendulum-1.0-open_loop-unclipped: 2 trials stored" in printed
    assert main([*command, "--trials", "1"]) == 0
    assert "3 trials stored" in capsys.readouterr().out
    plots = tmp_path / "plots"
    assert main(["tune", "--report", "--storage", storage, "--out", str(plots)]) == 0
    report = capsys.readouterr().out
    assert "study pendulum-1.0-open_loop-unclipped: 3 trials" in report
    assert "CVaR" in report
    for plot in ("history", "importance", "budget"):
        assert (plots / f"pendulum-1.0-open_loop-unclipped-{plot}.png").stat().st_size > 1000
    exported = tmp_path / "tuned.toml"
    assert (
        main(
            ["tune", "--export", str(exported), "--noise-model", "unclipped", "--storage", storage]
        )
        == 0
    )
    assert "1 tuned cells, 13 from hand" in capsys.readouterr().out
    written = load_settings(exported)
    assert written.cell("pendulum", 1.0).provenance["trials"] == 3
    assert written.cell("cartpole", 2.0, "linear_feedback").provenance["not_tuned"] == "from 'hand'"
    assert written.noise_model == "unclipped"


def test_the_command_explains_what_it_needs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    storage = f"sqlite:///{tmp_path / 'cli.db'}"
    with pytest.raises(SystemExit) as stop:
        main(["tune", "pendulum", "--storage", storage])
    assert stop.value.code == 2
    assert "tune needs SYSTEM and --noise" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["tune", "pendulum", "--noise", "1", "--storage", "tuning.db"])
    assert "must be sqlite:///FILE, got 'tuning.db'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["tune", "pendulum", "--noise", "1", "--storage", "sqlite:///no/such/dir/t.db"])
    assert "the folder no/such/dir" in capsys.readouterr().err
    real = importlib.import_module

    def without_optuna(name: str, *args: object) -> object:
        if name == "optuna":
            raise ImportError(name)
        return real(name, *args)

    monkeypatch.setattr(importlib, "import_module", without_optuna)
    assert main(["tune", "pendulum", "--noise", "1", "--storage", storage]) == 1
    assert capsys.readouterr().err.strip() == (
        "rs3kit: error: rs3kit tune needs Optuna: pip install 'rs3kit[tune]'"
    )


def test_the_budget_curve_is_the_lowest_cvar_within_each_time(tmp_path: Path) -> None:
    import matplotlib.pyplot as plt

    storage = f"sqlite:///{tmp_path / 'study.db'}"
    result = tune(_study(), 4, storage, sampler_seed=0)
    steps, values = budget_curve(result)
    done = [t for t in result.trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert np.all(np.diff(steps) >= 0)
    assert np.all(np.diff(values) < 0)
    assert values[-1] == min(t.value for t in done)
    for step, value in zip(steps, values, strict=True):  # nothing faster did better
        faster = [t.value for t in done if t.user_attrs["warm_step_ms"] <= step]
        assert min(faster) == value
    style = dict(plt.rcParams)
    tuning_report(storage, tmp_path / "plots")
    assert {k: str(v) for k, v in plt.rcParams.items()} == {k: str(v) for k, v in style.items()}


def test_a_report_of_an_empty_storage_says_so(tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 'empty.db'}"
    with pytest.raises(ValueError, match="holds no study"):
        tuning_report(storage, tmp_path)
    with pytest.raises(ValueError, match=r"holds no study named \['pendulum-s1'\]"):
        tuning_report(storage, tmp_path, studies=["pendulum-s1"])
    assert list(tmp_path.glob("*.png")) == []  # nothing half-written
