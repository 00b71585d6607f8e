"""Policies: the numeric contract, laws in CasADi, and the built-in laws.

:class:`Policy` is evaluated numerically (``act_batch``);
:class:`SymbolicPolicy` is written in CasADi and fused into compiled
rollouts; the built-ins are the open-loop, spline (knots interpolated over
the horizon) and linear-feedback laws (symbolic) and the neural one
(numeric).

:class:`NeuralPolicy` needs torch, which is imported only when one is made.
"""

from rs3kit.policies.base import Policy
from rs3kit.policies.linear import LinearFeedbackPolicy
from rs3kit.policies.neural import NeuralPolicy
from rs3kit.policies.open_loop import OpenLoopPolicy
from rs3kit.policies.spline import SplinePolicy
from rs3kit.policies.symbolic import SymbolicPolicy

__all__ = [
    "LinearFeedbackPolicy",
    "NeuralPolicy",
    "OpenLoopPolicy",
    "Policy",
    "SplinePolicy",
    "SymbolicPolicy",
]
