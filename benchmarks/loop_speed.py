"""What each kind of component costs a rollout: the guide's speed table (docs/guide/loop.rst).

For one rollout of :class:`~rs3kit.systems.Pendulum` with
``QuadraticCost([3.0, 0.01], [0.01], [0, 0], angles=(0,))`` at ``N x M x T =
256 x 8 x 10`` (the Table 1 pendulum budget) it times, side by side in this
run (the fastest of ``--repeat`` rounds of 20 calls, each call timed on its
own, the rows interleaved within each round so that the machine's drift
hits all alike):

- the fused kernel with the built-in open-loop policy (``CompiledRollout``)
  with the threads its work-size rule picks, and with one and two threads
  forced;
- the fused kernel with a policy and a cost that define only their
  symbolic terms (what a user writes);
- the stepped rollout (``SteppedRollout``): the symbolic model through its
  compiled step; the same with a numpy open-loop ``Policy``; a numpy
  ``Dynamics`` of the same equations with the numpy policy; a
  ``SymbolicPolicy`` with only ``symbolic_control``; a ``SymbolicCost`` with
  only the symbolic terms (the last two evaluated through CasADi);

and checks that every row's costs agree with the first row's (relative
difference at most 1e-9). It also times what the guide's interface table
quotes per iteration (truncated-normal sampling, the search update, the
exponential shape, CVaR) and the fastest of ``--steps`` warm control steps
of ``RS3Controller`` (``K = 4``), fused and stepped (numpy model and
policy).

``--json PATH`` writes the figures with the machine (CPU, cores, load
average, date); ``python -m rs3kit.experiments.doc_tables render`` turns
``docs/guide/data/loop_speed.json`` into the guide's table and figures.

Run: ``python benchmarks/loop_speed.py [--repeat R] [--json PATH]``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from rs3kit import CVaR, Exponential, RS3Controller, TruncatedGaussian, search_step
from rs3kit.compile import compile_rollout
from rs3kit.compile.rollout import _threads
from rs3kit.costs import QuadraticCost, SymbolicCost
from rs3kit.dynamics import Dynamics
from rs3kit.experiments import make_controller, pendulum_setup
from rs3kit.experiments.doc_tables import SCHEMA, machine_description
from rs3kit.policies import OpenLoopPolicy, Policy, SymbolicPolicy
from rs3kit.scenarios import ControlNoise
from rs3kit.systems import Pendulum

N, M, T = 256, 8, 10
CALLS = 20


class NumpyPendulum(Dynamics):
    """The pendulum's semi-implicit Euler step written in numpy."""

    def __init__(self, symbolic: Pendulum) -> None:
        super().__init__(
            state_names=symbolic.state_names,
            control_names=symbolic.control_names,
            parameters=dict(
                zip(symbolic.parameter_names, symbolic.nominal_parameters, strict=True)
            ),
            dt=symbolic.dt,
            control_lower=symbolic.control_lower,
            control_upper=symbolic.control_upper,
        )

    def _step(self, x, u, p):
        g, m, length = p[:, 0], p[:, 1], p[:, 2]
        rate = 3 * g / (2 * length) * np.sin(x[:, 0]) + 3.0 / (m * length**2) * u[:, 0]
        speed = x[:, 1] + self.dt * rate
        return np.stack([x[:, 0] + self.dt * speed, speed], axis=1)


class NumpyOpenLoop(Policy):
    """An open-loop plan as a numeric policy: the control is the step's block."""

    @property
    def parameter_shape(self):
        return (self.horizon, self.nu)

    @property
    def time_indexed(self):
        return True

    def act_batch(self, x, eta_t):
        return np.broadcast_to(eta_t[:, None, :], (*x.shape[:2], self.nu)).copy()


class OnlySymbolicPolicy(SymbolicPolicy):
    """An open-loop law that defines only ``symbolic_control`` (no numpy ``act_batch``)."""

    parameter_shape = property(lambda self: (self.horizon, self.nu))
    time_indexed = property(lambda self: True)

    def symbolic_control(self, x, eta_t):
        return eta_t


class OnlySymbolicCost(SymbolicCost):
    """The quadratic cost's symbolic terms, without its numpy overrides."""

    def __init__(self, inner: QuadraticCost) -> None:
        super().__init__()
        self.inner = inner

    def symbolic_running(self, x, u):
        return self.inner.symbolic_running(x, u)

    def symbolic_terminal(self, x):
        return self.inner.symbolic_terminal(x)


