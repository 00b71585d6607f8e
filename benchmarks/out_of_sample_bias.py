"""How far the plan's violation risk measured in sample is from the truth, against M.

The closed-form problem of ``tests/test_out_of_sample.py``: ``x' = u + w``,
``w ~ N(0, 0.3^2)``, cost ``(x' - 2)^2``, constraint ``x' <= 1`` at level
0.9. For each ``M`` it runs 200 receding solves twice with the same seed:
``evaluation_scenarios=0`` (``h`` measured on the last iteration's
scenarios, the ones the search optimised on) and ``evaluation_scenarios=64``
(fresh ones). The search is the same in both runs (the fresh scenarios come
from a generator of their own) except through the multiplier, which the
reported ``h`` drives. Prints, per ``M``: the mean error of the reported
``h`` against the exact one (with its standard error), and the share of
solves whose plan keeps ``P(violation) <= 0.12`` (the promise, 0.1, plus
0.02).

Run: ``python benchmarks/out_of_sample_bias.py [--solves 200]`` (about a
minute). The docs' table (``docs/guide/risk_matters.rst``) is its output.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy.stats import norm

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the problem lives in the tests

from tests.test_out_of_sample import SPREAD, WALL, _solves, _tail

LEVEL = 0.9


def main() -> None:
    """Print one JSON line per ``M`` and a table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--solves", type=int, default=200)
    arguments = parser.parse_args()
    import tests.test_out_of_sample as problem

    problem.SOLVES = arguments.solves
    rows = []
    for m in (4, 8, 16, 32, 64):
        row: dict[str, float] = {"M": m}
        for name, evaluation in (("in_sample", 0), ("fresh", 64)):
            plans, reported = _solves(m, evaluation, LEVEL)
            error = reported - (plans - WALL + _tail(LEVEL))
            kept = 1.0 - norm.cdf((WALL - plans) / SPREAD) <= 1.0 - LEVEL + 0.02
            row[f"{name}_bias"] = float(error.mean())
            row[f"{name}_se"] = float(error.std() / np.sqrt(error.size))
            row[f"{name}_kept"] = float(kept.mean())
        rows.append(row)
        print(json.dumps(row))
    print()
    print("   M   bias in sample    bias fresh (64)   promise kept: in sample  fresh")
    for r in rows:
        print(
            f"{r['M']:4d}  {r['in_sample_bias']:+.3f} ({r['in_sample_se']:.3f})"
            f"   {r['fresh_bias']:+.3f} ({r['fresh_se']:.3f})"
            f"               {r['in_sample_kept']:.3f}      {r['fresh_kept']:.3f}"
        )


if __name__ == "__main__":
    main()
