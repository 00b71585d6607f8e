"""The torch backend against the C kernel: rollouts at N x M = 1024 .. 10^6, T = 100, and the MPC step.

For the RK4 cart-pole (the model of ``benchmarks/mppi_generic.py``), an
open-loop plan, shared Gaussian noise and M = 8 scenarios, measured side by
side in this run:

1. one batch of N x M rollouts of T = 100 steps: the C kernel (float64 and
   float32, all cores) against the torch backend on ``--device`` (float32 and
   float64; eager, ``torch_compile="step"``, on CUDA ``"graph"`` and, with
   ``--rollout-compile``, ``"rollout"``, which takes minutes to compile), the
   torch inputs already on the device (``TorchRollout.run`` and a
   synchronise: what an iteration pays);
2. one whole search iteration (candidates, noise, rollouts, CVaR, weights):
   ``KernelIteration`` against ``TorchIteration`` (the distribution's box in,
   candidates, risks and weights out), float32, ``--compile``'s mode;
3. a warm MPC step of ``RS3Controller.act`` (4 iterations) with
   ``RS3Config(backend="c")`` and ``backend="torch"`` at N x M = 8192 and 65536.

Printed: milliseconds, ns per sample-step, the speed-up over the C kernel
(float64 and float32), the verdict on the issue's targets (30x the C kernel
at N x M = 65536, float32, and MPPI-Generic's 0.24 ns per sample-step on an
RTX 4090) and, on CUDA, the peak device memory per size. ``--out DIR``
writes ``gpu.json`` and ``gpu.png`` (ns per sample-step against N x M).

Run: ``python benchmarks/gpu.py [--device cuda] [--max-size 1000000] [--out DIR]``;
on the GPU machine ``benchmarks/gpu_device.sh`` runs it with the GPU tests.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from rs3kit import CVaR, Exponential, RS3Config, RS3Controller, TruncatedGaussian
from rs3kit.compile import compile_rollout, kernel_iteration
from rs3kit.costs import QuadraticCost
from rs3kit.policies import OpenLoopPolicy
from rs3kit.scenarios import ControlNoise
from rs3kit.systems import CartPole

HORIZON, SCENARIOS = 100, 8
SIZES = (1024, 8192, 65536, 262144, 1_000_000)
MPPI_GENERIC_NS = 0.24  # RTX 4090, 16384 samples, 100 steps (its benchmark page)
MODEL = CartPole(integrator="rk4")
COST = QuadraticCost([0.01, 0.1, 1.0, 0.1], [0.001], [0.0] * 4, angles=(2,))
STATE = np.array([0.0, 0.0, -np.pi, 0.0])


def synchronise(device: torch.device) -> None:
    """Wait for the device (CUDA kernels run asynchronously)."""
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def best(function: Callable[[], object], repeat: int, device: torch.device | None = None) -> float:
    """The shortest of ``repeat`` timed calls after one warm-up, in seconds."""
    function()
    if device is not None:
        synchronise(device)
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        if device is not None:
            synchronise(device)
        times.append(time.perf_counter() - start)
    return min(times)


def distribution(dim: int) -> TruncatedGaussian:
    """The search's initial distribution over the plan."""
    return TruncatedGaussian(
        np.zeros(dim), np.full(dim, 9.0), np.full(dim, -15.0), np.full(dim, 15.0)
    )


def torch_settings(args: argparse.Namespace, device: torch.device) -> dict:
    """The torch backend of parts 2 and 3: float32, ``--compile``'s mode."""
    return {
        "backend": "torch",
        "device": str(device),
        "dtype": "float32",
        "torch_compile": args.compile,
    }


