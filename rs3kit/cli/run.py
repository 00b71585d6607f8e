"""``rs3kit run``: RS3 MPC on a swing-up, its configuration written beside its results."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from rs3kit.cli._common import (
    OUTPUT_ROOT,
    WARM_STEP_NOTE,
    UsageError,
    claim,
    level,
    listing,
    non_negative,
    plural,
    positive_int,
    seed,
    setting_arguments,
)
from rs3kit.experiments.comparison import RISKS
from rs3kit.experiments.config import RunConfig

# What `rs3kit run` writes into its folder.
RUN_FILES = (
    "summary.json",
    "config.toml",
    "episode_*.npz",
    "trajectories.png",
    "costs.png",
    "success.png",
)

# Options that pick a settings cell: they have no meaning beside --config.
_CELL_OPTIONS = {"system": "SYSTEM", "settings": "--settings", "policy": "--policy"}


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add the ``run`` command.

    Parameters
    ----------
    commands : argparse._SubParsersAction
        The subcommands of ``rs3kit``.
    """
    run = commands.add_parser(
        "run",
        help="run RS3 MPC on a system and summarise the episode costs",
        description=(
            "Run the RS3 controller on a swing-up task of the paper's comparison "
            "(control noise N(0, s^2), known state) and report the mean, VaR and CVaR "
            "of the episode costs. The controller comes from a settings file (the cell "
            "nearest --noise); the options below override its values. The run's "
            "configuration is written to OUT/config.toml: --config FILE repeats it bit "
            "for bit (other options given beside it override the file's values). A FILE "
            "with only some keys takes the others from the settings cell its [run] settings, "
            "[task] system, noise, noise_model and [controller] policy pick (the defaults "
            "above where it names none), and OUT/config.toml then holds every value."
        ),
    )
    run.add_argument(
        "system",
        nargs="?",
        default=None,
        choices=("pendulum", "cartpole"),
        help="the task (default pendulum)",
    )
    run.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="FILE",
        help="run the configuration of an earlier run (its config.toml), or a file of "
        "some of its keys",
    )
    run.add_argument("--noise", type=non_negative, default=None, help="control-noise std s (1)")
    run.add_argument("--episodes", type=positive_int, default=None, help="episodes (10)")
    run.add_argument(
        "--steps", type=positive_int, default=None, help="episode length (default: the task's)"
    )
    run.add_argument("--seed", type=seed, default=None, help="first episode seed (1000)")
    run.add_argument(
        "--risk",
        choices=tuple(RISKS),
        default=None,
        help="the controller's risk measure over the scenarios: cvar (RS3), mean (MPPI) or "
        "worst (default cvar)",
    )
    run.add_argument(
        "--gamma", type=level, default=None, help="risk level of the CVaR and of the summary (0.9)"
    )
    setting_arguments(run)
    run.add_argument(
        "--policy",
        choices=("open_loop", "linear_feedback"),
        default=None,
        help="policy class (default open_loop, the paper's)",
    )
    run.add_argument("--horizon", type=positive_int, default=None, help="planning horizon T")
    run.add_argument("--samples", type=positive_int, default=None, help="candidates N")
    run.add_argument("--scenarios", type=positive_int, default=None, help="scenarios M")
    run.add_argument(
        "--iterations",
        type=positive_int,
        default=None,
        help="search iterations K per step (the first step keeps its own)",
    )
    run.add_argument(
        "--out",
        type=Path,
        default=None,
        help=f"output folder (default {OUTPUT_ROOT}/run-SYSTEM-sNOISE)",
    )
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an earlier run in the output folder (only its files are removed)",
    )


