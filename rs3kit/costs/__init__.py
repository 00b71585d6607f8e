"""Costs: the numeric contract, costs in CasADi, and the quadratic cost.

:class:`Cost` is evaluated numerically on batches; :class:`SymbolicCost`
is written in CasADi (fused into compiled rollouts, evaluated numerically
too); :class:`QuadraticCost` is symbolic with a numpy evaluation;
:class:`ObstacleCost` reaches a goal among circular obstacles;
:class:`ConstrainedCost` adds declared, softly penalised constraints (discs
to avoid, state bounds) to any symbolic cost.
"""

from rs3kit.costs.base import Cost
from rs3kit.costs.constrained import ConstrainedCost
from rs3kit.costs.obstacles import ObstacleCost
from rs3kit.costs.quadratic import QuadraticCost, wrap_angle
from rs3kit.costs.symbolic import SymbolicCost

__all__ = ["ConstrainedCost", "Cost", "ObstacleCost", "QuadraticCost", "SymbolicCost", "wrap_angle"]
