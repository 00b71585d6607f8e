"""The ``rs3kit`` command.

Every error ends the command with one line on stderr, ``rs3kit: error: ...``,
and a non-zero status: 2 for a usage error (bad arguments, an output folder
that holds another run), 1 for a failure while running. ``--debug`` shows the
traceback instead.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any, NoReturn

from rs3kit import __version__
from rs3kit._validation import NOISE_MODELS
from rs3kit.experiments.belief import BELIEF_SETUPS
from rs3kit.experiments.settings import DEFAULT_SETTINGS, PACKAGED

BELIEF_NAMES = tuple(BELIEF_SETUPS)

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (and exit code 2)."""

    def error(self, message: str) -> NoReturn:
        """Print ``rs3kit: error: ...`` on one line and exit with status 2.

        Parameters
        ----------
        message : str
            What was wrong.
        """
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        message = f"must be a positive integer, got {text}"
        raise argparse.ArgumentTypeError(message)
    return value


def _non_negative(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value >= 0):
        message = f"must be a finite non-negative number, got {text}"
        raise argparse.ArgumentTypeError(message)
    return value


def _level(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and 0.0 <= value < 1.0):
        message = f"must be a risk level in [0, 1), got {text}"
        raise argparse.ArgumentTypeError(message)
    return value


def _address(text: str) -> str:
    if not re.fullmatch(r"([a-z][a-z0-9+]*://)?(\[[0-9a-fA-F:.]+\]|[^\s:/\[\]]+):\d{1,5}", text):
        message = f"must be an address [PROTOCOL://]HOST:PORT (tcp://10.0.0.5:8786), got {text!r}"
        raise argparse.ArgumentTypeError(message)
    return text


def _settings(text: str) -> str:
    if text in PACKAGED or Path(text).is_file():
        return text
    message = f"{text!r} is neither packaged settings ({', '.join(PACKAGED)}) nor a file"
    raise argparse.ArgumentTypeError(message)


def _positive_float(text: str) -> float:
    value = _non_negative(text)
    if value == 0:
        message = f"must be positive, got {text!r}"
        raise argparse.ArgumentTypeError(message)
    return value


def _storage(text: str) -> str:
    prefix = "sqlite:///"
    if not text.startswith(prefix) or len(text) == len(prefix):
        message = f"must be sqlite:///FILE, got {text!r}"
        raise argparse.ArgumentTypeError(message)
    folder = Path(text.removeprefix(prefix)).parent
    if not folder.is_dir():
        message = f"the folder {folder} of {text!r} does not exist"
        raise argparse.ArgumentTypeError(message)
    return text


def _seed(text: str) -> int:
    value = int(text)
    if value < 0:
        message = f"must be a non-negative integer, got {text}"
        raise argparse.ArgumentTypeError(message)
    return value


