"""The cart-pole of gymnasium's CartPole-v1, with a continuous force."""

from __future__ import annotations

import casadi as ca

from rs3kit._validation import check_bound, check_positive_reals, check_real
from rs3kit.dynamics.symbolic import Integrator, SymbolicDynamics

__all__ = ["CartPole"]


class CartPole(SymbolicDynamics):
    r"""A pole on a cart pushed by a horizontal force, as gymnasium's CartPole-v1.

    State ``[x, x_dot, theta, theta_dot]`` with ``theta = 0`` upright,
    control ``[force]``, parameters ``[gravity, masscart, masspole, length]``
    (``length`` is half the pole's length). With :math:`M` the total mass and
    :math:`m l` the pole's mass times half-length:

    .. math::
        a = \frac{u + m l \dot\theta^2 \sin\theta}{M}, \quad
        \ddot\theta = \frac{g\sin\theta - a\cos\theta}
                           {l \left(\frac43 - \frac{m \cos^2\theta}{M}\right)}, \quad
        \ddot x = a - \frac{m l \ddot\theta \cos\theta}{M}.

    Parameters
    ----------
    gravity : float, default 9.8
        Gravity (gymnasium's value).
    masscart : float, default 1.0
        Mass of the cart.
    masspole : float, default 0.1
        Mass of the pole, the paper's uncertain parameter.
    length : float, default 0.5
        Half the pole's length.
    dt : float, default 0.02
        Gymnasium's ``tau``.
    max_force : float, default 15.0
        Force bound, ``|u| <= max_force`` (the paper's; gymnasium pushes with
        exactly ``force_mag = 10``).
    integrator : str, default "euler"
        Gymnasium's default ``kinematics_integrator``; ``"semi_implicit_euler"``
        is its other option, ``"rk4"`` is available too.
    substeps : int, default 1
        Integrator steps per ``dt``.

    Examples
    --------
    >>> import numpy as np
    >>> from rs3kit.systems import CartPole
    >>> CartPole().step(np.zeros(4), np.array([10.0])).round(4)
    array([ 0.    ,  0.1951,  0.    , -0.2927])
    """

    positive_parameters = ("masscart", "masspole", "length")

    def __init__(
        self,
        *,
        gravity: float = 9.8,
        masscart: float = 1.0,
        masspole: float = 0.1,
        length: float = 0.5,
        dt: float = 0.02,
        max_force: float = 15.0,
        integrator: Integrator = "euler",
        substeps: int = 1,
    ) -> None:
        check_positive_reals(masscart=masscart, masspole=masspole, length=length)
        check_real(gravity, "gravity", low=0.0)
        check_bound(max_force, "max_force")
        super().__init__(
            state_names=("x", "x_dot", "theta", "theta_dot"),
            control_names=("force",),
            parameters={
                "gravity": gravity,
                "masscart": masscart,
                "masspole": masspole,
                "length": length,
            },
            dt=dt,
            control_lower=[-max_force],
            control_upper=[max_force],
            uncertain=("masspole",),
            integrator=integrator,
            substeps=substeps,
            velocity_states=(1, 3),
            angle_states=(2,),
        )

    @classmethod
    def gym(cls) -> CartPole:
        """Gymnasium's settings: Euler, ``tau = 0.02``, ``|force| <= force_mag = 10``.

        Returns
        -------
        CartPole
            A model whose :meth:`step` with force ``u`` reproduces
            ``CartPole-v1``'s step with ``force_mag = |u|`` and the action
            ``u > 0``.
        """
        return cls(max_force=10.0)

    def equations(self, x: ca.SX, u: ca.SX, p: ca.SX) -> ca.SX:
        """The rates ``[x_dot, x_ddot, theta_dot, theta_ddot]``.

        Parameters
        ----------
        x : casadi.SX of shape (4, 1)
            ``[x, x_dot, theta, theta_dot]``.
        u : casadi.SX of shape (1, 1)
            ``[force]``.
        p : casadi.SX of shape (4, 1)
            ``[gravity, masscart, masspole, length]``.

        Returns
        -------
        casadi.SX of shape (4, 1)
            The rates, with gymnasium's order of operations.
        """
        gravity, masscart, masspole, length = p[0], p[1], p[2], p[3]
        total_mass = masspole + masscart
        polemass_length = masspole * length
        costheta, sintheta = ca.cos(x[2]), ca.sin(x[2])
        temp = (u[0] + polemass_length * x[3] ** 2 * sintheta) / total_mass
        thetaacc = (gravity * sintheta - costheta * temp) / (
            length * (4.0 / 3.0 - masspole * costheta**2 / total_mass)
        )
        xacc = temp - polemass_length * thetaacc * costheta / total_mass
        return ca.vertcat(x[1], xacc, x[3], thetaacc)
