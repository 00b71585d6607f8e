"""The numeric rollout of a numpy model against a hand-written batched numpy loop of it.

A user's model written in numpy (a :class:`~rs3kit.dynamics.Dynamics` with
``_step``) is rolled out by :class:`~rs3kit.compile.SteppedRollout`: one
batched call of the policy, the cost and the model per time step. This script
writes the pendulum, the cart-pole and the quadcopter (RK4, float64) as such
models, from the same right-hand sides as ``benchmarks/rollouts.py``, and
times one batch of ``N x M`` rollouts of ``T`` steps against that script's
straightforward vectorised numpy loop of the same equations, clip, noise and
quadratic cost (``numpy_by_hand``), measured side by side in this run. The
issue's target: the numeric rollout at most 1.5x the hand-written loop. The
fused C kernel of the same model (symbolic) is shown for scale.

Run: ``python benchmarks/numeric_rollout.py [--repeat R]``.
"""

from __future__ import annotations

import argparse

import numpy as np
from rollouts import SYSTEMS, best, numpy_by_hand, rk4

from rs3kit.compile import SteppedRollout, compile_rollout
from rs3kit.dynamics import Dynamics

SIZES = ((256, 8, 10), (256, 32, 50), (4096, 16, 100))


class NumpyModel(Dynamics):
    """A symbolic model's equations, written by hand in numpy, as a numeric model."""

    def __init__(self, symbolic, rhs) -> None:
        super().__init__(
            state_names=symbolic.state_names,
            control_names=symbolic.control_names,
            parameters=dict(zip(symbolic.parameter_names, symbolic.nominal_parameters, strict=True)),
            dt=symbolic.dt,
            control_lower=symbolic.control_lower,
            control_upper=symbolic.control_upper,
        )
        self._rhs = rhs

    def _step(self, x, u, p):
        return rk4(self._rhs, x, u, self.dt, np)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print(
        f"{'system':<11}{'N x M x T':>15}{'by hand ms':>12}{'numeric ms':>12}{'ratio':>8}"
        f"{'fused C ms':>12}"
    )
    for name, (symbolic, rhs, cost) in SYSTEMS.items():
        model = NumpyModel(symbolic, rhs)
        for n, m, horizon in SIZES:
            x0 = 0.1 * rng.normal(size=(m, model.nx))
            controls = 0.2 * rng.uniform(
                model.control_lower, model.control_upper, size=(n, horizon, model.nu)
            )
            noise = 0.5 * rng.normal(size=(m, horizon, model.nu))
            params = np.tile(model.nominal_parameters, (m, 1))
            numeric = compile_rollout(model, cost, horizon)
            fused = compile_rollout(symbolic, cost, horizon)
            if not isinstance(numeric, SteppedRollout):  # pragma: no cover - a sanity check
                raise TypeError("a numpy model must get the stepped rollout")
            reference = numpy_by_hand(model, rhs, cost, x0, controls, noise)
            np.testing.assert_allclose(numeric(x0, params, controls, noise), reference, rtol=1e-9)
            np.testing.assert_allclose(fused(x0, params, controls, noise), reference, rtol=1e-8)
            # Interleave the two, so that a busy machine slows both alike.
            hand, ours = [], []
            for _ in range(args.repeat):
                hand.append(best(lambda: numpy_by_hand(model, rhs, cost, x0, controls, noise), 1))
                ours.append(best(lambda: numeric(x0, params, controls, noise), 1))
            kernel = best(lambda: fused(x0, params, controls, noise), args.repeat)
            by_hand, stepped = min(hand), min(ours)
            print(
                f"{name:<11}{f'{n}x{m}x{horizon}':>15}{by_hand * 1e3:12.2f}{stepped * 1e3:12.2f}"
                f"{stepped / by_hand:7.2f}x{kernel * 1e3:12.2f}"
            )


if __name__ == "__main__":
    main()
