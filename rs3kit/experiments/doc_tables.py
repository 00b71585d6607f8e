"""The documentation's tables of measured results, generated from the files they summarise.

A figure typed into a page goes stale the moment the code or the machine
changes. The guide's measured tables are therefore fragments (``.inc``
files) that this module renders from committed results files, next to the
pages under ``docs/guide/data/``, and a test renders them again and
compares:

- ``risk_results.inc``: the table of ``rs3kit reproduce risk all``, from
  ``data/risk_results.json`` (the ``results.json`` of each task, as the
  command wrote it, with the command, the commit and the machine);
- ``loop_speed.inc`` (the rollout speed table) and
  ``loop_speed_figures.inc`` (the same figures as reStructuredText
  substitutions, ``|speed-stepped_numpy_model-ratio|`` and so on, for the
  prose of the pages that quote them), from ``data/loop_speed.json``,
  written by ``python benchmarks/loop_speed.py --json``.

The prose around the tables stays hand-written. Regenerate after a new run
with::

    python -m rs3kit.experiments.doc_tables risk OUT/risk --command "..."
    python benchmarks/loop_speed.py --json docs/guide/data/loop_speed.json
    python -m rs3kit.experiments.doc_tables render

and ``python -m rs3kit.experiments.doc_tables check`` exits 1, naming the
file, where a committed fragment differs from its results file.
"""

from __future__ import annotations

import argparse
import datetime as _datetime
import json
import math
import os
import platform
import subprocess
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "STEP_COLUMNS",
    "check_risk_document",
    "check_speed_document",
    "fragments",
    "machine_description",
    "main",
    "risk_details",
    "risk_document",
    "risk_table",
    "speed_figures",
    "speed_table",
]

#: The format version of the committed results files.
SCHEMA = 1

#: The step-time keys of ``results.json`` and their column headers:
#: ``warm_step_ms`` (the mean warm solve, as ``rs3kit run`` reports it) and
#: ``step_time_ms`` (the results of rs3kit before it: an episode's wall time
#: over its steps, the cold first solve and the plant included).
STEP_COLUMNS = {"warm_step_ms": "warm step [ms]", "step_time_ms": "step [ms]"}

# The statistics each method's summary must hold (summarise_risk_result),
# besides one step time.
_RISK_STATISTICS = ("violation_rate", "success_rate", "mean", "var", "cvar", "smoothness")


def _step_key(summary: Mapping[str, Any], where: str) -> str:
    """The step-time key a method's summary holds (exactly one of STEP_COLUMNS)."""
    keys = [key for key in STEP_COLUMNS if key in summary]
    if len(keys) != 1:
        message = f"{where}: needs exactly one step time of {', '.join(STEP_COLUMNS)}"
        raise ValueError(message)
    return keys[0]


# Where the fragments and their results files live, relative to docs/guide.
RISK_JSON = Path("data") / "risk_results.json"
RISK_INC = Path("risk_results.inc")
SPEED_JSON = Path("data") / "loop_speed.json"
SPEED_INC = Path("loop_speed.inc")
SPEED_FIGURES_INC = Path("loop_speed_figures.inc")

_GENERATED = (
    ".. Generated from {source} by python -m rs3kit.experiments.doc_tables render; do not edit.\n"
)


# -- the machine ---------------------------------------------------------------


def machine_description() -> dict[str, object]:
    """The machine a measurement ran on, as plain JSON values.

    Returns
    -------
    dict
        ``cpu`` (the model name in ``/proc/cpuinfo``, else
        :func:`platform.processor`), ``cores`` (the logical CPUs of the
        machine), ``usable_cores`` (those this process may run on), ``load``
        (the 1, 5 and 15 minute load averages when it was called, as
        ``uptime`` prints them), ``system``, ``python``, ``numpy`` and the
        ``date`` (UTC, ISO 8601).
    """
    import numpy as np

    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    try:
        load = [round(value, 2) for value in os.getloadavg()]
    except OSError:
        load = []
    now = _datetime.datetime.now(_datetime.UTC).replace(microsecond=0)
    return {
        "cpu": cpu or platform.processor() or "unknown",
        "cores": os.cpu_count(),
        "usable_cores": usable,
        "load": load,
        "system": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "numpy": np.__version__,
        "date": now.isoformat().replace("+00:00", "Z"),
    }


