"""The compile layer: the only code that builds or calls compiled functions.

:func:`compile_rollout` turns a :class:`~rs3kit.dynamics.SymbolicDynamics`
and a :class:`~rs3kit.costs.Cost` into a batched rollout ``(x0, params,
controls, noise) -> costs (N, M)``; :func:`compile_step` into a batched
one-step map. The generated C works on blocks of 8 samples so that every
operation is a vector instruction; a numpy translation of the same graph
serves where no C compiler is available. A policy with no symbolic form
gets a :class:`SteppedRollout` (the policy batched per step, the model
through the compiled step). :func:`step_function` gives the CasADi function
of a model's step, for Jacobians.
"""

from rs3kit.compile.cost import CostFunction, compile_cost
from rs3kit.compile.graph import step_function
from rs3kit.compile.rollout import (
    CompiledRollout,
    CompiledStep,
    RolloutResult,
    compile_rollout,
    compile_step,
)
from rs3kit.compile.stepped import SteppedRollout

__all__ = [
    "CompiledRollout",
    "CompiledStep",
    "CostFunction",
    "RolloutResult",
    "SteppedRollout",
    "compile_cost",
    "compile_rollout",
    "compile_step",
    "step_function",
]