def _parser() -> argparse.ArgumentParser:
    """Build the argument parser.

    Returns
    -------
    argparse.ArgumentParser
        The parser of the ``rs3kit`` command.
    """
    parser = _Parser(prog="rs3kit", description="Risk-sensitive stochastic search (RS3) MPC.")
    parser.add_argument("--version", action="version", version=f"rs3kit {__version__}")
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of an error (for bug reports)"
    )
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = commands.add_parser(
        "run",
        help="run RS3 MPC on a system and summarise the episode costs",
        description=(
            "Run the RS3 controller on a swing-up task of the paper's comparison "
            "(control noise N(0, s^2), known state) and report the mean, VaR(0.9) "
            "and CVaR(0.9) of the episode costs."
        ),
    )
    run.add_argument("system", nargs="?", default="pendulum", choices=("pendulum", "cartpole"))
    run.add_argument(
        "--noise", type=_non_negative, default=1.0, help="control-noise std s (default 1)"
    )
    run.add_argument("--episodes", type=_positive_int, default=10, help="episodes (default 10)")
    run.add_argument(
        "--steps", type=_positive_int, default=None, help="episode length (default: the setting's)"
    )
    run.add_argument("--seed", type=_seed, default=1000, help="first episode seed (default 1000)")
    run.add_argument(
        "--risk",
        choices=("cvar", "mean", "worst"),
        default="cvar",
        help="risk measure (default cvar)",
    )
    run.add_argument(
        "--out",
        type=Path,
        default=Path("rs3kit-output"),
        help="output folder (default rs3kit-output)",
    )
    _setting_arguments(run)
    run.add_argument(
        "--policy",
        choices=("open_loop", "linear_feedback"),
        default="open_loop",
        help="policy class (default open_loop, the paper's)",
    )
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an earlier run in the output folder (its files are removed first)",
    )
    reproduce = commands.add_parser(
        "reproduce",
        help="reproduce a result of the paper",
        description=(
            "table1: RS3 (CVaR 0.9) and the risk-neutral MPPI baseline (same budget, "
            "same seeds) on every setting of the paper's Table 1, next to the paper's "
            "RS3 and SDPG rows. risk: RS3 against MPPI at the highest noise of each system "
            "(pendulum s = 3, cart-pole s = 2), 200 episodes, with paired-bootstrap intervals "
            "of the CVaR difference. belief NAME: RS3 on a particle filter's belief, with and "
            "without estimation; NAME is one of " + ", ".join(BELIEF_NAMES) + " or all."
        ),
    )
    reproduce.add_argument("experiment", choices=("table1", "belief", "risk"))
    reproduce.add_argument("name", nargs="?", default=None, help="the belief experiment")
    reproduce.add_argument(
        "--quick",
        action="store_true",
        help="table1: 10 episodes per setting instead of 50; risk: 40 instead of 200; "
        "belief: 2 instead of 5",
    )
    reproduce.add_argument(
        "--episodes", type=_positive_int, default=None, help="episodes per setting"
    )
    reproduce.add_argument(
        "--seed",
        type=_seed,
        default=None,
        help="first episode seed (default 1000 for table1, 2000 for belief)",
    )
    reproduce.add_argument("--out", type=Path, default=Path("rs3kit-output"), help="output folder")
    _setting_arguments(reproduce)
    where = reproduce.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        help="table1: run the episodes on a new Dask LocalCluster of N workers "
        "(default: a local process pool, one worker per core)",
    )
    where.add_argument(
        "--scheduler",
        type=_address,
        default=None,
        help="table1: run the episodes on a running Dask scheduler, tcp://HOST:PORT",
    )
    tune = commands.add_parser(
        "tune",
        help="tune a Table 1 controller with Optuna, inside the real-time budget",
        description=(
            "Tune one cell (SYSTEM, --noise, --policy) with Optuna's TPE sampler on the "
            "tuning seeds (5000 and up): the objective is CVaR(0.9) of the episode costs, "
            "episodes are pruning steps (median pruner), and a trial whose warm step "
            "exceeds the model's time step (one thread) is infeasible. The study lives in "
            "--storage and resumes when the command runs again. --report prints the best "
            "trials and writes Optuna's plots; --export writes a settings file from the "
            "best trial of every study. Needs pip install 'rs3kit[tune]'."
        ),
    )
    tune.add_argument("system", nargs="?", choices=("pendulum", "cartpole"), default=None)
    tune.add_argument("--noise", type=_non_negative, default=None, help="control-noise std s")
    tune.add_argument("--policy", choices=("open_loop", "linear_feedback"), default="open_loop")
    tune.add_argument(
        "--noise-model",
        choices=NOISE_MODELS,
        default=None,
        help=f"the plant's noise model (default: the {DEFAULT_SETTINGS} settings')",
    )
    tune.add_argument("--trials", type=_positive_int, default=20, help="trials to add (20)")
    tune.add_argument(
        "--minutes",
        type=_positive_float,
        default=None,
        help="start no new trial after this many minutes (default: no limit)",
    )
    tune.add_argument(
        "--episodes", type=_positive_int, default=10, help="tuning episodes per trial (10)"
    )
    tune.add_argument("--seed", type=_seed, default=5000, help="first tuning seed (default 5000)")
    tune.add_argument(
        "--steps", type=_positive_int, default=None, help="episode length (default: the task's)"
    )
    tune.add_argument(
        "--budget-ms",
        type=_positive_float,
        default=None,
        help="warm-step budget in ms (default: the model's time step)",
    )
    tune.add_argument(
        "--storage",
        type=_storage,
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
        "--out", type=Path, default=Path("rs3kit-output"), help="--report: folder of the plots"
    )
    report = commands.add_parser(
        "report",
        help="the table, intervals and histograms of a stored sweep",
        description="Write DIR/report.md (the table with bootstrap intervals, cost "
        "histograms) from the per-episode results stored by `rs3kit reproduce table1 --out`.",
    )
    report.add_argument(
        "directory", type=Path, help="the sweep's folder (OUT/table1/SETTINGS-NOISE_MODEL)"
    )
    demo = commands.add_parser(
        "demo",
        help="minimise the CVaR and the mean of (u - xi)^2, xi ~ Exponential(1)",
        description="RS3 on a static problem whose CVaR- and mean-optimal answers differ.",
    )
    demo.add_argument("--seed", type=_seed, default=0, help="random seed (default 0)")
    demo.add_argument(
        "--gamma", type=_level, default=0.9, help="CVaR level in [0, 1) (default 0.9)"
    )
    return parser


