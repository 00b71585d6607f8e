"""float32 rollout kernels: their speed against float64, and what they do to Table 1.

1. Speed: the fused RK4 kernels of the pendulum and the cart-pole at
   4096 x 16 x 100 on two threads, float64 against float32 (twice the
   lanes per vector register, the float inline ``sin``/``cos``), timed side
   by side in this run; the ratio.
2. Accuracy: the Table 1 settings (pendulum s = 0.3, 1, 2, 3; cart-pole
   s = 0.3, 1, 2) on the same seeds, each episode run by the same controller
   once with a float64 and once with a float32 rollout (numpy sampling for
   both: the in-kernel iteration is float64 only, and the comparison needs
   the same random streams). Printed: the relative difference of the mean
   episode cost and the largest and median relative difference of one
   episode; beside them the same for a float64 rollout built with
   ``strict=True`` (no FMA contraction, scalar libm: last-bit differences
   only), which shows how far the closed loop itself amplifies rounding.

Run: ``python benchmarks/float32.py [--episodes E] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
from rollouts import SYSTEMS as ROLLOUT_SYSTEMS

from rs3kit.compile import compile_rollout
from rs3kit.experiments import cartpole_setup, make_controller, pendulum_setup, run_episode
from rs3kit.mpc import RS3Controller

# The RK4 pendulum and cart-pole of benchmarks/rollouts.py: (model, cost).
KERNELS = {
    name: (ROLLOUT_SYSTEMS[name][0], ROLLOUT_SYSTEMS[name][2]) for name in ("pendulum", "cartpole")
}


def speed(repeat: int) -> None:
    """Time float64 and float32 kernels side by side."""
    n, m, horizon = 4096, 16, 100
    print(f"RK4 rollouts, {n} x {m} x {horizon}, two threads, ns per sample-step:")
    print(f"  {'system':<10}{'float64':>10}{'float32':>10}{'speed-up':>10}")
    for name, (model, cost) in KERNELS.items():
        rng = np.random.default_rng(0)
        x0 = 0.1 * rng.normal(size=(m, model.nx))
        span = np.where(np.isfinite(model.control_upper), model.control_upper, 1.0)
        controls = rng.uniform(-0.5, 0.5, (n, horizon, model.nu)) * span
        noise = 0.1 * rng.normal(size=(m, horizon, model.nu))
        rollouts = {
            dtype: compile_rollout(model, cost, horizon, backend="c", num_threads=2, dtype=dtype)
            for dtype in ("float64", "float32")
        }
        best = dict.fromkeys(rollouts, np.inf)
        for _ in range(repeat):  # interleaved, so that drift hits both alike
            for dtype, rollout in rollouts.items():
                start = time.perf_counter()
                rollout(x0, None, controls, noise)
                best[dtype] = min(best[dtype], time.perf_counter() - start)
        per = {dtype: seconds / (n * m * horizon) * 1e9 for dtype, seconds in best.items()}
        ratio = per["float64"] / per["float32"]
        print(f"  {name:<10}{per['float64']:10.2f}{per['float32']:10.2f}{ratio:9.2f}x")


def accuracy(episodes: int) -> None:
    """Episode costs of Table 1 with float64 and float32 rollouts, same seeds."""
    print(f"\nTable 1 settings, seeds 1000-{999 + episodes}, episode cost float32 vs float64:")
    print(
        f"  {'setting':<14}{'mean f64':>10}{'mean f32':>10}{'mean diff':>11}{'max diff':>10}"
        f"{'median':>10}{'strict: max':>13}{'median':>10}"
    )
    settings = [(f"pendulum {s}", pendulum_setup(s, settings="hand")) for s in (0.3, 1.0, 2.0, 3.0)]
    settings += [(f"cartpole {s}", cartpole_setup(s, settings="hand")) for s in (0.3, 1.0, 2.0)]
    for label, setup in settings:
        setup = replace(setup, controller=replace(setup.controller, kernel_sampling=False))
        double = make_controller(setup)
        others = []
        for keywords in ({"dtype": "float32"}, {"strict": True}):
            rollout = compile_rollout(
                double.dynamics, double.cost, double.horizon, policy=double.policy, **keywords
            )
            others.append(
                RS3Controller(
                    double.dynamics,
                    double.cost,
                    double.policy,
                    double._initial_distribution,
                    double.shape,
                    double.risk,
                    double.scenarios,
                    double.config,
                    rollout=rollout,
                )
            )
        costs = np.array(
            [
                [run_episode(setup, control, seed).total_cost for control in (double, *others)]
                for seed in range(1000, 1000 + episodes)
            ]
        )
        single = np.abs(costs[:, 1] - costs[:, 0]) / costs[:, 0]
        strict = np.abs(costs[:, 2] - costs[:, 0]) / costs[:, 0]
        mean64, mean32, _ = costs.mean(axis=0)
        print(
            f"  {label:<14}{mean64:10.2f}{mean32:10.2f}{abs(mean32 - mean64) / mean64:10.4%}"
            f"{single.max():10.4%}{np.median(single):10.5%}"
            f"{strict.max():12.4%}{np.median(strict):10.5%}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10, help="episodes per setting")
    parser.add_argument("--repeat", type=int, default=5, help="timings per kernel (best kept)")
    args = parser.parse_args()
    speed(args.repeat)
    accuracy(args.episodes)


if __name__ == "__main__":
    main()