def _fastest_call(function: Callable[[], object], calls: int = CALLS) -> float:
    """The fastest of ``calls`` calls, each timed on its own.

    On a machine that other jobs share, a window of many calls is mostly
    interrupted; a single call of a few milliseconds mostly is not, so the
    fastest call is the time of the computation itself.
    """
    fastest = np.inf
    for _ in range(calls):
        start = time.perf_counter()
        function()
        fastest = min(fastest, time.perf_counter() - start)
    return fastest


def _best_interleaved(functions: dict[str, Callable[[], object]], repeat: int) -> dict[str, float]:
    best = dict.fromkeys(functions, np.inf)
    for _ in range(repeat):
        for key, function in functions.items():
            best[key] = min(best[key], _fastest_call(function))
    return best


def _rollout_rows(repeat: int) -> tuple[list[dict[str, object]], float, dict[str, int]]:
    model = Pendulum()
    cost = QuadraticCost([3.0, 0.01], [0.01], [0, 0], angles=(0,))
    rng = np.random.default_rng(0)
    x0 = np.column_stack([rng.uniform(-np.pi, np.pi, M), rng.normal(size=M)])
    params = np.tile(model.nominal_parameters, (M, 1))
    controls = rng.uniform(-10.0, 10.0, size=(N, T, 1))
    noise = rng.normal(size=(M, T, 1))
    open_loop = OpenLoopPolicy(model.nx, model.nu, T)
    built = {
        "fused": (
            "fused kernel, ``OpenLoopPolicy`` (``CompiledRollout``, the threads its work "
            "picks: {threads})",
            compile_rollout(model, cost, T, policy=open_loop),
        ),
        "fused_1thread": ("the same, ``num_threads=1``", None),
        "fused_2threads": ("the same, ``num_threads=2``", None),
        "fused_user": (
            "fused, a ``SymbolicPolicy`` and a ``SymbolicCost`` with only their symbolic terms",
            compile_rollout(
                model, OnlySymbolicCost(cost), T, policy=OnlySymbolicPolicy(model.nx, model.nu, T)
            ),
        ),
        "stepped_symbolic": (
            "stepped, symbolic model (``compile_rollout(..., stepped=True)``)",
            compile_rollout(model, cost, T, policy=open_loop, stepped=True),
        ),
        "stepped_numpy_policy": (
            "stepped, symbolic model, a numpy open-loop ``Policy``",
            compile_rollout(model, cost, T, policy=NumpyOpenLoop(model.nx, model.nu, T)),
        ),
        "stepped_numpy_model": (
            "stepped, a numpy ``Dynamics`` of the same equations, numpy policy",
            compile_rollout(
                NumpyPendulum(model), cost, T, policy=NumpyOpenLoop(model.nx, model.nu, T)
            ),
        ),
        "stepped_symbolic_policy": (
            "stepped, a ``SymbolicPolicy`` with only ``symbolic_control``",
            compile_rollout(
                model, cost, T, policy=OnlySymbolicPolicy(model.nx, model.nu, T), stepped=True
            ),
        ),
        "stepped_symbolic_cost": (
            "stepped, a ``SymbolicCost`` with only the symbolic terms",
            compile_rollout(model, OnlySymbolicCost(cost), T, policy=open_loop, stepped=True),
        ),
    }
    fused = built["fused"][1]
    built["fused_1thread"] = (
        built["fused_1thread"][0],
        compile_rollout(model, cost, T, policy=open_loop, num_threads=1),
    )
    built["fused_2threads"] = (
        built["fused_2threads"][0],
        compile_rollout(model, cost, T, policy=open_loop, num_threads=2),
    )
    threads = {"fused": _threads(N * M * T * fused.instructions, None)}
    reference = fused(x0, params, controls, noise)
    difference = 0.0
    for _, rollout in built.values():
        costs = rollout(x0, params, controls, noise)
        difference = max(difference, float(np.max(np.abs(costs - reference) / np.abs(reference))))
    calls = {
        key: (lambda r=rollout: r(x0, params, controls, noise))
        for key, (_, rollout) in built.items()
    }
    for function in calls.values():  # warm: CasADi maps, first kernel calls
        function()
    times = _best_interleaved(calls, repeat)
    rows = [
        {"key": key, "label": label.format(threads=threads["fused"]), "ms": 1e3 * times[key]}
        for key, (label, _) in built.items()
    ]
    return rows, difference, threads


