"""The particle filter against the exact Kalman filter, parameter learning, degeneracy."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from rs3kit.estimation import (
    Belief,
    FullStateMeasurement,
    KalmanFilter,
    LinearMeasurement,
    ParticleFilter,
    gaussian_prior,
)
from rs3kit.exceptions import DegeneracyWarning, ShapeError
from rs3kit.systems import DoubleIntegrator, Pendulum

Q = np.diag([1e-2, 2e-2])
R = np.array([[0.25]])
STEPS = 25


def _linear_problem(seed: int) -> tuple[DoubleIntegrator, np.ndarray, np.ndarray]:
    """A double integrator with process noise, observed in position: controls, measurements."""
    model = DoubleIntegrator(dim=1, dt=0.1)
    a, b = model.linear_matrices()
    rng = np.random.default_rng(seed)
    x = np.array([1.0, 0.0]) + rng.standard_normal(2)
    controls = np.sin(np.arange(STEPS) / 4.0)[:, None]
    measurements = []
    for u in controls:
        x = a @ x + b @ u + np.linalg.cholesky(Q) @ rng.standard_normal(2)
        measurements.append(x[:1] + 0.5 * rng.standard_normal(1))
    return model, controls, np.array(measurements)


def _prior() -> Belief:
    return Belief(np.array([1.0, 0.0]), np.eye(2), 2, np.array([1.0]))


def test_particle_filter_matches_the_kalman_filter() -> None:
    model, controls, measurements = _linear_problem(0)
    a, b = model.linear_matrices()
    sensor = LinearMeasurement([[1.0, 0.0]], R)
    kf = KalmanFilter(a, b, sensor, _prior(), process_covariance=Q)
    pf = ParticleFilter(model, sensor, _prior(), 10_000, process_noise=Q)
    rng = np.random.default_rng(1)
    kf.reset(rng=rng)
    pf.reset(rng=rng)
    worst = 0.0
    for u, z in zip(controls, measurements, strict=True):
        for estimator in (kf, pf):
            estimator.predict(u, rng=rng)
            estimator.update(z, rng=rng)
        exact = kf.belief
        gap = np.abs(pf.belief.mean - exact.mean) / exact.std
        worst = max(worst, float(gap.max()))
        np.testing.assert_allclose(pf.belief.std, exact.std, rtol=0.1)
    assert worst < 0.25
    assert abs(pf.log_likelihood - kf.log_likelihood) < 1.0


def test_kalman_log_likelihood_is_the_exact_marginal() -> None:
    """The KF's sum of innovations' log densities equals log N(z_1:T) of the stacked Gaussian."""
    model, controls, measurements = _linear_problem(3)
    a, b = model.linear_matrices()
    sensor = LinearMeasurement([[1.0, 0.0]], R)
    kf = KalmanFilter(a, b, sensor, _prior(), process_covariance=Q)
    kf.reset(rng=np.random.default_rng(0))
    for u, z in zip(controls, measurements, strict=True):
        kf.predict(u, rng=np.random.default_rng(0))
        kf.update(z, rng=np.random.default_rng(0))
    # Stacked Gaussian of z_1..z_T: mean and covariance from the linear recursion.
    n = STEPS
    mean_x = np.array([1.0, 0.0])
    means, maps = [], []
    transition = np.eye(2)
    for k in range(n):
        mean_x = a @ mean_x + b @ controls[k]
        transition = a @ transition
        means.append(mean_x[0])
        maps.append(transition)
    cov = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            # Cov(x_i, x_j) = A^{i+1} P0 A^{j+1}' + sum_k<=min A^{i-k} Q A^{j-k}'.
            c = maps[i] @ maps[j].T
            for k in range(min(i, j) + 1):
                c += np.linalg.matrix_power(a, i - k) @ Q @ np.linalg.matrix_power(a, j - k).T
            cov[i, j] = c[0, 0]
    cov += R[0, 0] * np.eye(n)
    residual = measurements[:, 0] - np.array(means)
    sign, log_det = np.linalg.slogdet(cov)
    exact = -0.5 * (residual @ np.linalg.solve(cov, residual) + log_det + n * np.log(2 * np.pi))
    assert sign > 0
    assert kf.log_likelihood == pytest.approx(exact, rel=1e-9)


def test_pendulum_mass_is_learned() -> None:
    """Swinging with known torques, the filter's mass estimate converges to the true 2 kg."""
    model = Pendulum()
    truth = model.nominal_parameters.copy()
    truth[model.parameter_index("m")] = 2.0
    prior = gaussian_prior(
        model, [np.pi, 0.0], [0.1, 0.1], {"m": (5.0, 4.0)}, parameter_lower={"m": 0.1}
    )
    sensor = FullStateMeasurement([1.0, 1.0])
    pf = ParticleFilter(model, sensor, prior, 2000, process_noise=[1e-5, 1e-5, 1e-9])
    rng = np.random.default_rng(0)
    plant_rng = np.random.default_rng(100)
    pf.reset(rng=rng)
    x = np.array([np.pi, 0.0])
    for k in range(200):
        u = np.array([6.0 * np.sin(k / 5.0)])
        x = model.step(x, u, truth)
        pf.predict(u, rng=rng)
        pf.update(sensor.sample(x, rng=plant_rng), rng=rng)
    mass = pf.belief.mean[2]
    assert abs(mass - 2.0) < 0.2  # within 10 %
    assert pf.belief.std[2] < 0.2


