"""The inverted pendulum of gymnasium's Pendulum-v1."""

from __future__ import annotations

import casadi as ca

from rs3kit._validation import check_bound, check_positive_reals, check_real
from rs3kit.dynamics.symbolic import Integrator, SymbolicDynamics

__all__ = ["Pendulum"]


class Pendulum(SymbolicDynamics):
    r"""A rod pendulum driven by a torque, as gymnasium's Pendulum-v1.

    State ``[theta, theta_dot]`` with ``theta = 0`` upright (angle wrapped in
    costs), control ``[torque]``, parameters ``[g, m, l]``:

    .. math:: \ddot\theta = \frac{3 g}{2 l}\sin\theta + \frac{3}{m l^2} u .

    Parameters
    ----------
    g : float, default 10.0
        Gravity (gymnasium's value).
    m : float, default 1.0
        Mass (the paper's uncertain parameter).
    l : float, default 1.0
        Length of the rod.
    dt : float, default 0.05
        Time step.
    max_torque : float, default 10.0
        Torque bound, ``|u| <= max_torque`` (the paper widens gymnasium's 2).
    max_speed : float, optional
        Clip ``theta_dot`` after each step to ``[-max_speed, max_speed]`` as
        gymnasium does (8); this makes the model a discrete map.
    integrator : str, default "semi_implicit_euler"
        Gymnasium's integrator: the velocity first, then the angle with the
        new velocity. ``"rk4"`` and ``"euler"`` are available too.
    substeps : int, default 1
        Integrator steps per ``dt``.

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.systems import Pendulum
    >>> Pendulum().step(np.array([np.pi, 0.0]), np.array([1.0]))
    array([3.14909265, 0.15      ])
    """

    positive_parameters = ("m", "l")

    def __init__(
        self,
        *,
        g: float = 10.0,
        m: float = 1.0,
        l: float = 1.0,  # noqa: E741 (gymnasium's name)
        dt: float = 0.05,
        max_torque: float = 10.0,
        max_speed: float | None = None,
        integrator: Integrator = "semi_implicit_euler",
        substeps: int = 1,
    ) -> None:
        check_positive_reals(m=m, l=l)
        check_real(g, "g", low=0.0)
        check_bound(max_torque, "max_torque")
        if max_speed is not None:
            check_bound(max_speed, "max_speed")
        if max_speed is not None and (integrator != "semi_implicit_euler" or substeps != 1):
            message = (
                "max_speed makes the model gymnasium's clipped semi-implicit step: "
                "it takes no other integrator and no substeps"
            )
            raise ValueError(message)
        self.max_speed = None if max_speed is None else float(max_speed)
        super().__init__(
            state_names=("theta", "theta_dot"),
            control_names=("torque",),
            parameters={"g": g, "m": m, "l": l},
            dt=dt,
            control_lower=[-max_torque],
            control_upper=[max_torque],
            uncertain=("m",),
            time="continuous" if max_speed is None else "discrete",
            integrator=integrator,
            substeps=substeps,
            velocity_states=(1,),
            angle_states=(0,),
        )

    @classmethod
    def gym(cls) -> Pendulum:
        """Gymnasium's own settings: torque in ``[-2, 2]``, speed clipped to 8.

        Returns
        -------
        Pendulum
            A model whose :meth:`step` reproduces ``Pendulum-v1``'s.
        """
        return cls(max_torque=2.0, max_speed=8.0)

    def _acceleration(self, x: ca.SX, u: ca.SX, p: ca.SX) -> ca.SX:
        """Angular acceleration, written as gymnasium writes it."""
        g, m, l = p[0], p[1], p[2]  # noqa: E741
        return 3 * g / (2 * l) * ca.sin(x[0]) + 3.0 / (m * l**2) * u[0]

    def equations(self, x: ca.SX, u: ca.SX, p: ca.SX) -> ca.SX:
        """Return the continuous rate, or gymnasium's clipped semi-implicit step.

        Parameters
        ----------
        x : casadi.SX of shape (2, 1)
            ``[theta, theta_dot]``.
        u : casadi.SX of shape (1, 1)
            ``[torque]``.
        p : casadi.SX of shape (3, 1)
            ``[g, m, l]``.

        Returns
        -------
        casadi.SX of shape (2, 1)
            ``[theta_dot, theta_ddot]``, or the next state when ``max_speed``
            is set.
        """
        acceleration = self._acceleration(x, u, p)
        if self.max_speed is None:
            return ca.vertcat(x[1], acceleration)
        speed = x[1] + acceleration * self.dt
        speed = ca.fmin(ca.fmax(speed, -self.max_speed), self.max_speed)
        return ca.vertcat(x[0] + speed * self.dt, speed)
