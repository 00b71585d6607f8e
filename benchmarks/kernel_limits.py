"""How close the rollout kernels run to this machine's arithmetic limit.

For the pendulum (RK4), the cart-pole (RK4) and the quadcopter (RK4) this
script

1. counts the operations of one time step of the fused kernel by kind (the
   stage program's nodes that the kernel computes inside the time loop:
   hoisted parameter-only nodes, constants and inputs excluded);
2. measures, in this run, the throughput of each kind of operation on lane
   blocks of 8 doubles, compiled with the kernels' own flags (``+ - *``,
   ``min``/``max`` as comparisons, ``/``, ``sqrt``, ``floor``, the kernels'
   inline ``sin`` and ``cos`` (``trig.h``), libmvec's ``exp``): many
   independent chains, so latency is hidden;
3. adds them up (perfect overlap, every operation at its measured
   throughput, no loads, stores or loop overhead): the limit per sample-step
   on one core, and on two cores (half of it);
4. times the real kernel at 4096 x 16 x 100 on two threads and prints its
   ratio to the two-core limit, and the kernel built with one chain per lane
   block instead of ``rs3kit.compile.codegen.CHAINS`` interleaved ones (the
   gain of the interleaving, measured in this run).

Run: ``python benchmarks/kernel_limits.py [--repeat R]``.
"""

from __future__ import annotations

import argparse
import ctypes
import time
from collections import Counter

import casadi as ca
import numpy as np
from rollouts import SYSTEMS as ROLLOUT_SYSTEMS

from rs3kit.compile import codegen, compile_rollout
from rs3kit.compile.build import load_library, vector_math_available
from rs3kit.compile.codegen import TRIG
from rs3kit.compile.graph import rollout_programs

# The RK4 systems of benchmarks/rollouts.py: (model, cost).
SYSTEMS = {name: (model, cost) for name, (model, _, cost) in ROLLOUT_SYSTEMS.items()}

# Operation kinds: the C expression of one operation on x (and a constant c).
KINDS = {
    "add/sub/mul/neg": "x * c + 0.25",  # counted per operation below: an FMA is two
    "min/max": "(x < c ? x : c) * 1.0001",
    "div": "c / (x + 1.5)",
    "sqrt": "sqrt(x + 1.0)",
    "floor": "floor(x * 3.0)",
    "sin": "rs3_lone_sin(x)",  # an angle of which only the sine is used
    "cos": "rs3_lone_cos(x)",
    "sin+cos": "rs3_sin(x) + rs3_cos(x)",  # one angle's pair shares its reduction
    "exp": "exp(-x)",
}
KIND_OF = {
    ca.OP_ADD: "add/sub/mul/neg",
    ca.OP_SUB: "add/sub/mul/neg",
    ca.OP_MUL: "add/sub/mul/neg",
    ca.OP_NEG: "add/sub/mul/neg",
    ca.OP_TWICE: "add/sub/mul/neg",
    ca.OP_SQ: "add/sub/mul/neg",
    ca.OP_FMIN: "min/max",
    ca.OP_FMAX: "min/max",
    ca.OP_DIV: "div",
    ca.OP_INV: "div",
    ca.OP_SQRT: "sqrt",
    ca.OP_FLOOR: "floor",
    ca.OP_SIN: "sin",
    ca.OP_COS: "cos",
    ca.OP_EXP: "exp",
}
CHAINS = 8
LANES = 8


def _probe_source(expression: str, vector: bool) -> str:
    """C source timing ``expression`` on CHAINS independent lane blocks."""
    declarations = ""
    if vector:
        declarations += "#pragma omp declare simd notinbranch\n"
    declarations += "double exp(double) __attribute__((const));\n"
    return f"""#include <math.h>
{declarations}
{TRIG}
double probe(long reps)
{{
    double v[{CHAINS}][{LANES}];
    for (int k = 0; k < {CHAINS}; ++k)
        for (int l = 0; l < {LANES}; ++l) v[k][l] = 0.1 + 0.01 * (k * {LANES} + l);
    const double c = 0.999;
    for (long r = 0; r < reps; ++r)
        for (int k = 0; k < {CHAINS}; ++k) {{
            #pragma omp simd
            for (int l = 0; l < {LANES}; ++l) {{
                const double x = v[k][l];
                v[k][l] = {expression};
            }}
        }}
    double total = 0.0;
    for (int k = 0; k < {CHAINS}; ++k)
        for (int l = 0; l < {LANES}; ++l) total += v[k][l];
    return total;
}}
"""


