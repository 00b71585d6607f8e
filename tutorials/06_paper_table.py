"""
Reproducing the paper's table at a reduced budget
=================================================

``rs3kit reproduce table1`` runs every setting of the paper's Table 1 with
RS3 (open loop, as the paper), RS3 with linear feedback and the risk-neutral
MPPI baseline, 50 episodes each, next to the paper's rows. Here the same
function runs with a few episodes per setting; ``docs/experiments.md`` has
the full table and every setting.
"""

# %%
import os

from rs3kit.experiments import format_table1, reproduce_table1

SMOKE = os.environ.get("RS3KIT_TUTORIAL_SMOKE") == "1"

if SMOKE:
    from rs3kit.experiments import pendulum_setup, run_setup

    evaluation, _ = run_setup(pendulum_setup(1.0), 1, seed=1000)
    print(f"one pendulum episode: cost {evaluation.mean:.1f}")
else:
    rows = reproduce_table1(episodes=3, seed=1000)
    print(format_table1(rows))
