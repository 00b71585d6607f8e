"""Reports built only from a sweep's stored results: the table, intervals, histograms."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from rs3kit.experiments.comparison import PAPER_TABLE1
from rs3kit.experiments.sweep import METHODS, ResultStore, bootstrap_interval
from rs3kit.experiments.table1 import Table1Row, format_table1
from rs3kit.risk import CVaR, VaR

__all__ = [
    "ReportRow",
    "RiskDifference",
    "baseline_difference",
    "risk_differences",
    "stored_costs",
    "summarise",
    "write_report",
]


@dataclass(frozen=True)
class ReportRow:
    """One method in one setting, from the stored episode costs.

    Parameters
    ----------
    system : str
        The system.
    noise : float
        The control-noise standard deviation.
    method : str
        The method.
    episodes : int
        Stored episodes.
    mean, var, cvar : float
        Mean, VaR(0.9) and CVaR(0.9) of their costs.
    mean_ci, cvar_ci : tuple of float
        90 % percentile-bootstrap intervals of the mean and the CVaR.
    smoothness : float
        Mean ``|u_t - u_(t-1)|`` of the planned controls over the episodes
        (NaN for records stored before it was recorded).
    """

    system: str
    noise: float
    method: str
    episodes: int
    mean: float
    var: float
    cvar: float
    mean_ci: tuple[float, float]
    cvar_ci: tuple[float, float]
    smoothness: float = float("nan")


@dataclass(frozen=True)
class RiskDifference:
    """RS3 against a baseline in one setting, on the same seeds.

    Parameters
    ----------
    system : str
        The system.
    noise : float
        The control-noise standard deviation.
    episodes : int
        Episodes both methods ran (the same seeds).
    cvar_rs3, cvar_baseline : float
        CVaR(0.9) of the episode costs of RS3 (CVaR-optimising) and of the
        baseline.
    cvar_difference : float
        ``cvar_rs3 - cvar_baseline``: negative where RS3 has the lighter
        tail.
    cvar_difference_ci : tuple of float
        Its 90 % paired-bootstrap interval (episodes resampled together).
    mean_difference : float
        The difference of the means.
    mean_difference_ci : tuple of float
        Its 90 % paired-bootstrap interval.
    baseline : str, default "MPPI"
        The baseline: ``"MPPI"`` (expectation-optimising, in the sweep's
        store) or ``"SDPG"`` (trained actors, :func:`baseline_difference`).
    """

    system: str
    noise: float
    episodes: int
    cvar_rs3: float
    cvar_baseline: float
    cvar_difference: float
    cvar_difference_ci: tuple[float, float]
    mean_difference: float
    mean_difference_ci: tuple[float, float]
    baseline: str = "MPPI"


def _cvar(costs: np.ndarray) -> float:
    return float(CVaR(0.9)(costs[None])[0])


def baseline_difference(
    system: str,
    noise: float,
    rs3: Mapping[int, float],
    baseline: Mapping[int, float],
    name: str,
) -> RiskDifference | None:
    """RS3 minus a baseline on the seeds both ran, with paired-bootstrap intervals.

    Parameters
    ----------
    system : str
        The system.
    noise : float
        The control-noise standard deviation.
    rs3, baseline : mapping of int to float
        Episode cost by episode seed, of RS3 and of the baseline.
    name : str
        The baseline's name (``RiskDifference.baseline``).

    Returns
    -------
    RiskDifference or None
        None where the two share no seed.
    """
    seeds = sorted(set(rs3) & set(baseline))
    if not seeds:
        return None
    costs = np.array([[rs3[s], baseline[s]] for s in seeds])  # (E, 2), paired by seed

    def cvar_gap(rows: np.ndarray) -> float:
        return _cvar(rows[:, 0]) - _cvar(rows[:, 1])

    def mean_gap(rows: np.ndarray) -> float:
        return float(rows[:, 0].mean() - rows[:, 1].mean())

    return RiskDifference(
        system=system,
        noise=float(noise),
        episodes=len(seeds),
        cvar_rs3=_cvar(costs[:, 0]),
        cvar_baseline=_cvar(costs[:, 1]),
        cvar_difference=cvar_gap(costs),
        cvar_difference_ci=bootstrap_interval(costs, cvar_gap),
        mean_difference=mean_gap(costs),
        mean_difference_ci=bootstrap_interval(costs, mean_gap),
        baseline=name,
    )


def stored_costs(
    store: ResultStore, keys: set[str] | None = None
) -> dict[tuple[str, float], dict[str, dict[int, float]]]:
    """The stored episode costs by setting, method and episode seed.

    Parameters
    ----------
    store : ResultStore
        A sweep's results.
    keys : set of str, optional
        Only these tasks.

    Returns
    -------
    dict
        ``{(system, noise): {method: {seed: cost}}}``.
    """
    costs: dict[tuple[str, float], dict[str, dict[int, float]]] = {}
    for result in store.results():
        if keys is not None and result["key"] not in keys:
            continue
        cell = costs.setdefault((result["system"], float(result["noise"])), {})
        cell.setdefault(result["method"], {})[int(result["seed"])] = float(result["cost"])
    return costs


def risk_differences(store: ResultStore, keys: set[str] | None = None) -> list[RiskDifference]:
    """RS3 minus MPPI in every setting where both ran on the same seeds.

    Parameters
    ----------
    store : ResultStore
        A sweep's results.
    keys : set of str, optional
        Only these tasks.

    Returns
    -------
    list of RiskDifference
        Sorted by system and noise; empty where no setting has both methods.
    """
    differences = []
    for (system, noise), methods in sorted(
        stored_costs(store, keys).items(), key=lambda i: (i[0][0] != "pendulum", i[0][1])
    ):
        if "RS3" in methods and "MPPI" in methods:
            difference = baseline_difference(system, noise, methods["RS3"], methods["MPPI"], "MPPI")
            if difference is not None:
                differences.append(difference)
    return differences


def _costs(
    store: ResultStore, keys: set[str] | None = None
) -> dict[tuple[str, float, str], np.ndarray]:
    """Each (system, noise, method)'s costs, ``(E,)`` in seed order."""
    return {
        (system, noise, method): np.array([by_seed[seed] for seed in sorted(by_seed)])
        for (system, noise), methods in stored_costs(store, keys).items()
        for method, by_seed in methods.items()
    }


