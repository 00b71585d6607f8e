"""Shape functions: map risks ``(N,)`` (lower is better) to weights ``(N,)``.

The base class :class:`ShapeFunction` is the contract for user subclasses; the
built-ins are :class:`Identity`, :class:`Exponential` (MPPI's weighting) and
:class:`Sigmoid` (a soft CEM) and :class:`Elite` (the hard elite fraction of
CEM).
"""

from rs3kit.shape.base import ShapeFunction
from rs3kit.shape.functions import Elite, Exponential, Identity, Sigmoid

__all__ = ["Elite", "Exponential", "Identity", "ShapeFunction", "Sigmoid"]
