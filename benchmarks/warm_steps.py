"""The warm step of every cell of a settings file, against its real-time budget.

A warm step is a solve after the first; the budget is the model's time step
(50 ms for the pendulum, 20 ms for the cart-pole). Each cell is timed on one
thread (``RS3KIT_NUM_THREADS=1``, as ``rs3kit tune`` measures) with
:func:`rs3kit.experiments.measure_warm_step` (median of 12 warm solves from
the start state), best of three rounds, all cells in one run.

Run: ``python benchmarks/warm_steps.py [SETTINGS]`` (default ``tuned``).
"""

from __future__ import annotations

import os
import sys

os.environ["RS3KIT_NUM_THREADS"] = "1"

from rs3kit.experiments import budget_ms, load_settings, measure_warm_step


def main() -> None:
    """Print one line per cell: warm step, budget, their ratio."""
    settings = load_settings(sys.argv[1] if len(sys.argv) > 1 else "tuned")
    print(f"settings {settings.name} ({settings.noise_model} noise), one thread, best of 3")
    print(f"{'cell':<30}{'warm step ms':>14}{'budget ms':>11}{'of budget':>11}")
    for cell in settings.cells:
        setup = cell.setup(noise_model=settings.noise_model)
        milliseconds = min(measure_warm_step(setup, solves=12) for _ in range(3))
        budget = budget_ms(cell.system)
        name = f"{cell.system} {cell.noise:g} {cell.policy}"
        print(f"{name:<30}{milliseconds:14.2f}{budget:11.0f}{milliseconds / budget:11.0%}")


if __name__ == "__main__":
    main()
