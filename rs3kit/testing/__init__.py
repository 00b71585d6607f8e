"""Public contract checks for user subclasses of the rs3kit interfaces.

Each ``check_*`` function exercises an instance against the contract in its
base class's docstring and raises :class:`AssertionError` with a message that
says what broke. Every built-in passes them; run them on your own subclasses
in your test suite::

    from rs3kit.testing import check_risk_measure
    check_risk_measure(MyRisk(), rng=np.random.default_rng(0))
"""

from rs3kit.testing.contracts import (
    check_risk_measure,
    check_sampling_distribution,
    check_shape_function,
)
from rs3kit.testing.dynamics import check_dynamics
from rs3kit.testing.estimation import check_estimator
from rs3kit.testing.policies import check_policy

__all__ = [
    "check_dynamics",
    "check_estimator",
    "check_policy",
    "check_risk_measure",
    "check_sampling_distribution",
    "check_shape_function",
]
