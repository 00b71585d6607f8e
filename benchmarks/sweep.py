"""Wall time of a fixed Monte-Carlo sweep on 1 and 2 workers, and the speed-up, in one run.

The sweep: the pendulum at s = 1, the three Table 1 methods (RS3, RS3 with
linear feedback, MPPI), 6 episodes each (18 independent tasks), on a spawned
process pool of 1 and then 2 workers, each worker's kernels single-threaded;
an optional third row runs it on a 2-worker Dask LocalCluster.

Run: ``python benchmarks/sweep.py``.
"""

from __future__ import annotations

import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from rs3kit.experiments.sweep import ResultStore, run_sweep, table1_tasks


def _time(tasks: list, folder: Path, executor: object) -> float:
    start = time.perf_counter()
    summary = run_sweep(tasks, ResultStore(folder), executor=executor)  # type: ignore[arg-type]
    assert summary.completed == len(tasks)
    return time.perf_counter() - start


def main() -> None:
    tasks = table1_tasks(6, settings=[("pendulum", 1.0)])
    rows = []
    with tempfile.TemporaryDirectory() as directory:
        for workers in (1, 2):
            with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
                run_sweep(
                    tasks[:workers], ResultStore(Path(directory) / f"warm{workers}"), executor=pool
                )
                rows.append(
                    (
                        f"process pool, {workers} worker(s)",
                        _time(tasks, Path(directory) / f"p{workers}", pool),
                    )
                )
        try:
            from rs3kit.experiments.sweep import dask_executor

            with dask_executor(workers=2) as executor:
                run_sweep(tasks[:2], ResultStore(Path(directory) / "warmd"), executor=executor)
                rows.append(
                    ("Dask LocalCluster, 2 workers", _time(tasks, Path(directory) / "d", executor))
                )
        except ImportError:
            print("(distributed not installed: no Dask row)")
    base = rows[0][1]
    print(f"{len(tasks)} episode tasks")
    print(f"{'executor':<32}{'wall s':>9}{'speed-up':>10}")
    for name, seconds in rows:
        print(f"{name:<32}{seconds:>9.2f}{base / seconds:>9.2f}x")


if __name__ == "__main__":
    main()
