"""A planar quadrotor: two rotors in the vertical plane, uncertain mass and wind."""

from __future__ import annotations

import casadi as ca

from rs3kit._validation import check_bound, check_positive_reals, check_real
from rs3kit.dynamics.symbolic import Integrator, SymbolicDynamics

__all__ = ["PlanarQuadrotor"]


class PlanarQuadrotor(SymbolicDynamics):
    r"""A quadrotor in the vertical ``x``-``z`` plane, driven by its two rotors' thrusts.

    State ``[x, z, theta, x_dot, z_dot, theta_dot]`` (``theta`` the roll,
    positive tilting the thrust towards ``-x``), control ``[f_1, f_2]`` (the
    rotors' thrusts in N, rotor 1 at ``+x``), parameters ``[mass, inertia,
    arm, gravity, wind]``:

    .. math::
        m \ddot x = -(f_1 + f_2) \sin\theta + w, \qquad
        m \ddot z = (f_1 + f_2) \cos\theta - m g, \qquad
        J \ddot\theta = a (f_1 - f_2),

    with ``w`` a horizontal wind force. The scenarios sample the mass and
    the wind (``uncertain``).

    Parameters
    ----------
    mass : float, default 1.0
        ``m`` in kg.
    inertia : float, default 0.02
        ``J`` in kg m^2.
    arm : float, default 0.15
        ``a``, the rotors' distance from the centre, in m.
    gravity : float, default 9.81
        ``g``.
    wind : float, default 0.0
        ``w`` in N.
    dt : float, default 0.05
        Time step.
    max_thrust : float, default 10.0
        ``0 <= f_i <= max_thrust`` (hover takes ``m g / 2`` each).
    integrator : str, default "rk4"
        The discretisation.
    substeps : int, default 1
        Integrator steps per ``dt``.

    Examples
    --------
    Hover thrust keeps it still:

    >>> import numpy as np
    >>> from rs3kit.systems import PlanarQuadrotor
    >>> PlanarQuadrotor().step(np.array([0.0, 1.0, 0, 0, 0, 0]), np.full(2, 4.905)).round(12)
    array([0., 1., 0., 0., 0., 0.])
    """

    positive_parameters = ("mass", "inertia", "arm")

    def __init__(
        self,
        *,
        mass: float = 1.0,
        inertia: float = 0.02,
        arm: float = 0.15,
        gravity: float = 9.81,
        wind: float = 0.0,
        dt: float = 0.05,
        max_thrust: float = 10.0,
        integrator: Integrator = "rk4",
        substeps: int = 1,
    ) -> None:
        check_positive_reals(mass=mass, inertia=inertia, arm=arm)
        check_real(gravity, "gravity", low=0.0)
        check_real(wind, "wind")
        check_bound(max_thrust, "max_thrust")
        super().__init__(
            state_names=("x", "z", "theta", "x_dot", "z_dot", "theta_dot"),
            control_names=("thrust_1", "thrust_2"),
            parameters={
                "mass": mass,
                "inertia": inertia,
                "arm": arm,
                "gravity": gravity,
                "wind": wind,
            },
            dt=dt,
            control_lower=[0.0, 0.0],
            control_upper=[max_thrust, max_thrust],
            uncertain=("mass", "wind"),
            integrator=integrator,
            substeps=substeps,
            velocity_states=(3, 4, 5),
            angle_states=(2,),
        )

    def equations(self, x: ca.SX, u: ca.SX, p: ca.SX) -> ca.SX:
        """The rates ``[x_dot, z_dot, theta_dot, x_ddot, z_ddot, theta_ddot]``.

        Parameters
        ----------
        x : casadi.SX of shape (6, 1)
            ``[x, z, theta, x_dot, z_dot, theta_dot]``.
        u : casadi.SX of shape (2, 1)
            ``[f_1, f_2]``.
        p : casadi.SX of shape (5, 1)
            ``[mass, inertia, arm, gravity, wind]``.

        Returns
        -------
        casadi.SX of shape (6, 1)
            The rates.
        """
        mass, inertia, arm, gravity, wind = p[0], p[1], p[2], p[3], p[4]
        thrust = u[0] + u[1]
        return ca.vertcat(
            x[3],
            x[4],
            x[5],
            (-thrust * ca.sin(x[2]) + wind) / mass,
            thrust * ca.cos(x[2]) / mass - gravity,
            arm * (u[0] - u[1]) / inertia,
        )
