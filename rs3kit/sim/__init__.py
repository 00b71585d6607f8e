"""Closed-loop simulation: :func:`simulate` one episode, :func:`evaluate` many.

:func:`simulate_env` runs a controller on a gymnasium environment as the plant.
"""

from rs3kit.sim.closed_loop import (
    Controller,
    Evaluation,
    Trajectory,
    ends_upright,
    episode_streams,
    evaluate,
    simulate,
    smoothness,
    warm_step_time,
)
from rs3kit.sim.environment import simulate_env

__all__ = [
    "Controller",
    "Evaluation",
    "Trajectory",
    "ends_upright",
    "episode_streams",
    "evaluate",
    "simulate",
    "simulate_env",
    "smoothness",
    "warm_step_time",
]