def _iteration_parts(repeat: int) -> list[dict[str, object]]:
    rng = np.random.default_rng(1)
    dim = T
    distribution = TruncatedGaussian(
        np.zeros(dim), np.full(dim, 4.0), np.full(dim, -10.0), np.full(dim, 10.0)
    )
    eta = distribution.sample(N, rng=rng)
    costs = rng.lognormal(size=(N, M))
    risk = CVaR(0.9)(costs)
    shape = Exponential(1.0)
    parts = {
        "sample": ("drawing 256 x 10 truncated normals", lambda: distribution.sample(N, rng=rng)),
        "update": (
            "the search update (shape, gradient, natural-gradient step)",
            lambda: search_step(distribution, eta, risk, shape, 1.0),
        ),
        "shape": ("Exponential on 256 risks", lambda: shape(risk)),
        "cvar": ("CVaR(0.9) on (256, 8)", lambda: CVaR(0.9)(costs)),
    }
    times = _best_interleaved({k: f for k, (_, f) in parts.items()}, repeat)
    return [{"key": k, "label": label, "ms": 1e3 * times[k]} for k, (label, _) in parts.items()]


def _control_steps(steps: int) -> list[dict[str, object]]:
    setup = pendulum_setup(1.0, settings="hand")
    fused = make_controller(setup)
    model = NumpyPendulum(Pendulum())
    stepped = RS3Controller(
        model,
        setup.cost(),
        NumpyOpenLoop(model.nx, model.nu, setup.horizon),
        TruncatedGaussian(
            np.zeros(setup.horizon),
            np.full(setup.horizon, setup.sampling_variance),
            np.tile(model.control_lower, setup.horizon),
            np.tile(model.control_upper, setup.horizon),
        ),
        Exponential(setup.kappa),
        CVaR(setup.gamma),
        ControlNoise(
            std=np.full(model.nu, setup.noise),
            params=model.nominal_parameters,
            noise_model=setup.noise_model,
        ),
        setup.controller,
    )
    state = np.array([-np.pi, 0.0])
    controllers = {"step_fused": fused, "step_stepped": stepped}
    for controller in controllers.values():
        controller.reset(seed=0)
        controller.act(state)  # the cold first solve
    calls = {key: (lambda c=c: c.act(state)) for key, c in controllers.items()}
    fastest = _best_interleaved(calls, max(1, steps // CALLS))
    labels = {
        "step_fused": "a warm RS3Controller step (K = 4), fused",
        "step_stepped": "the same, stepped: numpy model and policy",
    }
    return [{"key": k, "label": labels[k], "ms": 1e3 * fastest[k]} for k in controllers]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15, help="rounds (best of)")
    parser.add_argument("--steps", type=int, default=200, help="warm control steps timed")
    parser.add_argument("--json", type=Path, default=None, help="write the figures here")
    args = parser.parse_args()
    before = machine_description()
    rows, difference, threads = _rollout_rows(args.repeat)
    parts = _iteration_parts(args.repeat)
    steps = _control_steps(args.steps)
    after = machine_description()
    reference = rows[0]["ms"]
    print(f"one rollout, N x M x T = {N} x {M} x {T} (fastest of {args.repeat} x {CALLS} calls)")
    for row in rows:
        print(f"{row['label']:<95}{row['ms']:9.3f} ms {row['ms'] / reference:6.1f}x")
    print(f"largest relative difference of the costs from the first row: {difference:.1e}")
    for row in parts + steps:
        print(f"{row['label']:<95}{row['ms']:9.3f} ms")
    print(f"load average before {before['load']}, after {after['load']}")
    if args.json is not None:
        machine = dict(before)
        machine["load_after"] = after["load"]
        document = {
            "schema": SCHEMA,
            "benchmark": "python benchmarks/loop_speed.py"
            + (f" --repeat {args.repeat}" if args.repeat != 15 else ""),
            "machine": machine,
            "sizes": {"N": N, "M": M, "T": T},
            "timing": f"the fastest of {args.repeat} rounds of {CALLS} calls, each timed alone; "
            f"control steps: the fastest of {args.steps} warm steps, timed alone",
            "rows": rows,
            "extras": parts + steps,
            "threads": threads,
            "max_cost_difference": difference,
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(document, indent=1) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
