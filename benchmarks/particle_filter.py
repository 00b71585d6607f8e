"""Particle-filter step latency: rs3kit's batched filter against a per-particle loop.

For the pendulum-mass filter of the belief experiments (augmented state
``[theta, theta_dot, m]``, full-state sensor), times one ``predict`` plus
``update`` of :class:`rs3kit.estimation.ParticleFilter` (compiled batched
step, log-space weights, systematic resampling) and of the textbook
implementation that steps the particles one by one through the model's
CasADi function and weighs them with ``scipy.stats.multivariate_normal``,
both measured in this run, for several particle counts.

Run: ``python benchmarks/particle_filter.py [--repeats R]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.stats import multivariate_normal

from rs3kit.compile import step_function
from rs3kit.estimation import FullStateMeasurement, ParticleFilter, gaussian_prior
from rs3kit.estimation.resampling import systematic_resample
from rs3kit.systems import Pendulum


def _loop_step(
    model: Pendulum,
    function: object,
    particles: np.ndarray,
    u: np.ndarray,
    z: np.ndarray,
    cov: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray:
    """Predict, weigh and resample particle by particle (the reference)."""
    params = model.nominal_parameters.copy()
    moved = np.empty_like(particles)
    weights = np.empty(particles.shape[0])
    density = multivariate_normal(mean=np.zeros(2), cov=cov)
    for i, particle in enumerate(particles):
        params[1] = particle[2]
        x = np.asarray(function(particle[:2], u, params)).ravel()  # type: ignore[operator]
        moved[i, :2] = x
        moved[i, 2] = particle[2]
        weights[i] = density.pdf(z - x)
    weights /= weights.sum()
    return moved[systematic_resample(weights, rng=rng)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20, help="timed steps per count")
    args = parser.parse_args()
    model = Pendulum()
    prior = gaussian_prior(
        model, [np.pi, 0.0], [0.1, 0.1], {"m": (5.0, 4.0)}, parameter_lower={"m": 0.1}
    )
    sensor = FullStateMeasurement([1.0, 1.0])
    function = step_function(model)
    u, z = np.array([1.0]), np.array([3.0, 0.1])
    print(f"{'particles':>10}{'rs3kit ms':>12}{'loop ms':>12}{'speed-up':>10}")
    for count in (100, 1000, 10_000):
        pf = ParticleFilter(
            model, sensor, prior, count, process_noise=[1e-3, 1e-3, 1e-6], ess_threshold=1.0
        )
        rng = np.random.default_rng(0)
        pf.reset(rng=rng)
        pf.predict(u, rng=rng)
        pf.update(z, rng=rng)  # warm: the kernel is compiled
        start = time.perf_counter()
        for _ in range(args.repeats):
            pf.predict(u, rng=rng)
            pf.update(z, rng=rng)
        ours = (time.perf_counter() - start) / args.repeats
        particles = prior.sample_augmented(count, rng=rng)
        repeats = max(1, args.repeats // (10 if count >= 10_000 else 1))
        start = time.perf_counter()
        for _ in range(repeats):
            _loop_step(model, function, particles, u, z, np.eye(2), rng)
        loop = (time.perf_counter() - start) / repeats
        print(f"{count:>10}{1e3 * ours:>12.3f}{1e3 * loop:>12.2f}{loop / ours:>9.0f}x")


if __name__ == "__main__":
    main()
