"""Gymnasium environments of rs3kit's tasks, and any model as one.

Importing this module registers the paper's tasks (``pip install
'rs3kit[envs]'`` installs gymnasium):

- ``rs3kit/Pendulum-v0``: the pendulum swing-up of Table 1,
- ``rs3kit/CartPole-v0``: the cart-pole swing-up of Table 1,
- ``rs3kit/Quadcopter-v0``: the quadcopter flight of the belief experiments.

Rewards are the negative appendix costs (the last step also pays the
terminal cost), control noise is an option (``control_noise=s``,
``noise_model=...``), and ``reset(seed=...)`` is reproducible.
:class:`DynamicsEnv` turns any :class:`~rs3kit.dynamics.Dynamics` and
:class:`~rs3kit.costs.Cost` into an environment; to run an rs3kit controller
on any gymnasium environment (gymnasium's own ``Pendulum-v1`` included), see
:func:`rs3kit.sim.simulate_env`.

Examples
--------
>>> import gymnasium
>>> import rs3kit.envs
>>> env = gymnasium.make("rs3kit/Pendulum-v0", control_noise=1.0)
>>> observation, _ = env.reset(seed=0)
>>> env.unwrapped.steps  # truncated after these, the terminal cost paid on the last
100
"""

try:
    import gymnasium  # noqa: F401
except ImportError as error:  # pragma: no cover - depends on the environment
    message = "rs3kit.envs needs gymnasium: pip install 'rs3kit[envs]'"
    raise ImportError(message) from error

from rs3kit.envs.dynamics_env import DynamicsEnv
from rs3kit.envs.systems import ENV_IDS, cartpole_env, pendulum_env, quadcopter_env, register_envs

register_envs()

__all__ = [
    "ENV_IDS",
    "DynamicsEnv",
    "cartpole_env",
    "pendulum_env",
    "quadcopter_env",
    "register_envs",
]
