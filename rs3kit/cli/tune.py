"""``rs3kit tune``: Optuna studies of the Table 1 controllers, their report and export."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from rs3kit._validation import NOISE_MODELS
from rs3kit.cli._common import (
    OUTPUT_ROOT,
    UsageError,
    non_negative,
    positive_float,
    positive_int,
    seed,
    storage,
)
from rs3kit.experiments.settings import DEFAULT_SETTINGS


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add the ``tune`` command.

    Parameters
    ----------
    commands : argparse._SubParsersAction
        The subcommands of ``rs3kit``.
    """
    tune = commands.add_parser(
        "tune",
        help="tune a Table 1 controller with Optuna, inside the real-time budget",
        description=(
            "Tune one cell (SYSTEM, --noise, --policy) with Optuna's TPE sampler on the "
            "tuning seeds (5000 and up): the objective is CVaR(0.9) of the episode costs, "
            "episodes are pruning steps (median pruner), and a trial whose warm step "
            "exceeds the model's time step (one thread) is infeasible. The study lives in "
            "--storage and resumes when the command runs again. --report prints the best "
            "trials and writes Optuna's plots; --export writes a settings file with, of "
            "every study, the cheapest trial whose CVaR lies inside the best trial's 90 % "
            "bootstrap interval (the shipping rule). Needs pip install 'rs3kit[tune]'."
        ),
    )
    tune.add_argument("system", nargs="?", choices=("pendulum", "cartpole"), default=None)
    tune.add_argument("--noise", type=non_negative, default=None, help="control-noise std s")
    tune.add_argument("--policy", choices=("open_loop", "linear_feedback"), default="open_loop")
    tune.add_argument(
        "--noise-model",
        choices=NOISE_MODELS,
        default=None,
        help=f"the plant's noise model (default: the {DEFAULT_SETTINGS} settings')",
    )
    tune.add_argument("--trials", type=positive_int, default=20, help="trials to add (20)")
    tune.add_argument(
        "--minutes",
        type=positive_float,
        default=None,
        help="start no new trial after this many minutes (default: no limit)",
    )
    tune.add_argument(
        "--episodes", type=positive_int, default=10, help="tuning episodes per trial (10)"
    )
    tune.add_argument("--seed", type=seed, default=5000, help="first tuning seed (default 5000)")
    tune.add_argument(
        "--steps", type=positive_int, default=None, help="episode length (default: the task's)"
    )
    tune.add_argument(
        "--budget-ms",
        type=positive_float,
        default=None,
        help="warm-step budget in ms (default: the model's time step)",
    )
    tune.add_argument(
        "--storage",
        type=storage,
        required=True,
        metavar="sqlite:///FILE",
        help="the Optuna storage (an SQLite file; created if missing)",
    )
    tune.add_argument("--study", default=None, help="study name (default SYSTEM-S-POLICY-MODEL)")
    tune.add_argument(
        "--start-from",
        default=None,
        metavar="STUDY",
        help="a new study's second trial: the best of this study in the same storage "
        "(the first is always the hand settings)",
    )
    what = tune.add_mutually_exclusive_group()
    what.add_argument(
        "--report", action="store_true", help="print the best trials and write the plots"
    )
    what.add_argument(
        "--export",
        type=Path,
        default=None,
        metavar="FILE",
        help="write a settings TOML from the best feasible trial of every study (cells "
        "no study tuned keep the hand settings)",
    )
    tune.add_argument(
        "--out",
        type=Path,
        default=OUTPUT_ROOT / "tune",
        help=f"--report: folder of the plots (default {OUTPUT_ROOT / 'tune'})",
    )


def tune(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Run the ``tune`` command.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The ``rs3kit`` parser (its ``error`` exits on a usage error).
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    int
        The exit status.
    """
    from rs3kit.experiments import (
        TuningStudy,
        best_cell,
        export_settings,
        load_settings,
        settings_toml,
        tuning_report,
    )
    from rs3kit.experiments import tune as run_study

    studies = None if args.study is None else [args.study]
    if args.export is not None and not args.export.parent.is_dir():
        parser.error(f"--export: the folder {args.export.parent} does not exist")
    if args.report:
        try:
            text = tuning_report(args.storage, args.out, studies=studies)
        except ValueError as error:  # no such study in the storage: the input
            raise UsageError(str(error)) from None
        print(text)
        print(f"wrote the plots to {args.out}")
        return 0
    noise_model = args.noise_model or load_settings(DEFAULT_SETTINGS).noise_model
    if args.export is not None:
        try:
            settings = export_settings(
                args.storage,
                noise_model=noise_model,
                studies=studies,
                fallback=load_settings("hand"),
            )
        except ValueError as error:  # no (feasible) study in the storage: the input
            raise UsageError(str(error)) from None
        args.export.write_text(settings_toml(settings))
        tuned = sum("not_tuned" not in cell.provenance for cell in settings.cells)
        print(f"wrote {args.export}: {tuned} tuned cells, {len(settings.cells) - tuned} from hand")
        return 0
    if args.system is None or args.noise is None:
        parser.error("tune needs SYSTEM and --noise (or --report or --export)")
    study = TuningStudy(
        args.system,
        args.noise,
        args.policy,
        noise_model,
        args.episodes,
        seed=args.seed,
        budget_ms=args.budget_ms,
        steps=args.steps,
    )
    name = args.study or study.name
    print(
        f"tuning {name}: {args.trials} trials of {args.episodes} episodes (seeds from "
        f"{args.seed}), warm-step budget {study.budget_ms:g} ms, storage {args.storage}"
    )

    def show(_: Any, trial: Any) -> None:
        warm = trial.user_attrs.get("warm_step_ms", math.nan)
        state = trial.state.name.lower()
        if trial.user_attrs.get("feasible") is False:
            state = "infeasible"
        shown = "" if trial.value is None else f"CVaR {trial.value:8.2f}"
        reason = trial.system_attrs.get("fail_reason", "").strip().splitlines()
        why = f" ({reason[-1]})" if state == "fail" and reason else ""
        print(f"trial {trial.number:4d} {state:<10} {shown:<14} warm step {warm:7.2f} ms{why}")
        sys.stdout.flush()

    timeout = None if args.minutes is None else 60.0 * args.minutes
    start = None
    if args.start_from is not None:
        import optuna

        try:
            earlier = optuna.load_study(study_name=args.start_from, storage=args.storage)
        except KeyError:
            message = f"--start-from: {args.storage} holds no study named {args.start_from!r}"
            raise UsageError(message) from None
        start = best_cell(earlier)
    result = run_study(
        study,
        args.trials,
        args.storage,
        name=name,
        callback=show,
        timeout=timeout,
        start_from=start,
    )
    states = [t.state.name for t in result.trials]
    print(
        f"study {name}: {len(states)} trials stored ({states.count('COMPLETE')} complete, "
        f"{states.count('PRUNED')} pruned)"
    )
    return 0