def operation_costs(repeat: int) -> dict[str, float]:
    """Nanoseconds per element of each kind of operation, on one core."""
    vector = vector_math_available()
    costs = {}
    for kind, expression in KINDS.items():
        library = load_library(_probe_source(expression, vector), strict=False)
        probe = library.probe
        probe.restype = ctypes.c_double
        probe.argtypes = [ctypes.c_long]
        reps = 200_000
        probe(reps // 10)
        best = np.inf
        for _ in range(repeat):
            start = time.perf_counter()
            probe(reps)
            best = min(best, time.perf_counter() - start)
        elements = reps * CHAINS * LANES
        # The arithmetic probe is an FMA: a multiply and an add in one.
        per = 2 if kind == "add/sub/mul/neg" else 1
        costs[kind] = best / elements / per * 1e9
    # The probes of these carry one arithmetic operation besides.
    for kind in ("min/max", "div", "sqrt", "floor", "exp", "sin+cos"):
        costs[kind] = max(costs[kind] - costs["add/sub/mul/neg"], 0.0)
    return costs


def operation_counts(name: str) -> Counter[str]:
    """Operations of one time step of the fused kernel, by kind."""
    model, cost = SYSTEMS[name]
    stage, _ = rollout_programs(model, cost, None)
    hoisted = stage.constant_in_loop((0, 1, 2))
    counts: Counter[str] = Counter()
    angles = {ca.OP_SIN: set(), ca.OP_COS: set()}
    for k, node in enumerate(stage.nodes):
        if hoisted[k] or node.op in (ca.OP_CONST, ca.OP_INPUT):
            continue
        if node.op in angles:
            angles[node.op].add(node.args[0])
            continue
        counts[KIND_OF.get(node.op, "other")] += 1
    # The sine and cosine of one angle share the inline reduction: one pair.
    pairs = angles[ca.OP_SIN] & angles[ca.OP_COS]
    counts["sin+cos"] += len(pairs)
    counts["sin"] += len(angles[ca.OP_SIN] - pairs)
    counts["cos"] += len(angles[ca.OP_COS] - pairs)
    return +counts


def kernel_times(name: str, repeat: int, threads: int = 2) -> dict[int, float]:
    """Nanoseconds per sample-step of the fused kernel at 4096 x 16 x 100.

    By chains per lane block: ``codegen.CHAINS`` and one, timed in turns.
    """
    model, cost = SYSTEMS[name]
    n, m, horizon = 4096, 16, 100
    rollouts = {}
    default = codegen.CHAINS
    try:
        for chains in (default, 1):
            codegen.CHAINS = chains
            rollouts[chains] = compile_rollout(
                model, cost, horizon, backend="c", num_threads=threads
            )
    finally:
        codegen.CHAINS = default
    rng = np.random.default_rng(0)
    x0 = 0.1 * rng.normal(size=(m, model.nx))
    span = np.where(np.isfinite(model.control_upper), model.control_upper, 1.0)
    controls = rng.uniform(-0.5, 0.5, (n, horizon, model.nu)) * span
    if name == "quadcopter":
        controls = np.tile([[9.81 * 1.0, 0.0, 0.0, 0.0]], (n, horizon, 1)) * 0.5
    noise = 0.1 * rng.normal(size=(m, horizon, model.nu))
    best = dict.fromkeys(rollouts, np.inf)
    for rollout in rollouts.values():
        rollout(x0, None, controls, noise)
    for _ in range(repeat):
        for chains, rollout in rollouts.items():
            start = time.perf_counter()
            rollout(x0, None, controls, noise)
            best[chains] = min(best[chains], time.perf_counter() - start)
    return {chains: seconds / (n * m * horizon) * 1e9 for chains, seconds in best.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="timings per figure (best kept)")
    args = parser.parse_args()
    costs = operation_costs(args.repeat)
    print("operation throughput on one core, ns per element (8-lane blocks, this run):")
    for kind, value in costs.items():
        print(f"  {kind:<18}{value:8.3f}")
    print()
    print(
        f"{'system':<12}{'ops per step':>40}{'limit 1 core':>14}{'limit 2 cores':>15}"
        f"{'kernel 2 thr':>14}{'kernel/limit':>14}{'1 chain':>11}{'gain':>7}"
    )
    for name in SYSTEMS:
        counts = operation_counts(name)
        unknown = counts.pop("other", 0)
        limit = sum(costs[kind] * count for kind, count in counts.items())
        times = kernel_times(name, args.repeat)
        measured, single = times[codegen.CHAINS], times[1]
        summary = ", ".join(f"{count} {kind.split('/')[0]}" for kind, count in counts.most_common())
        if unknown:
            summary += f", {unknown} other (not counted)"
        print(
            f"{name:<12}{summary:>40}{limit:12.2f} ns{limit / 2:13.2f} ns"
            f"{measured:12.2f} ns{measured / (limit / 2):13.2f}x"
            f"{single:8.2f} ns{single / measured:6.2f}x"
        )
    print("(ns per sample-step at 4096 x 16 x 100, float64; the limit assumes perfect overlap)")


if __name__ == "__main__":
    main()
