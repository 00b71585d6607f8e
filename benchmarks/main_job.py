"""The main job as a new user meets it: the default ``rs3kit run`` on a fresh kernel cache.

Runs ``rs3kit run`` (pendulum, s = 1, open loop, the ``tuned`` settings, 10
episodes of 100 steps) in a subprocess with an empty ``RS3KIT_CACHE_DIR``, so
the kernel builds are included in the wall time, and reads the control steps'
solve times back from the episodes it wrote. The target (issue 31): the
whole run within 20 s on two idle cores, and the median step at most a
quarter of the model's time step (12.5 ms) on one thread.

Run: ``python benchmarks/main_job.py [--threads N] [--repeat R] [RUN OPTIONS ...]``;
``--threads 1`` sets ``RS3KIT_NUM_THREADS=1`` (one thread), the default
leaves the thread count to rs3kit. Prints one JSON object per run: the wall
time, the median and mean step, the median warm step (every solve after an
episode's first), the machine's CPU and its load average before the run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from rs3kit.sim import Trajectory


def _cpu() -> str:
    """The CPU's model name (Linux), else the platform's processor string."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def run_once(threads: int | None, options: list[str]) -> dict[str, object]:
    """One ``rs3kit run`` on a fresh cache; its wall time and step times.

    Parameters
    ----------
    threads : int or None
        ``RS3KIT_NUM_THREADS`` for the run (None: rs3kit's choice).
    options : list of str
        More ``rs3kit run`` options.

    Returns
    -------
    dict
        The measurements (milliseconds and seconds).
    """
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        env = dict(os.environ, RS3KIT_CACHE_DIR=cache)
        if threads is not None:
            env["RS3KIT_NUM_THREADS"] = str(threads)
        load = os.getloadavg()
        command = [sys.executable, "-m", "rs3kit", "run", "--out", f"{out}/r", *options]
        start = time.perf_counter()
        subprocess.run(command, env=env, check=True, capture_output=True)
        wall = time.perf_counter() - start
        episodes = [Trajectory.load(p) for p in sorted(Path(out, "r").glob("episode_*.npz"))]
    steps = np.concatenate([t.solve_times for t in episodes])
    warm = np.concatenate([t.solve_times[1:] for t in episodes])
    return {
        "wall_s": round(wall, 2),
        "episodes": len(episodes),
        "median_step_ms": round(1e3 * float(np.median(steps)), 3),
        "mean_step_ms": round(1e3 * float(np.mean(steps)), 3),
        "median_warm_step_ms": round(1e3 * float(np.median(warm)), 3),
        "threads": "rs3kit's choice" if threads is None else threads,
        "load_before": [round(x, 2) for x in load],
        "cpu": _cpu(),
        "cores": os.cpu_count(),
    }


def main() -> None:
    """Time the runs and print their measurements."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--repeat", type=int, default=1)
    args, options = parser.parse_known_args()
    for _ in range(args.repeat):
        print(json.dumps(run_once(args.threads, options)), flush=True)


if __name__ == "__main__":
    main()
