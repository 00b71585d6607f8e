"""
Your own model: a Duffing oscillator under RS3
==============================================

Write a :class:`~rs3kit.dynamics.SymbolicDynamics` in CasADi, check it with
:func:`~rs3kit.testing.check_dynamics`, and control it with RS3: rs3kit
discretises it (RK4), compiles batched rollouts and runs the MPC.
"""

# %%
# The model: a mass on a hardening spring with damping,
# :math:`\ddot q = -k q - \alpha q^3 - c \dot q + u`, force ``|u| <= 5``.
import os

import casadi as ca
import numpy as np

from rs3kit import CVaR, Exponential, RS3Config, RS3Controller, TruncatedGaussian
from rs3kit.costs import QuadraticCost
from rs3kit.dynamics import SymbolicDynamics
from rs3kit.policies import OpenLoopPolicy
from rs3kit.scenarios import ControlNoise
from rs3kit.sim import simulate
from rs3kit.testing import check_dynamics

SMOKE = os.environ.get("RS3KIT_TUTORIAL_SMOKE") == "1"


class Duffing(SymbolicDynamics):
    """A damped Duffing oscillator driven by a bounded force."""

    def __init__(self) -> None:
        super().__init__(
            state_names=("q", "q_dot"),
            control_names=("force",),
            parameters={"k": 1.0, "alpha": 2.0, "c": 0.2},
            dt=0.05,
            control_lower=[-5.0],
            control_upper=[5.0],
            uncertain=("alpha",),
        )

    def equations(self, x: ca.SX, u: ca.SX, p: ca.SX) -> ca.SX:
        k, alpha, c = ca.vertsplit(p)
        q, v = x[0], x[1]
        return ca.vertcat(v, -k * q - alpha * q**3 - c * v + u[0])


model = Duffing()
check_dynamics(model, rng=np.random.default_rng(0))  # raises if the contract breaks
print(model, "passes check_dynamics")

# %%
# ``step`` broadcasts over leading axes; each sample may carry its own
# parameters (the particle filter and the scenarios rely on that).
x = np.zeros((3, 2))
params = np.array([[1.0, 0.0, 0.2], [1.0, 2.0, 0.2], [1.0, 8.0, 0.2]])
print(model.step(x + 1.0, np.zeros((3, 1)), params))

# %%
# RS3 drives the mass to ``q = 1`` and holds it there, under control noise
# ``N(0, 1)``, minimising the CVaR of each plan over 8 noise scenarios.
horizon = 15
config = RS3Config(n_samples=64 if SMOKE else 256, n_scenarios=8, n_iterations=4)
cost = QuadraticCost([10.0, 0.1], [0.01], [1.0, 0.0])
controller = RS3Controller(
    model,
    cost,
    OpenLoopPolicy(model.nx, model.nu, horizon),
    TruncatedGaussian(
        np.zeros(horizon),
        np.full(horizon, 4.0),
        np.full(horizon, -5.0),
        np.full(horizon, 5.0),
    ),
    Exponential(1.0),
    CVaR(0.9),
    ControlNoise(std=[1.0], params=model.nominal_parameters),
    config,
)
episode = simulate(
    model,
    controller,
    cost,
    np.zeros(2),
    20 if SMOKE else 100,
    rng=np.random.default_rng(1),
    control_noise=[1.0],
    seed=2,
)
print(
    f"final q = {episode.states[-1, 0]:.3f}, cost {episode.total_cost:.1f}, "
    f"{1e3 * np.median(episode.solve_times):.1f} ms per control step"
)

# %%
import matplotlib.pyplot as plt

time = model.dt * np.arange(episode.states.shape[0])
figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6, 4))
top.plot(time, episode.states[:, 0])
top.axhline(1.0, color="k", lw=0.8)
top.set_ylabel("q")
bottom.step(time[:-1], episode.controls[:, 0], where="post")
bottom.set_ylabel("force")
bottom.set_xlabel("time [s]")
figure.tight_layout()

# %%
# Run as a script (``python tutorials/02_custom_model.py``), the tutorial opens its
# figures in windows, or saves them to ``rs3kit-output/tutorials/`` where
# there is no display.
from rs3kit.plotting import show_figures

show_figures("02_custom_model")
