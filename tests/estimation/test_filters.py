"""Beliefs, sensors, the filterpy adapters and the estimator contract over every built-in."""

from __future__ import annotations

import numpy as np
import pytest

from rs3kit.estimation import (
    Belief,
    Estimator,
    FullStateMeasurement,
    FunctionMeasurement,
    KalmanFilter,
    LinearMeasurement,
    ParticleFilter,
    StateFeedback,
    UnscentedKalmanFilter,
    gaussian_prior,
)
from rs3kit.exceptions import ShapeError
from rs3kit.systems import DoubleIntegrator, Pendulum
from rs3kit.testing import check_estimator


def test_gaussian_belief_samples_its_moments() -> None:
    model = Pendulum()
    belief = gaussian_prior(model, [np.pi, 0.0], [[0.5, 0.2], [0.2, 0.4]], {"m": (5.0, 4.0)})
    assert belief.estimated == (model.parameter_index("m"),)
    y = belief.sample_augmented(200_000, rng=np.random.default_rng(0))
    np.testing.assert_allclose(y.mean(axis=0), [np.pi, 0.0, 5.0], atol=0.02)
    np.testing.assert_allclose(np.cov(y.T), belief.covariance, atol=0.03)
    x0, params = belief.sample(5, rng=np.random.default_rng(1))
    assert x0.shape == (5, 2)
    others = [i for i in range(model.n_params) if i != model.parameter_index("m")]
    np.testing.assert_array_equal(
        params[:, others], np.tile(model.nominal_parameters[others], (5, 1))
    )


def test_singular_gaussian_belief_is_deterministic_where_its_variance_is_zero() -> None:
    model = Pendulum()
    belief = gaussian_prior(model, [1.0, 2.0], [0.0, 0.0], {"m": (5.0, 4.0)})
    x0, params = belief.sample(5000, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(x0, np.tile([1.0, 2.0], (5000, 1)))
    m = model.parameter_index("m")
    assert params[:, m].std() == pytest.approx(2.0, rel=0.05)
    others = [i for i in range(model.n_params) if i != m]
    np.testing.assert_array_equal(
        params[:, others], np.tile(model.nominal_parameters[others], (5000, 1))
    )


def test_particle_belief_moments_and_draws() -> None:
    particles = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]])
    weights = np.array([0.5, 0.25, 0.25])
    belief = Belief.from_particles(particles, weights, 2, np.zeros(0))
    np.testing.assert_allclose(belief.mean, [1.5, 2.5])
    expected = ((particles - belief.mean) * weights[:, None]).T @ (particles - belief.mean)
    np.testing.assert_allclose(belief.covariance, expected)
    x0, _ = belief.sample(40_000, rng=np.random.default_rng(0))
    shares = [(x0[:, 0] == v).mean() for v in (0.0, 2.0, 4.0)]
    np.testing.assert_allclose(shares, weights, atol=0.01)


def test_belief_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="semi-definite"):
        Belief(np.zeros(2), [[1.0, 0.0], [0.0, -1.0]], 2, np.zeros(0))
    with pytest.raises(ValueError, match="non-negative"):
        gaussian_prior(Pendulum(), [0.0, 0.0], [-1.0, 1.0])
    with pytest.raises(ShapeError):
        Belief(np.zeros(3), np.eye(3), 2, np.zeros(0))
    with pytest.raises(KeyError, match="no parameter"):
        gaussian_prior(Pendulum(), [0.0, 0.0], [1.0, 1.0], {"mass": (1.0, 1.0)})
    with pytest.raises(ValueError, match="sum to 1"):
        Belief.from_particles(np.zeros((2, 2)), [0.5, 0.6], 2, np.zeros(0))
    with pytest.raises(ValueError, match=r"parameters\['m'\] variance must be finite"):
        gaussian_prior(Pendulum(), [0.0, 0.0], [1.0, 1.0], {"m": (1.0, -1.0)})


def test_gaussian_log_likelihood_is_scipys() -> None:
    from scipy.stats import multivariate_normal

    cov = np.array([[0.7, 0.1], [0.1, 0.3]])
    sensor = FullStateMeasurement(cov)
    x = np.random.default_rng(0).standard_normal((6, 2))
    z = np.array([0.3, -1.0])
    expected = [multivariate_normal(mean=row, cov=cov).logpdf(z) for row in x]
    np.testing.assert_allclose(sensor.log_likelihood(z, x), expected, rtol=1e-12)
    far = sensor.log_likelihood(np.array([1e6, 1e6]), x)
    assert np.isfinite(far).all()


def test_user_sensor_and_linear_sensor_agree() -> None:
    linear = LinearMeasurement([[1.0, 0.0]], [0.04])
    function = FunctionMeasurement(lambda x: x[:, :1], 2, 1, [0.04])
    x = np.random.default_rng(0).standard_normal((5, 2))
    np.testing.assert_array_equal(linear.predict(x), function.predict(x))
    np.testing.assert_allclose(
        linear.log_likelihood([0.2], x), function.log_likelihood([0.2], x), rtol=1e-14
    )
    broken = FunctionMeasurement(lambda x: x, 2, 1, [0.04])
    with pytest.raises(ShapeError, match="h returned"):
        broken.predict(x)
    with pytest.raises(ValueError, match="no likelihood"):
        FullStateMeasurement([0.0, 0.0]).log_likelihood([0.0, 0.0], x)


