"""Control-step latency of the RS3 controller at the Table 1 budgets, next to pytorch_mppi.

For the pendulum and the cart-pole settings of ``rs3kit.experiments``, times
warm control steps (after the first, longer solve) of ``RS3Controller.act``
and pytorch_mppi's ``MPPI.command`` with ``K = N * M`` samples over the same
horizon ``T`` (float64, two threads), measured in this run. One RS3 step runs
``K`` search iterations of ``N * M * T`` sample-steps; one MPPI command runs
one pass of ``N * M * T``: the table shows both the step ratio and the ratio
per sample-step. pytorch_mppi is optional (``pip install -e ".[bench]"``).

Run: ``python benchmarks/mpc_step.py [--steps S]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from rollouts import SYSTEMS, mppi_timer

from rs3kit.experiments import cartpole_setup, make_controller, pendulum_setup


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30, help="warm steps to time")
    args = parser.parse_args()
    print(
        f"{'system':<10}{'N x M x T x K':>18}{'RS3 ms/step':>13}{'MPPI ms/cmd':>13}{'step ratio':>12}{'per sample-step':>17}"
    )
    for name, setup in (
        ("pendulum", pendulum_setup(1.0, settings="hand")),
        ("cartpole", cartpole_setup(1.0, settings="hand")),
    ):
        config = setup.controller
        controller = make_controller(setup)
        state = np.array(setup.x0)
        controller.act(state)  # the first, longer solve
        times = []
        for _ in range(args.steps):
            start = time.perf_counter()
            controller.act(state)
            times.append(time.perf_counter() - start)
        rs3 = float(np.median(times))
        model, rhs, _ = SYSTEMS[name]
        timer = mppi_timer(
            model, rhs, setup.cost(), (config.n_samples, config.n_scenarios, setup.horizon)
        )
        mppi = None
        if timer is not None:
            timer()
            samples = []
            for _ in range(max(5, args.steps // 3)):
                start = time.perf_counter()
                timer()
                samples.append(time.perf_counter() - start)
            mppi = float(np.median(samples))
        budget = f"{config.n_samples}x{config.n_scenarios}x{setup.horizon}x{config.n_iterations}"
        ratio = "-" if mppi is None else f"{mppi / rs3:11.1f}x"
        per_step = "-" if mppi is None else f"{mppi * config.n_iterations / rs3:16.1f}x"
        mppi_text = "-" if mppi is None else f"{mppi * 1e3:13.1f}"
        print(f"{name:<10}{budget:>18}{rs3 * 1e3:13.2f}{mppi_text:>13}{ratio:>12}{per_step:>17}")
    print("(RS3: median warm step; real time needs < 50 ms for the pendulum at dt = 0.05)")


if __name__ == "__main__":
    main()