def run_config(args: argparse.Namespace) -> RunConfig:
    """The run the arguments ask for.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``run`` arguments.

    Returns
    -------
    RunConfig
        The configuration file's run, or the settings cell's, with the
        options' overrides.

    Raises
    ------
    UsageError
        If ``--config`` comes with an option that picks a settings cell, the
        file cannot be used, or the settings have no such cell.
    """
    from rs3kit.experiments.config import load_run_config, with_overrides
    from rs3kit.experiments.settings import DEFAULT_SETTINGS, load_settings

    if args.config is not None:
        given = [flag for name, flag in _CELL_OPTIONS.items() if getattr(args, name) is not None]
        if given:
            message = (
                f"--config holds the controller; {', '.join(given)} would pick another "
                "(edit the file instead)"
            )
            raise UsageError(message)
        try:
            config = load_run_config(args.config)
        except ValueError as error:
            raise UsageError(str(error)) from error
    else:
        settings = args.settings or DEFAULT_SETTINGS
        try:
            setup = load_settings(settings).setup(
                args.system or "pendulum",
                1.0 if args.noise is None else args.noise,
                args.policy or "open_loop",
                noise_model=args.noise_model,
            )
        except (KeyError, ValueError) as error:  # a settings file without this cell
            raise UsageError(f"--settings {settings}: {error.args[0]}") from None
        config = RunConfig(setup, settings=str(settings))
    return with_overrides(
        config,
        episodes=args.episodes,
        seed=args.seed,
        risk=args.risk,
        steps=args.steps,
        noise=args.noise,
        noise_model=args.noise_model,
        gamma=args.gamma,
        horizon=args.horizon,
        n_samples=args.samples,
        n_scenarios=args.scenarios,
        n_iterations=args.iterations,
    )


def default_folder(config: RunConfig) -> Path:
    """``rs3kit-output/run-pendulum-s1`` (with the policy and risk where not the defaults).

    Parameters
    ----------
    config : RunConfig
        The run.

    Returns
    -------
    pathlib.Path
        The folder.
    """
    setup = config.setup
    name = f"run-{setup.system}-s{setup.noise:g}"
    if setup.policy != "open_loop":
        name += f"-{setup.policy.replace('_', '-')}"
    if config.risk != "cvar":
        name += f"-{config.risk}"
    return OUTPUT_ROOT / name


def method_label(config: RunConfig) -> str:
    """``RS3, CVaR(0.9)``, ``MPPI (mean)`` or ``RS3, worst case``."""
    if config.risk == "cvar":
        return f"RS3, CVaR({config.setup.gamma:g})"
    return "MPPI (mean)" if config.risk == "mean" else "RS3, worst case"