def test_unscented_filter_equals_the_kalman_filter_on_a_linear_model() -> None:
    model = DoubleIntegrator(dim=1, dt=0.1)
    a, b = model.linear_matrices()
    sensor = LinearMeasurement([[1.0, 0.0]], [0.25])
    prior = Belief(np.array([1.0, 0.0]), np.eye(2), 2, model.nominal_parameters)
    q = np.diag([1e-2, 2e-2])
    kf = KalmanFilter(a, b, sensor, prior, process_covariance=q)
    ukf = UnscentedKalmanFilter(model, sensor, prior, process_covariance=q, alpha=0.5)
    rng = np.random.default_rng(0)
    for f in (kf, ukf):
        f.reset(rng=rng)
    for k in range(20):
        u, z = np.array([np.sin(k)]), np.array([np.cos(k / 3)])
        for f in (kf, ukf):
            f.predict(u, rng=rng)
            f.update(z, rng=rng)
        np.testing.assert_allclose(ukf.belief.mean, kf.belief.mean, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(ukf.belief.covariance, kf.belief.covariance, rtol=1e-7)
    assert ukf.log_likelihood == pytest.approx(kf.log_likelihood, rel=1e-8)


def test_negative_control_noise_is_rejected_everywhere() -> None:
    model = DoubleIntegrator(dim=1, dt=0.1)
    a, b = model.linear_matrices()
    prior = Belief(np.zeros(2), np.eye(2), 2, model.nominal_parameters)
    sensor = LinearMeasurement([[1.0, 0.0]], [0.25])
    with pytest.raises(ValueError, match="non-negative"):
        KalmanFilter(a, b, sensor, prior, control_noise=[-1.0])
    with pytest.raises(ValueError, match="non-negative"):
        ParticleFilter(model, FullStateMeasurement([1.0, 1.0]), prior, 10, control_noise=[-1.0])


def test_kalman_control_noise_enters_as_b_s_b() -> None:
    model = DoubleIntegrator(dim=1, dt=0.1)
    a, b = model.linear_matrices()
    sensor = LinearMeasurement([[1.0, 0.0]], [0.25])
    prior = Belief(np.zeros(2), np.zeros((2, 2)), 2, model.nominal_parameters)
    kf = KalmanFilter(a, b, sensor, prior, control_noise=[2.0])
    kf.reset(rng=np.random.default_rng(0))
    kf.predict([0.0], rng=np.random.default_rng(0))
    np.testing.assert_allclose(kf.belief.covariance, 4.0 * b @ b.T)


def test_state_feedback_centres_its_belief_on_the_measurement() -> None:
    estimator = StateFeedback(2, 1, [10.0, 1.0, 1.0], covariance=[0.5, 0.25])
    rng = np.random.default_rng(0)
    estimator.reset(rng=rng)
    with pytest.raises(RuntimeError, match="no measurement"):
        estimator.belief  # noqa: B018
    estimator.update([1.0, -1.0], rng=rng)
    x0, params = estimator.belief.sample(100_000, rng=rng)
    np.testing.assert_allclose(x0.mean(axis=0), [1.0, -1.0], atol=0.01)
    np.testing.assert_allclose(x0.var(axis=0), [0.5, 0.25], rtol=0.02)
    np.testing.assert_array_equal(params[0], [10.0, 1.0, 1.0])


def _builtins() -> list[tuple[Estimator, np.ndarray]]:
    pendulum = Pendulum()
    linear = DoubleIntegrator(dim=1, dt=0.1)
    a, b = linear.linear_matrices()
    sensor = FullStateMeasurement([0.1, 0.1])
    prior = gaussian_prior(
        pendulum, [np.pi, 0.0], [0.1, 0.1], {"m": (5.0, 4.0)}, parameter_lower={"m": 0.1}
    )
    return [
        (StateFeedback(2, 1, pendulum.nominal_parameters), np.array([np.pi, 0.0])),
        (
            StateFeedback(2, 1, pendulum.nominal_parameters, covariance=[0.5, 0.5]),
            np.array([1.0, 0.0]),
        ),
        (
            ParticleFilter(pendulum, sensor, prior, 300, process_noise=[1e-5, 1e-5, 1e-9]),
            np.array([np.pi, 0.0]),
        ),
        (
            ParticleFilter(
                pendulum,
                sensor,
                prior,
                300,
                resampling="residual",
                ess_threshold=1.0,
                control_noise=[1.0],
            ),
            np.array([np.pi, 0.0]),
        ),
        (
            KalmanFilter(
                a,
                b,
                LinearMeasurement([[1.0, 0.0]], [0.1]),
                Belief(np.zeros(2), np.eye(2), 2, linear.nominal_parameters),
                process_covariance=[1e-3, 1e-3],
            ),
            np.zeros(2),
        ),
        (
            UnscentedKalmanFilter(pendulum, sensor, prior, process_covariance=[1e-4, 1e-4, 1e-6]),
            np.array([np.pi, 0.0]),
        ),
    ]


@pytest.mark.parametrize("index", range(6))
def test_every_builtin_passes_check_estimator(index: int) -> None:
    estimator, x0 = _builtins()[index]
    check_estimator(estimator, x0, rng=np.random.default_rng(index))


def test_check_estimator_catches_a_broken_estimator() -> None:
    class Forgetful(StateFeedback):
        calls = 0

        def _update(self, z: np.ndarray, rng: np.random.Generator) -> None:
            self.calls += 1  # survives reset: a second run differs
            self._state = z + self.calls

    estimator = Forgetful(2, 1, np.zeros(0))
    with pytest.raises(AssertionError, match="same seeds"):
        check_estimator(estimator, np.zeros(2), rng=np.random.default_rng(0))
