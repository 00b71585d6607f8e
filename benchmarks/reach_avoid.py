"""A new user's reach-avoid problem, written as a user would: numpy model, numpy cost.

A point mass (a double integrator in the plane, ``dt = 0.1``, accelerations
within ``[-3, 3]``) must go from the origin to ``(4, 0)`` past a disc of radius
0.5 centred at ``(2, 0.1)``, under additive acceleration noise of standard
deviation 1.5 (the plant's and the scenarios'). The cost is a quadratic
distance to the goal plus a soft penalty ``200 g^2`` on the depth ``g`` inside
the disc, which is also declared as the cost's one constraint. Neither the
model nor the cost is a built-in: the controller runs them through the
stepped rollout, and linearises the model by central differences.

It compares, on the same seeded episodes (plant noise and controller seeds
alike), controllers that differ in the risk measure only (``Expectation``,
``CVaR(0.9)``, ``CVaR(0.9)`` with a ``RiskConstraint`` at level 0.9), each
with open-loop or closed-loop scenario prediction (``AncillaryLQR``), at
``N x M = 128 x 32``, ``K = 4``, ``T = 15``. Prints per controller the mean
episode cost, the CVaR(0.9) of the episode costs and the collisions, and the
paired 90 % bootstrap intervals of the differences against Expectation.

Run: ``python benchmarks/reach_avoid.py [--episodes 40] [--seed 7000]
[--only NAME ...]`` (about 5 s per episode and controller on one core).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from rs3kit import CVaR, Expectation, Exponential, OpenLoopPolicy, RS3Config, RS3Controller
from rs3kit.costs.base import Cost
from rs3kit.dynamics import Dynamics
from rs3kit.experiments.sweep import bootstrap_interval
from rs3kit.feedback import AncillaryLQR
from rs3kit.risk import RiskConstraint
from rs3kit.sampling import TruncatedGaussian
from rs3kit.scenarios import ControlNoise
from rs3kit.sim import episode_streams, simulate

DT, NOISE, STEPS, HORIZON = 0.1, 1.5, 60, 15
GOAL = np.array([4.0, 0.0])
DISC = (2.0, 0.1, 0.5)  # centre x, centre y, radius


class PointMass(Dynamics):
    """``p' = p + dt v'``, ``v' = v + dt a``: positions and velocities in the plane."""

    def __init__(self) -> None:
        super().__init__(
            state_names=("px", "py", "vx", "vy"),
            control_names=("ax", "ay"),
            parameters={},
            dt=DT,
            control_lower=[-3.0, -3.0],
            control_upper=[3.0, 3.0],
        )

    def _step(self, x: np.ndarray, u: np.ndarray, params: np.ndarray) -> np.ndarray:
        v = x[:, 2:] + DT * u
        return np.concatenate([x[:, :2] + DT * v, v], axis=1)


