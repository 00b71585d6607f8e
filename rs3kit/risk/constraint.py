r"""A risk level on constraints: the CVaR of a trajectory's worst violation, bounded.

A cost declares constraints :math:`g_c(x, u) \le 0`
(:attr:`Cost.n_constraints <rs3kit.costs.Cost.n_constraints>`); a rollout
returns, per trajectory, the worst value of each,
:math:`\max_t g_c(x_{t+1}, u_t)`. :class:`RiskConstraint` reduces those to

.. math::
    Z = \max_c \max_t g_c(x_{t+1}, u_t), \qquad
    h(\eta) = \mathrm{CVaR}_\beta(Z) \le 0

over the scenarios of a candidate :math:`\eta` (the worst violation of the
whole trajectory, one number per scenario; its CVaR over the ``M``
scenarios). Since :math:`\mathrm{VaR}_\beta(Z) \le \mathrm{CVaR}_\beta(Z)`,
:math:`h \le 0` implies the chance constraint :math:`P(Z > 0) \le 1 - \beta`:
the trajectory stays feasible at every step with probability at least
:math:`\beta`; CVaR also bounds how deep the violations in the remaining
tail go. The search minimises the augmented Lagrangian (Powell-Hestenes-
Rockafellar) of the objective,

.. math::
    \rho(J) + \psi(h; \lambda, \mu), \qquad
    \psi = \frac{\max(0, \lambda + \mu h)^2 - \lambda^2}{2 \mu},

with the penalty :math:`\mu` and a multiplier :math:`\lambda \ge 0` that
the controller updates after every solve from the plan's own :math:`h`:
:math:`\lambda \leftarrow \max(0, \lambda + \mu h)`. With ``adapt=False``
the multiplier stays fixed (a plain quadratic penalty for ``multiplier=0``).
``kind="exact"`` adds the exact penalty :math:`\mu \max(0, h)` instead,
with no multiplier: the risk term of the risk-aware MPPI of Yin, Zhang and
Tsiotras (arXiv 2209.12842), which penalises the CVaR of a collision
channel above a threshold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rs3kit._validation import real_array
from rs3kit.exceptions import ShapeError
from rs3kit.risk.measures import CVaR

__all__ = ["RiskConstraint"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class RiskConstraint:
    r"""``CVaR_level`` of the worst constraint violation ``<= 0``, by an augmented Lagrangian.

    See the module for the semantics. Give it to
    :class:`~rs3kit.RS3Controller` (``constraint=``) with a cost that
    declares constraints.

    Parameters
    ----------
    level : float, default 0.9
        :math:`\beta \in [0, 1)`: the constraint bounds the mean of the worst
        ``1 - level`` of the scenarios' worst violations (``0``: their mean).
    penalty : float, default 100.0
        :math:`\mu > 0`, in cost units per squared violation unit.
    multiplier : float, default 0.0
        The initial multiplier :math:`\lambda \ge 0` of every episode.
    adapt : bool, default True
        Update the multiplier after every solve.
    kind : {"augmented_lagrangian", "exact"}, default "augmented_lagrangian"
        The term added to the risk: :math:`\psi(h; \lambda, \mu)`, or the
        exact penalty :math:`\mu \max(0, h)` (no multiplier).

    Examples
    --------
    >>> import numpy as np
    >>> constraint = RiskConstraint(level=0.5, penalty=10.0)
    >>> violations = np.array([[[-1.0], [-0.5], [0.2], [0.4]]])  # (N=1, M=4, 1)
    >>> constraint.violation_risk(violations)  # the mean of the worst half
    array([0.3])
    >>> constraint.augmented(np.array([0.3]), multiplier=0.0)  # 10 * 0.3**2 / 2
    array([0.45])
    >>> constraint.next_multiplier(0.0, 0.3)
    3.0
    """

    level: float = 0.9
    penalty: float = 100.0
    multiplier: float = 0.0
    adapt: bool = True
    kind: str = "augmented_lagrangian"

    def __post_init__(self) -> None:
        """Validate the settings."""
        if self.kind not in ("augmented_lagrangian", "exact"):
            message = f"kind must be 'augmented_lagrangian' or 'exact', got {self.kind!r}"
            raise ValueError(message)
        self._measure  # noqa: B018 (validates level)
        for name, low, value in (
            ("penalty", 0.0, self.penalty),
            ("multiplier", 0.0, self.multiplier),
        ):
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                message = f"{name} must be a real number, got {type(value).__name__}"
                raise TypeError(message)
            if not np.isfinite(value) or value < low or (name == "penalty" and value == 0):
                bound = "> 0" if name == "penalty" else ">= 0"
                message = f"{name} must be finite and {bound}, got {value}"
                raise ValueError(message)
        if not isinstance(self.adapt, bool):
            message = f"adapt must be a bool, got {type(self.adapt).__name__}"
            raise TypeError(message)

    @property
    def _measure(self) -> CVaR:
        """The CVaR of the worst violations."""
        return CVaR(self.level)

    def violation_risk(
        self, violations: ArrayLike, weights: ArrayLike | None = None
    ) -> FloatArray:
        r"""Each candidate's :math:`h = \mathrm{CVaR}_\beta(\max_c v_c)` over its scenarios.

        Parameters
        ----------
        violations : array_like of shape (N, M, n_constraints)
            The worst value of each constraint along each trajectory (a
            rollout's ``costs_and_violations``); ``+inf`` for a diverged one.
        weights : array_like of shape (M,), optional
            Scenario probabilities (uniform by default).

        Returns
        -------
        ndarray of shape (N,)
            :math:`h`; ``<= 0`` where the constraint holds.

        Raises
        ------
        ShapeError
            If ``violations`` is not ``(N, M, n)`` with ``n >= 1``.
        """
        values = real_array(violations, "violations")
        if values.ndim != 3 or values.shape[2] == 0:
            message = (
                f"violations must have shape (N, M, n_constraints) with n_constraints >= 1, "
                f"got {values.shape}"
            )
            raise ShapeError(message)
        if np.isnan(values).any():
            message = "violations must not be NaN"
            raise ValueError(message)
        return self._measure(values.max(axis=2), weights)

    def augmented(self, h: ArrayLike, multiplier: float) -> FloatArray:
        r"""The augmented-Lagrangian term :math:`\psi(h; \lambda, \mu)` added to each risk.

        Parameters
        ----------
        h : array_like of shape (N,)
            The candidates' :meth:`violation_risk`.
        multiplier : float
            :math:`\lambda \ge 0`.

        Returns
        -------
        ndarray of shape (N,)
            :math:`(\max(0, \lambda + \mu h)^2 - \lambda^2) / (2 \mu)`: zero
            at :math:`h = 0`, :math:`-\lambda^2 / (2\mu)` deep inside,
            ``+inf`` where :math:`h` is; :math:`\mu \max(0, h)` for
            ``kind="exact"``.
        """
        values = real_array(h, "h")
        mu, lam = self.penalty, float(multiplier)
        if self.kind == "exact":
            return mu * np.maximum(0.0, values)
        with np.errstate(over="ignore"):
            return (np.maximum(0.0, lam + mu * values) ** 2 - lam**2) / (2.0 * mu)

    def next_multiplier(self, multiplier: float, h: float) -> float:
        r"""The multiplier after a solve whose plan has :math:`h`.

        Parameters
        ----------
        multiplier : float
            The current :math:`\lambda`.
        h : float
            The plan's :meth:`violation_risk` on the solve's last scenarios.

        Returns
        -------
        float
            :math:`\max(0, \lambda + \mu h)` when ``adapt`` (and ``h`` is
            finite, and the kind is the augmented Lagrangian), else ``multiplier``.
        """
        if not self.adapt or self.kind == "exact" or not np.isfinite(h):
            return float(multiplier)
        return float(max(0.0, multiplier + self.penalty * h))
