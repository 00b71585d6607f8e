"""The shipping rule, step 1: evaluate candidate controllers per Table 1 cell on the tuning seeds.

Usage: RS3KIT_NUM_THREADS=1 python benchmarks/settings_rule/candidates.py OUTDIR CELL [CELL ...]
with CELL = system:noise:policy, e.g. pendulum:1.0:open_loop.
Writes OUTDIR/<system>-<noise>-<policy>.json with, per candidate, the cell's
values, the episode costs on the tuning seeds and the warm-step times.
Never uses the evaluation seeds (1000-1049).
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from rs3kit.experiments.comparison import make_controller, run_episode
from rs3kit.experiments.settings import CellSettings, load_settings
from rs3kit.experiments.tuning import measure_warm_step

#: The study-tuned cells the candidates derive from: tuned.toml before the rule.
BEFORE = Path(__file__).with_name("tuned_before_rule.toml")

assert os.environ.get("RS3KIT_NUM_THREADS") == "1", "run with RS3KIT_NUM_THREADS=1"


def variants(cell: CellSettings) -> list[tuple[str, CellSettings]]:
    n, m, k = cell.n_samples, cell.n_scenarios, cell.n_iterations
    specs = [
        ("tuned", n, m, k),
        ("N/2", n // 2, m, k),
        ("N/4", n // 4, m, k),
        ("N/8", n // 8, m, k),
        ("M/2", n, m // 2, k),
        ("M/4", n, m // 4, k),
        ("K/2", n, m, max(1, k // 2)),
        ("N/2 M/2", n // 2, m // 2, k),
        ("N/4 M/2", n // 4, m // 2, k),
        ("N/4 M/4", n // 4, m // 4, k),
        ("N/2 K/2", n // 2, m, max(1, k // 2)),
    ]
    seen, out = set(), []
    for name, nn, mm, kk in specs:
        # stay inside the tuner's search space (N >= 64, M >= 4, K >= 1)
        if nn < 64 or mm < 4 or kk < 1 or (nn, mm, kk) in seen:
            continue
        seen.add((nn, mm, kk))
        out.append((name, replace(cell, n_samples=nn, n_scenarios=mm, n_iterations=kk)))
    return out


def main() -> None:
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    tuned, hand = load_settings(BEFORE), load_settings("hand")
    for spec in sys.argv[2:]:
        system, noise_text, policy = spec.split(":")
        noise = float(noise_text)
        cell = tuned.cell(system, noise, policy)
        assert (cell.system, cell.noise, cell.policy) == (system, noise, policy)
        first, last = (int(s) for s in str(cell.provenance["tuning_seeds"]).split("-"))
        seeds = list(range(first, last + 1))
        assert all(s >= 5000 for s in seeds)
        candidates = variants(cell)
        hand_cell = replace(hand.cell(system, noise, policy), noise=noise, provenance={})
        candidates.append(("hand", hand_cell))
        path = out / f"{system}-{noise}-{policy}.json"
        results = json.loads(path.read_text()) if path.exists() else {}
        for name, candidate in candidates:
            if name in results:
                continue
            setup = candidate.setup(noise, noise_model="unclipped")
            start = time.perf_counter()
            controller = make_controller(setup)
            costs, warm = [], []
            for seed in seeds:
                trajectory = run_episode(setup, controller, seed)
                costs.append(float(trajectory.total_cost))
                warm.extend(trajectory.solve_times[1:].tolist())
            probe = measure_warm_step(setup, solves=20)
            values = {k: v for k, v in asdict(candidate).items() if k != "provenance"}
            results[name] = {
                "cell": values,
                "seeds": seeds,
                "costs": costs,
                "episode_warm_median_ms": 1e3 * float(np.median(warm)),
                "probe_warm_ms": probe,
                "wall_s": time.perf_counter() - start,
                "load": os.getloadavg()[0],
            }
            path.write_text(json.dumps(results, indent=1))
            print(
                f"{spec} {name:8s} N={candidate.n_samples} M={candidate.n_scenarios} "
                f"K={candidate.n_iterations} H={candidate.horizon} "
                f"mean={np.mean(costs):.2f} max={np.max(costs):.2f} "
                f"warm={results[name]['episode_warm_median_ms']:.2f}ms probe={probe:.2f}ms "
                f"wall={results[name]['wall_s']:.0f}s load={os.getloadavg()[0]:.2f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
