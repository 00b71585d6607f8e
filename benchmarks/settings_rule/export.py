"""The shipping rule, step 3: apply the shipping rule to the evaluated candidates and write tuned.toml.

Usage: python benchmarks/settings_rule/export.py CANDDIR OUT.toml [--table TABLE.md]
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from rs3kit.experiments.settings import CellSettings, Settings, load_settings, settings_toml
from rs3kit.experiments.table1 import SETTINGS
from rs3kit.experiments.tuning import RULE, cheapest_within_best

#: The study-tuned cells the candidates derive from: tuned.toml before the rule.
BEFORE = Path(__file__).with_name("tuned_before_rule.toml")

folder, target = Path(sys.argv[1]), Path(sys.argv[2])
timing = json.loads((folder / "timing.json").read_text())
tuned = load_settings(BEFORE)
cells = {(c.system, c.noise, c.policy): c for c in tuned.cells}
lines = []
summary = {}
for system, noise in SETTINGS:
    for policy in ("open_loop", "linear_feedback"):
        name = f"{system}-{noise}-{policy}.json"
        if not (folder / name).exists() or name not in timing:
            print(f"MISSING {name}: cell kept")
            continue
        results = json.loads((folder / name).read_text())
        names = [n for n in results if n in timing[name]]
        costs = np.array([results[n]["costs"] for n in names])
        steps = np.array([timing[name][n]["warm_ms"] for n in names])
        choice = cheapest_within_best(costs, steps)
        old = cells[(system, noise, policy)]
        chosen = names[choice.chosen]
        lines.append(
            f"\n### {system} s = {noise:g}, {policy.replace('_', ' ')} "
            f"(seeds {old.provenance['tuning_seeds']}, {costs.shape[1]} episodes)\n"
        )
        lines.append(
            f"best: {names[choice.best]}, CVaR {choice.cvar[choice.best]:.2f}, "
            f"90 % interval [{choice.interval[0]:.2f}, {choice.interval[1]:.2f}]; "
            f"chosen: **{chosen}**\n"
        )
        lines.append(
            "| candidate | T | N | M | K | N M K T | mean | CVaR(0.9) | inside | warm step (ms) |"
        )
        lines.append("|---|---|---|---|---|---|---|---|---|---|")
        listing = []
        for i, n in enumerate(names):
            c = results[n]["cell"]
            work = c["n_samples"] * c["n_scenarios"] * c["n_iterations"] * c["horizon"]
            mark = " (chosen)" if i == choice.chosen else (" (best)" if i == choice.best else "")
            lines.append(
                f"| {n}{mark} | {c['horizon']} | {c['n_samples']} | {c['n_scenarios']} | "
                f"{c['n_iterations']} | {work} | {np.mean(costs[i]):.2f} | {choice.cvar[i]:.2f} | "
                f"{'yes' if choice.inside[i] else 'no'} | {steps[i]:.2f} |"
            )
            listing.append(
                f"{n} {c['n_samples']}x{c['n_scenarios']}x{c['n_iterations']} T{c['horizon']}: "
                f"CVaR {choice.cvar[i]:.2f}, {steps[i]:.2f} ms"
            )
        values = dict(results[chosen]["cell"])
        new = CellSettings(**values)
        provenance = {
            k: v for k, v in old.provenance.items() if k not in ("objective_cvar", "warm_step_ms")
        }
        provenance.update(
            {
                "rule": RULE,
                "chosen": chosen if chosen != "tuned" else "the study's trial",
                "objective_cvar": round(float(choice.cvar[choice.chosen]), 3),
                "warm_step_ms": round(float(steps[choice.chosen]), 3),
                "best": names[choice.best],
                "best_cvar": round(float(choice.cvar[choice.best]), 3),
                "best_interval_low": round(choice.interval[0], 3),
                "best_interval_high": round(choice.interval[1], 3),
                "within_interval": int(choice.inside.sum()),
                "candidates": "; ".join(listing),
                "study_objective_cvar": old.provenance["objective_cvar"],
                "study_warm_step_ms": old.provenance["warm_step_ms"],
            }
        )
        cells[(system, noise, policy)] = replace(new, noise=noise, provenance=provenance)
        summary[name] = {"chosen": chosen, "best": names[choice.best]}
stamp = datetime.now(UTC).strftime("%Y-%m-%d")
description = (
    "Tuned by rs3kit tune (Optuna TPE, median pruner) under unclipped noise: one study per cell, "
    "12 tuning episodes per trial (seeds 5000-5011; 40, seeds 5000-5039, for the pendulum's open "
    "loop at s = 2 and 3 and the cart-pole's at s = 0.3; 10, seeds 5000-5009, for the pendulum's "
    "noise-free cell). Each Table 1 cell then shipped by the rule: of the study's best trial, its "
    "cheaper variants (N/2, N/4, N/8, M/2, M/4, K/2 and combinations, N >= 64, M >= 4) and the "
    "hand cell, run on the cell's tuning seeds, " + RULE + f"; re-chosen {stamp}. The noise-free "
    "cells are the studies' best trials."
)
settings = Settings(
    name="tuned",
    description=description,
    noise_model="unclipped",
    cells=tuple(sorted(cells.values(), key=lambda c: (c.system != "pendulum", c.noise, c.policy))),
)
header = (
    "# rs3kit settings: one controller per Table 1 cell (see rs3kit.experiments.settings).\n"
    "# Written by `rs3kit tune --export` from the studies in tuning.db, then each Table 1 cell\n"
    "# re-chosen by the shipping rule (rs3kit.experiments.tuning.cheapest_within_best) among\n"
    "# candidates run on its tuning seeds (see docs/experiments.md).\n"
)
target.write_text(header + settings_toml(settings))
assert load_settings(target) == settings
if len(sys.argv) > 4 and sys.argv[3] == "--table":
    Path(sys.argv[4]).write_text("\n".join(lines) + "\n")
print("\n".join(lines))
print(json.dumps(summary, indent=1))
