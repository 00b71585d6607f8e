"""Risk measures: reduce costs ``(N, M)`` over scenarios to risks ``(N,)``.

The base class :class:`RiskMeasure` is the contract for user subclasses; the
built-ins are :class:`Expectation`, :class:`VaR`, :class:`CVaR`,
:class:`WorstCase`, :class:`MeanVariance` and :class:`Entropic`.
:class:`RiskConstraint` bounds the CVaR of a trajectory's worst constraint
violation.
"""

from rs3kit.risk.base import RiskMeasure
from rs3kit.risk.constraint import RiskConstraint
from rs3kit.risk.measures import CVaR, Entropic, Expectation, MeanVariance, VaR, WorstCase

__all__ = [
    "CVaR",
    "Entropic",
    "Expectation",
    "MeanVariance",
    "RiskConstraint",
    "RiskMeasure",
    "VaR",
    "WorstCase",
]
