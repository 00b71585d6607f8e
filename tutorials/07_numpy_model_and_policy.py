"""
Your own numpy model and numeric policy: a unicycle around an obstacle
======================================================================

Nothing here is CasADi. The model is a :class:`~rs3kit.dynamics.Dynamics`
whose ``_step`` is numpy, the control law a :class:`~rs3kit.policies.Policy`
whose ``act_batch`` is numpy, the cost a :class:`~rs3kit.costs.Cost` whose
``_running`` and ``_terminal`` are numpy. :class:`~rs3kit.RS3Controller`
accepts them as they are: its rollout is then a
:class:`~rs3kit.compile.SteppedRollout`, one batched call of the policy, the
cost and the model per time step on all ``N x M`` trajectories (slower than
the fused C kernel of tutorial 02, see :doc:`/guide/loop`, but no code
generation and any numpy you like).

The task: a differential-drive robot starts at the origin facing the goal
3 m ahead, with a disc of radius 0.5 m in the way, under noisy speed and
turn-rate commands. RS3 minimises the CVaR(0.9) of the cost over noise
scenarios at every control step.
"""

# %%
# The model: a unicycle, state ``[x, y, heading]``, controls ``[speed,
# turn_rate]`` bounded to ``[-0.5, 1] m/s`` and ``[-2, 2] rad/s``. With the
# controls held over a step of ``dt`` the robot drives along a circular
# arc, and the step integrates it exactly: it turns by ``w dt`` and moves
# along the chord ``v dt sinc(w dt / 2)`` at the mean heading. Two
# parameters scale the commands (a wheel radius and a track width that are
# not quite what the controller believes would change them; here they stay
# nominal). ``_step`` receives flat, validated rows ``(B, 3), (B, 2), (B,
# 2)``, the controls already clipped to the bounds, and returns ``(B, 3)``;
# the base class adds the broadcasting, the clipping and the checks.
import os

import matplotlib.pyplot as plt
import numpy as np

from rs3kit import CVaR, Exponential, Gaussian, RS3Config, RS3Controller
from rs3kit.costs import Cost
from rs3kit.dynamics import Dynamics
from rs3kit.policies import Policy
from rs3kit.scenarios import ControlNoise
from rs3kit.search import SearchIteration
from rs3kit.sim import simulate
from rs3kit.testing import check_dynamics, check_policy

