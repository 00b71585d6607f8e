"""Rollout cost of the policies: open loop, linear feedback (fused and stepped), a network.

For the pendulum at the Table 1 budget (N x M x T = 256 x 8 x 10, control
noise), times one batch of rollouts, all measured in this run:

- open-loop plans in the fused compiled kernel (the paper's policy);
- linear feedback in the fused kernel (the law compiled into the loop);
- linear feedback stepped in Python (``compile_rollout(..., stepped=True)``:
  the law batched per step, the model through the compiled step kernel);
- a 16-unit network (:class:`rs3kit.policies.NeuralPolicy`, torch, vmap over
  candidates), stepped, if torch is installed.

Run: ``python benchmarks/policies.py [--repeats R]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rs3kit.compile import compile_rollout
from rs3kit.experiments import pendulum_setup
from rs3kit.policies import LinearFeedbackPolicy, OpenLoopPolicy
from rs3kit.systems import Pendulum


def _time(call: object, repeats: int) -> float:
    call()  # type: ignore[operator]
    start = time.perf_counter()
    for _ in range(repeats):
        call()  # type: ignore[operator]
    return (time.perf_counter() - start) / repeats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30, help="timed batches per path")
    args = parser.parse_args()
    n, m, horizon = 256, 8, 10
    model, cost = Pendulum(), pendulum_setup(2.0, settings="hand").cost()
    rng = np.random.default_rng(0)
    x0 = np.tile([np.pi, 0.0], (m, 1))
    noise = 2.0 * rng.standard_normal((m, horizon, 1))
    open_loop = OpenLoopPolicy(2, 1, horizon)
    feedback = LinearFeedbackPolicy(2, 1, horizon, angles=(0,))
    plans = rng.standard_normal((n, open_loop.dim))
    gains = 0.3 * rng.standard_normal((n, feedback.dim))
    paths = [
        (
            "open loop, fused",
            compile_rollout(model, cost, horizon, policy=open_loop),
            open_loop,
            plans,
        ),
        (
            "feedback, fused",
            compile_rollout(model, cost, horizon, policy=feedback),
            feedback,
            gains,
        ),
        (
            "feedback, stepped",
            compile_rollout(model, cost, horizon, policy=feedback, stepped=True),
            feedback,
            gains,
        ),
    ]
    try:
        from rs3kit.experiments import pendulum_network
        from rs3kit.policies import NeuralPolicy

        network = NeuralPolicy(pendulum_network(16), 2, 1, horizon)
        weights = network.initial_parameters() + 0.1 * rng.standard_normal((n, network.dim))
        paths.append(
            (
                "network (16 units), stepped",
                compile_rollout(model, cost, horizon, policy=network),
                network,
                weights,
            )
        )
    except ImportError:
        print("(torch not installed: no network row)")
    base = None
    print(f"{'policy, path':<30}{'ms per batch':>14}{'vs open loop':>14}")
    for name, rollout, policy, eta in paths:
        blocks = policy.blocks(eta)
        seconds = _time(lambda r=rollout, b=blocks: r(x0, None, b, noise), args.repeats)
        base = seconds if base is None else base
        print(f"{name:<30}{1e3 * seconds:>14.3f}{seconds / base:>13.1f}x")


if __name__ == "__main__":
    main()
