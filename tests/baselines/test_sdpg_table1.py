"""SDPG's Table 1 row: trained actors evaluated on RS3's seeds, and the shipped actors."""

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
from rs3kit.baselines.sdpg import (  # noqa: E402
    SDPGActor,
    SDPGConfig,
    actor_controller,
    load_actor,
    packaged_actors,
    save_actor,
)
from rs3kit.experiments import SETTINGS, load_settings, run_setup, sdpg_rows  # noqa: E402


def _actor_folder(tmp_path, system="pendulum", noise=1.0, **metadata):
    nx = 2 if system == "pendulum" else 4
    bound = 10.0 if system == "pendulum" else 15.0
    angles = (0,) if system == "pendulum" else (2,)
    actor = SDPGActor(nx, 1, [-bound], [bound], angles=angles, hidden=(8, 8), seed=3)
    folder = tmp_path / f"{system}-s{noise:g}"
    folder.mkdir(parents=True)
    given = {"system": system, "noise": noise, **metadata}
    save_actor(actor, folder / "actor.pt", **given)
    return actor


def test_rows_are_the_actors_evaluated_on_rs3s_seeds(tmp_path) -> None:
    actor = _actor_folder(tmp_path)
    rows = sdpg_rows(tmp_path, episodes=3, seed=1000)
    assert [(r.system, r.noise, r.method, r.episodes) for r in rows] == [
        ("pendulum", 1.0, "SDPG", 3)
    ]  # only the settings with an actor
    setup = load_settings("tuned").setup("pendulum", 1.0)
    evaluation, _ = run_setup(setup, 3, seed=1000, controller=actor_controller(actor))
    costs = np.sort(evaluation.costs)
    assert rows[0].mean == pytest.approx(costs.mean(), rel=1e-12)
    # CVaR(0.9) of three costs: the worst one (ceil(0.1 * 3) = 1 of them).
    assert rows[0].cvar == pytest.approx(costs[-1], rel=1e-12)


def test_an_actor_of_another_setting_is_refused(tmp_path) -> None:
    _actor_folder(tmp_path, noise=1.0)
    (tmp_path / "pendulum-s1").rename(tmp_path / "pendulum-s2")
    with pytest.raises(ValueError, match="trained on pendulum with s = 1, not on its folder's"):
        sdpg_rows(tmp_path, episodes=1)


def test_a_folder_without_actors_is_an_error(tmp_path) -> None:
    (tmp_path / "pendulum-s1").mkdir()
    with pytest.raises(ValueError, match=r"actors: .* holds no SDPG actor for a Table 1 setting"):
        sdpg_rows(tmp_path, episodes=1)


def test_the_shipped_actors_cover_table_1_with_their_provenance() -> None:
    folder = packaged_actors()
    total = 0
    for system, noise in SETTINGS:
        cell = folder / f"{system}-s{noise:g}"
        actor, metadata = load_actor(cell / "actor.pt")
        assert (metadata["system"], metadata["noise"]) == (system, noise)
        assert f"--seed {metadata['seed']} " in metadata["command"] + " "
        assert metadata["wall_seconds"] > 0
        training = json.loads((cell / "training.json").read_text())
        assert training["command"] == metadata["command"]
        assert training["steps"] == metadata["steps"]
        settings = json.loads((cell / "settings.json").read_text())
        assert (settings["system"], settings["noise"]) == (system, noise)
        assert actor.first.out_features == settings["config"]["hidden"][0]
        # The recorded command is the settings it was trained with: the defaults, --hidden, --set.
        words = metadata["command"].split()
        config = SDPGConfig().to_dict()
        if "--hidden" in words:
            at = words.index("--hidden")
            config["hidden"] = [int(words[at + 1]), int(words[at + 2])]
        for i, word in enumerate(words):
            if word == "--set":
                key, value = words[i + 1].split("=", 1)
                config[key] = json.loads(value)
        assert settings["config"] == config, cell.name
        select = int(words[words.index("--select") + 1]) if "--select" in words else 0
        assert settings.get("select", 0) == select, cell.name
        assert ("selected_step" in metadata) == bool(select), cell.name
        total += sum(path.stat().st_size for path in cell.iterdir())
    assert total < 400_000  # "a few hundred KB at most in all"