def _smoothness(store: ResultStore, keys: set[str] | None) -> dict[tuple[str, float, str], float]:
    """The mean smoothness of each (setting, method), over the records that hold it."""
    groups: dict[tuple[str, float, str], list[float]] = {}
    for result in store.results():
        if (keys is None or result["key"] in keys) and isinstance(
            result.get("smoothness"), (int, float)
        ):
            key = (result["system"], float(result["noise"]), result["method"])
            groups.setdefault(key, []).append(float(result["smoothness"]))
    return {key: float(np.mean(values)) for key, values in groups.items()}


def summarise(store: ResultStore, keys: set[str] | None = None) -> list[ReportRow]:
    """The statistics of every (setting, method) in the store.

    Parameters
    ----------
    store : ResultStore
        A sweep's results.
    keys : set of str, optional
        Only these tasks (by default every stored one).

    Returns
    -------
    list of ReportRow
        Sorted by system, noise and method.
    """
    rows = []
    smooth = _smoothness(store, keys)
    order = {method: i for i, method in enumerate(METHODS)}
    for (system, noise, method), costs in sorted(
        _costs(store, keys).items(),
        key=lambda item: (item[0][0] != "pendulum", item[0][1], order.get(item[0][2], 99)),
    ):
        rows.append(
            ReportRow(
                system=system,
                noise=noise,
                method=method,
                episodes=int(costs.shape[0]),
                mean=float(costs.mean()),
                var=float(VaR(0.9)(costs[None])[0]),
                cvar=_cvar(costs),
                mean_ci=bootstrap_interval(costs, lambda c: float(c.mean())),
                cvar_ci=bootstrap_interval(costs, _cvar),
                smoothness=smooth.get((system, noise, method), float("nan")),
            )
        )
    return rows


