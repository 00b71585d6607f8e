"""Costs: the numeric contract, costs in CasADi, and the quadratic cost.

:class:`Cost` is evaluated numerically on batches; :class:`SymbolicCost`
is written in CasADi (fused into compiled rollouts, evaluated numerically
too); :class:`QuadraticCost` is symbolic with a numpy evaluation;
:class:`ObstacleCost` reaches a goal among circular obstacles.
"""

from rs3kit.costs.base import Cost
from rs3kit.costs.obstacles import ObstacleCost
from rs3kit.costs.quadratic import QuadraticCost, wrap_angle
from rs3kit.costs.symbolic import SymbolicCost

__all__ = ["Cost", "ObstacleCost", "QuadraticCost", "SymbolicCost", "wrap_angle"]
