"""
Belief-space control: learning a pendulum's mass online
=======================================================

The paper's adaptive experiment: the pendulum's true mass is 2 kg, the prior
``N(5, 4)``, the sensor noisy (``N(0, 1)`` on both states). A particle filter
over ``[theta, theta_dot, m]`` learns the mass while RS3 minimises the CVaR
of the plan over scenarios drawn from the filter's belief. Without
estimation, the controller plans with the prior mean, 5 kg.
"""

# %%
# The filter and its prior, by hand: the pieces ``rs3kit.experiments`` uses.
import os

import matplotlib.pyplot as plt
import numpy as np

from rs3kit.estimation import FullStateMeasurement, ParticleFilter, gaussian_prior
from rs3kit.systems import Pendulum

SMOKE = os.environ.get("RS3KIT_TUTORIAL_SMOKE") == "1"

model = Pendulum()
prior = gaussian_prior(
    model, [np.pi, 0.0], [0.1, 0.1], {"m": (5.0, 4.0)}, parameter_lower={"m": 0.1}
)
sensor = FullStateMeasurement([1.0, 1.0])
pf = ParticleFilter(model, sensor, prior, 5000, process_noise=[1e-3, 1e-3, 1e-6])
rng = np.random.default_rng(0)
pf.reset(rng=rng)
x0, params = pf.belief.sample(4, rng=rng)  # what the controller's scenarios look like
print("scenario masses from the prior:", params[:, model.parameter_index("m")].round(2))

# %%
# The whole loop (measure, update, RS3 on the belief, apply, predict) with
# and without estimation, on the same seed.
from rs3kit.experiments import BELIEF_SETUPS, run_belief_episode

setup = BELIEF_SETUPS["pendulum-mass"]
if SMOKE:
    from dataclasses import replace

    setup = replace(setup, steps=15, n_particles=500)
adaptive = run_belief_episode(setup, estimate=True, seed=2000)
fixed = run_belief_episode(setup, estimate=False, seed=2000)
print(
    f"with estimation:    cost {adaptive.total_cost:7.1f}, final mass estimate "
    f"{adaptive.belief_mean[-1, 2]:.3f} +- {adaptive.belief_std[-1, 2]:.3f} kg"
)
print(f"without estimation: cost {fixed.total_cost:7.1f}")

# %%
# The posterior mean with its +-3 sigma band against the truth; the last
# panel is the mass estimate over time.
time = model.dt * np.arange(adaptive.states.shape[0])
names = ["theta", "theta_dot", "m"]
figure, axes = plt.subplots(3, 1, sharex=True, figsize=(6, 6))
for i, axis in enumerate(axes):
    mean, std = adaptive.belief_mean[:, i], adaptive.belief_std[:, i]
    axis.fill_between(time, mean - 3 * std, mean + 3 * std, alpha=0.25)
    axis.plot(time, mean, ":", label="posterior mean")
    truth = adaptive.states[:, i] if i < 2 else np.full_like(time, 2.0)
    axis.plot(time, truth, "k", lw=1.0, label="truth")
    axis.set_ylabel(names[i])
axes[0].legend(loc="upper right")
axes[-1].set_xlabel("time [s]")
figure.tight_layout()

# %%
# Run as a script (``python tutorials/04_belief_space.py``), the tutorial opens its
# figures in windows, or saves them to ``rs3kit-output/tutorials/`` where
# there is no display.
from rs3kit.plotting import show_figures

show_figures("04_belief_space")
