"""
Quickstart: CVaR against risk-neutral MPC on the pendulum
=========================================================

RS3 MPC swings a pendulum up under strong control noise, ``N(0, 2^2)``, once
minimising the CVaR(0.9) of each candidate plan's cost over noise scenarios
and once its mean (MPPI: the expectation with the exponential shape), with
the same budget and the same seeds. The histogram compares the episode
costs.

On this task the two land close (over the 50 episodes of ``rs3kit reproduce
table1``: CVaR 196.1 against 190.7, a difference whose 90 % paired-bootstrap
interval, [-5.7, +15.2], holds zero): the noise is symmetric and both plans
must swing up the same way. The risk measure matters where a plan can trade
mean for tail, as in the cliff problem of ``tests/test_risk_sensitivity.py``
and ``rs3kit demo`` (``docs/experiments.md`` measures this at 200 episodes).
"""

# %%
# The settings of the paper's Table 1 are declared in
# :mod:`rs3kit.experiments`: the model and the cost, and from the tuned
# settings file the horizon, ``N``, ``M``, ``K`` and the sampling
# distribution. ``run_setup`` runs seeded episodes.
import os

import matplotlib.pyplot as plt
import numpy as np

from rs3kit.experiments import pendulum_setup, run_setup
from rs3kit.risk import CVaR, Expectation

SMOKE = os.environ.get("RS3KIT_TUTORIAL_SMOKE") == "1"
EPISODES = 2 if SMOKE else 20

setup = pendulum_setup(noise=2.0)
print(setup.controller)

results = {}
for name, risk in (("CVaR(0.9)", CVaR(0.9)), ("mean (MPPI)", Expectation())):
    evaluation, trajectories = run_setup(setup, EPISODES, risk=risk, seed=1000)
    results[name] = evaluation
    print(
        f"{name:<12} mean {evaluation.mean:6.1f}  VaR {evaluation.var:6.1f}  "
        f"CVaR {evaluation.cvar:6.1f}"
    )

# %%
# The episode costs, with each controller's CVaR(0.9) dashed.
figure, axis = plt.subplots(figsize=(6, 3.5))
bins = np.linspace(
    min(e.costs.min() for e in results.values()), max(e.costs.max() for e in results.values()), 20
)
for name, evaluation in results.items():
    axis.hist(evaluation.costs, bins=bins, alpha=0.5, label=name)
    axis.axvline(evaluation.cvar, ls="--", color=axis.patches[-1].get_facecolor(), alpha=1.0)
axis.set_xlabel("episode cost")
axis.set_ylabel("episodes")
axis.set_title(f"Pendulum, N(0, 2^2) control noise: {EPISODES} episodes per controller")
axis.legend()
figure.tight_layout()

# %%
# One episode in detail: the angle and the applied torque (the noise is
# added to the bounded plan, so it may pass the bound of 10).
from rs3kit.experiments import make_controller, run_episode

episode = run_episode(setup, make_controller(setup), seed=1000)
final_angle = episode.states[-1, 0]
from_upright = (final_angle + np.pi) % (2 * np.pi) - np.pi  # the angle wrapped to [-pi, pi)
print(
    f"final angle {final_angle:.3f} rad ({from_upright:+.3f} rad from upright), "
    f"cost {episode.total_cost:.1f}"
)
time = 0.05 * np.arange(episode.states.shape[0])
figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6, 4))
top.plot(time, episode.states[:, 0])
top.set_ylabel("theta [rad]")
bottom.step(time[:-1], episode.controls[:, 0], where="post")
bottom.set_ylabel("applied torque")
bottom.set_xlabel("time [s]")
top.set_title("RS3 CVaR(0.9) on the pendulum, N(0, 2^2) control noise: episode 1000")
figure.tight_layout()

# %%
# Run as a script (``python tutorials/01_quickstart.py``), the tutorial opens its
# figures in windows, or saves them to ``rs3kit-output/tutorials/`` where
# there is no display.
from rs3kit.plotting import show_figures

show_figures("01_quickstart")
