"""The shipping rule, step 2: each candidate's warm step as CPU time on one thread (robust to a busy machine).

As rs3kit.experiments.tuning.measure_warm_step (a first solve of n_iterations from the start
state, then timed warm solves), but timed with time.process_time (the process's CPU time), so
preemption by other processes does not count; median of 15 solves, best of 3.
Usage: RS3KIT_NUM_THREADS=1 python benchmarks/settings_rule/cpu_time.py CANDDIR OUTNAME CELLFILE ...
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from rs3kit.experiments.comparison import make_controller
from rs3kit.experiments.settings import CellSettings
from rs3kit.experiments.tuning import TUNING_SEED
from rs3kit.sim import episode_streams

assert os.environ.get("RS3KIT_NUM_THREADS") == "1"


def cpu_warm_step(setup, solves=15):
    warm_only = replace(setup.controller, first_iterations=setup.controller.n_iterations)
    controller = make_controller(replace(setup, controller=warm_only))
    _, controller_seed = episode_streams(TUNING_SEED)
    controller.reset(controller_seed)
    state = np.array(setup.x0)
    controller.act(state)
    times = []
    for _ in range(solves):
        start = time.process_time()
        controller.act(state)
        times.append(time.process_time() - start)
    return 1e3 * float(np.median(times))


folder = Path(sys.argv[1])
out = folder / sys.argv[2]
timing = json.loads(out.read_text()) if out.exists() else {}
for name in sys.argv[3:]:
    results = json.loads((folder / name).read_text())
    for candidate, entry in results.items():
        cell = CellSettings(**entry["cell"])
        setup = cell.setup(cell.noise, noise_model="unclipped")
        runs = [cpu_warm_step(setup) for _ in range(3)]
        timing.setdefault(name, {})[candidate] = {
            "runs": runs,
            "warm_ms": min(runs),
            "load": os.getloadavg()[0],
        }
        out.write_text(json.dumps(timing, indent=1))
        print(
            f"{name} {candidate:8s} {min(runs):7.2f} ms  runs {[round(r, 2) for r in runs]} load {os.getloadavg()[0]:.2f}",
            flush=True,
        )
