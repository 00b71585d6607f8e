"""A 12-state quadcopter with Euler angles and linear drag."""

from __future__ import annotations

import casadi as ca

from rs3kit._validation import check_positive_reals, check_real
from rs3kit.dynamics.symbolic import Integrator, SymbolicDynamics

__all__ = ["Quadcopter"]


class Quadcopter(SymbolicDynamics):
    r"""A quadcopter driven by its total thrust and three body torques.

    The model of Elkholy (2014), which the paper cites, with a linear drag on
    the translational velocity. State ``[x, y, z, phi, theta, psi, x_dot,
    y_dot, z_dot, phi_dot, theta_dot, psi_dot]`` (positions, roll-pitch-yaw
    angles, their rates), control ``[U1, U2, U3, U4]`` (thrust in N, roll,
    pitch and yaw torques in N m), parameters ``[mass, Ixx, Iyy, Izz,
    gravity, drag]``:

    .. math::
        \ddot x &= (\cos\phi\sin\theta\cos\psi + \sin\phi\sin\psi)\,U_1/m - k\,\dot x/m,\\
        \ddot y &= (\cos\phi\sin\theta\sin\psi - \sin\phi\cos\psi)\,U_1/m - k\,\dot y/m,\\
        \ddot z &= \cos\phi\cos\theta\,U_1/m - g - k\,\dot z/m,\\
        \ddot\phi &= \dot\theta\dot\psi\,(I_{yy} - I_{zz})/I_{xx} + U_2/I_{xx},\\
        \ddot\theta &= \dot\phi\dot\psi\,(I_{zz} - I_{xx})/I_{yy} + U_3/I_{yy},\\
        \ddot\psi &= \dot\phi\dot\theta\,(I_{xx} - I_{yy})/I_{zz} + U_4/I_{zz}.

    The angular accelerations are those of the body rates, applied to the
    Euler-angle rates (valid near hover, as in the cited model); rotor
    gyroscopic terms are neglected. The paper gives no constants: the
    defaults are those of the common small quadrotor of Luukkonen (2011),
    ``m = 0.468 kg``, ``Ixx = Iyy = 4.856e-3``, ``Izz = 8.801e-3 kg m^2``,
    with ``g = 9.81`` and the paper's true drag ``k = 0.1 kg/s``.

    Parameters
    ----------
    mass, Ixx, Iyy, Izz, gravity, drag : float
        The parameters above.
    dt : float, default 0.05
        Time step.
    control_lower, control_upper : sequence of float
        The paper's bounds ``[0, -10, -10, -1] <= u <= [20, 10, 10, 1]``.
    integrator : str, default "rk4"
        The discretisation (see :class:`~rs3kit.dynamics.SymbolicDynamics`).
    substeps : int, default 1
        Integrator steps per ``dt``.

    Examples
    --------
    Hovering thrust keeps it still:

    >>> import numpy as np
    >>> from rs3kit.systems import Quadcopter
    >>> model = Quadcopter()
    >>> hover = np.array([0.468 * 9.81, 0.0, 0.0, 0.0])
    >>> bool(np.allclose(model.step(np.zeros(12), hover), 0.0))
    True
    """

    positive_parameters = ("mass", "Ixx", "Iyy", "Izz")

    def __init__(
        self,
        *,
        mass: float = 0.468,
        Ixx: float = 4.856e-3,  # noqa: N803 (the textbook names)
        Iyy: float = 4.856e-3,  # noqa: N803
        Izz: float = 8.801e-3,  # noqa: N803
        gravity: float = 9.81,
        drag: float = 0.1,
        dt: float = 0.05,
        control_lower: tuple[float, ...] = (0.0, -10.0, -10.0, -1.0),
        control_upper: tuple[float, ...] = (20.0, 10.0, 10.0, 1.0),
        integrator: Integrator = "rk4",
        substeps: int = 1,
    ) -> None:
        check_positive_reals(mass=mass, Ixx=Ixx, Iyy=Iyy, Izz=Izz)
        check_real(gravity, "gravity", low=0.0)
        check_real(drag, "drag", low=0.0)
        super().__init__(
            state_names=(
                "x",
                "y",
                "z",
                "phi",
                "theta",
                "psi",
                "x_dot",
                "y_dot",
                "z_dot",
                "phi_dot",
                "theta_dot",
                "psi_dot",
            ),
            control_names=("thrust", "roll_torque", "pitch_torque", "yaw_torque"),
            parameters={
                "mass": mass,
                "Ixx": Ixx,
                "Iyy": Iyy,
                "Izz": Izz,
                "gravity": gravity,
                "drag": drag,
            },
            dt=dt,
            control_lower=control_lower,
            control_upper=control_upper,
            uncertain=("drag",),
            integrator=integrator,
            substeps=substeps,
            velocity_states=(6, 7, 8, 9, 10, 11),
            angle_states=(3, 4, 5),
        )

    def equations(self, x: ca.SX, u: ca.SX, p: ca.SX) -> ca.SX:
        """The rates of the 12 states.

        Parameters
        ----------
        x : casadi.SX of shape (12, 1)
            The state.
        u : casadi.SX of shape (4, 1)
            ``[U1, U2, U3, U4]``.
        p : casadi.SX of shape (6, 1)
            ``[mass, Ixx, Iyy, Izz, gravity, drag]``.

        Returns
        -------
        casadi.SX of shape (12, 1)
            ``[velocities, accelerations]``.
        """
        mass, ixx, iyy, izz, gravity, drag = (p[i] for i in range(6))
        phi, theta, psi = x[3], x[4], x[5]
        vx, vy, vz, p_rate, q_rate, r_rate = (x[i] for i in range(6, 12))
        thrust = u[0] / mass
        cphi, sphi = ca.cos(phi), ca.sin(phi)
        ctheta, stheta = ca.cos(theta), ca.sin(theta)
        cpsi, spsi = ca.cos(psi), ca.sin(psi)
        ax = (cphi * stheta * cpsi + sphi * spsi) * thrust - drag * vx / mass
        ay = (cphi * stheta * spsi - sphi * cpsi) * thrust - drag * vy / mass
        az = cphi * ctheta * thrust - gravity - drag * vz / mass
        roll = q_rate * r_rate * (iyy - izz) / ixx + u[1] / ixx
        pitch = p_rate * r_rate * (izz - ixx) / iyy + u[2] / iyy
        yaw = p_rate * q_rate * (ixx - iyy) / izz + u[3] / izz
        return ca.vertcat(x[6:12], ax, ay, az, roll, pitch, yaw)
