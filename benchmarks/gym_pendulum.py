"""RS3 against pytorch_mppi on gymnasium's ``Pendulum-v1``, the same seeds, side by side.

Both controllers run on the real environment (``gymnasium.make("Pendulum-v1")``,
random starts from ``reset(seed=s)``, 200 steps) and plan on its true
equations: rs3kit with :func:`rs3kit.experiments.pendulum_v1_controller`
(``Pendulum.gym()``, N = 256, horizon 20, 4 iterations per step), pytorch_mppi
(0.9, ``pip install 'rs3kit[bench]'``) with the settings of its own
``tests/pendulum.py`` (100 samples, horizon 15, noise sigma 10, lambda 1,
torque clamped to [-2, 2]) and once at rs3kit's budget (256 samples, horizon
20, the same noise). pytorch_mppi draws from torch's global generator,
seeded per episode.

Run: ``python benchmarks/gym_pendulum.py [EPISODES]`` (default 20, seeds 0 and up).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from rs3kit.experiments import run_pendulum_v1


def pytorch_mppi_returns(
    episodes: int, *, samples: int, horizon: int
) -> tuple[np.ndarray, float] | None:
    """Returns of pytorch_mppi on the same seeds, and its ms per step (None if missing)."""
    try:
        import gymnasium
        import torch
        from pytorch_mppi import MPPI
    except ImportError:
        return None

    def dynamics(state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        theta, speed = state[:, 0:1], state[:, 1:2]
        u = torch.clamp(action, -2.0, 2.0)
        speed = speed + (3 * 10.0 / 2 * torch.sin(theta) + 3.0 * u) * 0.05
        speed = torch.clamp(speed, -8.0, 8.0)
        return torch.cat((theta + speed * 0.05, speed), dim=1)

    def running_cost(state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        theta = (state[:, 0] + math.pi) % (2 * math.pi) - math.pi
        return theta**2 + 0.1 * state[:, 1] ** 2 + 0.001 * action[:, 0] ** 2

    env = gymnasium.make("Pendulum-v1")
    returns, steps, wall = [], 0, 0.0
    for seed in range(episodes):
        torch.manual_seed(seed)
        controller = MPPI(
            dynamics,
            running_cost,
            2,
            torch.tensor([[10.0]], dtype=torch.double),
            num_samples=samples,
            horizon=horizon,
            lambda_=1.0,
            u_min=torch.tensor([-2.0], dtype=torch.double),
            u_max=torch.tensor([2.0], dtype=torch.double),
        )
        env.reset(seed=seed)
        total = 0.0
        for _ in range(200):
            state = torch.tensor(env.unwrapped.state, dtype=torch.double)
            start = time.perf_counter()
            action = controller.command(state).cpu().numpy()
            wall += time.perf_counter() - start
            steps += 1
            _, reward, _, truncated, _ = env.step(action.astype(np.float32))
            total += float(reward)
            if truncated:
                break
        returns.append(total)
    return np.array(returns), 1e3 * wall / steps


def main() -> None:
    """Print each controller's mean return, step time and paired difference to rs3kit's."""
    episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    if episodes < 2:
        sys.exit("give at least 2 episodes (the standard errors need them)")
    print(f"Pendulum-v1, {episodes} episodes of 200 steps, seeds 0-{episodes - 1}")
    print(
        f"{'controller':<46}{'mean return':>12}{'s.e.':>7}{'ms/step':>9}"
        f"{'rs3kit minus it (paired s.e.)':>32}"
    )
    rs3 = run_pendulum_v1(episodes=episodes, seed=0)

    def show(name: str, returns: np.ndarray, ms: float) -> None:
        spread = returns.std(ddof=1) if returns.size > 1 else np.nan
        error = spread / np.sqrt(returns.size)
        difference = rs3.returns - returns
        paired = difference.std(ddof=1) / np.sqrt(returns.size) if returns.size > 1 else np.nan
        shown = f"{difference.mean():+.1f} ({paired:.1f})" if difference.any() else "-"
        print(f"{name:<46}{returns.mean():12.1f}{error:7.1f}{ms:9.2f}{shown:>32}")

    show("rs3kit RS3 (N 256, T 20, K 4)", rs3.returns, rs3.ms_per_step)
    for samples, horizon, label in ((100, 15, "its example's"), (256, 20, "rs3kit's budget")):
        other = pytorch_mppi_returns(episodes, samples=samples, horizon=horizon)
        if other is None:
            print("pytorch_mppi: not installed (pip install 'rs3kit[bench]')")
            return
        show(f"pytorch_mppi (N {samples}, T {horizon}, {label})", *other)


if __name__ == "__main__":
    main()
