"""Threads that never slow a step: the MPC step under a competing busy process, and the idle speed-up.

Under contention (a busy Python loop that this script starts itself, as a
second job on a laptop would be) it times warm ``RS3Controller.act`` steps of
the Table 1 pendulum and cart-pole settings with the default threads and with
``RS3KIT_NUM_THREADS=1``, interleaved, and prints the ratio (target: at most
1.2). Idle, it times one 4096 x 16 x 100 rollout of each system on one and two
threads (target: at least 1.8x faster on two).

Run: ``python benchmarks/threads.py [--steps S]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np
from rollouts import SYSTEMS, best

from rs3kit.compile import compile_rollout
from rs3kit.experiments import cartpole_setup, make_controller, pendulum_setup


def _median_step(controller, state: np.ndarray, steps: int) -> float:
    times = []
    for _ in range(steps):
        start = time.perf_counter()
        controller.act(state)
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def _step_times(steps: int) -> list[tuple[str, float, float]]:
    rows = []
    for name, setup in (
        ("pendulum", pendulum_setup(1.0, settings="hand")),
        ("cartpole", cartpole_setup(1.0, settings="hand")),
    ):
        controller = make_controller(setup)
        state = np.array(setup.x0)
        controller.act(state)  # the first, longer solve
        default, single = [], []
        for _ in range(5):  # interleaved, so that both see the same machine
            os.environ.pop("RS3KIT_NUM_THREADS", None)
            default.append(_median_step(controller, state, steps))
            os.environ["RS3KIT_NUM_THREADS"] = "1"
            single.append(_median_step(controller, state, steps))
        os.environ.pop("RS3KIT_NUM_THREADS", None)
        rows.append((name, float(np.median(default)), float(np.median(single))))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=40, help="warm steps per measurement")
    args = parser.parse_args()
    os.environ.pop("RS3KIT_NUM_THREADS", None)
    print("idle: one 4096 x 16 x 100 rollout (float64)")
    print(f"{'system':<11}{'1 thread ms':>13}{'2 threads ms':>14}{'speed-up':>10}")
    rng = np.random.default_rng(0)
    n, m, horizon = 4096, 16, 100
    for name, (model, _, cost) in SYSTEMS.items():
        x0 = 0.1 * rng.normal(size=(m, model.nx))
        controls = 0.2 * rng.uniform(
            model.control_lower, model.control_upper, size=(n, horizon, model.nu)
        )
        noise = 0.5 * rng.normal(size=(m, horizon, model.nu))
        rollouts = {t: compile_rollout(model, cost, horizon, num_threads=t) for t in (1, 2)}
        times = dict.fromkeys(rollouts, np.inf)
        for _ in range(9):  # interleaved, so that drift of the machine hits both alike
            for threads, rollout in rollouts.items():
                run = lambda rollout=rollout: rollout(x0, None, controls, noise)  # noqa: E731
                times[threads] = min(times[threads], best(run, 1))
        print(f"{name:<11}{times[1] * 1e3:13.1f}{times[2] * 1e3:14.1f}{times[1] / times[2]:9.2f}x")
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.5)
        rows = _step_times(args.steps)
    finally:
        busy.kill()
        busy.wait()
    print("\nunder one competing busy process: warm RS3 control step (median)")
    print(f"{'system':<11}{'default ms':>12}{'1 thread ms':>13}{'ratio':>8}")
    for name, default, single in rows:
        print(f"{name:<11}{default * 1e3:12.2f}{single * 1e3:13.2f}{default / single:7.2f}x")


if __name__ == "__main__":
    main()