def test_reproduce_table1_adds_the_sdpg_row(tmp_path, capsys, monkeypatch) -> None:
    import rs3kit.experiments as experiments
    from rs3kit.cli import main

    # One setting and one method keep the sweep small; the SDPG row is what is tested.
    monkeypatch.setattr(experiments, "SETTINGS", (("pendulum", 1.0),))
    monkeypatch.setattr(experiments, "METHODS", ("MPPI",))
    actors = tmp_path / "actors"
    _actor_folder(actors)
    out = tmp_path / "out"
    argv = ["reproduce", "table1", "--episodes", "2", "--out", str(out), "--sdpg", str(actors)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "SDPG: 1 trained actors evaluated on the same 2 seeds" in printed
    stored = json.loads((out / "table1" / "tuned-unclipped" / "table1.json").read_text())
    sdpg = [row for row in stored if row["method"] == "SDPG"]
    assert [(row["system"], row["noise"], row["episodes"]) for row in sdpg] == [
        ("pendulum", 1.0, 2)
    ]
    expected = sdpg_rows(actors, episodes=2)[0]
    assert sdpg[0]["cvar"] == pytest.approx(expected.cvar, rel=1e-12)
    assert any(line.startswith("SDPG ") for line in printed.splitlines())


def test_reproduce_table1_pairs_rs3_with_sdpg_seed_by_seed(tmp_path, capsys, monkeypatch) -> None:
    import rs3kit.experiments as experiments
    from rs3kit.cli import main
    from rs3kit.experiments.report import stored_costs
    from rs3kit.experiments.sweep import ResultStore

    monkeypatch.setattr(experiments, "SETTINGS", (("pendulum", 1.0),))
    monkeypatch.setattr(experiments, "METHODS", ("RS3",))
    actors = tmp_path / "actors"
    actor = _actor_folder(actors)
    out = tmp_path / "out"
    argv = ["reproduce", "table1", "--episodes", "3", "--out", str(out), "--sdpg", str(actors)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    folder = out / "table1" / "tuned-unclipped"
    (saved,) = json.loads((folder / "sdpg.json").read_text())
    # Independently: RS3's stored costs and the actor's own episodes, seed by seed.
    rs3 = stored_costs(ResultStore(folder))["pendulum", 1.0]["RS3"]
    setup = load_settings("tuned").setup("pendulum", 1.0)
    evaluation, _ = run_setup(setup, 3, seed=1000, controller=actor_controller(actor))
    assert sorted(rs3) == evaluation.seeds.tolist() == [1000, 1001, 1002]
    gap = np.array([rs3[s] for s in evaluation.seeds.tolist()]) - evaluation.costs
    assert saved["baseline"] == "SDPG"
    assert saved["episodes"] == 3
    # CVaR(0.9) of three costs is the worst; the mean difference is the mean gap.
    assert saved["cvar_rs3"] == pytest.approx(max(rs3.values()), rel=1e-12)
    assert saved["cvar_baseline"] == pytest.approx(evaluation.costs.max(), rel=1e-12)
    assert saved["mean_difference"] == pytest.approx(gap.mean(), rel=1e-9)
    low, high = saved["mean_difference_ci"]
    assert gap.min() - 1e-9 <= low <= saved["mean_difference"] <= high <= gap.max() + 1e-9
    assert "RS3 (CVaR 0.9) against the trained SDPG actors, paired by seed:" in printed
    assert f"{saved['cvar_difference']:+.1f}" in printed
    assert "sdpg.json" in printed.splitlines()[-1]
    # Run again without --sdpg (every episode stored): the table has no SDPG, nor its file.
    assert main(argv[:-2]) == 0
    assert not (folder / "sdpg.json").exists()
    assert "sdpg.json" not in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["reproduce", "risk", "--sdpg"], "--sdpg is an option of reproduce table1"),
        (["reproduce", "table1", "--sdpg", "/no/such/folder"], "--sdpg: no folder"),
        (["reproduce", "table1", "--sdpg", "EMPTY"], "holds no SDPG actor for a Table 1"),
    ],
)
def test_bad_sdpg_arguments_are_one_line(argv, match, tmp_path, capsys, monkeypatch) -> None:
    from rs3kit.cli import main

    # Refused before the sweep starts: no episode runs for a row that cannot be made.
    monkeypatch.setattr("rs3kit.cli.reproduce._sweep", lambda args: pytest.fail("ran"))
    argv = [str(tmp_path) if a == "EMPTY" else a for a in argv]
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    error = capsys.readouterr().err.strip()
    assert match in error
    assert error.count("\n") <= 1  # argparse's usage line and the message