SMOKE = os.environ.get("RS3KIT_TUTORIAL_SMOKE") == "1"


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to ``[-pi, pi)``."""
    return (angle + np.pi) % (2 * np.pi) - np.pi


class Unicycle(Dynamics):
    """A differential-drive robot driven by its speed and turn rate."""

    def __init__(self) -> None:
        super().__init__(
            state_names=("x", "y", "heading"),
            control_names=("speed", "turn_rate"),
            parameters={"speed_gain": 1.0, "turn_gain": 1.0},
            dt=0.1,
            control_lower=[-0.5, -2.0],
            control_upper=[1.0, 2.0],
        )

    def _step(self, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        speed = p[:, 0] * u[:, 0]
        turn = p[:, 1] * u[:, 1] * self.dt  # the heading change over the step
        chord = speed * self.dt * np.sinc(turn / (2 * np.pi))  # np.sinc(t) = sin(pi t) / (pi t)
        heading = x[:, 2] + 0.5 * turn
        return np.stack(
            [x[:, 0] + chord * np.cos(heading), x[:, 1] + chord * np.sin(heading), x[:, 2] + turn],
            axis=1,
        )


model = Unicycle()
check_dynamics(model, rng=np.random.default_rng(0))  # raises if the contract breaks
print(model, "passes check_dynamics")

# %%
# The policy: go to the goal, with the gains that matter searched. At each
# state it measures the distance ``rho`` to the goal and the bearing
# ``alpha`` of the goal relative to the heading, and commands
#
# .. math:: v = s_t \tanh(\rho / 0.3), \qquad
#           \omega = 2 \tanh\bigl(2\, \mathrm{wrap}(\alpha + \delta_t)\bigr)
#           \tanh(\rho / 0.3).
#
# The search plans, for each step ``t`` of the horizon, a cruise speed
# ``s_t`` and a steering offset ``delta_t`` (aim ``delta_t`` to the side of
# the goal, which is how the robot gets round the obstacle); the feedback
# keeps turning towards the (offset) goal, within the turn-rate bound, and
# calms both commands within about 0.3 m of it, so every scored trajectory
# reacts to its own noise, which an open-loop plan of controls cannot.
#
# The block of step ``t`` is ``(s_t, delta_t)``: the policy is
# *time-indexed*, with parameters ``(T, 2)``, so the controller shifts the
# plan by one step between solves (warm start) and its sampling
# distribution must be a :class:`~rs3kit.sampling.TimeIndexedDistribution`
# (every built-in is).
# ``act_batch`` gets the states ``(N, M, 3)`` of candidate ``n``'s ``M``
# trajectories and each candidate's block ``(N, 2)``, and returns the
# controls ``(N, M, 2)``, before the noise and the clipping.
GOAL = np.array([3.0, 0.0])
OBSTACLE, RADIUS = np.array([1.5, 0.0]), 0.5


class GoToGoal(Policy):
    """Saturated go-to-goal feedback with a planned speed and steering offset per step."""

    def __init__(self, horizon: int, goal: np.ndarray) -> None:
        super().__init__(nx=3, nu=2, horizon=horizon)
        self.goal = np.asarray(goal, dtype=np.float64)

    @property
    def parameter_shape(self) -> tuple[int, ...]:
        return (self.horizon, 2)

    @property
    def time_indexed(self) -> bool:
        return True

    def act_batch(self, x: np.ndarray, eta_t: np.ndarray) -> np.ndarray:
        offset = self.goal - x[..., :2]
        rho = np.hypot(offset[..., 0], offset[..., 1])
        alpha = wrap(np.arctan2(offset[..., 1], offset[..., 0]) - x[..., 2])
        cruise, steer = eta_t[:, None, 0], eta_t[:, None, 1]  # (N, 1): one per candidate
        near = np.tanh(rho / 0.3)  # about 1 far from the goal, 0 at it
        speed = cruise * near
        turn = 2.0 * np.tanh(2.0 * wrap(alpha + steer)) * near
        return np.stack([speed, turn], axis=-1)


horizon = 20  # 2 s; the policy's horizon is the controller's planning horizon
policy = GoToGoal(horizon, GOAL)
check_policy(policy, rng=np.random.default_rng(0))
print(policy, "passes check_policy")

# %%
# The cost, in numpy too: the squared distance to the goal at every step
# (ten times at the end), a small control term, and a steep penalty inside
# a 0.1 m margin around the obstacle. ``_running`` and ``_terminal`` get
# rows ``(B, nx)`` (and ``(B, nu)``) and return ``(B,)``.


class GoalCost(Cost):
    """Distance to the goal, control effort and an obstacle penalty."""

    def __init__(self, goal: np.ndarray, obstacle: np.ndarray, keep_out: float) -> None:
        self.goal, self.obstacle, self.keep_out = goal, obstacle, keep_out

    def _distance(self, x: np.ndarray) -> np.ndarray:
        return np.hypot(x[:, 0] - self.goal[0], x[:, 1] - self.goal[1])

    def _penalty(self, x: np.ndarray) -> np.ndarray:
        inside = self.keep_out - np.hypot(x[:, 0] - self.obstacle[0], x[:, 1] - self.obstacle[1])
        return 1000.0 * np.maximum(inside, 0.0) ** 2

    def _running(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self._distance(x) ** 2 + self._penalty(x) + 0.01 * (u**2).sum(axis=1)

    def _terminal(self, x: np.ndarray) -> np.ndarray:
        return 10.0 * self._distance(x) ** 2 + self._penalty(x)


cost = GoalCost(GOAL, OBSTACLE, keep_out=RADIUS + 0.1)

# %%
# The controller: a Gaussian over the ``T x 2`` parameters (fixed
# standard deviations, 0.2 m/s on the speeds and 0.3 rad on the offsets; the mean
# starts at 0.5 m/s straight at the goal), the exponential shape, CVaR(0.9)
# over 8 scenarios of the control noise the plant will get (``N(0, 0.1^2)``
# on the speed, ``N(0, 0.5^2)`` on the turn rate). The callback receives a
# :class:`~rs3kit.search.SearchIteration` after every search iteration of
# every solve; here it keeps them all.
noise = [0.1, 0.5]
history: list[SearchIteration] = []
controller = RS3Controller(
    model,
    cost,
    policy,
    Gaussian(np.tile([0.5, 0.0], horizon), np.tile([0.2**2, 0.3**2], horizon)),
    Exponential(0.5),
    CVaR(0.9),
    ControlNoise(std=noise, params=model.nominal_parameters),
    RS3Config(n_samples=64 if SMOKE else 256, n_iterations=4, first_iterations=10 if SMOKE else 60),
    callback=history.append,
)
print(controller.rollout)  # a numpy model and policy: the stepped rollout

episode = simulate(
    model,
    controller,
    cost,
    np.zeros(3),
    60,
    rng=np.random.default_rng(1),
    control_noise=noise,
    seed=2,
)
distance = np.hypot(*(episode.states[:, :2] - GOAL).T)
clearance = np.hypot(*(episode.states[:, :2] - OBSTACLE).T) - RADIUS
print(f"final distance to the goal: {distance[-1]:.3f} m")
print(f"closest approach to the obstacle: {clearance.min():.3f} m (the cost's margin: 0.1 m)")
print(f"episode cost: {episode.total_cost:.1f}")
print(f"{1e3 * np.median(episode.solve_times):.1f} ms per control step (median)")

# %%
# Convergence of the first solve, from the callback: the iteration counter
# restarts at 0 at every solve. The first solve starts cold (straight at
# the obstacle) and runs ``first_iterations``; the later ones run 4 from the
# shifted plan. Every iteration scores its candidates on fresh noise
# scenarios, so the curves are noisy; in the full run the best candidate's
# CVaR falls by about a third and then levels off, and the median stays
# above it by the spread of the (fixed-variance) sampling distribution.
starts = [i for i, record in enumerate(history) if record.iteration == 0]
first = history[: starts[1]]
print(
    f"{len(starts)} solves; the first: best CVaR {first[0].best_risk:.1f} -> "
    f"{first[-1].best_risk:.1f} in {len(first)} iterations"
)
figure, axis = plt.subplots(figsize=(6, 3))
iterations = [record.iteration for record in first]
axis.plot(iterations, [record.best_risk for record in first], label="best candidate")
axis.plot(iterations, [record.median_risk for record in first], label="median candidate")
axis.set_xlabel("search iteration of the first solve")
axis.set_ylabel("CVaR(0.9) of the cost")
axis.legend()
figure.tight_layout()

# %%
# The episode: the path round the obstacle (grey, with the cost's margin
# dashed) to the goal, and the applied (noisy, clipped) controls.
figure, (path, controls) = plt.subplots(1, 2, figsize=(9, 3.5))
path.add_patch(plt.Circle(OBSTACLE, RADIUS, color="0.7"))
path.add_patch(plt.Circle(OBSTACLE, RADIUS + 0.1, fill=False, ls="--", color="0.4"))
path.plot(episode.states[:, 0], episode.states[:, 1], ".-", ms=3, label="robot")
path.plot(*GOAL, "k*", ms=12, label="goal")
path.set_aspect("equal")
path.set_xlabel("x [m]")
path.set_ylabel("y [m]")
path.legend(loc="lower right")
time = model.dt * np.arange(episode.controls.shape[0])
controls.step(time, episode.controls[:, 0], where="post", label="speed [m/s]")
controls.step(time, episode.controls[:, 1], where="post", label="turn rate [rad/s]")
controls.set_xlabel("time [s]")
controls.legend()
figure.tight_layout()

# %%
# Run as a script (``python tutorials/07_numpy_model_and_policy.py``), the tutorial opens its
# figures in windows, or saves them to ``rs3kit-output/tutorials/`` where
# there is no display.
from rs3kit.plotting import show_figures

show_figures("07_numpy_model_and_policy")
