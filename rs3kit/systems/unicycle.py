"""A unicycle (differential-drive robot) with uncertain actuator gains and drift."""

from __future__ import annotations

import casadi as ca

from rs3kit._validation import check_bound, check_positive_reals, check_real
from rs3kit.dynamics.symbolic import Integrator, SymbolicDynamics

__all__ = ["Unicycle"]


class Unicycle(SymbolicDynamics):
    r"""A unicycle driven by its speed and turn rate, with actuator gains and a drift.

    State ``[x, y, heading]``, control ``[speed, turn_rate]``, parameters
    ``[speed_gain, turn_gain, drift_x, drift_y]``:

    .. math::
        \dot x = k_v v \cos\psi + d_x, \qquad
        \dot y = k_v v \sin\psi + d_y, \qquad
        \dot\psi = k_\omega \omega .

    The gains ``k`` stand for wheels whose radius or track is not what the
    controller believes, the drift ``d`` for a slope or a current; the
    scenarios sample them (``uncertain``: the speed gain and the lateral
    drift by default).

    Parameters
    ----------
    speed_gain, turn_gain : float, default 1.0
        Actuator gains ``k_v``, ``k_omega`` (positive).
    drift_x, drift_y : float, default 0.0
        Drift velocity in m/s.
    dt : float, default 0.1
        Time step.
    max_speed : float, default 1.0
        ``-max_speed / 2 <= v <= max_speed`` (it backs up at half speed).
    max_turn_rate : float, default 2.0
        ``|omega| <= max_turn_rate`` in rad/s.
    integrator : str, default "rk4"
        The discretisation.
    substeps : int, default 1
        Integrator steps per ``dt``.

    Examples
    --------
    Straight ahead at 1 m/s for 0.1 s:

    >>> import numpy as np
    >>> from rs3kit.systems import Unicycle
    >>> Unicycle().step(np.zeros(3), np.array([1.0, 0.0]))
    array([0.1, 0. , 0. ])
    """

    positive_parameters = ("speed_gain", "turn_gain")

    def __init__(
        self,
        *,
        speed_gain: float = 1.0,
        turn_gain: float = 1.0,
        drift_x: float = 0.0,
        drift_y: float = 0.0,
        dt: float = 0.1,
        max_speed: float = 1.0,
        max_turn_rate: float = 2.0,
        integrator: Integrator = "rk4",
        substeps: int = 1,
    ) -> None:
        check_positive_reals(speed_gain=speed_gain, turn_gain=turn_gain)
        check_real(drift_x, "drift_x")
        check_real(drift_y, "drift_y")
        check_bound(max_speed, "max_speed")
        check_bound(max_turn_rate, "max_turn_rate")
        super().__init__(
            state_names=("x", "y", "heading"),
            control_names=("speed", "turn_rate"),
            parameters={
                "speed_gain": speed_gain,
                "turn_gain": turn_gain,
                "drift_x": drift_x,
                "drift_y": drift_y,
            },
            dt=dt,
            control_lower=[-0.5 * max_speed, -max_turn_rate],
            control_upper=[max_speed, max_turn_rate],
            uncertain=("speed_gain", "drift_y"),
            integrator=integrator,
            substeps=substeps,
            angle_states=(2,),
        )

    def equations(self, x: ca.SX, u: ca.SX, p: ca.SX) -> ca.SX:
        """The rates ``[x_dot, y_dot, heading_dot]``.

        Parameters
        ----------
        x : casadi.SX of shape (3, 1)
            ``[x, y, heading]``.
        u : casadi.SX of shape (2, 1)
            ``[speed, turn_rate]``.
        p : casadi.SX of shape (4, 1)
            ``[speed_gain, turn_gain, drift_x, drift_y]``.

        Returns
        -------
        casadi.SX of shape (3, 1)
            The rates.
        """
        speed = p[0] * u[0]
        return ca.vertcat(speed * ca.cos(x[2]) + p[2], speed * ca.sin(x[2]) + p[3], p[1] * u[1])
