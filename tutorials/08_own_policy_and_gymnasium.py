"""
Your own policy on gymnasium environments
=========================================

A policy is anything that maps a state and a block of parameters to a
control; RS3 searches over the parameters. Written in CasADi (a
:class:`~rs3kit.policies.SymbolicPolicy`), the law is fused into the
generated C rollout like the built-in ones. Here: a *squashed* plan,
``u_t = u_max tanh(a_t)``, whose parameters ``a_t`` are unbounded (a plain
Gaussian samples them) while every control stays inside the bounds, and
smoothly so, where clipping would pile samples onto the bound.

The plant is a gymnasium environment: ``rs3kit/Pendulum-v0`` (the paper's
swing-up, registered by :mod:`rs3kit.envs`), then gymnasium's own
``Pendulum-v1``. :func:`~rs3kit.sim.simulate_env` runs any controller on
any environment whose state it can read.
"""

# %%
# The policy: one parameter per control and step (``parameter_shape``),
# shifted by the controller between solves like an open-loop plan
# (``time_indexed``). ``symbolic_control`` receives CasADi symbols: the
# state ``x`` (unused here) and this step's block ``eta_t``.
# :func:`rs3kit.testing.check_policy` checks the contract (shapes, batches
# against single calls, CasADi against numeric evaluation).
import os

import casadi as ca
import gymnasium
import matplotlib.pyplot as plt
import numpy as np

import rs3kit.envs  # noqa: F401  (registers rs3kit/Pendulum-v0 and the others)
from rs3kit import CVaR, Exponential, Gaussian, RS3Config, RS3Controller
from rs3kit.experiments import pendulum_v1_controller, run_pendulum_v1
from rs3kit.policies import SymbolicPolicy
from rs3kit.scenarios import ControlNoise
from rs3kit.sim import ends_upright, simulate_env
from rs3kit.testing import check_policy

SMOKE = os.environ.get("RS3KIT_TUTORIAL_SMOKE") == "1"


class SquashedPlan(SymbolicPolicy):
    """``u_t = u_max tanh(a_t)``: an open-loop plan squashed into ``|u| <= u_max``."""

    def __init__(self, nx: int, nu: int, horizon: int, *, u_max: float) -> None:
        super().__init__(nx, nu, horizon)
        self.u_max = u_max

    @property
    def parameter_shape(self) -> tuple[int, ...]:
        return (self.horizon, self.nu)

    @property
    def time_indexed(self) -> bool:
        return True

    def symbolic_control(self, x: ca.SX, eta_t: ca.SX) -> ca.SX:
        return self.u_max * ca.tanh(eta_t)


check_policy(SquashedPlan(2, 1, 5, u_max=10.0), rng=np.random.default_rng(0))

# %%
# The environment: the paper's pendulum, ``|u| <= 10``, ``N(0, 1)`` control
# noise added to the bounded torque, 100 steps, rewards minus the appendix
# cost. Its ``unwrapped`` environment is a :class:`~rs3kit.envs.DynamicsEnv`
# that keeps the model, so the controller plans on exactly the plant's
# equations; the controller's scenarios model the same noise.
env = gymnasium.make("rs3kit/Pendulum-v0", control_noise=1.0)
model, cost = env.unwrapped.model, env.unwrapped.cost
horizon = 12
policy = SquashedPlan(model.nx, model.nu, horizon, u_max=10.0)
controller = RS3Controller(
    model,
    cost,
    policy,
    # Over a_t, not u_t: a spread of 0.14 moves a torque near 0 by about 1.4.
    Gaussian(np.zeros(horizon), np.full(horizon, 0.02)),
    Exponential(30.0),
    CVaR(0.9),
    ControlNoise(std=[1.0], params=model.nominal_parameters, noise_model="unclipped"),
    RS3Config(n_samples=256, n_scenarios=8, n_iterations=8, first_iterations=40),
)
print(f"rollout: {type(controller.rollout).__name__} (the law fused into C)")
episodes = 2 if SMOKE else 10
runs = [simulate_env(env, controller, steps=100, seed=seed) for seed in range(episodes)]
returns = np.array([run.rewards.sum() for run in runs])
upright = sum(ends_upright(run, angle=0) for run in runs)
change = np.mean([np.abs(np.diff(run.controls[:, 0])).mean() for run in runs])
print(
    f"rs3kit/Pendulum-v0: mean return {returns.mean():.1f}, {upright} of {episodes} upright, "
    f"mean |u_t - u_(t-1)| {change:.2f}"
)
assert np.isclose(-returns[0], runs[0].total_cost)  # rewards are minus the episode cost

# %%
# The planned torques stay inside the bound by construction (the plant then
# adds the noise). A wide sampling variance over ``a_t`` would saturate the
# tanh and make the plan bang-bang: with 1.0 instead of 0.02 the mean step
# change of the torque is 7.2 instead of 1.3, and the return drops from about
# -172 to -203 (six episodes).
figure, (angle, torque) = plt.subplots(2, 1, sharex=True, figsize=(6, 4))
time = model.dt * np.arange(101)
for run in runs:
    angle.plot(time, np.abs((run.states[:, 0] + np.pi) % (2 * np.pi) - np.pi), alpha=0.5)
    torque.step(time[:-1], run.controls[:, 0], where="post", alpha=0.5)
angle.set_ylabel("|theta| (wrapped)")
torque.set_ylabel("planned torque")
torque.axhline(10.0, color="k", lw=0.8, ls="--")
torque.axhline(-10.0, color="k", lw=0.8, ls="--")
torque.set_xlabel("time [s]")
figure.suptitle("SquashedPlan on rs3kit/Pendulum-v0, N(0, 1) noise")
figure.tight_layout()

# %%
# Gymnasium's own ``Pendulum-v1`` (torque within ``[-2, 2]``, random starts,
# 200 steps, no noise): the controller plans on ``Pendulum.gym()``, which
# follows its equations, with its reward as the cost.
# ``python benchmarks/gym_pendulum.py`` compares it with pytorch_mppi on the
# same seeds (20 episodes: -149.8 against -151.8 and -153.8, see the
# user guide).
result = run_pendulum_v1(
    pendulum_v1_controller(n_samples=64 if SMOKE else 256), episodes=2 if SMOKE else 10
)
print(f"Pendulum-v1: mean return {result.mean:.1f} over {result.returns.size} random starts")
figure, axis = plt.subplots(figsize=(6, 3))
axis.bar(result.seeds, result.returns)
axis.set_xlabel("reset seed")
axis.set_ylabel("return")
axis.set_title("RS3 on gymnasium's Pendulum-v1, one bar per random start")
figure.tight_layout()

# %%
# Run as a script (``python tutorials/08_own_policy_and_gymnasium.py``), the
# tutorial opens its figures in windows, or saves them to
# ``rs3kit-output/tutorials/`` where there is no display.
from rs3kit.plotting import show_figures

show_figures("08_own_policy_and_gymnasium")
