"""Reproduce the paper's Table 1: RS3 against the risk-neutral baseline, next to the paper."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rs3kit.experiments.comparison import PAPER_TABLE1, run_setup
from rs3kit.experiments.settings import DEFAULT_SETTINGS, load_settings
from rs3kit.risk import CVaR, Expectation

__all__ = ["SETTINGS", "Table1Row", "format_table1", "reproduce_table1"]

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
        shape, the same budget), or the paper's ``"RS3 (paper)"`` and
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

    Returns
    -------
    list of Table1Row
        For every setting: this library's RS3 (open loop, as the paper), RS3
        with linear feedback and MPPI (the open-loop setting with the
        expectation), then the paper's rows.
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
    return rows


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
