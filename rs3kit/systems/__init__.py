"""Reference plants: pendulum, cart-pole, quadcopter, double integrator, unicycle, planar quadrotor.

Pendulum and CartPole follow gymnasium's Pendulum-v1 and CartPole-v1 (their
``gym()`` constructors reproduce gymnasium's own settings); each system names
its uncertain parameters in ``uncertain_parameters``.
"""

from rs3kit.systems.cartpole import CartPole
from rs3kit.systems.double_integrator import DoubleIntegrator
from rs3kit.systems.pendulum import Pendulum
from rs3kit.systems.planar_quadrotor import PlanarQuadrotor
from rs3kit.systems.quadcopter import Quadcopter
from rs3kit.systems.unicycle import Unicycle

__all__ = [
    "CartPole",
    "DoubleIntegrator",
    "Pendulum",
    "PlanarQuadrotor",
    "Quadcopter",
    "Unicycle",
]
