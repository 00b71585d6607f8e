"""Reproduce the paper's Table 1: RS3 against the risk-neutral baseline, next to the paper."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rs3kit.experiments.comparison import PAPER_TABLE1, run_setup
from rs3kit.experiments.settings import DEFAULT_SETTINGS, load_settings
from rs3kit.risk import CVaR, Expectation
from rs3kit.sim import Evaluation

__all__ = [
    "SETTINGS",
    "Table1Row",
    "format_table1",
    "reproduce_table1",
    "sdpg_evaluations",
    "sdpg_rows",
]

#: ``(system, noise)`` of every column of the paper's Table 1.
SETTINGS: tuple[tuple[str, float], ...] = (
    ("pendulum", 0.3),
    ("pendulum", 1.0),
    ("pendulum", 2.0),
    ("pendulum", 3.0),
    ("cartpole", 0.3),
    ("cartpole", 1.0),
    ("cartpole", 2.0),
)


_NAMES = {"mean": "Mean", "var": "VaR", "cvar": "CVaR"}


@dataclass(frozen=True)
class Table1Row:
    """Mean, VaR and CVaR of one method's episode costs in one setting.

    Parameters
    ----------
    system : str
        ``"pendulum"`` or ``"cartpole"``.
    noise : float
        The control-noise standard deviation.
    method : str
        ``"RS3"`` (CVaR(0.9), open loop as the paper, this library),
        ``"RS3 feedback"`` (the same with linear feedback),
        ``"MPPI"`` (the risk-neutral baseline: expectation, exponential
        shape, the same budget), ``"SDPG"`` (trained actors,
        :func:`sdpg_rows`), or the paper's ``"RS3 (paper)"`` and
        ``"SDPG (paper)"``.
    mean, var, cvar : float
        The statistics of the episode costs.
    episodes : int
        Episodes behind them (0 for the paper's rows).
    """

    system: str
    noise: float
    method: str
    mean: float
    var: float
    cvar: float
    episodes: int


def reproduce_table1(
    *,
    episodes: int = 50,
    seed: int = 1000,
    settings: str | Path = DEFAULT_SETTINGS,
    noise_model: str | None = None,
    progress: bool = False,
    sdpg: bool | str | Path = False,
) -> list[Table1Row]:
    """Run every setting with RS3 (CVaR) and the MPPI baseline, same seeds, same budget.

    Parameters
    ----------
    episodes : int, default 50
        Episodes per setting and method.
    seed : int, default 1000
        The first episode seed (shared by both methods).
    settings : str or pathlib.Path, default DEFAULT_SETTINGS
        The controllers (``"hand"``, ``"tuned"`` or a settings file).
    noise_model : {"clipped", "unclipped"}, optional
        The plant's noise model (the settings file's by default).
    progress : bool, default False
        Show progress bars.
    sdpg : bool or str or pathlib.Path, default False
        Also evaluate trained SDPG actors on the same seeds (:func:`sdpg_rows`):
        ``True`` for the ones shipped with rs3kit, or a folder of
        ``rs3kit train sdpg`` runs. Needs torch.

    Returns
    -------
    list of Table1Row
        For every setting: this library's RS3 (open loop, as the paper), RS3
        with linear feedback and MPPI (the open-loop setting with the
        expectation), then the paper's rows; then SDPG's rows if asked.
    """
    chosen = load_settings(settings)
    rows = []
    for system, noise in SETTINGS:
        setup = chosen.setup(system, noise, noise_model=noise_model)
        runs = (
            ("RS3", setup, CVaR(setup.gamma)),
            (
                "RS3 feedback",
                chosen.setup(system, noise, "linear_feedback", noise_model=noise_model),
                CVaR(setup.gamma),
            ),
            ("MPPI", setup, Expectation()),
        )
        for method, used, risk in runs:
            result, _ = run_setup(used, episodes, risk=risk, seed=seed, progress=progress)
            rows.append(
                Table1Row(system, noise, method, result.mean, result.var, result.cvar, episodes)
            )
        for method in ("RS3", "SDPG"):
            mean, var, cvar = PAPER_TABLE1[system][method][noise]
            rows.append(Table1Row(system, noise, f"{method} (paper)", mean, var, cvar, 0))
    if sdpg is not False:
        actors = None if sdpg is True else sdpg
        rows += sdpg_rows(
            actors,
            episodes=episodes,
            seed=seed,
            settings=settings,
            noise_model=noise_model,
            progress=progress,
        )
    return rows


def actor_files(folder: str | Path) -> list[tuple[str, float, Path]]:
    """The SDPG actors a folder holds for Table 1's settings (no torch needed).

    Parameters
    ----------
    folder : str or pathlib.Path
        A folder of ``SYSTEM-sS/actor.pt`` files.

    Returns
    -------
    list of (str, float, pathlib.Path)
        ``(system, noise, path)`` for each setting with an actor, in Table 1's order.

    Raises
    ------
    ValueError
        If it holds none.
    """
    paths = [(s, n, Path(folder) / f"{s}-s{n:g}" / "actor.pt") for s, n in SETTINGS]
    found = [entry for entry in paths if entry[2].is_file()]
    if not found:
        message = (
            f"{folder} holds no SDPG actor for a Table 1 setting (expected "
            "SYSTEM-sS/actor.pt, e.g. pendulum-s1/actor.pt, as `rs3kit train sdpg` writes)"
        )
        raise ValueError(message)
    return found


def sdpg_evaluations(
    actors: str | Path | None = None,
    *,
    episodes: int = 50,
    seed: int = 1000,
    settings: str | Path = DEFAULT_SETTINGS,
    noise_model: str | None = None,
    progress: bool = False,
) -> dict[tuple[str, float], Evaluation]:
    """Evaluate trained SDPG actors on Table 1's plant, cost and episode seeds.

    Each actor runs as a fixed policy (no planning) on the same seeded
    episodes as RS3 (:func:`rs3kit.experiments.comparison.run_setup`): the
    same initial state, control noise and cost as the setting of
    ``settings``, so its episode costs pair with RS3's seed by seed
    (:func:`rs3kit.experiments.report.baseline_difference`).

    Parameters
    ----------
    actors : str or pathlib.Path, optional
        A folder holding ``SYSTEM-sS/actor.pt`` for some Table 1 settings
        (what ``rs3kit train sdpg SYSTEM --noise S --out DIR/SYSTEM-sS``
        writes); by default the actors shipped with rs3kit
        (:func:`rs3kit.baselines.sdpg.packaged_actors`). Settings without an
        actor are left out.
    episodes : int, default 50
        Episodes per setting.
    seed : int, default 1000
        The first episode seed (RS3's).
    settings : str or pathlib.Path, default DEFAULT_SETTINGS
        Whose plant, cost and noise model the episodes use.
    noise_model : {"clipped", "unclipped"}, optional
        The plant's noise model (the settings file's by default).
    progress : bool, default False
        Show progress bars.

    Returns
    -------
    dict
        ``{(system, noise): Evaluation}`` for every setting that has an
        actor, in Table 1's order; each :class:`rs3kit.sim.Evaluation` holds
        the ``(episodes,)`` costs and their seeds.

    Raises
    ------
    ValueError
        If the folder holds no actor for any Table 1 setting, or an actor
        was trained for another setting than its folder's name.
    ImportError
        If torch is not installed.
    """
    from rs3kit.baselines.sdpg import actor_controller, load_actor, packaged_actors

    try:
        found = actor_files(packaged_actors() if actors is None else actors)
    except ValueError as error:
        raise ValueError(f"actors: {error}") from None
    chosen = load_settings(settings)
    evaluations = {}
    for system, noise, path in found:
        actor, metadata = load_actor(path)
        trained = (metadata.get("system", system), float(metadata.get("noise", noise)))
        if trained != (system, noise):
            message = (
                f"actors: {path} was trained on {trained[0]} with s = {trained[1]:g}, "
                f"not on its folder's {system} with s = {noise:g}"
            )
            raise ValueError(message)
        setup = chosen.setup(system, noise, noise_model=noise_model)
        evaluations[system, noise], _ = run_setup(
            setup, episodes, seed=seed, progress=progress, controller=actor_controller(actor)
        )
    return evaluations


def sdpg_rows(
    actors: str | Path | None = None,
    *,
    episodes: int = 50,
    seed: int = 1000,
    settings: str | Path = DEFAULT_SETTINGS,
    noise_model: str | None = None,
    progress: bool = False,
) -> list[Table1Row]:
    """The Table 1 rows of trained SDPG actors, evaluated on RS3's seeds.

    Parameters
    ----------
    actors : str or pathlib.Path, optional
        The folder of ``SYSTEM-sS/actor.pt`` (by default the shipped actors),
        as for :func:`sdpg_evaluations`.
    episodes : int, default 50
        Episodes per setting.
    seed : int, default 1000
        The first episode seed (RS3's).
    settings : str or pathlib.Path, default DEFAULT_SETTINGS
        Whose plant, cost and noise model the episodes use.
    noise_model : {"clipped", "unclipped"}, optional
        The plant's noise model (the settings file's by default).
    progress : bool, default False
        Show progress bars.

    Returns
    -------
    list of Table1Row
        One ``"SDPG"`` row per setting that has an actor.

    Raises
    ------
    ValueError, ImportError
        As :func:`sdpg_evaluations`.
    """
    evaluations = sdpg_evaluations(
        actors,
        episodes=episodes,
        seed=seed,
        settings=settings,
        noise_model=noise_model,
        progress=progress,
    )
    return [
        Table1Row(system, noise, "SDPG", result.mean, result.var, result.cvar, episodes)
        for (system, noise), result in evaluations.items()
    ]


def format_table1(rows: list[Table1Row]) -> str:
    """Lay the rows out as the paper's table: one column per setting.

    Parameters
    ----------
    rows : list of Table1Row
        As from :func:`reproduce_table1`.

    Returns
    -------
    str
        A plain-text table.
    """
    columns = sorted({(r.system, r.noise) for r in rows}, key=lambda c: (c[0] != "pendulum", c[1]))
    methods = list(dict.fromkeys(r.method for r in rows))
    lookup = {(r.system, r.noise, r.method): r for r in rows}
    header = f"{'':<14}{'':<6}" + "".join(f"{s[:4]} {n:<4}".rjust(11) for s, n in columns)
    lines = [header]
    for method in methods:
        for statistic in ("mean", "var", "cvar"):
            cells = []
            for system, noise in columns:
                row = lookup.get((system, noise, method))
                cells.append(f"{getattr(row, statistic):11.1f}" if row else f"{'-':>11}")
            label = method if statistic == "mean" else ""
            lines.append(f"{label:<14}{_NAMES[statistic]:<6}" + "".join(cells))
    return "\n".join(lines)
