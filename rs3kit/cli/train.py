"""``rs3kit train sdpg``: train the paper's RL baseline on a Table 1 task, resumably."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from rs3kit._validation import NOISE_MODELS
from rs3kit.cli._common import (
    MARKER,
    OUTPUT_ROOT,
    UsageError,
    non_negative,
    plural,
    positive_int,
    prepare,
    seed,
)

#: What ``rs3kit train sdpg`` writes in its folder.
TRAIN_FILES = ("settings.json", "checkpoint.pt", "actor.pt", "training.json")
_WHAT = "rs3kit train sdpg"
# The original's NUM_STEPS_TRAIN (params.py of qsh-zh/CVaR-SDPG).
_DEFAULT_STEPS = 100_000


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add the ``train`` command.

    Parameters
    ----------
    commands : argparse._SubParsersAction
        The subcommands of ``rs3kit``.
    """
    train = commands.add_parser(
        "train",
        help="train the SDPG baseline on a Table 1 task (resumes where it stopped)",
        description=(
            "Train risk-sensitive SDPG (rs3kit.baselines.sdpg, the original work's "
            "hyperparameters unless given) on rs3kit/Pendulum-v0 or rs3kit/CartPole-v0 with "
            "control noise of std --noise. OUT gets settings.json, a checkpoint after every "
            "--checkpoint-every episodes, and at the end actor.pt and training.json (the "
            "episode returns, the wall time). Run the same command again to go on from the "
            "last checkpoint up to --steps. Needs torch and gymnasium."
        ),
    )
    train.add_argument("method", choices=("sdpg",), help="the baseline to train")
    train.add_argument("system", choices=("pendulum", "cartpole"), help="the Table 1 task")
    train.add_argument("--noise", type=non_negative, required=True, help="control-noise std s")
    train.add_argument(
        "--noise-model",
        choices=NOISE_MODELS,
        default="unclipped",
        help="where the noise enters the plant (default unclipped, the tuned settings')",
    )
    train.add_argument(
        "--steps",
        type=positive_int,
        default=_DEFAULT_STEPS,
        help=f"environment steps in all (default {_DEFAULT_STEPS}, the original's)",
    )
    train.add_argument("--seed", type=seed, default=0, help="training seed (default 0)")
    train.add_argument(
        "--hidden",
        type=positive_int,
        nargs=2,
        default=None,
        metavar=("H1", "H2"),
        help="hidden layer sizes (default 400 300, the original's)",
    )
    train.add_argument(
        "--set",
        type=_setting,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=(
            "another value of an SDPGConfig field, as JSON (repeatable; e.g. --set "
            "actor_lr=0.001 --set batch_norm=false)"
        ),
    )
    train.add_argument(
        "--checkpoint-every",
        type=positive_int,
        default=10,
        metavar="EPISODES",
        help="episodes between checkpoints (default 10)",
    )
    train.add_argument(
        "--out", type=Path, default=None, help=f"folder (default {OUTPUT_ROOT}/sdpg/SYSTEM-sS)"
    )
    train.add_argument(
        "--overwrite", action="store_true", help="start afresh in a folder that holds a run"
    )


