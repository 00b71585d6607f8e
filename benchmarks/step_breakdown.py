"""Where a warm RS3 control step spends its time: the kernel's share and each overhead.

For the Table 1 pendulum (N x M x T = 256 x 8 x 10, K = 4 iterations per
step), times warm steps of ``RS3Controller.act`` twice in this run: with the
in-kernel sampling (the default: one kernel call per iteration draws the
candidates and the noise, rolls out and reduces the risks) and with numpy
sampling (``RS3Config(kernel_sampling=False)``, the rs3kit 0.1 path). For
each it then wraps the parts of a step with timers and prints each part's
share of the step:

- ``C``: the compiled code, the kernel's share (the iteration kernel, which
  draws, rolls out and reduces the risks; the plan's score; the truncated
  moments), and the Python around it; for the numpy path the rollout
  kernel, numpy's candidate sampling and numpy's risk;
- ``update``: the search gradient and the natural-gradient step (with the
  truncated moments of the new distribution);
- ``shape``: the shape function's weights;
- ``scenarios``: the scenario source (initial conditions, numpy noise);
- ``plan``: scoring the plan after the search, averaging and the shift;
- ``rest``: the loop, the policy's control and the bookkeeping.

The timers add about a microsecond per wrapped call, counted in the parts
(so the compiled code's share is a lower bound); of three rounds the
fastest is shown, since the machine's speed drifts. Every figure is
measured in this run; the first block compares the two paths as a ratio. Run: ``python benchmarks/step_breakdown.py [--steps S]``.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace

import numpy as np

from rs3kit.compile import KernelIteration
from rs3kit.compile.rollout import BatchedRollout
from rs3kit.experiments import make_controller, pendulum_setup
from rs3kit.mpc import RS3Controller
from rs3kit.risk.base import RiskMeasure
from rs3kit.sampling.base import SamplingDistribution, TimeIndexedDistribution
from rs3kit.scenarios import GaussianNoiseScenarios
from rs3kit.shape.base import ShapeFunction

TOTALS: dict[str, float] = defaultdict(float)


@contextmanager
def timed(owner: object, name: str, part: str) -> Iterator[None]:
    """Accumulate the time of calls of ``owner.name`` (a method, or a C function
    held by an instance) into ``TOTALS[part]``."""
    original = getattr(owner, name)

    def wrapper(*args: object, **kwargs: object) -> object:
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            TOTALS[part] += time.perf_counter() - start

    setattr(owner, name, wrapper)
    try:
        yield
    finally:
        setattr(owner, name, original)


def warm_steps(controller: RS3Controller, state: np.ndarray, steps: int) -> float:
    """Median seconds of ``steps`` warm control steps."""
    times = []
    for _ in range(steps):
        start = time.perf_counter()
        controller.act(state)
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def breakdown(controller: RS3Controller, state: np.ndarray, steps: int) -> dict[str, float]:
    """Seconds per step of each part, from ``steps`` timed steps."""
    TOTALS.clear()
    kernel = controller._kernel
    if kernel is not None:  # the C calls inside the iteration, apart from its Python
        with (
            timed(kernel, "_kernel", "C: iteration kernel"),
            timed(kernel, "_evaluate", "C: plan score"),
            timed(kernel, "_moments", "C: truncated moments"),
        ):
            result = _parts(controller, state, steps)
        inside = sum(
            result.get(part, 0.0) for part in ("C: iteration kernel", "C: truncated moments")
        )
        wrapper = "kernel iteration: Python around the C"
        result[wrapper] = result.pop(_ITERATION) - inside
        return result
    return _parts(controller, state, steps)


_ITERATION = "kernel: iteration (sampling, rollouts, risk)"


def _parts(controller: RS3Controller, state: np.ndarray, steps: int) -> dict[str, float]:
    """Seconds per step of the wrapped parts and in total."""
    parts: list[tuple[type, str, str]] = [
        (KernelIteration, "__call__", _ITERATION),
        (BatchedRollout, "__call__", "kernel: rollout (numpy path; and the plan)"),
        (SamplingDistribution, "sample", "numpy: candidate sampling"),
        (RiskMeasure, "__call__", "numpy: risk"),
        (SamplingDistribution, "_update", "update: gradient and natural step"),
        (ShapeFunction, "__call__", "shape: weights"),
        (GaussianNoiseScenarios, "sample", "scenarios: numpy noise"),
        (type(controller.scenarios), "sample_initial", "scenarios: initial conditions"),
        (SamplingDistribution, "with_natural_parameters", "plan: Polyak average"),
        (TimeIndexedDistribution, "shift", "plan: shift"),
    ]
    start = time.perf_counter()
    with _all(parts):
        for _ in range(steps):
            controller.act(state)
    total = time.perf_counter() - start
    result = {part: seconds / steps for part, seconds in TOTALS.items()}
    result["total"] = total / steps
    return result


@contextmanager
def _all(parts: list[tuple[type, str, str]]) -> Iterator[None]:
    """Wrap every ``(owner, name, part)`` that the owner defines itself."""
    stack = []
    try:
        for owner, name, part in parts:
            if name in owner.__dict__:
                manager = timed(owner, name, part)
                manager.__enter__()
                stack.append(manager)
        yield
    finally:
        for manager in reversed(stack):
            manager.__exit__(None, None, None)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200, help="warm steps per measurement")
    args = parser.parse_args()
    setup = pendulum_setup(1.0, settings="hand")
    state = np.array(setup.x0)
    controllers = {}
    for label, kernel in (("in-kernel sampling", True), ("numpy sampling", False)):
        config = replace(setup.controller, kernel_sampling=kernel)
        controller = make_controller(replace(setup, controller=config))
        controller.act(state)  # the first, longer solve
        controllers[label] = controller
    budget = "x".join(
        str(v) for v in (setup.controller.n_samples, setup.controller.n_scenarios, setup.horizon)
    )
    print(
        f"pendulum {budget}, K = {setup.controller.n_iterations}: warm step, median of {args.steps}"
    )
    medians = {}
    for _ in range(2):  # interleaved, so drift of the machine hits both alike
        for label, controller in controllers.items():
            medians.setdefault(label, []).append(warm_steps(controller, state, args.steps))
    fast, slow = (min(medians[label]) for label in controllers)
    for label in controllers:
        print(f"  {label:<22}{min(medians[label]) * 1e3:8.3f} ms")
    print(f"  numpy / in-kernel      {slow / fast:8.2f}x")
    for label, controller in controllers.items():
        # Three rounds, the least disturbed one kept: the machine's speed drifts.
        rounds = [breakdown(controller, state, max(1, args.steps // 3)) for _ in range(3)]
        parts = min(rounds, key=lambda measured: measured["total"])
        total = parts.pop("total")
        print(f"\n{label}: {total * 1e3:.3f} ms per step with timers")
        accounted = 0.0
        for part, seconds in sorted(parts.items(), key=lambda item: -item[1]):
            accounted += seconds
            print(f"  {part:<46}{seconds * 1e6:9.1f} us {seconds / total:7.1%}")
        rest = total - accounted
        print(f"  {'rest: loop, policy, bookkeeping':<46}{rest * 1e6:9.1f} us {rest / total:7.1%}")
        compiled = sum(seconds for part, seconds in parts.items() if part.startswith("C:"))
        if compiled:
            print(
                f"  compiled code {compiled * 1e6:.0f} us: {compiled / total:.1%} of the step "
                "(the timers' own cost counts against the Python parts)"
            )


if __name__ == "__main__":
    main()
