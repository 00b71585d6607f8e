"""Policies: the :class:`Policy` contract and the open-loop, linear-feedback and neural laws.

:class:`NeuralPolicy` needs torch, which is imported only when one is made.
"""

from rs3kit.policies.base import Policy
from rs3kit.policies.linear import LinearFeedbackPolicy
from rs3kit.policies.neural import NeuralPolicy
from rs3kit.policies.open_loop import OpenLoopPolicy

__all__ = ["LinearFeedbackPolicy", "NeuralPolicy", "OpenLoopPolicy", "Policy"]
