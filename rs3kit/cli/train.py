"""``rs3kit train sdpg``: train the paper's RL baseline on a Table 1 task, resumably."""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path
from typing import Any

from rs3kit._validation import NOISE_MODELS
from rs3kit.cli._common import (
    MARKER,
    OUTPUT_ROOT,
    UsageError,
    non_negative,
    non_negative_int,
    plural,
    positive_int,
    prepare,
    seed,
)

#: What ``rs3kit train sdpg`` writes in its folder.
TRAIN_FILES = ("settings.json", "checkpoint.pt", "actor.pt", "training.json")
_WHAT = "rs3kit train sdpg"
#: The actors kept at each checkpoint for ``--select`` (a folder of OUT).
SNAPSHOTS = "snapshots"
#: The first held-out seed of ``--select``: apart from Table 1's evaluation
#: seeds (1000 and up), the docs' second evaluation set (3000-3039) and the
#: tuning seeds (5000 and up).
SELECT_SEED = 7000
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
            "episode returns, the wall time). With --select N, the actor of every checkpoint "
            "is kept and actor.pt is the one with the lowest CVaR(0.9) of the cost over N "
            f"held-out episodes (seeds {SELECT_SEED} and up). Run the same command again to go "
            "on from the last checkpoint up to --steps. Needs torch and gymnasium."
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
        "--select",
        type=non_negative_int,
        default=0,
        metavar="EPISODES",
        help=(
            "keep the actor of every checkpoint and write as actor.pt the one with the lowest "
            f"CVaR(0.9) over EPISODES held-out episodes (seeds {SELECT_SEED} and up; default 0: "
            "the last actor)"
        ),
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
        "select": args.select,
        # With --select the checkpoints are the candidates; otherwise they change nothing.
        "checkpoint_every": args.checkpoint_every if args.select else None,
        "config": config.to_dict(),
    }


def _folder(args: argparse.Namespace, settings: dict[str, Any]) -> tuple[Path, bool]:
    """The output folder, and whether it holds a run to resume."""
    out = OUTPUT_ROOT / "sdpg" / f"{args.system}-s{args.noise:g}" if args.out is None else args.out
    stored = out / "settings.json"
    marker = out / MARKER
    ours = marker.is_file() and marker.read_text().strip() == _WHAT
    present = [name for name in TRAIN_FILES if (out / name).is_file()]
    present += [f"{SNAPSHOTS}/"] if (out / SNAPSHOTS).is_dir() else []
    if present and not ours:
        message = (
            f"{out} holds files that {_WHAT} would replace ({', '.join(present)}) but did not "
            "write; move them or choose another --out"
        )
        raise UsageError(message)
    resumable = ours and stored.is_file() and (out / "checkpoint.pt").is_file()
    if resumable and not args.overwrite:
        # Folders written before --select existed hold neither key.
        earlier = {"select": 0, "checkpoint_every": None} | json.loads(stored.read_text())
        if earlier != settings:
            changed = sorted(k for k in settings if k != "config" and earlier.get(k) != settings[k])
            before = earlier.get("config", {})
            changed += sorted(
                f"config.{k}" for k in settings["config"] if before.get(k) != settings["config"][k]
            )
            message = (
                f"{out} holds a run with other settings (differing: {', '.join(changed)}); "
                "pass --overwrite to start afresh or choose another --out"
            )
            raise UsageError(message)
        return out, True
    prepare(out)
    for name in TRAIN_FILES:
        (out / name).unlink(missing_ok=True)
    shutil.rmtree(out / SNAPSHOTS, ignore_errors=True)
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
                if args.select:  # first: a run resumed from the checkpoint keeps it
                    save_actor(trained.actor, _snapshot(out, trained.steps), steps=trained.steps)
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
        + (f" --select {args.select}" if args.select else "")
        # The checkpoints are the candidates of --select; otherwise they change nothing.
        + (f" --checkpoint-every {args.checkpoint_every}" if args.select else "")
    )
    actor, selection = agent.actor, None
    if args.select:
        env = make_env(control_noise=args.noise, noise_model=args.noise_model)
        actor, selection = _select(out, args.select, env, last=(agent.actor, agent.steps))
    save_actor(
        actor,
        out / "actor.pt",
        command=command,
        seed=args.seed,
        steps=agent.steps,
        episodes=agent.episodes,
        wall_seconds=history["wall_seconds"],
        system=args.system,
        noise=args.noise,
        noise_model=args.noise_model,
        **({} if selection is None else {"selected_step": selection["step"]}),
    )
    returns = history["returns"]
    summary = {
        "command": command,
        "steps": agent.steps,
        "episodes": agent.episodes,
        "wall_seconds": history["wall_seconds"],
        "returns": returns,
    }
    if selection is not None:
        summary["selection"] = selection
    (out / "training.json").write_text(json.dumps(summary, indent=1) + "\n")
    last = returns[-10:]
    tail = f", mean return of the last {len(last)} episodes {np.mean(last):.1f}" if last else ""
    print(
        f"wrote {out}: actor.pt, checkpoint.pt, training.json"
        + (f", {SNAPSHOTS}/" if args.select else "")
        + f" ({plural(agent.episodes, 'episode')}, {history['wall_seconds']:.0f} s{tail})"
    )
    return 0


def _snapshot(out: Path, step: int) -> Path:
    """The file of the actor kept at a step (the folder made if missing)."""
    folder = out / SNAPSHOTS
    folder.mkdir(exist_ok=True)
    return folder / f"actor-{step:09d}.pt"


def _select(
    out: Path, episodes: int, env: Any, *, last: tuple[Any, int]
) -> tuple[Any, dict[str, Any]]:
    """The actor with the lowest held-out CVaR(0.9), and every one's scores.

    The candidates are the kept actors (one per checkpoint) and ``last``, the
    final actor and its step, unless a checkpoint kept it already; it is not
    written, so a resumed run's candidates are the uninterrupted run's.
    """
    import numpy as np

    from rs3kit.baselines.sdpg import episode_costs, load_actor
    from rs3kit.risk import CVaR

    cvar = CVaR(0.9)
    kept = [load_actor(path) for path in sorted((out / SNAPSHOTS).glob("actor-*.pt"))]
    candidates = [(actor, int(metadata["steps"])) for actor, metadata in kept]
    if not candidates or candidates[-1][1] != last[1]:
        candidates.append(last)
    scores, best = [], None
    for actor, step in candidates:
        costs = episode_costs(actor, env, episodes, seed=SELECT_SEED)
        score = {
            "step": step,
            "mean": float(np.mean(costs)),
            "cvar": float(cvar(costs[None])[0]),
        }
        scores.append(score)
        if best is None or score["cvar"] <= best[1]["cvar"]:  # ties: the later actor
            best = (actor, score)
    assert best is not None  # the last actor is always a candidate
    chosen = best[1]
    print(
        f"selected the actor of step {chosen['step']} of {plural(len(scores), 'kept actor')}: "
        f"CVaR(0.9) {chosen['cvar']:.1f}, mean {chosen['mean']:.1f} over "
        f"{plural(episodes, 'held-out episode')} (seeds {SELECT_SEED}-{SELECT_SEED + episodes - 1})"
    )
    selection = {
        "episodes": episodes,
        "seed": SELECT_SEED,
        "risk": "CVaR(0.9) of the cost",
        "step": chosen["step"],
        "scores": scores,
    }
    return best[0], selection