def rollouts(args: argparse.Namespace, device: torch.device) -> list[dict]:
    """Part 1: one batch of rollouts per size and backend."""
    rng = np.random.default_rng(0)
    c_kernels = {
        dtype: compile_rollout(MODEL, COST, HORIZON, backend="c", dtype=dtype)
        for dtype in ("float64", "float32")
    }
    modes = ["none", "step"] + (["graph"] if device.type == "cuda" else [])
    modes += ["rollout"] if args.rollout_compile else []
    torch_rollouts = {
        (dtype, mode): compile_rollout(
            MODEL,
            COST,
            HORIZON,
            backend="torch",
            device=str(device),
            dtype=dtype,
            torch_compile=mode,
        )
        for dtype in ("float32", "float64")
        for mode in modes
    }
    rows = []
    for size in (s for s in SIZES if s <= args.max_size):
        n = size // SCENARIOS
        controls = np.clip(3.0 * rng.standard_normal((n, HORIZON, 1)), -15, 15)
        x0 = STATE + 0.05 * rng.standard_normal((SCENARIOS, 4))
        noise = rng.standard_normal((SCENARIOS, HORIZON, 1))
        steps = size * HORIZON
        repeat = max(2, min(args.repeat, int(2e8 // steps)))
        row: dict = {"size": size, "N": n, "M": SCENARIOS}
        reference = c_kernels["float64"](x0, None, controls, noise)
        for dtype, kernel in c_kernels.items():
            row[f"c {dtype}"] = best(lambda k=kernel: k(x0, None, controls, noise), repeat)
        for (dtype, mode), rollout in torch_rollouts.items():
            inputs = [
                rollout.tensor(a)
                for a in (
                    x0,
                    rollout.dynamics.nominal_parameters[None].repeat(SCENARIOS, 0),
                    controls,
                    noise,
                )
            ]
            if device.type == "cuda":
                torch.cuda.reset_peak_memory_stats(device)
            start = time.perf_counter()
            costs = rollout.run(*inputs)[0]
            synchronise(device)
            first = time.perf_counter() - start
            error = np.max(np.abs(costs.double().cpu().numpy() - reference) / np.abs(reference))
            seconds = best(lambda r=rollout, i=inputs: r.run(*i), repeat, device)
            key = f"torch {dtype} {mode}"
            row[key] = seconds
            row[key + " first call"] = first
            row[key + " max rel error"] = float(error)
            if device.type == "cuda":
                row[key + " peak MiB"] = torch.cuda.max_memory_allocated(device) / 2**20
        rows.append(row)
        line = f"N x M = {size:>8}:  C f64 {row['c float64'] * 1e3:9.2f} ms  C f32 {row['c float32'] * 1e3:9.2f} ms"
        for dtype, mode in torch_rollouts:
            seconds = row[f"torch {dtype} {mode}"]
            line += (
                f"\n    torch {dtype} {mode:<8}{seconds * 1e3:9.2f} ms {seconds / steps * 1e9:7.3f} ns"
                f"  x{row['c float64'] / seconds:7.2f} vs C f64  x{row['c float32'] / seconds:7.2f}"
                f" vs C f32  (first call {row[f'torch {dtype} {mode} first call']:.1f} s,"
                f" rel. error {row[f'torch {dtype} {mode} max rel error']:.1e})"
            )
        print(line, flush=True)
    return rows


def iterations(args: argparse.Namespace, device: torch.device) -> list[dict]:
    """Part 2: one whole search iteration, in the C kernel and on the torch device."""
    rows = []
    params = np.tile(MODEL.nominal_parameters, (SCENARIOS, 1))
    x0 = STATE + 0.05 * np.random.default_rng(1).standard_normal((SCENARIOS, 4))
    search = distribution(HORIZON)
    for size in (s for s in SIZES if s <= min(args.max_size, 262144)):
        n = size // SCENARIOS
        row: dict = {"size": size}
        for name, settings in (
            ("c", {"backend": "c"}),
            ("torch float32", torch_settings(args, device)),
        ):
            rollout = compile_rollout(MODEL, COST, HORIZON, **settings)
            iteration = kernel_iteration(
                rollout,
                search,
                CVaR(0.9),
                np.array([1.0]),
                per_candidate=False,
                shape=Exponential(1.0),
            )
            rng = np.random.default_rng(2)
            row[name] = best(
                lambda it=iteration, r=rng: it(
                    search, n, x0, params, None, include_mean=True, rng=r
                ),
                max(2, min(args.repeat, int(2e8 // (size * HORIZON)))),
            )
        rows.append(row)
        print(
            f"iteration N x M = {size:>7}: C {row['c'] * 1e3:8.2f} ms   torch {row['torch float32'] * 1e3:8.2f} ms"
            f"   x{row['c'] / row['torch float32']:6.2f}",
            flush=True,
        )
    return rows


def mpc_steps(args: argparse.Namespace, device: torch.device) -> list[dict]:
    """Part 3: warm control steps of the controller, C against torch."""
    rows = []
    for size in (8192, 65536):
        if size > args.max_size:
            continue
        row: dict = {"size": size}
        for name, settings in (
            ("c", {"backend": "c"}),
            ("torch float32", torch_settings(args, device)),
        ):
            controller = RS3Controller(
                MODEL,
                COST,
                OpenLoopPolicy(4, 1, HORIZON),
                distribution(HORIZON),
                Exponential(1.0),
                CVaR(0.9),
                ControlNoise(std=[1.0], params=MODEL.nominal_parameters),
                RS3Config(
                    n_samples=size // SCENARIOS,
                    n_scenarios=SCENARIOS,
                    n_iterations=4,
                    first_iterations=4,
                    **settings,
                ),
            )
            controller.act(STATE)
            row[name] = best(lambda c=controller: c.act(STATE), max(2, args.repeat // 2))
        rows.append(row)
        print(
            f"MPC step (K = 4) N x M = {size:>6}: C {row['c'] * 1e3:8.1f} ms   "
            f"torch {row['torch float32'] * 1e3:8.1f} ms   x{row['c'] / row['torch float32']:6.2f}",
            flush=True,
        )
    return rows


def verdict(rows: list[dict]) -> dict:
    """The issue's targets at N x M = 65536, float32."""
    row = next((r for r in rows if r["size"] == 65536), None)
    if row is None:
        return {}
    keys = [k for k in row if k.startswith("torch float32") and k.count(" ") == 2]
    fastest = min(keys, key=lambda k: row[k])
    seconds = row[fastest]
    ns = seconds / (65536 * HORIZON) * 1e9
    result = {
        "fastest": fastest,
        "speed-up over C float64": row["c float64"] / seconds,
        "speed-up over C float32": row["c float32"] / seconds,
        "ns per sample-step": ns,
    }
    print(
        f"target at N x M = 65536, T = 100, float32 ({fastest}): "
        f"x{result['speed-up over C float64']:.1f} over the C kernel (float64; x"
        f"{result['speed-up over C float32']:.1f} over its float32) [target >= 30]; "
        f"{ns:.3f} ns per sample-step [target < {MPPI_GENERIC_NS}]"
    )
    return result


def figure(rows: list[dict], path: Path, device: str) -> None:
    """ns per sample-step against N x M, one line per backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [k for k in rows[0] if k.startswith(("c ", "torch ")) and k.count(" ") <= 2]
    fig, ax = plt.subplots(figsize=(7, 4.2))
    sizes = [r["size"] for r in rows]
    for key in keys:
        ns = [r[key] / (r["size"] * HORIZON) * 1e9 for r in rows]
        label = key.replace("torch", f"torch {device}")
        if key.startswith("c "):
            label = f"C kernel, {os.cpu_count()} cores, {key[2:]}"
        ax.loglog(sizes, ns, marker="o", label=label)
    ax.axhline(MPPI_GENERIC_NS, color="k", ls=":", lw=1, label="MPPI-Generic, RTX 4090")
    ax.set_xlabel("N x M (rollouts per batch)")
    ax.set_ylabel("ns per sample-step")
    ax.set_title(f"RK4 cart-pole, T = {HORIZON}: the C kernel and the torch backend")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--max-size", type=int, default=1_000_000, help="largest N x M")
    parser.add_argument("--repeat", type=int, default=5, help="timed calls per figure")
    parser.add_argument(
        "--rollout-compile",
        action="store_true",
        help="also torch_compile='rollout' (slow to build)",
    )
    parser.add_argument(
        "--compile",
        default=None,
        choices=("none", "step", "rollout", "graph"),
        help="torch_compile of parts 2 and 3 (default: graph on CUDA, step on a CPU)",
    )
    parser.add_argument("--skip-mpc", action="store_true", help="no part 3")
    parser.add_argument("--out", type=Path, help="write gpu.json and gpu.png here")
    args = parser.parse_args()
    device = torch.device(args.device)
    if args.compile is None:
        args.compile = "graph" if device.type == "cuda" else "step"
    name = torch.cuda.get_device_name(device) if device.type == "cuda" else platform.processor()
    print(
        f"device {device} ({name}), torch {torch.__version__}, {os.cpu_count()} CPU cores for "
        f"the C kernel; RK4 cart-pole, T = {HORIZON}, M = {SCENARIOS}",
        flush=True,
    )
    report = {"device": str(device), "name": name, "torch": torch.__version__}
    report["rollouts"] = rows = rollouts(args, device)
    report["verdict"] = verdict(rows)
    report["iterations"] = iterations(args, device)
    if not args.skip_mpc:
        report["mpc"] = mpc_steps(args, device)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "gpu.json").write_text(json.dumps(report, indent=1))
        figure(rows, args.out / "gpu.png", str(device))
        print(f"wrote {args.out / 'gpu.json'} and {args.out / 'gpu.png'}")


if __name__ == "__main__":
    main()
