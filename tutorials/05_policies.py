"""
Linear-feedback and neural policies
===================================

The search runs over the parameters of any policy. Linear feedback
``u_t = K_t (x_t - x_ref) + v_t`` lets every scored trajectory react to the
noise inside the horizon, which open-loop plans cannot; a neural network
trained offline by the same search needs no online optimisation at all.
"""

# %%
# Linear feedback against open-loop plans, the same budget and seeds, on the
# pendulum under ``N(0, 2^2)`` control noise, with the first build's ``hand``
# settings (clipped noise, where their feedback gains were chosen).
import os

import matplotlib.pyplot as plt
import numpy as np

from rs3kit.experiments import compare_feedback, pendulum_setup

SMOKE = os.environ.get("RS3KIT_TUTORIAL_SMOKE") == "1"

setup = pendulum_setup(2.0, settings="hand")
comparison = compare_feedback(setup, episodes=2 if SMOKE else 20, seed=1000)
for name, evaluation in (("open loop", comparison.open_loop), ("feedback", comparison.feedback)):
    print(f"{name:<10} mean {evaluation.mean:6.1f}  CVaR(0.9) {evaluation.cvar:6.1f}")

# %%
# A network policy, trained offline: RS3 over its weights, the CVaR of the
# episode cost over random initial states.
try:
    import torch
except ImportError:
    torch = None
    print("torch is not installed: pip install torch==2.13.0 for the network part")

if torch is not None:
    from rs3kit.experiments import NeuralTraining, swing_up_rate, train_neural_pendulum
    from rs3kit.mpc import PolicyController
    from rs3kit.sim import simulate
    from rs3kit.systems import Pendulum

    trained = train_neural_pendulum(NeuralTraining(iterations=10 if SMOKE else 60), seed=0)
    rate, costs = swing_up_rate(trained.policy, trained.weights, starts=100)
    print(f"trained in {trained.wall_time_s:.1f} s; upright from {100 * rate:.0f} % of 100 starts")

    # The network alone on the plant: no optimisation at run time.
    episode = simulate(
        Pendulum(),
        PolicyController(trained.policy, trained.weights),
        pendulum_setup(0.0).cost(),
        np.array([np.pi, 0.0]),
        100,
        rng=np.random.default_rng(0),
    )
    print(f"{1e6 * np.median(episode.solve_times):.0f} us per control step")
    figure, axis = plt.subplots(figsize=(6, 3))
    axis.plot(0.05 * np.arange(101), episode.states[:, 0])
    axis.set_xlabel("time [s]")
    axis.set_ylabel("theta [rad]")
    figure.tight_layout()

# %%
# Run as a script (``python tutorials/05_policies.py``), the tutorial opens its
# figures in windows, or saves them to ``rs3kit-output/tutorials/`` where
# there is no display.
from rs3kit.plotting import show_figures

show_figures("05_policies")
