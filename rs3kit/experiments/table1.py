"""Reproduce the paper's Table 1: RS3 against the risk-neutral baseline, next to the paper."""

from __future__ import annotations

from dataclasses import dataclass, replace

from rs3kit.experiments.comparison import (
    PAPER_TABLE1,
    ComparisonSetup,
    cartpole_setup,
    pendulum_setup,
    run_setup,
)
from rs3kit.risk import CVaR, Expectation

__all__ = ["SETTINGS", "Table1Row", "feedback_setup", "format_table1", "reproduce_table1"]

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


def _setup(system: str, noise: float) -> ComparisonSetup:
    return pendulum_setup(noise) if system == "pendulum" else cartpole_setup(noise)


def feedback_setup(setup: ComparisonSetup) -> ComparisonSetup:
    """The same setting and budget with linear feedback instead of open-loop plans.

    Parameters
    ----------
    setup : ComparisonSetup
        A Table 1 setting.

    Returns
    -------
    ComparisonSetup
        ``policy="linear_feedback"`` with the gain variance chosen on the
        tuning seeds: 0.1 for the pendulum, 1 for the cart-pole.
    """
    return replace(
        setup, policy="linear_feedback", gain_variance=0.1 if setup.system == "pendulum" else 1.0
    )


def reproduce_table1(
    *, episodes: int = 50, seed: int = 1000, progress: bool = False
) -> list[Table1Row]:
    """Run every setting with RS3 (CVaR) and the MPPI baseline, same seeds, same budget.

    Parameters
    ----------
    episodes : int, default 50
        Episodes per setting and method.
    seed : int, default 1000
        The first episode seed (shared by both methods).
    progress : bool, default False
        Show progress bars.

    Returns
    -------
    list of Table1Row
        For every setting: this library's RS3 (open loop, as the paper), RS3
        with linear feedback (the same budget) and MPPI, then the paper's rows.
    """
    rows = []
    for system, noise in SETTINGS:
        setup = _setup(system, noise)
        runs = (
            ("RS3", setup, CVaR(setup.gamma)),
            ("RS3 feedback", feedback_setup(setup), CVaR(setup.gamma)),
            ("MPPI", setup, Expectation()),
        )
        for method, chosen, risk in runs:
            result, _ = run_setup(chosen, episodes, risk=risk, seed=seed, progress=progress)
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