def _commit(folder: Path) -> str:
    """The git commit of ``folder``'s checkout (with ``+dirty`` for local edits), or ``""``."""
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=folder, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=folder,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""
    return head + ("+dirty" if dirty else "")


def _check_machine(machine: object, where: str) -> None:
    """Refuse a machine record without the CPU, the cores, the load and the date."""
    if not isinstance(machine, Mapping):
        message = f"{where}: 'machine' must be an object naming the cpu, cores, load and date"
        raise ValueError(message)
    for key in ("cpu", "cores", "load", "date"):
        if key not in machine or machine[key] in ("", None):
            message = f"{where}: machine.{key} is missing"
            raise ValueError(message)


# -- the risk table --------------------------------------------------------------


def risk_document(
    root: str | Path,
    *,
    command: str,
    tasks: Sequence[str] | None = None,
    commit: str | None = None,
    machine: Mapping[str, object] | None = None,
    load: str = "",
) -> dict[str, object]:
    """Collect the ``results.json`` of ``rs3kit reproduce risk`` tasks into one document.

    Parameters
    ----------
    root : str or pathlib.Path
        The command's ``OUT/risk`` folder (``TASK/results.json`` under it).
    command : str
        The command that wrote them, as it was typed (recorded, and named
        by the table's page).
    tasks : sequence of str, optional
        The tasks, in the table's order (default: every task of
        :data:`~rs3kit.experiments.risk_tasks.RISK_TASKS` that ``root``
        holds, in that order).
    commit : str, optional
        The source the command ran (default: the git commit of the current
        folder's checkout).
    machine : mapping, optional
        The machine it ran on (default: :func:`machine_description` of
        this one; call this on the machine that ran the command).
    load : str, default ""
        What else ran meanwhile, in words (``uptime`` before and after, say):
        the step times depend on it.

    Returns
    -------
    dict
        ``schema``, ``command``, ``commit``, ``machine``, ``load``,
        ``tasks`` (each task's ``results.json`` as written: ``task`` the
        settings, ``episodes``, ``seed``, ``methods`` the summaries) and
        ``details`` (:func:`risk_details` of the stored episodes).

    Raises
    ------
    ValueError
        If ``root`` holds none of the tasks, a named task has no
        ``results.json``, or the collected document fails
        :func:`check_risk_document`.
    """
    from rs3kit.experiments.risk_tasks import RISK_TASKS

    folder = Path(root)
    if tasks is None:
        tasks = [name for name in RISK_TASKS if (folder / name / "results.json").is_file()]
        if not tasks:
            message = f"root: no TASK/results.json under {folder}"
            raise ValueError(message)
    documents = []
    for name in tasks:
        path = folder / name / "results.json"
        if not path.is_file():
            message = f"root: no {path}"
            raise ValueError(message)
        documents.append(json.loads(path.read_text()))
    document: dict[str, object] = {
        "schema": SCHEMA,
        "command": command,
        "commit": _commit(Path.cwd()) if commit is None else commit,
        "machine": dict(machine_description() if machine is None else machine),
        "load": load,
        "tasks": documents,
        "details": risk_details(folder, [d["task"]["name"] for d in documents]),
    }
    check_risk_document(document)
    return document