class ReachAvoid(Cost):
    """Distance to the goal, a soft penalty inside the disc, the disc as a constraint."""

    nx, nu, n_constraints = 4, 2, 1

    def depth(self, x: np.ndarray) -> np.ndarray:
        """How far inside the disc each state is ``(B,)`` (negative: outside)."""
        return DISC[2] - np.hypot(x[:, 0] - DISC[0], x[:, 1] - DISC[1])

    def _running(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        distance = ((x[:, :2] - GOAL) ** 2).sum(axis=1)
        effort = 0.1 * (x[:, 2:] ** 2).sum(axis=1) + 0.01 * (u**2).sum(axis=1)
        return distance + effort + 200.0 * np.maximum(self.depth(x), 0.0) ** 2

    def _terminal(self, x: np.ndarray) -> np.ndarray:
        return 10.0 * ((x[:, :2] - GOAL) ** 2).sum(axis=1) + (x[:, 2:] ** 2).sum(axis=1)

    def _constraints(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self.depth(x)[:, None]


CONTROLLERS = {
    "Expectation": (Expectation, None),
    "CVaR": (lambda: CVaR(0.9), None),
    "CVaR+C": (lambda: CVaR(0.9), 0.9),
}


def controller(name: str, *, tube: bool) -> RS3Controller:
    """One of the compared controllers (the risk measure, a constraint, the prediction)."""
    risk, level = CONTROLLERS[name]
    model = PointMass()
    lower, upper = np.tile(model.control_lower, HORIZON), np.tile(model.control_upper, HORIZON)
    feedback = None
    if tube:  # the cost is numeric: the LQR's weights are given
        feedback = AncillaryLQR([1.0, 1.0, 0.1, 0.1], [0.01, 0.01], [10.0, 10.0, 1.0, 1.0])
    return RS3Controller(
        model,
        ReachAvoid(),
        OpenLoopPolicy(4, 2, HORIZON),
        TruncatedGaussian(np.zeros(2 * HORIZON), np.full(2 * HORIZON, 4.0), lower, upper),
        Exponential(1.0),
        risk(),
        ControlNoise([NOISE, NOISE], np.zeros(0)),
        RS3Config(n_samples=128, n_scenarios=32, n_iterations=4, first_iterations=30),
        constraint=None if level is None else RiskConstraint(level=level, penalty=1e3),
        feedback=feedback,
    )


def run(name: str, *, tube: bool, episodes: int, seed: int) -> dict[str, object]:
    """Seeded episodes of one controller: costs and collisions."""
    chosen = controller(name, tube=tube)
    cost = ReachAvoid()
    costs, collided = [], []
    start = time.perf_counter()
    for s in range(seed, seed + episodes):
        plant, controller_seed = episode_streams(s)
        trajectory = simulate(
            chosen.dynamics,
            chosen,
            cost,
            np.zeros(4),
            STEPS,
            rng=plant,
            control_noise=[NOISE, NOISE],
            seed=controller_seed,
        )
        costs.append(trajectory.total_cost)
        collided.append(bool((cost.depth(trajectory.states) > 0).any()))
    return {
        "controller": name + (" tube" if tube else ""),
        "costs": costs,
        "collided": collided,
        "wall_s": time.perf_counter() - start,
    }


def _cvar(costs: np.ndarray) -> float:
    return float(CVaR(0.9)(np.asarray(costs)[None])[0])


def main() -> None:
    """Run the controllers and print their statistics and paired differences."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--seed", type=int, default=7000)
    parser.add_argument("--only", nargs="*", default=None, help="e.g. 'CVaR tube' 'Expectation'")
    parser.add_argument("--out", type=Path, default=None, help="write the episodes as JSON")
    arguments = parser.parse_args()
    warnings.simplefilter("ignore")  # M = 32 under CVaR(0.9): no tail warning anyway
    rows = []
    for tube in (False, True):
        for name in CONTROLLERS:
            label = name + (" tube" if tube else "")
            if arguments.only is not None and label not in arguments.only:
                continue
            row = run(name, tube=tube, episodes=arguments.episodes, seed=arguments.seed)
            rows.append(row)
            c = np.array(row["costs"])
            print(
                f"{label:<18} mean {c.mean():8.1f}  CVaR(0.9) {_cvar(c):8.1f}  collisions "
                f"{sum(row['collided'])}/{len(c)}  ({row['wall_s']:.0f} s)",
                flush=True,
            )
    by_name = {r["controller"]: np.array(r["costs"]) for r in rows}
    for tube in ("", " tube"):
        base = by_name.get("Expectation" + tube)
        if base is None:
            continue
        for name in ("CVaR", "CVaR+C"):
            other = by_name.get(name + tube)
            if other is None:
                continue
            paired = np.stack([other, base], axis=1)
            for what, statistic in (("mean", np.mean), ("CVaR(0.9)", _cvar)):
                difference = float(statistic(other) - statistic(base))

                def delta(sample: np.ndarray, statistic=statistic) -> float:
                    return float(statistic(sample[:, 0]) - statistic(sample[:, 1]))

                low, high = bootstrap_interval(paired, delta)
                print(
                    f"{name + tube} - Expectation{tube}: {what} {difference:+.1f} "
                    f"[{low:+.1f}, {high:+.1f}]"
                )
    if arguments.out is not None:
        arguments.out.write_text(json.dumps(rows, indent=1))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