def _setting(text: str) -> tuple[str, Any]:
    """``KEY=VALUE`` with a JSON value, as ``(key, value)``."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        message = f"must be KEY=VALUE, got {text!r}"
        raise argparse.ArgumentTypeError(message)
    try:
        return key.strip(), json.loads(value)
    except json.JSONDecodeError:
        message = f"the value of {key} must be JSON (a number, true, false, a list), got {value!r}"
        raise argparse.ArgumentTypeError(message) from None


def _config(args: argparse.Namespace) -> Any:
    """The SDPG settings of the command line (the original's, then --hidden, then --set)."""
    from rs3kit.baselines.sdpg import SDPGConfig

    values = SDPGConfig().to_dict()
    if args.hidden is not None:
        values["hidden"] = list(args.hidden)
    values.update(dict(args.set))
    try:
        return SDPGConfig.from_dict(values)
    except (TypeError, ValueError) as error:
        raise UsageError(f"--set: {error}") from None


def _settings(args: argparse.Namespace, config: Any) -> dict[str, Any]:
    """What fixes a training run (the folder's settings.json)."""
    return {
        "method": "sdpg",
        "system": args.system,
        "noise": args.noise,
        "noise_model": args.noise_model,
        "seed": args.seed,
        "config": config.to_dict(),
    }


def _folder(args: argparse.Namespace, settings: dict[str, Any]) -> tuple[Path, bool]:
    """The output folder, and whether it holds a run to resume."""
    out = OUTPUT_ROOT / "sdpg" / f"{args.system}-s{args.noise:g}" if args.out is None else args.out
    stored = out / "settings.json"
    marker = out / MARKER
    ours = marker.is_file() and marker.read_text().strip() == _WHAT
    present = [name for name in TRAIN_FILES if (out / name).is_file()]
    if present and not ours:
        message = (
            f"{out} holds files that {_WHAT} would replace ({', '.join(present)}) but did not "
            "write; move them or choose another --out"
        )
        raise UsageError(message)
    resumable = ours and stored.is_file() and (out / "checkpoint.pt").is_file()
    if resumable and not args.overwrite:
        earlier = json.loads(stored.read_text())
        if earlier != settings:
            changed = sorted(k for k in settings if earlier.get(k) != settings[k])
            message = (
                f"{out} holds a run with other settings (differing: {', '.join(changed)}); "
                "pass --overwrite to start afresh or choose another --out"
            )
            raise UsageError(message)
        return out, True
    prepare(out)
    for name in present:
        (out / name).unlink()
    marker.write_text(_WHAT + "\n")
    stored.write_text(json.dumps(settings, indent=1) + "\n")
    return out, False


def train(args: argparse.Namespace) -> int:
    """Run the ``train`` command.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    int
        The exit status.
    """
    import numpy as np

    from rs3kit._progress import Progress
    from rs3kit.baselines.sdpg import (
        SDPG,
        load_checkpoint,
        save_actor,
        save_checkpoint,
    )
    from rs3kit.envs import cartpole_env, pendulum_env

    config = _config(args)
    settings = _settings(args, config)
    out, resuming = _folder(args, settings)
    make_env = pendulum_env if args.system == "pendulum" else cartpole_env
    env = make_env(control_noise=args.noise, noise_model=args.noise_model)
    model = env.model
    agent = SDPG(
        model.nx,
        model.nu,
        model.control_lower,
        model.control_upper,
        angles=model.angle_states,
        config=config,
        seed=args.seed,
    )
    history: dict[str, Any] = {"returns": [], "wall_seconds": 0.0}
    rng = np.random.default_rng(args.seed)
    if resuming:
        rng, history = load_checkpoint(agent, out / "checkpoint.pt")
    remaining = args.steps - agent.steps
    print(
        f"SDPG on the {args.system}: noise s = {args.noise:g} ({args.noise_model}), "
        f"{plural(args.steps, 'step')} in all, seed {args.seed}, hidden {config.hidden}"
        + (f"; resuming at step {agent.steps}" if resuming else "")
    )
    start = time.perf_counter() - float(history["wall_seconds"])

    def record(progress: Progress) -> Any:
        counted = [agent.steps]

        def on_episode(trained: SDPG, episode_return: float) -> None:
            history["returns"].append(episode_return)
            history["wall_seconds"] = time.perf_counter() - start
            progress.update(trained.steps - counted[0], **{"return": f"{episode_return:.0f}"})
            counted[0] = trained.steps
            if trained.episodes % args.checkpoint_every == 0:
                save_checkpoint(trained, out / "checkpoint.pt", rng, **history)

        return on_episode

    if remaining > 0:
        with Progress(remaining, "sdpg steps", unit="step") as progress:
            agent.train(env, remaining, rng=rng, on_episode=record(progress))
    history["wall_seconds"] = time.perf_counter() - start
    save_checkpoint(agent, out / "checkpoint.pt", rng, **history)
    command = (
        f"rs3kit train sdpg {args.system} --noise {args.noise:g} --noise-model "
        f"{args.noise_model} --steps {args.steps} --seed {args.seed}"
        + ("" if args.hidden is None else f" --hidden {args.hidden[0]} {args.hidden[1]}")
        + "".join(f" --set {k}={json.dumps(v, separators=(',', ':'))}" for k, v in args.set)
    )
    save_actor(
        agent.actor,
        out / "actor.pt",
        command=command,
        seed=args.seed,
        steps=agent.steps,
        episodes=agent.episodes,
        wall_seconds=history["wall_seconds"],
        system=args.system,
        noise=args.noise,
        noise_model=args.noise_model,
    )
    returns = history["returns"]
    summary = {
        "command": command,
        "steps": agent.steps,
        "episodes": agent.episodes,
        "wall_seconds": history["wall_seconds"],
        "returns": returns,
    }
    (out / "training.json").write_text(json.dumps(summary, indent=1) + "\n")
    last = returns[-10:]
    tail = f", mean return of the last {len(last)} episodes {np.mean(last):.1f}" if last else ""
    print(
        f"wrote {out}: actor.pt, checkpoint.pt, training.json "
        f"({plural(agent.episodes, 'episode')}, {history['wall_seconds']:.0f} s{tail})"
    )
    return 0