def risk_details(root: str | Path, tasks: Sequence[str]) -> dict[str, dict[str, object]]:
    """The figures of the stored episodes that the summaries lack, for the prose.

    Parameters
    ----------
    root : str or pathlib.Path
        The ``OUT/risk`` folder (``TASK/episodes/METHOD.npz`` under it, as
        ``rs3kit reproduce risk`` stores them).
    tasks : sequence of str
        The tasks.

    Returns
    -------
    dict
        ``details[task][method]``: ``median`` (of the episode costs),
        ``worst_seed`` and ``worst_cost`` (the costliest episode),
        ``mean_without_worst`` (the mean of the others) and
        ``constraint_violations`` (per constraint name, the number of
        episodes in which that constraint was positive at some state
        reached). Methods without stored episodes are left out.
    """
    import numpy as np

    from rs3kit.experiments.risk_tasks import RISK_METHODS, RISK_TASKS, worst_constraints

    details: dict[str, dict[str, object]] = {}
    for name in tasks:
        task = RISK_TASKS[name]
        names = task.cost().constraint_names
        per_method: dict[str, object] = {}
        for method in RISK_METHODS:
            path = Path(root) / name / "episodes" / f"{method}.npz"
            if not path.is_file():
                continue
            with np.load(path) as data:
                costs = np.asarray(data["costs"], dtype=float)
                seeds = np.asarray(data["seeds"])
                states = np.asarray(data["states"], dtype=float)
            worst = int(np.argmax(costs))
            result = _Episodes(states)
            broken = (worst_constraints(task, result) > 0).sum(axis=0)  # type: ignore[arg-type]
            per_method[method] = {
                "median": float(np.median(costs)),
                "worst_seed": int(seeds[worst]),
                "worst_cost": float(costs[worst]),
                "mean_without_worst": float(np.delete(costs, worst).mean()),
                "constraint_violations": {c: int(n) for c, n in zip(names, broken, strict=True)},
            }
        details[name] = per_method
    return details


class _Episodes:
    """The states of stored episodes, as :func:`worst_constraints` reads them."""

    def __init__(self, states: Any) -> None:
        self.states = states


