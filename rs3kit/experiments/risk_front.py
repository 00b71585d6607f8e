"""Pareto fronts of violation rate against mean cost: risk-neutral control against RS3.

A single operating point is not evidence that risk sensitivity pays: a
risk-neutral controller with a heavier soft penalty also violates less, at a
higher cost. :func:`front_points` lists each family's settings at the task's
equal budget ``N x M x K x T``, both on the same particle filter's belief:
the risk-neutral family (MPPI-A) over the soft penalty's weight (five values
around the task's), the recommended RS3 over the CVaR level ``gamma`` and its
:class:`~rs3kit.risk.RiskConstraint`'s level (or none). Every point
runs the same seeded episodes (the same plant draws), and every episode's
cost is the task's own (the task's penalty weight), whatever the controller
planned with. :func:`front_comparison` reads the RS3 points against the
risk-neutral front: at each RS3 point's mean cost, the violation rate the
risk-neutral front reaches there (linear between its points), and whether the
RS3 point lies below, on (the bootstrap intervals overlap) or above it.

``rs3kit reproduce risk TASK --front`` runs them (stored per point, resumed
when interrupted) and writes ``front.json`` and ``front.png``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from rs3kit.experiments.risk_tasks import RiskTask

__all__ = [
    "FRONT_GAMMAS",
    "FRONT_LEVELS",
    "FRONT_WEIGHTS",
    "FrontPoint",
    "front_comparison",
    "front_points",
]

FloatArray = NDArray[np.float64]

#: The risk-neutral family's soft penalty weights, as multiples of the task's.
FRONT_WEIGHTS: tuple[float, ...] = (0.25, 0.5, 1.0, 2.0, 4.0)
#: RS3's CVaR levels.
FRONT_GAMMAS: tuple[float, ...] = (0.5, 0.9)
#: RS3's constraint levels (``None``: no constraint).
FRONT_LEVELS: tuple[float | None, ...] = (None, 0.5, 0.9)


@dataclass(frozen=True)
class FrontPoint:
    """One setting of a family: a method and the task its controller is built from.

    Parameters
    ----------
    family : {"risk-neutral", "RS3"}
        The family.
    label : str
        A short name, unique in the front (``MPPI-A w=0.5x``, ``RS3 g=0.9 c=0.5``).
    method : str
        The method of :func:`~rs3kit.experiments.risk_tasks.risk_controller`.
    controller_task : RiskTask
        The task with the point's settings (penalty weight, ``gamma``,
        constraint level): the controller is built from it, the episodes
        are the base task's.
    """

    family: str
    label: str
    method: str
    controller_task: RiskTask


def front_points(task: RiskTask) -> list[FrontPoint]:
    """The settings of both families at the task's budget, on the same belief.

    Both families plan on the recommended configuration's particle filter
    (the same information): the risk-neutral one is ``MPPI-A`` over the soft
    penalty's weight, RS3 the recommended ``RS3`` over ``gamma`` and its
    constraint's level (``RS3-A`` where there is no constraint).

    Parameters
    ----------
    task : RiskTask
        The task.

    Returns
    -------
    list of FrontPoint
        ``len(FRONT_WEIGHTS)`` risk-neutral points, then
        ``len(FRONT_GAMMAS) * len(FRONT_LEVELS)`` RS3 points.
    """
    points = [
        FrontPoint(
            "risk-neutral",
            f"MPPI-A w={factor:g}x",
            "MPPI-A",
            replace(task, penalty_weight=factor * task.penalty_weight),
        )
        for factor in FRONT_WEIGHTS
    ]
    for gamma in FRONT_GAMMAS:
        for level in FRONT_LEVELS:
            settings = replace(task, gamma=gamma)
            if level is not None:
                settings = replace(settings, recommended_level=level)
            method = "RS3-A" if level is None else "RS3"
            name = f"RS3 g={gamma:g}" + (" no c" if level is None else f" c={level:g}")
            points.append(FrontPoint("RS3", name, method, settings))
    return points


def _front(costs: FloatArray, rates: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The lower-left (Pareto) subset of points, sorted by cost."""
    order = np.argsort(costs, kind="stable")
    kept_cost, kept_rate = [], []
    best = np.inf
    for i in order:
        if rates[i] < best:
            best = rates[i]
            kept_cost.append(costs[i])
            kept_rate.append(rates[i])
    return np.array(kept_cost), np.array(kept_rate)


def front_comparison(points: list[dict[str, object]]) -> list[dict[str, object]]:
    """Each RS3 point against the risk-neutral front at its mean cost.

    Parameters
    ----------
    points : list of dict
        One per point: ``family``, ``label``, ``mean`` and ``violation_rate``
        with their ``mean_ci`` and ``violation_rate_ci`` (``[low, high]``),
        as ``front.json`` holds them.

    Returns
    -------
    list of dict
        Per RS3 point: ``label``, ``mean``, ``violation_rate``, the
        risk-neutral front's ``neutral_rate`` at that mean cost and its
        interval ``neutral_rate_ci`` (the front through the points' rates,
        and through their intervals' ends), and ``verdict``: ``"below"`` (its
        interval under the front's), ``"on"`` (they overlap), ``"above"``, or
        ``"unmatched"`` (its mean cost outside the risk-neutral points').

    Raises
    ------
    ValueError
        If there are no risk-neutral points.
    """
    neutral = [p for p in points if p["family"] == "risk-neutral"]
    if not neutral:
        message = "the front has no risk-neutral points"
        raise ValueError(message)
    costs = np.array([float(p["mean"]) for p in neutral])  # type: ignore[arg-type]
    rates = [np.array([float(p["violation_rate"]) for p in neutral])]  # type: ignore[arg-type]
    for end in (0, 1):
        rates.append(np.array([float(p["violation_rate_ci"][end]) for p in neutral]))  # type: ignore[index]
    fronts = [_front(costs, r) for r in rates]
    out = []
    for point in points:
        if point["family"] != "RS3":
            continue
        cost = float(point["mean"])  # type: ignore[arg-type]
        low, high = (float(v) for v in point["violation_rate_ci"])  # type: ignore[attr-defined]
        row: dict[str, object] = {
            "label": point["label"],
            "mean": cost,
            "violation_rate": point["violation_rate"],
        }
        if not costs.min() <= cost <= costs.max():
            row.update(neutral_rate=None, neutral_rate_ci=None, verdict="unmatched")
            out.append(row)
            continue
        level, front_low, front_high = (
            float(np.interp(cost, c, r, left=r[0], right=r[-1])) for c, r in fronts
        )
        verdict = "below" if high < front_low else "above" if low > front_high else "on"
        row.update(neutral_rate=level, neutral_rate_ci=[front_low, front_high], verdict=verdict)
        out.append(row)
    return out
