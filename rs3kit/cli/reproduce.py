"""``rs3kit reproduce`` (Table 1, the risk comparisons, belief) and ``rs3kit report``."""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import shutil
import time
from pathlib import Path
from typing import TYPE_CHECKING

from rs3kit.cli._common import (
    OUTPUT_ROOT,
    WARM_STEP_NOTE,
    UsageError,
    address,
    claim,
    listing,
    plural,
    positive_int,
    prepare,
    seed,
    setting_arguments,
)
from rs3kit.experiments.belief import BELIEF_SETUPS
from rs3kit.experiments.risk_tasks import RISK_TASKS

if TYPE_CHECKING:
    from rs3kit.experiments.report import RiskDifference
    from rs3kit.experiments.risk_tasks import RiskTask, RiskTaskResult
    from rs3kit.experiments.table1 import Table1Row

BELIEF_NAMES = tuple(BELIEF_SETUPS)
RISK_TASK_NAMES = tuple(RISK_TASKS)

# The folders a sweep's store keeps (rs3kit.experiments.sweep.ResultStore).
_STORE_PARTS = ("done", "failed", "quarantine", "config.json")


def add_parsers(commands: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` and ``report`` commands.

    Parameters
    ----------
    commands : argparse._SubParsersAction
        The subcommands of ``rs3kit``.
    """
    reproduce = commands.add_parser(
        "reproduce",
        help="reproduce a result of the paper",
        description=(
            "table1: RS3 (CVaR 0.9) and the risk-neutral MPPI baseline (same budget, "
            "same seeds) on every setting of the paper's Table 1, next to the paper's "
            "RS3 and SDPG rows (--sdpg adds rs3kit's trained SDPG actors). risk: RS3 against "
            "MPPI at the highest noise of each system (pendulum s = 3, cart-pole s = 2), 200 "
            "episodes, with paired-bootstrap intervals "
            "of the CVaR difference. risk TASK: the tasks where risk matters ("
            + ", ".join(RISK_TASK_NAMES)
            + " or all): RS3, RS3 with the risk constraint, RS3 with spline plans, MPPI, CEM "
            "and iCEM at an equal "
            "budget, 200 episodes, violation and success rates, cost statistics with bootstrap "
            "intervals, trajectory fans (OUT/risk/TASK). belief NAME: RS3 on a particle "
            "filter's belief, with and without estimation; NAME is one of "
            + ", ".join(BELIEF_NAMES)
            + " or all. "
            "table1 and risk store every episode in OUT/EXPERIMENT/SETTINGS-NOISE_MODEL and "
            "resume there when run again."
        ),
    )
    reproduce.add_argument("experiment", choices=("table1", "belief", "risk"))
    reproduce.add_argument(
        "name", nargs="?", default=None, help="the belief experiment, or the risk task"
    )
    reproduce.add_argument(
        "--quick",
        action="store_true",
        help="table1: 10 episodes per setting instead of 50; risk (and risk TASK): 40 "
        "instead of 200; belief: 2 instead of 5",
    )
    reproduce.add_argument(
        "--episodes", type=positive_int, default=None, help="episodes per setting"
    )
    reproduce.add_argument(
        "--seed",
        type=seed,
        default=None,
        help="first episode seed (default 1000 for table1 and risk, 2000 for belief)",
    )
    reproduce.add_argument(
        "--out",
        type=Path,
        default=OUTPUT_ROOT,
        help=f"output root (default {OUTPUT_ROOT}): OUT/table1/..., OUT/risk/..., OUT/belief/NAME",
    )
    reproduce.add_argument(
        "--overwrite",
        action="store_true",
        help="start afresh: remove the stored episodes (table1, risk) or the earlier "
        "output (belief) first",
    )
    reproduce.add_argument(
        "--front",
        action="store_true",
        help="risk TASK: sweep the risk-neutral family (MPPI over five soft penalty weights) "
        "and RS3 (over gamma and the constraint level) on the same episodes; write "
        "front.json and front.png (OUT/risk/TASK)",
    )
    reproduce.add_argument(
        "--sdpg",
        nargs="?",
        const="",
        default=None,
        type=str,
        metavar="DIR",
        help="table1: add the row of trained SDPG actors, evaluated on the same seeds: "
        "DIR/SYSTEM-sS/actor.pt from `rs3kit train sdpg` (without DIR: the actors shipped "
        "with rs3kit); needs torch",
    )
    setting_arguments(reproduce)
    where = reproduce.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        help="table1: run the episodes on a new Dask LocalCluster of N workers; risk TASK: "
        "N processes (default: a local process pool, one worker per core)",
    )
    where.add_argument(
        "--scheduler",
        type=address,
        default=None,
        help="table1: run the episodes on a running Dask scheduler, tcp://HOST:PORT",
    )
    report = commands.add_parser(
        "report",
        help="the table, intervals and histograms of stored sweeps",
        description="Write report.md (the table with bootstrap intervals, cost histograms) "
        "for every sweep stored by `rs3kit reproduce table1|risk` in DIR or under it.",
    )
    report.add_argument(
        "directory",
        type=Path,
        help="a sweep's folder (OUT/table1/SETTINGS-NOISE_MODEL) or a folder above sweeps",
    )


def check(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse argument combinations that mean nothing (usage errors, status 2).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The ``rs3kit`` parser (its ``error`` exits).
    args : argparse.Namespace
        The parsed arguments.
    """
    if args.experiment == "belief" and args.name not in (*BELIEF_NAMES, "all"):
        parser.error(
            f"reproduce belief needs NAME, one of {', '.join(BELIEF_NAMES)} or all "
            f"(got {args.name!r})"
        )
    if args.experiment == "belief" and (args.settings is not None or args.noise_model is not None):
        parser.error("--settings and --noise-model are options of reproduce table1 and risk")
    if args.experiment != "table1" and args.sdpg is not None:
        parser.error("--sdpg is an option of reproduce table1")
    if args.sdpg is not None:
        _check_sdpg(parser, args.sdpg)
    if args.experiment == "table1" and args.name is not None:
        parser.error(f"reproduce table1 takes no NAME (got {args.name!r})")
    if args.experiment == "risk" and args.name is not None:
        if args.name not in (*RISK_TASK_NAMES, "all"):
            parser.error(
                f"reproduce risk TASK needs one of {', '.join(RISK_TASK_NAMES)} or all "
                f"(got {args.name!r}); without TASK it compares RS3 and MPPI on the swing-ups"
            )
        if args.settings is not None or args.noise_model is not None or args.scheduler:
            parser.error(
                "--settings, --noise-model and --scheduler are options of reproduce table1 "
                "and of risk without TASK"
            )


def _check_sdpg(parser: argparse.ArgumentParser, folder: str) -> None:
    """Refuse ``--sdpg`` before the sweep runs if it cannot give a row."""
    import importlib.util

    from rs3kit.experiments.table1 import actor_files

    if importlib.util.find_spec("torch") is None:
        parser.error("--sdpg needs torch: pip install torch==2.13.0 (the CPU build)")
    if not folder:
        return
    if not Path(folder).is_dir():
        parser.error(f"--sdpg: no folder {folder}")
    try:
        actor_files(folder)
    except ValueError as error:
        parser.error(f"--sdpg: {error}")


def reproduce(args: argparse.Namespace) -> int:
    """Run the ``reproduce`` command.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    int
        The exit status (1 if an episode failed).
    """
    if args.experiment == "belief":
        return _belief(args)
    if args.experiment == "risk" and args.name is not None:
        return _risk_front(args) if args.front else _risk_tasks(args)
    if args.front:
        message = "--front needs a risk task: rs3kit reproduce risk TASK --front"
        raise UsageError(message)
    return _sweep(args)


def _risk_folders(
    args: argparse.Namespace, outputs: tuple[str, ...], stored: str, what: str
) -> tuple[list[str], int, int, Path]:
    """The tasks, episodes, first seed and root of ``reproduce risk``; their folders claimed.

    With ``--overwrite`` the stored episodes (``TASK/<stored>/*.npz``) go too.
    """
    names = list(RISK_TASKS) if args.name == "all" else [args.name]
    episodes = args.episodes or (40 if args.quick else 200)
    first = 1000 if args.seed is None else args.seed
    root = args.out / "risk"
    prepare(args.out)
    for name in names:
        folder = root / name
        claim(folder, outputs, what=f"reproduce risk {name}{what}", overwrite=args.overwrite)
        if args.overwrite:
            for stale in (folder / stored).glob("*.npz"):
                stale.unlink()
    return names, episodes, first, root


def _stored_or_run(
    args: argparse.Namespace,
    stored: Path,
    task: RiskTask,
    method: str,
    *,
    episodes: int,
    seed: int,
    controller_task: RiskTask | None = None,
    label: str | None = None,
) -> RiskTaskResult:
    """A method's stored episodes if they match the settings, else run (and store) them."""
    from rs3kit.experiments.risk_tasks import load_risk_result, run_risk_method, save_risk_result

    settings = task if controller_task is None else controller_task
    result = load_risk_result(stored, settings, episodes=episodes, seed=seed)
    if result is None:
        result = run_risk_method(
            task,
            method,
            episodes=episodes,
            seed=seed,
            workers=args.workers,
            progress=True,
            controller_task=controller_task,
            label=label,
        )
        save_risk_result(stored, result, settings, seed=seed)
    return result


def _risk_tasks(args: argparse.Namespace) -> int:
    """``reproduce risk TASK``: every method on every episode, resumable per method."""
    from rs3kit.experiments.risk_tasks import (
        RISK_METHODS,
        RISK_TASKS,
        summarise_risk_result,
        task_settings,
        worst_constraints,
    )
    from rs3kit.plotting import plot_belief_spread, plot_risk_fans, plot_risk_violations

    outputs = ("results.json", "fans.png", "violations.png", "belief.png")
    names, episodes, first, root = _risk_folders(args, outputs, "episodes", "")
    print(
        f"Tasks where risk matters: {', '.join(RISK_METHODS)} at an equal budget, "
        f"{plural(episodes, 'episode')} from seed {first}"
    )
    header = (
        f"{'task':<10}{'method':<7}{'violate':>8}{'success':>8}{'mean':>9}{'VaR 0.9':>9}"
        f"{'CVaR 0.9':>9}{'|du|':>7}{'warm ms':>8}"
    )
    print(header)
    for name in names:
        task = RISK_TASKS[name]
        folder = root / name
        results, summaries = [], []
        for method in RISK_METHODS:
            stored = folder / "episodes" / f"{method}.npz"
            result = _stored_or_run(args, stored, task, method, episodes=episodes, seed=first)
            summary = summarise_risk_result(result)
            results.append(result)
            summaries.append(summary)
            print(
                f"{name:<10}{method:<7}{summary['violation_rate']:8.1%}"
                f"{summary['success_rate']:8.1%}{summary['mean']:9.1f}{summary['var']:9.1f}"
                f"{summary['cvar']:9.1f}{summary['smoothness']:7.3f}"
                f"{summary['warm_step_ms']:8.1f}"
            )
        model = task.model()
        plane = [model.state_names[i] for i in task.position]
        bounded = [model.state_names[int(b[0])] for b in task.bounds]
        plot_risk_fans(
            results,
            folder / "fans.png",
            discs=task.discs,
            position=task.position,
            bounds=task.bounds,
            dt=model.dt,
            names=tuple(plane) if task.discs else (bounded[0], ""),  # type: ignore[arg-type]
            title=f"{name}: the first {min(60, episodes)} episodes of each method (red: violated)",
        )
        worst = [worst_constraints(task, r) for r in results]
        plot_risk_violations(
            worst,
            list(RISK_METHODS),
            folder / "violations.png",
            names=task.cost().constraint_names,
            title=f"{name}: the worst value of each constraint in each episode (above 0: violated)",
        )
        believed = [(m, r) for m, r in zip(RISK_METHODS, results, strict=True) if r.belief_std.size]
        if believed:
            uncertain = list(task.uncertain())
            plot_belief_spread(
                [r.belief_std for _, r in believed],
                [m for m, _ in believed],
                folder / "belief.png",
                names=[model.parameter_names[i] for i in uncertain],
                prior=[task.parameter_std[i] for i in uncertain],
                dt=model.dt,
                title=f"{name}: the particle filter's spread over each uncertain parameter",
            )
        document = {
            "task": task_settings(task),
            "episodes": episodes,
            "seed": first,
            "methods": summaries,
        }
        (folder / "results.json").write_text(json.dumps(document, indent=2))
    print(WARM_STEP_NOTE)
    shown = listing([f"{root / name}" for name in names], limit=2)
    print(
        f"wrote {shown}: results.json, fans.png, violations.png, belief.png, "
        "the episodes in episodes/"
    )
    return 0


def _risk_front(args: argparse.Namespace) -> int:
    """``reproduce risk TASK --front``: both families' settings on the same episodes."""
    from rs3kit.experiments.risk_front import front_comparison, front_points
    from rs3kit.experiments.risk_tasks import (
        RISK_TASKS,
        summarise_risk_result,
        task_settings,
    )
    from rs3kit.plotting import plot_risk_front

    names, episodes, first, root = _risk_folders(
        args, ("front.json", "front.png"), "front", " --front"
    )
    print(
        f"Pareto fronts on the belief: MPPI-A over the soft penalty's weight, RS3 over gamma "
        f"and the constraint level, {plural(episodes, 'episode')} from seed {first}"
    )
    print(f"{'task':<10}{'point':<18}{'violate':>8}{'mean':>9}{'CVaR 0.9':>9}")
    for name in names:
        task = RISK_TASKS[name]
        folder = root / name
        rows = []
        for point in front_points(task):
            stored = folder / "front" / f"{point.label.replace(' ', '_')}.npz"
            result = _stored_or_run(
                args,
                stored,
                task,
                point.method,
                episodes=episodes,
                seed=first,
                controller_task=point.controller_task,
                label=point.label,
            )
            summary = summarise_risk_result(result)
            summary.update(family=point.family, label=point.label)
            summary["settings"] = {
                "penalty_weight": point.controller_task.penalty_weight,
                "gamma": point.controller_task.gamma,
                "constraint_level": (
                    point.controller_task.recommended_level if point.method == "RS3" else None
                ),
            }
            rows.append(summary)
            print(
                f"{name:<10}{point.label:<18}{summary['violation_rate']:8.1%}"
                f"{summary['mean']:9.1f}{summary['cvar']:9.1f}"
            )
        comparison = front_comparison(rows)
        for row in comparison:
            matched = row["neutral_rate"]
            against = (
                "no risk-neutral point at that cost"
                if matched is None
                else (f"risk-neutral front {matched:.1%} there")
            )
            print(f"  {row['label']}: {row['verdict']} ({against})")
        plot_risk_front(
            rows,
            folder / "front.png",
            title=f"{name}: violation rate against mean cost, {episodes} episodes per point",
        )
        document = {
            "task": task_settings(task),
            "episodes": episodes,
            "seed": first,
            "points": rows,
            "comparison": comparison,
        }
        (folder / "front.json").write_text(json.dumps(document, indent=2))
    shown = listing([f"{root / name}" for name in names], limit=2)
    print(f"wrote {shown}: front.json, front.png, the episodes in front/")
    return 0


def _belief(args: argparse.Namespace) -> int:
    """``reproduce belief NAME``."""
    from rs3kit.experiments.belief import run_belief, write_runs
    from rs3kit.plotting import plot_belief, plot_trajectories

    names = list(BELIEF_SETUPS) if args.name == "all" else [args.name]
    episodes = args.episodes or (2 if args.quick else 5)
    first = 2000 if args.seed is None else args.seed
    root = args.out / "belief"
    prepare(args.out)
    for name in names:
        patterns = ("results.json", "with_*.npz", "without_*.npz", "*.png")
        claim(root / name, patterns, what=f"reproduce belief {name}", overwrite=args.overwrite)
    print(f"RS3 (CVaR 0.9) on a particle filter's belief: {episodes} episodes, seeds from {first}")
    print(
        f"{'experiment':<22}{'estimation':>11}{'mean':>9}{'CVaR 0.9':>10}{'final err':>10}"
        f"{'estimate':>10}{'wall s':>8}"
    )
    for name in names:
        setup = BELIEF_SETUPS[name]
        folder = root / name
        runs = []
        for estimate in (True, False):
            run, trajectories = run_belief(
                setup, episodes, estimate=estimate, seed=first, progress=True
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
            title = f"RS3 CVaR(0.9), {name}, {label} estimation"
            plot_trajectories(
                trajectories,
                folder / f"trajectories_{label}.png",
                state_names=model.state_names,
                control_names=model.control_names,
                dt=model.dt,
                angles=tuple(model.angle_states),
                title=f"{title}: {len(trajectories)} episodes",
            )
            estimated = list(setup.prior) if estimate and setup.case == "parameter" else []
            plot_belief(
                trajectories[0],
                folder / f"belief_{label}.png",
                names=[*model.state_names, *estimated],
                dt=model.dt,
                true_parameters=[setup.true_parameters[n] for n in estimated],
                title=f"{name}, {label} estimation: the belief of episode 0",
            )
        write_runs(runs, folder / "results.json")
    shown = listing([f"{root / name}" for name in names], limit=2)
    print(
        f"wrote {shown}: results.json, {plural(episodes, 'episode')} with and without "
        "estimation, "
        "figures trajectories_*.png, belief_*.png"
    )
    return 0


def _sweep(args: argparse.Namespace) -> int:
    """``reproduce table1`` and ``reproduce risk``: a resumable sweep."""
    from contextlib import nullcontext
    from dataclasses import asdict

    from rs3kit.experiments import (
        METHODS,
        PAPER_TABLE1,
        SETTINGS,
        Table1Row,
        format_table1,
        load_settings,
        settings_toml,
    )
    from rs3kit.experiments.report import (
        risk_differences,
        stored_costs,
        summarise,
        write_report,
    )
    from rs3kit.experiments.sweep import ResultStore, dask_executor, run_sweep, table1_tasks

    risk = args.experiment == "risk"
    quick, full = (40, 200) if risk else (10, 50)
    episodes = args.episodes or (quick if args.quick else full)
    first = 1000 if args.seed is None else args.seed
    settings = load_settings(args.settings)
    noise_model = args.noise_model or settings.noise_model
    folder = args.out / args.experiment / f"{Path(args.settings).stem}-{noise_model}"
    prepare(args.out)
    config = {
        "sweep": args.experiment,
        "episodes": episodes,
        "seed": first,
        "settings": str(args.settings),
        "settings_sha256": hashlib.sha256(settings_toml(settings).encode()).hexdigest(),
        "noise_model": noise_model,
    }
    _claim_store(folder, config, args.overwrite)
    cells = [("pendulum", 3.0), ("cartpole", 2.0)] if risk else SETTINGS
    tasks = table1_tasks(
        episodes,
        seed=first,
        cells=cells,
        methods=("RS3", "MPPI") if risk else METHODS,
        settings=args.settings,
        noise_model=noise_model,
    )
    store = ResultStore(folder, config)
    start = time.perf_counter()
    where = (
        dask_executor(workers=args.workers, scheduler=args.scheduler)
        if args.workers or args.scheduler
        else nullcontext(None)
    )
    with where as executor:
        summary = run_sweep(tasks, store, executor=executor, progress=True)
    keys = {task.key for task in tasks}
    counts = (
        f"{summary.completed} episodes run, {summary.skipped} already stored, "
        f"{summary.failed} failed; wall time {time.perf_counter() - start:.0f} s"
    )
    write_report(folder)
    wrote = f"wrote {folder}: report.md, report.json, costs_*.png, the episodes in done/"
    if risk:
        print(
            f"Risk sensitivity: RS3 (CVaR 0.9) against MPPI (mean), {episodes} episodes from "
            f"seed {first}, settings {args.settings}, {noise_model} noise"
        )
        _print_differences(risk_differences(store, keys), "MPPI")
        print(counts)
        print(wrote + ", risk.json")
        return 0 if summary.failed == 0 else 1
    rows = [
        Table1Row(r.system, r.noise, r.method, r.mean, r.var, r.cvar, r.episodes)
        for r in summarise(store, keys)
    ]
    for system, table in PAPER_TABLE1.items():
        for method, by_noise in table.items():
            for noise, (mean, var, cvar) in by_noise.items():
                rows.append(Table1Row(system, noise, f"{method} (paper)", mean, var, cvar, 0))
    differences = []
    if args.sdpg is not None:
        sdpg, differences = _sdpg(args, episodes, first, noise_model, stored_costs(store, keys))
        rows += sdpg
    print(
        f"Table 1: episode costs over {episodes} seeded episodes per setting (noise std s), "
        f"settings {args.settings}, {noise_model} noise"
    )
    print(format_table1(rows))
    if differences:
        print("RS3 (CVaR 0.9) against the trained SDPG actors, paired by seed:")
        _print_differences(differences, "SDPG")
    print(counts)
    (folder / "table1.json").write_text(json.dumps([asdict(row) for row in rows], indent=2))
    if differences:
        (folder / "sdpg.json").write_text(json.dumps([asdict(d) for d in differences], indent=1))
    else:
        (folder / "sdpg.json").unlink(missing_ok=True)  # an earlier run's, not this table's
    print(wrote + ", table1.json" + (", sdpg.json" if differences else ""))
    return 0 if summary.failed == 0 else 1


def _sdpg(
    args: argparse.Namespace,
    episodes: int,
    first: int,
    noise_model: str,
    costs: dict[tuple[str, float], dict[str, dict[int, float]]],
) -> tuple[list[Table1Row], list[RiskDifference]]:
    """``--sdpg``: the trained actors' rows and RS3 minus SDPG where RS3 ran on the same seeds.

    A usage error if there are no actors, or no torch.
    """
    from rs3kit.experiments import Table1Row, sdpg_evaluations
    from rs3kit.experiments.report import baseline_difference

    try:
        evaluations = sdpg_evaluations(
            args.sdpg or None,
            episodes=episodes,
            seed=first,
            settings=args.settings,
            noise_model=noise_model,
            progress=True,
        )
    except (ImportError, ValueError) as error:
        raise UsageError(f"--sdpg: {error}") from None
    print(f"SDPG: {len(evaluations)} trained actors evaluated on the same {episodes} seeds")
    rows, differences = [], []
    for (system, noise), result in evaluations.items():
        statistics = (result.mean, result.var, result.cvar)
        rows.append(Table1Row(system, noise, "SDPG", *statistics, episodes))
        sdpg = dict(zip(result.seeds.tolist(), result.costs.tolist(), strict=True))
        rs3 = costs.get((system, noise), {}).get("RS3", {})
        difference = baseline_difference(system, noise, rs3, sdpg, "SDPG")
        if difference is not None:
            differences.append(difference)
    return rows, differences


def _print_differences(differences: list[RiskDifference], baseline: str) -> None:
    """Print RS3 minus the baseline per setting, with the paired intervals."""
    print(
        f"{'setting':<14}{'CVaR RS3':>10}{'CVaR ' + baseline:>11}{'difference [90 % CI]':>26}"
        f"{'mean difference [90 % CI]':>31}"
    )
    for d in differences:
        cvar = _with_interval(d.cvar_difference, d.cvar_difference_ci)
        mean = _with_interval(d.mean_difference, d.mean_difference_ci)
        setting = f"{d.system[:4]} {d.noise}"
        print(f"{setting:<14}{d.cvar_rs3:10.1f}{d.cvar_baseline:11.1f}{cvar:>26}{mean:>31}")


def _claim_store(folder: Path, config: dict[str, object], overwrite: bool) -> None:
    """Resume a sweep's own store; refuse another sweep's or other files unless ``overwrite``.

    A store resumes only under the same sweep, settings (their content, not
    only their name) and noise model; ``overwrite`` removes the store and its
    reports (and nothing else) to start afresh.
    """
    if not folder.is_dir():
        return
    known = (*_STORE_PARTS, "report.md", "report.json", "risk.json", "sdpg.json", "table1.json")
    ours = [p for p in folder.iterdir() if p.name in known or p.name.startswith("costs_")]
    foreign = [p.name for p in folder.iterdir() if p not in ours and not p.name.startswith(".")]
    if foreign and not overwrite:
        message = (
            f"{folder} holds files that are not a sweep's ({', '.join(sorted(foreign)[:3])}); "
            "pass --overwrite to replace the sweep there or choose another --out"
        )
        raise UsageError(message)
    stored = folder / "config.json"
    if stored.is_file() and not overwrite:
        try:
            before = json.loads(stored.read_text())
        except (OSError, json.JSONDecodeError):
            before = {}
        if not isinstance(before, dict):
            before = {}
        keys = ("sweep", "settings_sha256", "noise_model")
        changed = [k for k in keys if before.get(k) != config.get(k)]
        if changed:
            differs = ", ".join(changed)
            message = (
                f"{folder} holds the episodes of another sweep (its {differs} differs: other "
                "settings, or a store of an older rs3kit); pass --overwrite to start afresh or "
                "choose another --out"
            )
            raise UsageError(message)
    if overwrite:
        for path in ours:
            if path.is_dir():
                shutil.rmtree(path)
            else:
                path.unlink()


def _with_interval(value: float, interval: tuple[float, float]) -> str:
    """``+1.2 [-0.3, +2.5]``."""
    return f"{value:+.1f} [{interval[0]:+.1f}, {interval[1]:+.1f}]"


def report(args: argparse.Namespace) -> int:
    """Run the ``report`` command: every sweep in ``DIR`` or under it.

    Records of ``done/`` that cannot be used (truncated, foreign, of another
    version) are left out of the report; a one-line warning on stderr names
    their count and the first files, and the status stays 0.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    int
        The exit status.

    Raises
    ------
    UsageError
        If ``DIR`` is no folder, holds no sweep, or a sweep in it holds no
        usable record (status 2).
    """
    from rs3kit.experiments.report import write_report

    directory = args.directory
    if not directory.is_dir():
        kind = "a file" if directory.exists() else "missing"
        message = (
            f"{directory} is not a folder ({kind}; give a sweep's folder, "
            "OUT/table1/SETTINGS-NOISE_MODEL, or a folder above sweeps)"
        )
        raise UsageError(message)
    if (directory / "done").is_dir():
        sweeps = [directory]
    else:
        sweeps = sorted(
            path.parent
            for path in directory.rglob("done")
            if path.is_dir() and any(path.glob("*.json"))
        )
    if not sweeps:
        message = (
            f"{directory} holds no stored results (done/*.json), in it or under it "
            "(give a sweep's folder, OUT/table1/SETTINGS-NOISE_MODEL, or a folder above one)"
        )
        raise UsageError(message)
    for sweep in sweeps:
        try:
            written = write_report(sweep)
        except FileNotFoundError as error:  # no usable record: the input, not a failure
            raise UsageError(str(error)) from None
        print(f"wrote {written}")
        _warn_unusable(sweep)
    return 0


def _warn_unusable(sweep: Path) -> None:
    """One line on stderr if the report left out records of ``done/`` that cannot be used."""
    import sys

    from rs3kit.experiments.sweep import ResultStore

    skipped = ResultStore(sweep).unusable()  # done/ exists: nothing is created
    if not skipped:
        return
    names = [path.name for path, _ in skipped]
    shown = ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")
    first, why = skipped[0]
    reason = why.strip().splitlines()[0] if why.strip() else "cannot be used"
    sys.stderr.write(
        f"rs3kit: warning: {sweep}: {plural(len(skipped), 'unusable record')} in done/ left out "
        f"of the report ({shown}; {first.name} {reason})\n"
    )
