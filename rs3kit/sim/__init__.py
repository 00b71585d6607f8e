"""Closed-loop simulation: :func:`simulate` one episode, :func:`evaluate` many."""

from rs3kit.sim.closed_loop import (
    Controller,
    Evaluation,
    Trajectory,
    ends_upright,
    episode_streams,
    evaluate,
    simulate,
)

__all__ = [
    "Controller",
    "Evaluation",
    "Trajectory",
    "ends_upright",
    "episode_streams",
    "evaluate",
    "simulate",
]