def test_particles_stay_inside_the_prior_bounds() -> None:
    model = Pendulum()
    prior = gaussian_prior(
        model, [0.0, 0.0], [0.0, 0.0], {"m": (0.0, 4.0)}, parameter_lower={"m": 0.1}
    )
    pf = ParticleFilter(
        model, FullStateMeasurement([1.0, 1.0]), prior, 500, process_noise=[0, 0, 1.0]
    )
    rng = np.random.default_rng(0)
    pf.reset(rng=rng)
    assert pf.belief.particles[:, 2].min() >= 0.1
    pf.predict([0.0], rng=rng)
    assert pf.belief.particles[:, 2].min() >= 0.1


def test_resampling_follows_the_ess_threshold() -> None:
    model = Pendulum()
    prior = gaussian_prior(model, [0.0, 0.0], [1.0, 1.0])
    sensor = FullStateMeasurement([0.01, 0.01])
    never = ParticleFilter(model, sensor, prior, 300, ess_threshold=0.0)
    always = ParticleFilter(model, sensor, prior, 300, ess_threshold=1.0)
    rng = np.random.default_rng(0)
    for pf in (never, always):
        pf.reset(rng=rng)
        pf.update([0.1, 0.0], rng=rng)
    assert not never.resampled_
    assert always.resampled_
    assert never.ess_ < 300
    np.testing.assert_allclose(always.belief.weights, 1 / 300)


def test_a_far_measurement_warns_once_and_stays_finite() -> None:
    model = Pendulum()
    prior = gaussian_prior(model, [0.0, 0.0], [0.01, 0.01])
    pf = ParticleFilter(model, FullStateMeasurement([1e-4, 1e-4]), prior, 200)
    rng = np.random.default_rng(0)
    pf.reset(rng=rng)
    with pytest.warns(DegeneracyWarning, match="far outside") as record:
        pf.update([50.0, 50.0], rng=rng)
    assert len(record) == 1
    belief = pf.belief
    assert np.isfinite(belief.mean).all()
    assert np.isfinite(belief.weights).all()
    assert np.isfinite(pf.log_likelihood)


def test_diverged_particles_lose_their_weight_and_total_divergence_restarts() -> None:
    model = DoubleIntegrator(dim=1, dt=0.1)
    sensor = FullStateMeasurement([1.0, 1.0])
    # Masses of 1e-300 make the step overflow to inf for every particle.
    prior = gaussian_prior(model, [0.0, 0.0], [0.0, 0.0], {"mass": (1e-300, 0.0)})
    pf = ParticleFilter(model, sensor, prior, 50)
    rng = np.random.default_rng(0)
    pf.reset(rng=rng)
    with pytest.warns(DegeneracyWarning, match="restarting from the prior") as record:
        pf.predict([1e10], rng=rng)
    assert len(record) == 1
    assert np.isfinite(pf.belief.particles).all()
    # Half the particles diverge: they get zero weight, the rest carry on.
    mixed = Belief.from_particles(
        np.array([[0.0, 0.0, 1.0]] * 25 + [[0.0, 0.0, 1e-300]] * 25),
        np.full(50, 1 / 50),
        2,
        model.nominal_parameters,
        (0,),
    )
    pf = ParticleFilter(model, sensor, mixed, 50)
    pf.reset(rng=rng)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pf.predict([1e10], rng=np.random.default_rng(1))
    weights = pf.belief.weights
    light = pf.belief.particles[:, 2] < 1e-200
    assert light.any()
    assert (weights[light] == 0).all()
    assert np.isfinite(pf.belief.mean).all()


def test_bad_input_raises_and_leaves_the_filter_unchanged() -> None:
    model = Pendulum()
    prior = gaussian_prior(model, [0.0, 0.0], [1.0, 1.0])
    pf = ParticleFilter(model, FullStateMeasurement([0.1, 0.1]), prior, 100)
    rng = np.random.default_rng(0)
    pf.reset(rng=rng)
    before = pf.belief
    with pytest.raises(ShapeError):
        pf.update([0.0, 0.0, 0.0], rng=rng)
    with pytest.raises(ValueError, match="finite"):
        pf.update([np.nan, 0.0], rng=rng)
    with pytest.raises(ShapeError):
        pf.predict([0.0, 1.0], rng=rng)
    after = pf.belief
    np.testing.assert_array_equal(before.particles, after.particles)
    np.testing.assert_array_equal(before.weights, after.weights)
    with pytest.raises(ValueError, match="semi-definite"):
        ParticleFilter(
            model, FullStateMeasurement([0.1, 0.1]), prior, 10, process_noise=[[1, 2], [2, 1]]
        )
    with pytest.raises(ValueError, match="non-negative"):
        FullStateMeasurement([0.1, -0.1])
    with pytest.raises(ValueError, match="resampling"):
        ParticleFilter(model, FullStateMeasurement([0.1, 0.1]), prior, 10, resampling="best")
    with pytest.raises(RuntimeError, match="reset"):
        ParticleFilter(model, FullStateMeasurement([0.1, 0.1]), prior, 10).belief  # noqa: B018


def test_control_noise_spreads_the_particles() -> None:
    model = Pendulum()
    prior = gaussian_prior(model, [0.0, 0.0], [0.0, 0.0])
    quiet = ParticleFilter(model, FullStateMeasurement([0.1, 0.1]), prior, 400)
    noisy = ParticleFilter(model, FullStateMeasurement([0.1, 0.1]), prior, 400, control_noise=[3.0])
    rng = np.random.default_rng(0)
    for pf in (quiet, noisy):
        pf.reset(rng=rng)
        pf.predict([1.0], rng=rng)
    assert quiet.belief.std.max() < 1e-12
    # theta_dot' = theta_dot + 3 dt w: std 3 * 3 * 0.05 = 0.45 under gymnasium's equations.
    assert noisy.belief.std[1] == pytest.approx(0.45, rel=0.1)