def write_report(directory: str | Path) -> Path:
    """Write ``report.md``, ``report.json`` and cost histograms from a stored sweep.

    Where RS3 and MPPI ran on the same seeds, the report also gives their
    CVaR difference with a paired-bootstrap interval (and ``risk.json``).

    Parameters
    ----------
    directory : str or pathlib.Path
        The sweep's output directory (its ``done/`` results).

    Returns
    -------
    pathlib.Path
        ``report.md``.

    Raises
    ------
    FileNotFoundError
        If the directory holds no usable stored results. Records that do not
        parse or do not match their task are skipped and counted in the
        report (and left where they are).
    """
    from rs3kit.plotting import plot_cost_histogram

    folder = Path(directory)
    if not folder.is_dir():
        message = (
            f"{folder} is not a folder (give the sweep's folder, OUT/table1/SETTINGS-NOISE_MODEL)"
        )
        raise FileNotFoundError(message)
    if not (folder / "done").is_dir():
        message = f"{folder} holds no stored results (done/*.json)"
        raise FileNotFoundError(message)
    store = ResultStore(folder)
    rows = summarise(store)
    if not rows:
        skipped = store.unusable()
        if skipped:
            path, why = skipped[0]
            message = (
                f"{folder} holds no usable results: {len(skipped)} records in done/ were "
                f"skipped, for instance {path.name} {why}"
            )
        else:
            message = f"{folder} holds no stored results (done/*.json)"
        raise FileNotFoundError(message)
    table_rows = [
        Table1Row(r.system, r.noise, r.method, r.mean, r.var, r.cvar, r.episodes) for r in rows
    ]
    for system, noise in sorted({(r.system, r.noise) for r in rows}):
        paper = PAPER_TABLE1.get(system, {}).get("RS3", {}).get(noise)
        if paper is not None:
            table_rows.append(Table1Row(system, noise, "RS3 (paper)", *paper, 0))
    costs = _costs(store)
    skipped = store.unusable()
    lines = [
        "# Sweep report",
        "",
        f"{len(store.results())} stored episodes, {len(store.failures())} failed tasks"
        + (f", {len(skipped)} unusable records skipped." if skipped else "."),
        "Built only from the stored per-episode results in `done/`.",
        "",
        "| system | noise | method | episodes | mean [90 % CI] | VaR 0.9 | CVaR 0.9 [90 % CI] "
        "| mean abs(du) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.system} | {r.noise} | {r.method} | {r.episodes} | {r.mean:.1f} "
            f"[{r.mean_ci[0]:.1f}, {r.mean_ci[1]:.1f}] | {r.var:.1f} | {r.cvar:.1f} "
            f"[{r.cvar_ci[0]:.1f}, {r.cvar_ci[1]:.1f}] | {r.smoothness:.2f} |"
        )
    lines += ["", "```", format_table1(table_rows), "```", ""]
    differences = risk_differences(store)
    if differences:
        lines += [
            "## Risk sensitivity: RS3 (CVaR) minus MPPI (mean), same seeds",
            "",
            "| system | noise | episodes | CVaR RS3 | CVaR MPPI | difference [90 % CI] "
            "| mean difference [90 % CI] |",
            "|---|---|---|---|---|---|---|",
        ]
        for d in differences:
            lines.append(
                f"| {d.system} | {d.noise} | {d.episodes} | {d.cvar_rs3:.1f} | "
                f"{d.cvar_baseline:.1f} | {d.cvar_difference:+.1f} "
                f"[{d.cvar_difference_ci[0]:+.1f}, {d.cvar_difference_ci[1]:+.1f}] | "
                f"{d.mean_difference:+.1f} "
                f"[{d.mean_difference_ci[0]:+.1f}, {d.mean_difference_ci[1]:+.1f}] |"
            )
        lines.append("")
    for (system, noise, method), values in sorted(costs.items()):
        name = f"costs_{system}_{noise}_{method.replace(' ', '-')}.png"
        title = f"{method} on the {system}, noise s = {noise:g}: {len(values)} episodes"
        plot_cost_histogram(values, folder / name, title=title)
        lines.append(f"![{system} s={noise} {method}]({name})")
    (folder / "report.json").write_text(json.dumps([asdict(r) for r in rows], indent=1))
    if differences:
        (folder / "risk.json").write_text(json.dumps([asdict(d) for d in differences], indent=1))
    target = folder / "report.md"
    target.write_text("\n".join(lines) + "\n")
    return target