def run(args: argparse.Namespace) -> int:
    """Run the ``run`` command.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    int
        The exit status.
    """
    from rs3kit.experiments import run_setup
    from rs3kit.experiments.config import run_config_toml
    from rs3kit.risk import CVaR
    from rs3kit.sim import ends_upright, smoothness
    from rs3kit.sim.closed_loop import warm_step_time

    config = run_config(args)
    setup = config.setup
    out = default_folder(config) if args.out is None else args.out
    claim(out, RUN_FILES, what="rs3kit run", overwrite=args.overwrite)
    (out / "config.toml").write_text(run_config_toml(config))
    risk = CVaR(setup.gamma) if config.risk == "cvar" else RISKS[config.risk]
    policy = setup.policy.replace("_", "-")
    print(
        f"{method_label(config)} MPC on the {setup.system}: noise s = {setup.noise:g} "
        f"({setup.noise_model}), {plural(config.episodes, 'episode')} of "
        f"{plural(setup.steps, 'step')} from seed {config.seed}, {policy} policy, "
        f"settings {config.settings}"
    )
    start = time.perf_counter()
    evaluation, trajectories = run_setup(
        setup, config.episodes, risk=risk, seed=config.seed, progress=True
    )
    wall = time.perf_counter() - start
    warm_ms = 1e3 * warm_step_time(trajectories)  # each episode's first (cold) solve left out
    warm_median_ms = 1e3 * warm_step_time(trajectories, np.median)
    first_ms = 1e3 * float(np.mean([t.solve_times[0] for t in trajectories]))
    change = float(np.mean([smoothness(t) for t in trajectories]))
    angle, hold = setup.angles[0], min(10, setup.steps + 1)
    upright = sum(ends_upright(t, angle, hold=hold) for t in trajectories)
    gamma = f"{setup.gamma:g}"
    print(
        f"{'mean':>10}{'VaR ' + gamma:>10}{'CVaR ' + gamma:>10}{'upright':>9}"
        f"{'|du|':>8}{'warm ms':>9}{'wall s':>8}"
    )
    print(
        f"{evaluation.mean:10.1f}{evaluation.var:10.1f}{evaluation.cvar:10.1f}"
        f"{f'{upright}/{len(trajectories)}':>9}{change:8.2f}{_ms(warm_ms):>9}{wall:8.1f}"
    )
    print(
        f"{WARM_STEP_NOTE}; the first took {first_ms:.0f} ms, the model's time step is "
        f"{1e3 * _time_step(setup):g} ms"
    )
    summary = {
        "system": setup.system,
        "noise": setup.noise,
        "noise_model": setup.noise_model,
        "policy": setup.policy,
        "risk": config.risk,
        "gamma": setup.gamma,
        "episodes": config.episodes,
        "seeds": evaluation.seeds.tolist(),
        "costs": evaluation.costs.tolist(),
        "mean": evaluation.mean,
        "VaR": evaluation.var,
        "CVaR": evaluation.cvar,
        "upright": int(upright),
        "upright_means": f"|theta| < 0.5 rad in the last {hold} states (rs3kit.sim.ends_upright)",
        "smoothness": change,
        "smoothness_means": "mean |u_t - u_(t-1)| of the planned controls (rs3kit.sim.smoothness)",
        "wall_time_s": wall,
        "warm_step_ms": _number(warm_ms),
        "warm_step_median_ms": _number(warm_median_ms),
        "first_step_ms": first_ms,
        "warm_step_means": "wall time of the controller's act() (its solve) at every step but "
        "each episode's first (the cold solve); warm_step_ms the mean, warm_step_median_ms the "
        "median, over every episode; first_step_ms the mean of the first steps",
        "settings": config.settings,
        "config": "config.toml",
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    episodes = []
    for index, trajectory in enumerate(trajectories):
        episodes.append(f"episode_{index:03d}.npz")
        trajectory.save(out / episodes[-1])
    figures = [] if args.no_figures else _figures(config, trajectories, evaluation.costs, out)
    wrote = f"wrote {out}: summary.json, config.toml, {plural(len(episodes), 'episode')}"
    wrote += f" ({listing(episodes)})"
    print(wrote + (f", figures {', '.join(figures)}" if figures else ""))
    return 0


def _ms(value: float) -> str:
    """A time in ms for the table, ``-`` where there is none (episodes of one step)."""
    return f"{value:.1f}" if np.isfinite(value) else "-"


def _number(value: float) -> float | None:
    """A finite number, or None (JSON has no NaN): an episode of one step has no warm step."""
    return value if np.isfinite(value) else None


def _time_step(setup: object) -> float:
    """The model's time step in seconds."""
    from rs3kit.experiments import make_model

    return float(make_model(setup).dt)  # type: ignore[arg-type]


def _figures(config: RunConfig, trajectories: list, costs: object, out: Path) -> list[str]:
    """The run's three figures, titled; their names."""
    from rs3kit.experiments import make_model
    from rs3kit.plotting import plot_cost_histogram, plot_success, plot_trajectories

    setup = config.setup
    model = make_model(setup)
    title = (
        f"{method_label(config)}, {setup.system}, noise s = {setup.noise:g} "
        f"({setup.noise_model}), {setup.policy.replace('_', '-')}"
    )
    plot_trajectories(
        trajectories,
        out / "trajectories.png",
        state_names=model.state_names,
        control_names=[f"{name} (applied)" for name in model.control_names],
        dt=model.dt,
        angles=setup.angles,
        title=f"{title}: {plural(len(trajectories), 'episode')}",
    )
    plot_cost_histogram(
        costs, out / "costs.png", gamma=setup.gamma, title=f"episode costs\n{title}"
    )
    plot_success(
        trajectories,
        out / "success.png",
        angle=setup.angles[0],
        dt=model.dt,
        hold=min(10, setup.steps + 1),
        title=title,
    )
    return ["trajectories.png", "costs.png", "success.png"]