def _number(value: object, where: str) -> float:
    """A JSON number as a float, or a ValueError naming ``where``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        message = f"{where} must be a number, got {value!r}"
        raise ValueError(message)
    return float(value)


def check_risk_document(document: Mapping[str, Any]) -> None:
    """Check that a risk results document is complete and its figures consistent.

    Parameters
    ----------
    document : mapping
        As :func:`risk_document` returns it (or ``json.load`` of the
        committed file).

    Raises
    ------
    ValueError
        Naming the task, the method and the figure, if a field is missing; the
        tasks differ in episodes or seeds; a method's episodes differ from its
        task's; a rate lies outside ``[0, 1]`` or is not a whole number of
        episodes; an interval does not contain its estimate; the VaR or the
        mean exceeds the CVaR (the mean of the worst tail is at least both);
        a smoothness or step time is negative; a task repeats a method; or
        the ``details`` disagree with the summaries (the worst episode and
        the mean of the others must give the mean, the worst cost be at
        least the median and the CVaR, and the per-constraint counts bracket
        the violating episodes).
    """
    if document.get("schema") != SCHEMA:
        message = f"schema must be {SCHEMA}, got {document.get('schema')!r}"
        raise ValueError(message)
    for key in ("command", "commit"):
        if not isinstance(document.get(key), str) or not document[key]:
            message = f"{key} must name what produced the figures"
            raise ValueError(message)
    _check_machine(document.get("machine"), "risk document")
    tasks = document.get("tasks")
    if not isinstance(tasks, list) or not tasks:
        message = "tasks must be a non-empty list of results.json documents"
        raise ValueError(message)
    runs, steps = set(), set()
    for task in tasks:
        name = task.get("task", {}).get("name")
        if not isinstance(name, str):
            message = "every task needs task.name"
            raise ValueError(message)
        episodes, seed = task.get("episodes"), task.get("seed")
        if not isinstance(episodes, int) or episodes < 1 or not isinstance(seed, int):
            message = f"{name}: episodes must be a positive integer and seed an integer"
            raise ValueError(message)
        runs.add((episodes, seed))
        methods = task.get("methods")
        if not isinstance(methods, list) or not methods:
            message = f"{name}: methods must be a non-empty list"
            raise ValueError(message)
        seen = set()
        for summary in methods:
            steps.add(_step_key(summary, f"{name} {summary.get('method')}"))
            method = summary.get("method")
            where = f"{name} {method}"
            if method in seen:
                message = f"{name}: method {method!r} appears twice"
                raise ValueError(message)
            seen.add(method)
            if summary.get("episodes") != episodes:
                message = f"{where}: {summary.get('episodes')} episodes, the task {episodes}"
                raise ValueError(message)
            _check_summary(summary, episodes, where)
    if len(runs) > 1:
        message = f"tasks differ in their episodes or first seed: {sorted(runs)}"
        raise ValueError(message)
    _check_details(document, tasks)
    if len(steps) > 1:
        message = f"methods differ in their step time: {sorted(steps)}"
        raise ValueError(message)


def _check_details(document: Mapping[str, Any], tasks: list[Any]) -> None:
    """The details of the episodes against the summaries (see :func:`check_risk_document`)."""
    details = document.get("details", {})
    if not isinstance(details, Mapping):
        message = "details must map each task to its methods' details"
        raise ValueError(message)
    summaries = {
        (t["task"]["name"], m["method"]): (m, t["episodes"], t["seed"])
        for t in tasks
        for m in t["methods"]
    }
    for name, methods in details.items():
        for method, detail in methods.items():
            where = f"details of {name} {method}"
            if (name, method) not in summaries:
                message = f"{where}: no such task and method in the summaries"
                raise ValueError(message)
            summary, episodes, seed = summaries[(name, method)]
            worst = _number(detail.get("worst_cost"), f"{where}: worst_cost")
            rest = _number(detail.get("mean_without_worst"), f"{where}: mean_without_worst")
            median = _number(detail.get("median"), f"{where}: median")
            total = rest * (episodes - 1) + worst
            if not math.isclose(total, summary["mean"] * episodes, rel_tol=1e-9):
                message = f"{where}: the worst episode and the mean of the rest miss the mean"
                raise ValueError(message)
            if not (median <= worst and summary["cvar"] <= worst * (1 + 1e-12)):
                message = f"{where}: the worst cost {worst} is below the median or the CVaR"
                raise ValueError(message)
            if detail.get("worst_seed") not in range(seed, seed + episodes):
                message = f"{where}: the worst seed is not one of the run's"
                raise ValueError(message)
            counts = list(detail.get("constraint_violations", {}).values())
            violated = round(summary["violation_rate"] * episodes)
            if counts and not max(counts) <= violated <= sum(counts):
                message = (
                    f"{where}: {violated} violating episodes, but constraint counts {counts} "
                    "(each at most the episodes that violate, together at least as many)"
                )
                raise ValueError(message)


def _check_summary(summary: Mapping[str, Any], episodes: int, where: str) -> None:
    """The checks of one method's statistics (see :func:`check_risk_document`)."""
    values = {}
    step = _step_key(summary, where)
    for key in (*_RISK_STATISTICS, step):
        value = _number(summary.get(key), f"{where}: {key}")
        interval = summary.get(f"{key}_ci")
        if not isinstance(interval, list) or len(interval) != 2:
            message = f"{where}: {key}_ci must be [low, high]"
            raise ValueError(message)
        low = _number(interval[0], f"{where}: {key}_ci")
        high = _number(interval[1], f"{where}: {key}_ci")
        slack = 1e-9 * abs(value)
        if math.isfinite(value) and not low - slack <= value <= high + slack:
            message = f"{where}: {key} {value} lies outside its interval [{low}, {high}]"
            raise ValueError(message)
        values[key] = value
    for key in ("violation_rate", "success_rate"):
        count = values[key] * episodes
        if not 0.0 <= values[key] <= 1.0 or abs(count - round(count)) > 1e-6:
            message = f"{where}: {key} {values[key]} is not a fraction of {episodes} episodes"
            raise ValueError(message)
    tolerance = 1e-9 * max(1.0, abs(values["cvar"]))
    if not values["var"] <= values["cvar"] + tolerance:
        message = f"{where}: VaR {values['var']} exceeds CVaR {values['cvar']}"
        raise ValueError(message)
    if not values["mean"] <= values["cvar"] + tolerance:
        message = f"{where}: the mean {values['mean']} exceeds CVaR {values['cvar']}"
        raise ValueError(message)
    for key in ("smoothness", step):
        if not values[key] >= 0.0:
            message = f"{where}: {key} {values[key]} is negative"
            raise ValueError(message)


def _percent(value: float) -> str:
    return f"{100 * value:.1f} %"


def _interval(value: float, interval: Sequence[float], show: Any) -> str:
    return f"{show(value)} [{show(interval[0])}, {show(interval[1])}]"


