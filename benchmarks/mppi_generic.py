"""MPPI-Generic's published protocol on rs3kit: one MPPI iteration at 128 to 16384 samples.

MPPI-Generic (Vlahov et al. 2024) times one controller iteration (sampling,
rollouts of 100 steps, costs, weights, update) at 128, 2048, 8192 and 16384
samples and reports the time per sample-step; its figures (from its
benchmark page, a diff-drive model with a costmap): 4.1 and 3.4 ns at 2048
and 16384 samples on a GTX 1050 Ti, 0.71 and 0.24 ns on an RTX 4090.

Here the same protocol runs rs3kit's MPPI (the risk-neutral RS3 of Table 1:
expectation, exponential shape, one scenario, one iteration per step, a
truncated Gaussian inside the bounds) on the RK4 cart-pole, 100 steps, in
three ways measured side by side in this run:

- rs3kit with the in-kernel iteration (the default);
- rs3kit with numpy's sampling (``RS3Config(kernel_sampling=False)``);
- MPPI written by hand in vectorised numpy (sampling, RK4 rollouts, costs,
  weights, update), the same arithmetic as the kernel.

Printed: ns per sample-step of each, the ratios, and rs3kit's ratio to the
published GPU figures (other hardware and another model: a coarse
comparison). Run: ``python benchmarks/mppi_generic.py [--steps S]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from rollouts import cartpole_rhs, numpy_by_hand

from rs3kit import Expectation, RS3Config, RS3Controller
from rs3kit.costs import QuadraticCost
from rs3kit.policies import OpenLoopPolicy
from rs3kit.sampling import TruncatedGaussian
from rs3kit.scenarios import ControlNoise
from rs3kit.shape import Exponential
from rs3kit.systems import CartPole

SAMPLES = (128, 512, 2048, 8192, 16384)
HORIZON = 100
PUBLISHED = {"GTX 1050 Ti": {2048: 4.1, 16384: 3.4}, "RTX 4090": {2048: 0.71, 16384: 0.24}}
MODEL = CartPole(integrator="rk4")
COST = QuadraticCost([0.01, 0.1, 1.0, 0.1], [0.001], [0.0] * 4, angles=(2,))
STATE = np.array([0.0, 0.0, -np.pi, 0.0])


def controller(samples: int, kernel: bool) -> RS3Controller:
    """rs3kit's MPPI: one scenario, one iteration per step."""
    size = HORIZON * MODEL.nu
    return RS3Controller(
        MODEL,
        COST,
        OpenLoopPolicy(MODEL.nx, MODEL.nu, HORIZON),
        TruncatedGaussian(
            np.zeros(size), np.full(size, 9.0), np.full(size, -15.0), np.full(size, 15.0)
        ),
        Exponential(1.0),
        Expectation(),
        ControlNoise(std=[1.0], params=MODEL.nominal_parameters),
        RS3Config(
            n_samples=samples,
            n_scenarios=1,
            n_iterations=1,
            first_iterations=1,
            polyak_from=None,
            kernel_sampling=kernel,
        ),
    )


def by_hand(samples: int, rng: np.random.Generator) -> float:
    """Seconds of one MPPI iteration written in vectorised numpy."""
    plan = np.zeros((HORIZON, 1))
    start = time.perf_counter()
    controls = np.clip(plan + 3.0 * rng.standard_normal((samples, HORIZON, 1)), -15.0, 15.0)
    noise = rng.standard_normal((1, HORIZON, 1))
    costs = numpy_by_hand(MODEL, cartpole_rhs, COST, STATE[None], controls, noise)[:, 0]
    weights = np.exp(-(costs - costs.min()))
    weights /= weights.sum()
    plan = np.einsum("n,ntu->tu", weights, controls)
    return time.perf_counter() - start


def step_time(control: RS3Controller, steps: int) -> float:
    """Median seconds of warm steps."""
    control.act(STATE)
    times = []
    for _ in range(steps):
        start = time.perf_counter()
        control.act(STATE)
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20, help="warm steps per figure")
    args = parser.parse_args()
    print(f"one MPPI iteration, RK4 cart-pole, {HORIZON} steps: ns per sample-step")
    head = f"{'samples':>8}{'kernel':>10}{'numpy smp':>11}{'by hand':>10}{'vs numpy':>10}{'vs hand':>9}"
    for card in PUBLISHED:
        head += f"{'vs ' + card:>16}"
    print(head)
    rng = np.random.default_rng(0)
    for samples in SAMPLES:
        per = samples * HORIZON * 1e-9
        kernel = step_time(controller(samples, True), args.steps) / per
        sampled = step_time(controller(samples, False), max(3, args.steps // 4)) / per
        hand = min(by_hand(samples, rng) for _ in range(3)) / per
        line = f"{samples:8d}{kernel:10.2f}{sampled:11.2f}{hand:10.1f}{sampled / kernel:9.2f}x"
        line += f"{hand / kernel:8.1f}x"
        for figures in PUBLISHED.values():
            published = figures.get(samples)
            line += f"{'-':>16}" if published is None else f"{kernel / published:15.2f}x"
        print(line)
    print(
        "(vs numpy, vs hand: how many times slower the alternative is; vs a GPU: rs3kit's "
        "time over its published one, >1 = the GPU is faster)"
    )


if __name__ == "__main__":
    main()