def _setting_arguments(command: argparse.ArgumentParser) -> None:
    """The ``--settings`` and ``--noise-model`` options of ``run`` and ``reproduce``."""
    command.add_argument(
        "--settings",
        type=_settings,
        default=None,
        metavar="NAME|FILE",
        help=f"controller settings: {' or '.join(PACKAGED)} (packaged) or a TOML file "
        f"(default {DEFAULT_SETTINGS})",
    )
    command.add_argument(
        "--noise-model",
        choices=NOISE_MODELS,
        default=None,
        help="where the plant's control noise enters: clipped, clip(u + w), or "
        "unclipped, clip(u) + w (default: the settings file's)",
    )


def _prepare(out: Path) -> None:
    """Create the output folder and check that it takes files, before a long run."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as error:
        reason = error.strerror or str(error)
        message = f"cannot write to the output folder {out}: {reason}"
        raise OSError(message) from error


# What `rs3kit run` writes into its folder.
_RUN_FILES = ("summary.json", "episode_*.npz", "trajectories.png", "costs.png")


def _earlier_run(out: Path) -> list[Path]:
    """The files of an earlier ``rs3kit run`` in ``out``."""
    if not out.is_dir():
        return []
    return sorted(path for pattern in _RUN_FILES for path in out.glob(pattern))


def _run(args: argparse.Namespace) -> int:
    """The ``run`` command."""
    from dataclasses import replace

    from rs3kit.experiments import RISKS, load_settings, run_setup

    setup = load_settings(args.settings).setup(
        args.system, args.noise, args.policy, noise_model=args.noise_model
    )
    if args.steps is not None:
        setup = replace(setup, steps=args.steps)
    earlier = _earlier_run(args.out)
    if earlier and not args.overwrite:
        names = ", ".join(sorted({path.name for path in earlier})[:3])
        sys.stderr.write(
            f"rs3kit: error: {args.out} holds an earlier run ({len(earlier)} files: {names}"
            f"{', ...' if len(earlier) > 3 else ''}); pass --overwrite to replace it or choose "
            "another --out\n"
        )
        return 2
    _prepare(args.out)
    for path in earlier:
        path.unlink()
    start = time.perf_counter()
    evaluation, trajectories = run_setup(
        setup, args.episodes, risk=RISKS[args.risk], seed=args.seed, progress=sys.stderr.isatty()
    )
    wall = time.perf_counter() - start
    solve_times = [t.solve_times for t in trajectories]
    per_step_ms = 1e3 * float(sum(s.sum() for s in solve_times) / sum(s.size for s in solve_times))
    print(
        f"RS3 MPC on {setup.system}: noise s = {setup.noise} ({setup.noise_model}), "
        f"{args.episodes} episodes of {setup.steps} steps, risk {args.risk}, "
        f"{setup.policy.replace('_', '-')} policy, settings {args.settings}"
    )
    print(f"{'mean':>10}{'VaR 0.9':>10}{'CVaR 0.9':>10}{'ms/step':>10}{'wall s':>9}")
    print(
        f"{evaluation.mean:10.1f}{evaluation.var:10.1f}{evaluation.cvar:10.1f}{per_step_ms:10.1f}{wall:9.1f}"
    )
    args.out.mkdir(parents=True, exist_ok=True)
    summary = {
        "system": setup.system,
        "noise": setup.noise,
        "gamma": setup.gamma,
        "episodes": args.episodes,
        "costs": evaluation.costs.tolist(),
        "mean": evaluation.mean,
        "var": evaluation.var,
        "cvar": evaluation.cvar,
        "wall_time_s": wall,
        "ms_per_step": per_step_ms,
        "risk": args.risk,
        "settings": str(args.settings),
        "seeds": evaluation.seeds.tolist(),
        "config": json.loads(json.dumps(asdict(setup), default=repr)),
    }
    summary["config"]["controller"]["step_size"] = repr(setup.controller.step_size)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    for index, trajectory in enumerate(trajectories):
        trajectory.save(args.out / f"episode_{index:03d}.npz")
    if not args.no_figures:
        from rs3kit.experiments import make_model
        from rs3kit.plotting import plot_cost_histogram, plot_trajectories

        model = make_model(setup)
        plot_trajectories(
            trajectories,
            args.out / "trajectories.png",
            state_names=model.state_names,
            control_names=model.control_names,
            dt=model.dt,
        )
        plot_cost_histogram(evaluation.costs, args.out / "costs.png", gamma=setup.gamma)
    print(f"wrote {args.out / 'summary.json'}")
    return 0


def _reproduce_belief(args: argparse.Namespace) -> int:
    """The ``reproduce belief NAME`` command."""
    from rs3kit.experiments.belief import run_belief, write_runs
    from rs3kit.plotting import plot_belief, plot_trajectories

    names = list(BELIEF_SETUPS) if args.name == "all" else [args.name]
    episodes = args.episodes or (2 if args.quick else 5)
    seed = 2000 if args.seed is None else args.seed
    _prepare(args.out)
    print(f"RS3 (CVaR 0.9) on a particle filter's belief: {episodes} episodes, seeds from {seed}")
    print(
        f"{'experiment':<22}{'estimation':>11}{'mean':>9}{'CVaR 0.9':>10}{'final err':>10}"
        f"{'estimate':>10}{'wall s':>8}"
    )
    for name in names:
        setup = BELIEF_SETUPS[name]
        folder = args.out / name
        folder.mkdir(parents=True, exist_ok=True)
        runs = []
        for estimate in (True, False):
            run, trajectories = run_belief(
                setup, episodes, estimate=estimate, seed=seed, progress=sys.stderr.isatty()
            )
            runs.append(run)
            label = "with" if estimate else "without"
            estimates = run.parameter_estimate
            shown = float(estimates[:, 0].mean()) if estimates.size else math.nan
            print(
                f"{name:<22}{label:>11}{run.mean:9.1f}{run.cvar:10.1f}"
                f"{run.final_error.mean():10.3f}{shown:10.3f}{run.wall_time_s:8.1f}"
            )
            model = setup.model()
            for index, trajectory in enumerate(trajectories):
                trajectory.save(folder / f"{label}_{index:03d}.npz")
            plot_trajectories(
                trajectories,
                folder / f"trajectories_{label}.png",
                state_names=model.state_names,
                control_names=model.control_names,
                dt=model.dt,
            )
            estimated = list(setup.prior) if estimate and setup.case == "parameter" else []
            plot_belief(
                trajectories[0],
                folder / f"belief_{label}.png",
                names=[*model.state_names, *estimated],
                dt=model.dt,
                true_parameters=[setup.true_parameters[n] for n in estimated],
            )
        write_runs(runs, folder / "results.json")
    print(f"wrote {args.out}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    """The ``reproduce`` command."""
    from dataclasses import asdict as as_dict

    if args.experiment == "belief":
        return _reproduce_belief(args)

    from contextlib import nullcontext

    from rs3kit.experiments import (
        METHODS,
        PAPER_TABLE1,
        SETTINGS,
        Table1Row,
        format_table1,
        load_settings,
    )
    from rs3kit.experiments.report import risk_differences, summarise, write_report
    from rs3kit.experiments.sweep import ResultStore, dask_executor, run_sweep, table1_tasks

    risk = args.experiment == "risk"
    episodes = args.episodes or (
        (40 if args.quick else 200) if risk else (10 if args.quick else 50)
    )
    seed = 1000 if args.seed is None else args.seed
    settings = load_settings(args.settings)
    noise_model = args.noise_model or settings.noise_model
    _prepare(args.out)
    folder = args.out / args.experiment / f"{Path(args.settings).stem}-{noise_model}"
    cells = [("pendulum", 3.0), ("cartpole", 2.0)] if risk else SETTINGS
    tasks = table1_tasks(
        episodes,
        seed=seed,
        cells=cells,
        methods=("RS3", "MPPI") if risk else METHODS,
        settings=args.settings,
        noise_model=noise_model,
    )
    store = ResultStore(
        folder,
        {
            "sweep": args.experiment,
            "episodes": episodes,
            "seed": seed,
            "settings": str(args.settings),
            "noise_model": noise_model,
        },
    )
    start = time.perf_counter()
    where = (
        dask_executor(workers=args.workers, scheduler=args.scheduler)
        if args.workers or args.scheduler
        else nullcontext(None)
    )
    with where as executor:
        summary = run_sweep(tasks, store, executor=executor, progress=sys.stderr.isatty())
    keys = {task.key for task in tasks}
    counts = (
        f"{summary.completed} episodes run, {summary.skipped} already stored, "
        f"{summary.failed} failed; wall time {time.perf_counter() - start:.0f} s"
    )
    write_report(folder)
    if risk:
        print(
            f"Risk sensitivity: RS3 (CVaR 0.9) against MPPI (mean), {episodes} episodes from "
            f"seed {seed}, settings {args.settings}, {noise_model} noise"
        )
        print(
            f"{'setting':<14}{'CVaR RS3':>10}{'CVaR MPPI':>11}{'difference [90 % CI]':>26}"
            f"{'mean difference [90 % CI]':>31}"
        )
        for d in risk_differences(store, keys):
            cvar = _with_interval(d.cvar_difference, d.cvar_difference_ci)
            mean = _with_interval(d.mean_difference, d.mean_difference_ci)
            setting = f"{d.system[:4]} {d.noise}"
            print(f"{setting:<14}{d.cvar_rs3:10.1f}{d.cvar_mppi:11.1f}{cvar:>26}{mean:>31}")
        print(counts)
        print(f"wrote {folder / 'report.md'}")
        return 0 if summary.failed == 0 else 1
    rows = [
        Table1Row(r.system, r.noise, r.method, r.mean, r.var, r.cvar, r.episodes)
        for r in summarise(store, keys)
    ]
    for system, table in PAPER_TABLE1.items():
        for method, by_noise in table.items():
            for noise, (mean, var, cvar) in by_noise.items():
                rows.append(Table1Row(system, noise, f"{method} (paper)", mean, var, cvar, 0))
    print(
        f"Table 1: episode costs over {episodes} seeded episodes per setting (noise std s), "
        f"settings {args.settings}, {noise_model} noise"
    )
    print(format_table1(rows))
    print(counts)
    (folder / "table1.json").write_text(json.dumps([as_dict(row) for row in rows], indent=2))
    print(f"wrote {folder / 'table1.json'} and {folder / 'report.md'}")
    return 0 if summary.failed == 0 else 1


def _with_interval(value: float, interval: tuple[float, float]) -> str:
    """``+1.2 [-0.3, +2.5]``."""
    return f"{value:+.1f} [{interval[0]:+.1f}, {interval[1]:+.1f}]"


def _tune(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """The ``tune`` command."""
    from rs3kit.experiments import (
        TuningStudy,
        best_cell,
        export_settings,
        load_settings,
        settings_toml,
        tune,
        tuning_report,
    )

    studies = None if args.study is None else [args.study]
    if args.report:
        print(tuning_report(args.storage, args.out, studies=studies))
        print(f"wrote the plots to {args.out}")
        return 0
    noise_model = args.noise_model or load_settings(DEFAULT_SETTINGS).noise_model
    if args.export is not None:
        settings = export_settings(
            args.storage,
            noise_model=noise_model,
            studies=studies,
            fallback=load_settings("hand"),
        )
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

        start = best_cell(optuna.load_study(study_name=args.start_from, storage=args.storage))
    result = tune(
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


def _report(args: argparse.Namespace) -> int:
    """The ``report`` command."""
    from rs3kit.experiments.report import write_report

    target = write_report(args.directory)
    print(f"wrote {target}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    """The ``demo`` command."""
    from rs3kit.demo import run_demo

    results = run_demo(seed=args.seed, gamma=args.gamma)
    print("RS3 on J(u, xi) = (u - xi)^2, xi ~ Exponential(1), 4000 shared scenarios")
    print(f"{'risk measure':<18}{'RS3 answer':>12}{'grid optimum':>14}{'risk':>10}")
    for result in results:
        print(
            f"{result.risk!r:<18}{result.answer:>12.4f}"
            f"{result.reference:>14.4f}{result.risk_of_answer:>10.4f}"
        )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``rs3kit`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status.
    """
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return _dispatch(parser, args)
    except KeyboardInterrupt:
        if args.debug:
            raise
        sys.stderr.write("rs3kit: interrupted\n")
        return 130
    except Exception as error:
        if args.debug:
            raise
        lines = str(error).strip().splitlines()
        reason = lines[0] if lines else type(error).__name__
        if not isinstance(error, (OSError, ValueError, ImportError)):  # likely a bug
            reason += f" ({type(error).__name__}; rerun with --debug for the traceback)"
        sys.stderr.write(f"rs3kit: error: {reason}\n")
        return 1


def _dispatch(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Run the chosen command; return its exit status."""
    if args.command in ("run", "reproduce") and getattr(args, "experiment", None) != "belief":
        args.settings = args.settings or DEFAULT_SETTINGS
    if args.command == "run":
        return _run(args)
    if args.command == "reproduce":
        if args.experiment == "belief" and args.name not in (*BELIEF_NAMES, "all"):
            parser.error(
                f"reproduce belief needs NAME, one of {', '.join(BELIEF_NAMES)} or all "
                f"(got {args.name!r})"
            )
        if args.experiment == "belief" and (
            args.settings is not None or args.noise_model is not None
        ):
            parser.error("--settings and --noise-model are options of reproduce table1 and risk")
        if args.experiment in ("table1", "risk") and args.name is not None:
            parser.error(f"reproduce {args.experiment} takes no NAME (got {args.name!r})")
        return _reproduce(args)
    if args.command == "report":
        return _report(args)
    if args.command == "tune":
        return _tune(parser, args)
    return _demo(args)


if __name__ == "__main__":
    sys.exit(main())