def risk_table(document: Mapping[str, Any]) -> str:
    r"""The list-table of a risk results document, as ``risk_results.inc`` holds it.

    Parameters
    ----------
    document : mapping
        A document that passes :func:`check_risk_document`.

    Returns
    -------
    str
        A reStructuredText ``list-table``: per task and method the violation
        rate with its interval, the success rate, the mean cost and its
        CVaR (0.9) with their intervals, the smoothness and the step time
        (:data:`STEP_COLUMNS`);
        its title names the episodes, the seeds and, where the document
        records them, the command, the machine, its load and the date.

    Examples
    --------
    >>> figures = {"violation_rate": (0.195, 0.15, 0.24), "success_rate": (0.825, 0.77, 0.88),
    ...            "mean": (241.6, 238.6, 244.6), "var": (271.3, 262.0, 280.0),
    ...            "cvar": (290.3, 281.9, 298.1), "smoothness": (0.458, 0.45, 0.47),
    ...            "warm_step_ms": (7.8, 7.6, 8.0)}
    >>> summary = {"method": "RS3", "episodes": 200}
    >>> for key, (value, low, high) in figures.items():
    ...     summary[key], summary[key + "_ci"] = value, [low, high]
    >>> document = {"tasks": [{"task": {"name": "field"}, "episodes": 200, "seed": 1000,
    ...                        "methods": [summary]}]}
    >>> title, table = risk_table(document).split("\n", 1)
    >>> title.removeprefix(".. list-table:: ")
    'Measured: 200 episodes per method, seeds 1000-1199 (90 % bootstrap intervals in brackets)'
    >>> print(table)  # doctest: +NORMALIZE_WHITESPACE
       :header-rows: 1
    <BLANKLINE>
       * - task
         - method
         - violation rate
         - success rate
         - mean cost
         - CVaR 0.9 of cost
         - smoothness
         - warm step [ms]
       * - field
         - RS3
         - 19.5 % [15.0 %, 24.0 %]
         - 82.5 %
         - 241.6 [238.6, 244.6]
         - 290.3 [281.9, 298.1]
         - 0.458
         - 7.8
    <BLANKLINE>
    """
    tasks = document["tasks"]
    episodes, first = tasks[0]["episodes"], tasks[0]["seed"]
    step = _step_key(tasks[0]["methods"][0], tasks[0]["task"]["name"])
    seeds = f"seed {first}" if episodes == 1 else f"seeds {first}-{first + episodes - 1}"
    where = ""
    if "machine" in document:
        machine = document["machine"]
        load = document.get("load") or "load average " + ", ".join(
            f"{value:.2f}" for value in machine["load"]
        )
        where = (
            f"; ``{document['command']}`` on {machine['cpu']}, {machine['cores']} cores, "
            f"{load}, {str(machine['date'])[:10]}"
        )
    lines = [
        f".. list-table:: Measured: {episodes} episodes per method, {seeds} "
        f"(90 % bootstrap intervals in brackets){where}",
        "   :header-rows: 1",
        "",
        "   * - task",
        "     - method",
        "     - violation rate",
        "     - success rate",
        "     - mean cost",
        "     - CVaR 0.9 of cost",
        "     - smoothness",
        f"     - {STEP_COLUMNS[step]}",
    ]
    for task in tasks:
        name = task["task"]["name"]
        for s in task["methods"]:
            cells = [
                name,
                s["method"],
                _interval(s["violation_rate"], s["violation_rate_ci"], _percent),
                _percent(s["success_rate"]),
                _interval(s["mean"], s["mean_ci"], lambda v: f"{v:.1f}"),
                _interval(s["cvar"], s["cvar_ci"], lambda v: f"{v:.1f}"),
                f"{s['smoothness']:.3f}",
                f"{s[step]:.1f}",
            ]
            lines.append(f"   * - {cells[0]}")
            lines.extend(f"     - {cell}" for cell in cells[1:])
    return "\n".join(lines) + "\n"


# -- the speed table ---------------------------------------------------------------


