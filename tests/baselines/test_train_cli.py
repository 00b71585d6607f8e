"""``rs3kit train sdpg``: a tiny run, its files, resumption and its errors."""

import json

import pytest

pytest.importorskip("torch")
pytest.importorskip("gymnasium")
from rs3kit.baselines.sdpg import load_actor
from rs3kit.cli import main

TINY = ["--hidden", "8", "8", "--checkpoint-every", "1"]


def test_train_writes_an_actor_and_resumes_to_more_steps(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    argv = ["train", "sdpg", "pendulum", "--noise", "1", "--out", str(out), *TINY]
    assert main([*argv, "--steps", "300"]) == 0
    printed = capsys.readouterr().out
    assert "SDPG on the pendulum: noise s = 1 (unclipped), 300 steps in all, seed 0" in printed
    assert f"wrote {out}: actor.pt, checkpoint.pt, training.json (3 episodes" in printed
    summary = json.loads((out / "training.json").read_text())
    assert summary["steps"] == 300
    assert len(summary["returns"]) == 3
    actor, metadata = load_actor(out / "actor.pt")
    assert metadata["command"].startswith("rs3kit train sdpg pendulum --noise 1")
    assert metadata["seed"] == 0
    assert metadata["wall_seconds"] > 0
    assert (actor.first.out_features, actor.second.out_features) == (8, 8)
    # The same command with more steps goes on from the checkpoint.
    assert main([*argv, "--steps", "400"]) == 0
    assert "resuming at step 300" in capsys.readouterr().out
    resumed = json.loads((out / "training.json").read_text())
    assert resumed["steps"] == 400
    assert resumed["returns"][:3] == summary["returns"]
    assert len(resumed["returns"]) == 4


def test_other_settings_in_a_trained_folder_are_refused(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    argv = ["train", "sdpg", "pendulum", "--out", str(out), "--steps", "100", *TINY]
    assert main([*argv, "--noise", "1"]) == 0
    capsys.readouterr()
    assert main([*argv, "--noise", "2"]) == 2
    error = capsys.readouterr().err.strip()
    assert error.count("\n") == 0
    assert "holds a run with other settings (differing: noise)" in error
    assert main([*argv, "--noise", "2", "--overwrite"]) == 0
    assert json.loads((out / "settings.json").read_text())["noise"] == 2.0


def test_foreign_files_are_never_replaced(tmp_path, capsys) -> None:
    (tmp_path / "actor.pt").write_text("mine")
    argv = ["train", "sdpg", "cartpole", "--noise", "1", "--out", str(tmp_path), "--steps", "10"]
    assert main(argv) == 2
    assert "but did not write" in capsys.readouterr().err
    assert (tmp_path / "actor.pt").read_text() == "mine"


def test_set_changes_a_setting_and_the_command_repeats_it(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    argv = ["train", "sdpg", "pendulum", "--noise", "1", "--steps", "100", "--out", str(out)]
    extra = ["--set", "critic_lr=0.001", "--set", "batch_norm=false", *TINY]
    assert main([*argv, *extra]) == 0
    config = json.loads((out / "settings.json").read_text())["config"]
    assert (config["critic_lr"], config["batch_norm"], config["actor_lr"]) == (1e-3, False, 1e-4)
    _, metadata = load_actor(out / "actor.pt")
    assert metadata["command"].endswith("--hidden 8 8 --set critic_lr=0.001 --set batch_norm=false")
    # The recorded command, run again, is the same run: it resumes, nothing differs.
    repeated = [*metadata["command"].split()[1:], "--out", str(out), "--checkpoint-every", "1"]
    capsys.readouterr()
    assert main(repeated) == 0
    assert "resuming at step 100" in capsys.readouterr().out


def test_select_ships_the_kept_actor_with_the_lowest_held_out_cvar(tmp_path, capsys) -> None:
    import torch

    from rs3kit.baselines.sdpg import episode_costs
    from rs3kit.envs import pendulum_env

    out = tmp_path / "run"
    argv = ["train", "sdpg", "pendulum", "--noise", "1", "--steps", "300", "--out", str(out)]
    assert main([*argv, *TINY, "--select", "2"]) == 0
    printed = capsys.readouterr().out
    kept = sorted((out / "snapshots").glob("actor-*.pt"))
    assert len(kept) == 3  # one per episode's checkpoint, the last one included
    # Each kept actor scored independently: the CVaR(0.9) of two costs is the larger.
    env = pendulum_env(control_noise=1.0)
    scores = [max(episode_costs(load_actor(path)[0], env, 2, seed=7000)) for path in kept]
    # No gradient step before the warm-up's 256 transitions: the first two tie (the later wins).
    best = max(i for i, score in enumerate(scores) if score == min(scores))
    summary = json.loads((out / "training.json").read_text())["selection"]
    assert [s["cvar"] for s in summary["scores"]] == pytest.approx(scores)
    assert summary["step"] == 100 * (best + 1)
    assert f"selected the actor of step {summary['step']} of 3 kept actors" in printed
    shipped, metadata = load_actor(out / "actor.pt")
    chosen, _ = load_actor(kept[best])
    for name, tensor in chosen.state_dict().items():
        assert torch.equal(shipped.state_dict()[name], tensor), name
    assert metadata["selected_step"] == summary["step"]
    assert metadata["steps"] == 300
    assert metadata["command"].endswith("--select 2 --checkpoint-every 1")
    # Starting afresh clears the kept actors of the earlier run.
    assert main([*argv, "--hidden", "8", "8", "--overwrite"]) == 0
    assert not (out / "snapshots").exists()


def test_a_resumed_selection_has_the_uninterrupted_runs_candidates(tmp_path, capsys) -> None:
    def run(out, steps: int) -> dict:
        argv = ["train", "sdpg", "pendulum", "--noise", "1", "--out", str(out), "--steps"]
        tiny = ["--hidden", "8", "8", "--checkpoint-every", "2", "--select", "1"]
        assert main([*argv, str(steps), *tiny]) == 0
        return json.loads((out / "training.json").read_text())["selection"]

    # 100-step episodes: checkpoints at 200 and 400; the last actor (300) is scored, not kept.
    first = run(tmp_path / "resumed", 300)
    assert [score["step"] for score in first["scores"]] == [200, 300]
    resumed = run(tmp_path / "resumed", 400)
    uninterrupted = run(tmp_path / "uninterrupted", 400)
    assert [score["step"] for score in resumed["scores"]] == [200, 400]
    assert resumed == uninterrupted
    # The checkpoints are the candidates: another spacing is another run.
    argv = ["train", "sdpg", "pendulum", "--noise", "1", "--out", str(tmp_path / "resumed")]
    capsys.readouterr()
    assert main([*argv, "--hidden", "8", "8", "--select", "1", "--checkpoint-every", "3"]) == 2
    assert "(differing: checkpoint_every)" in capsys.readouterr().err


def test_another_config_names_the_fields_that_differ(tmp_path, capsys) -> None:
    argv = ["train", "sdpg", "pendulum", "--noise", "1", "--out", str(tmp_path), "--steps", "100"]
    assert main([*argv, *TINY]) == 0
    capsys.readouterr()
    assert main([*argv, *TINY, "--set", "critic_lr=0.001"]) == 2
    assert "(differing: config.critic_lr)" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["train", "sdpg", "pendulum", "--noise", "1", "--set", "tau"], "must be KEY=VALUE"),
        (["train", "sdpg", "pendulum", "--noise", "1", "--set", "tau=x"], "must be JSON"),
        (["train", "sdpg", "pendulum"], "--noise"),
        (["train", "sdpg", "acrobot", "--noise", "1"], "invalid choice"),
        (["train", "sdpg", "pendulum", "--noise", "-1"], "noise"),
        (["train", "sdpg", "pendulum", "--noise", "1", "--steps", "0"], "steps"),
        (["train", "sdpg", "pendulum", "--noise", "1", "--select", "-2"], "--select"),
    ],
)
def test_bad_arguments_are_one_line(argv, match, capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    assert match in capsys.readouterr().err


@pytest.mark.parametrize(
    ("setting", "match"),
    [("foo=1", "unknown SDPG settings ['foo']"), ("tau=2", "tau must be finite and in")],
)
def test_bad_settings_are_one_line_and_write_nothing(setting, match, tmp_path, capsys) -> None:
    out = tmp_path / "run"
    argv = ["train", "sdpg", "pendulum", "--noise", "1", "--out", str(out), "--set", setting]
    assert main(argv) == 2
    error = capsys.readouterr().err.strip()
    assert error.count("\n") == 0
    assert f"--set: {match}" in error
    assert not out.exists()


def test_a_recorded_list_setting_is_one_shell_word(tmp_path) -> None:
    out = tmp_path / "run"
    argv = ["train", "sdpg", "pendulum", "--noise", "1", "--steps", "100", "--out", str(out)]
    assert main([*argv, "--set", "hidden=[8, 8]", "--checkpoint-every", "1"]) == 0
    _, metadata = load_actor(out / "actor.pt")
    assert metadata["command"].endswith(" --set hidden=[8,8]")
    assert json.loads((out / "settings.json").read_text())["config"]["hidden"] == [8, 8]