def check_speed_document(document: Mapping[str, Any]) -> None:
    """Check a speed document as ``benchmarks/loop_speed.py --json`` writes it.

    Parameters
    ----------
    document : mapping
        ``schema``, ``benchmark`` (the command), ``machine``
        (:func:`machine_description`), ``sizes`` (``N``, ``M``, ``T``),
        ``rows`` (each ``key``, ``label``, ``ms``; the first row is the
        reference of the ratios), optional ``extras`` (more timings of the
        same form, quoted by the pages but not in the table), optional
        ``threads`` (a row's key to the thread count its kernel chose) and
        ``max_cost_difference`` (the largest relative difference of any
        row's costs from the first row's).

    Raises
    ------
    ValueError
        If a field is missing, a time is not positive and finite, a key
        repeats or the rows' costs disagree by more than ``1e-9`` (then they
        did not time the same computation).
    """
    if document.get("schema") != SCHEMA:
        message = f"schema must be {SCHEMA}, got {document.get('schema')!r}"
        raise ValueError(message)
    if not isinstance(document.get("benchmark"), str) or not document["benchmark"]:
        message = "benchmark must name the command that measured the figures"
        raise ValueError(message)
    _check_machine(document.get("machine"), "speed document")
    sizes = document.get("sizes")
    if not isinstance(sizes, Mapping) or any(
        not isinstance(sizes.get(k), int) or sizes[k] < 1 for k in "NMT"
    ):
        message = "sizes must hold positive integers N, M and T"
        raise ValueError(message)
    rows = document.get("rows")
    extras = document.get("extras", [])
    if not isinstance(rows, list) or not rows or not isinstance(extras, list):
        message = "rows must be a non-empty list (and extras a list)"
        raise ValueError(message)
    keys = set()
    for row in rows + extras:
        key = row.get("key")
        if not isinstance(key, str) or not key.replace("_", "").isalnum() or key in keys:
            message = f"every row needs a unique key of letters, digits and _, got {key!r}"
            raise ValueError(message)
        keys.add(key)
        if not isinstance(row.get("label"), str) or not row["label"]:
            message = f"row {key}: label is missing"
            raise ValueError(message)
        ms = _number(row.get("ms"), f"row {key}: ms")
        if not (math.isfinite(ms) and ms > 0):
            message = f"row {key}: ms must be positive and finite, got {ms}"
            raise ValueError(message)
    difference = _number(document.get("max_cost_difference"), "max_cost_difference")
    if not difference <= 1e-9:
        message = f"the rows' costs differ by {difference}: they did not time the same rollout"
        raise ValueError(message)


def _milliseconds(ms: float) -> str:
    """Three significant digits (0.0703, 0.108, 1.23, 7.50, 12.3, 169)."""
    decimals = max(0, 2 - math.floor(math.log10(ms)))
    return f"{ms:.{decimals}f}"


def _ratio(ratio: float) -> str:
    return f"{ratio:.1f}x" if ratio < 9.95 else f"{ratio:.0f}x"


def _machine_words(machine: Mapping[str, Any]) -> str:
    load = ", ".join(f"{value:.2f}" for value in machine["load"])
    return (
        f"{machine['cpu']}, {machine['cores']} cores, load average {load}, "
        f"{str(machine['date'])[:10]}"
    )


def speed_table(document: Mapping[str, Any]) -> str:
    """The list-table of a speed document: each row's time and its ratio to the first.

    Parameters
    ----------
    document : mapping
        A document that passes :func:`check_speed_document`.

    Returns
    -------
    str
        A reStructuredText ``list-table`` whose title names the sizes, the
        machine, its load and the date.
    """
    sizes, rows = document["sizes"], document["rows"]
    reference = rows[0]["ms"]
    lines = [
        f".. list-table:: One rollout, N x M x T = {sizes['N']} x {sizes['M']} x {sizes['T']}, "
        f"measured by ``{document['benchmark']}`` on {_machine_words(document['machine'])}",
        "   :header-rows: 1",
        "   :widths: 70 15 15",
        "",
        "   * - rollout",
        "     - ms",
        "     - ratio",
    ]
    for index, row in enumerate(rows):
        lines.append(f"   * - {row['label']}")
        lines.append(f"     - {_milliseconds(row['ms'])}")
        lines.append(f"     - {'1x' if index == 0 else _ratio(row['ms'] / reference)}")
    return "\n".join(lines) + "\n"


def speed_figures(document: Mapping[str, Any]) -> str:
    """The speed document's figures as reStructuredText substitutions.

    Parameters
    ----------
    document : mapping
        A document that passes :func:`check_speed_document`.

    Returns
    -------
    str
        For every row ``|speed-KEY-ms|`` (its time) and
        ``|speed-KEY-ratio|`` (its time over the first row's, ``13x``), for
        every extra ``|speed-KEY-ms|``, for every entry of ``threads``
        ``|speed-KEY-threads|``, and ``|speed-machine|`` (the CPU, cores,
        load and date), for a page to ``.. include::`` before it quotes
        them.
    """
    rows = document["rows"]
    reference = rows[0]["ms"]
    lines = [f".. |speed-machine| replace:: {_machine_words(document['machine'])}"]
    for index, row in enumerate(rows):
        ratio = "1x" if index == 0 else _ratio(row["ms"] / reference)
        lines.append(f".. |speed-{row['key']}-ms| replace:: {_milliseconds(row['ms'])}")
        lines.append(f".. |speed-{row['key']}-ratio| replace:: {ratio}")
    for row in document.get("extras", []):
        lines.append(f".. |speed-{row['key']}-ms| replace:: {_milliseconds(row['ms'])}")
    for key, value in document.get("threads", {}).items():
        lines.append(f".. |speed-{key}-threads| replace:: {value}")
    return "\n".join(lines) + "\n"


# -- all fragments -----------------------------------------------------------------


def fragments(guide: str | Path) -> dict[Path, str]:
    """Every generated fragment of the guide, rendered from its committed results file.

    Parameters
    ----------
    guide : str or pathlib.Path
        The ``docs/guide`` folder.

    Returns
    -------
    dict
        The fragment's path to its text (a header comment naming the
        results file, then the table or substitutions). Results files that
        the folder lacks give no fragment.

    Raises
    ------
    ValueError
        If a results file fails its check (naming the file).
    """
    folder = Path(guide)
    out: dict[Path, str] = {}
    risk = folder / RISK_JSON
    if risk.is_file():
        document = json.loads(risk.read_text())
        try:
            check_risk_document(document)
        except ValueError as error:
            message = f"{risk}: {error}"
            raise ValueError(message) from None
        header = _GENERATED.format(source=RISK_JSON.as_posix())
        out[folder / RISK_INC] = header + "\n" + risk_table(document)
    speed = folder / SPEED_JSON
    if speed.is_file():
        document = json.loads(speed.read_text())
        try:
            check_speed_document(document)
        except ValueError as error:
            message = f"{speed}: {error}"
            raise ValueError(message) from None
        header = _GENERATED.format(source=SPEED_JSON.as_posix())
        out[folder / SPEED_INC] = header + "\n" + speed_table(document)
        out[folder / SPEED_FIGURES_INC] = header + "\n" + speed_figures(document)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m rs3kit.experiments.doc_tables {risk,render,check}``.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success; 1 if ``check`` found a stale fragment or a results
        file is inconsistent; 2 for bad arguments.
    """
    parser = argparse.ArgumentParser(
        prog="python -m rs3kit.experiments.doc_tables",
        description="Generate the guide's measured tables from their results files.",
    )
    parser.add_argument("--guide", type=Path, default=Path("docs/guide"), help="docs/guide")
    commands = parser.add_subparsers(dest="action", required=True)
    risk = commands.add_parser("risk", help="collect OUT/risk/TASK/results.json into the guide")
    risk.add_argument("root", type=Path, help="the OUT/risk folder of `rs3kit reproduce risk`")
    risk.add_argument("--command", required=True, help="the command that wrote it")
    risk.add_argument("--commit", default=None, help="the source it ran (default: git HEAD)")
    risk.add_argument("--load", default="", help="what else ran meanwhile, in words")
    commands.add_parser("render", help="write every fragment from its results file")
    commands.add_parser("check", help="exit 1 if a fragment differs from its results file")
    args = parser.parse_args(argv)
    try:
        if args.action == "risk":
            document = risk_document(
                args.root, command=args.command, commit=args.commit, load=args.load
            )
            path = args.guide / RISK_JSON
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(document, indent=1) + "\n")
            print(f"wrote {path}")
        rendered = fragments(args.guide)
    except (ValueError, OSError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    if args.action == "check":
        stale = [p for p, text in rendered.items() if not p.is_file() or p.read_text() != text]
        for path in stale:
            print(
                f"{path} differs from its results file: run "
                "python -m rs3kit.experiments.doc_tables render",
                file=sys.stderr,
            )
        return 1 if stale else 0
    for path, text in rendered.items():
        path.write_text(text)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
