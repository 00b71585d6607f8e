"""Colored-noise Gaussians: the sampled plans' spectrum follows 1/f^beta."""

import numpy as np
import pytest

from rs3kit.sampling import Gaussian, colored_noise_covariance, colored_noise_gaussian


@pytest.mark.parametrize("beta", [0.0, 0.5, 1.0, 2.0, 3.0])
def test_the_spectrum_of_the_samples_falls_as_one_over_f_to_the_beta(beta) -> None:
    horizon = 64
    plans = colored_noise_gaussian(np.zeros(horizon), 1.0, horizon=horizon, beta=beta).sample(
        4000, rng=np.random.default_rng(1)
    )
    # The mean periodogram with a Hann window (a rectangular one leaks and
    # cannot show slopes steeper than about -2).
    power = (np.abs(np.fft.rfft(plans * np.hanning(horizon), axis=1)) ** 2).mean(axis=0)
    frequencies = np.fft.rfftfreq(horizon)
    band = (frequencies >= 3 / horizon) & (frequencies <= 0.25)
    slope = np.polyfit(np.log(frequencies[band]), np.log(power[band]), 1)[0]
    assert slope == pytest.approx(-beta, abs=0.2)
    np.testing.assert_allclose(plans.var(axis=0), 1.0, rtol=0.1)


def test_the_covariance_is_a_stationary_correlation() -> None:
    for beta in (0.0, 1.0, 2.5):
        c = colored_noise_covariance(12, beta)
        np.testing.assert_allclose(np.diag(c), 1.0)
        np.testing.assert_allclose(c, c.T)
        for lag in range(12):  # Toeplitz: the same for every window
            assert np.ptp(np.diag(c, lag)) < 1e-12
        assert np.linalg.eigvalsh(c).min() > -1e-12
    np.testing.assert_array_equal(colored_noise_covariance(5, 0.0), np.eye(5))
    # A steeper spectrum correlates neighbours more.
    neighbours = [colored_noise_covariance(20, b)[0, 1] for b in (0.5, 1.0, 2.0, 3.0)]
    assert neighbours == sorted(neighbours)


def test_controls_are_independent_and_time_blocked() -> None:
    dist = colored_noise_gaussian(np.arange(6.0), [1.0, 4.0], horizon=3, beta=2.0)
    assert isinstance(dist, Gaussian)
    np.testing.assert_array_equal(dist.mean, np.arange(6.0))
    cov = np.asarray(dist._cov)
    np.testing.assert_allclose(cov[0::2, 1::2], 0.0)  # control 0 against control 1
    correlation = colored_noise_covariance(3, 2.0)
    np.testing.assert_allclose(cov[0::2, 0::2], correlation + 1e-9 * np.eye(3), rtol=1e-12)
    np.testing.assert_allclose(cov[1::2, 1::2], 4.0 * (correlation + 1e-9 * np.eye(3)))


def test_bad_arguments_name_what_is_wrong() -> None:
    with pytest.raises(ValueError, match="multiple of horizon"):
        colored_noise_gaussian(np.zeros(5), 1.0, horizon=2, beta=1.0)
    with pytest.raises(ValueError, match="variance must be positive"):
        colored_noise_gaussian(np.zeros(4), -1.0, horizon=2, beta=1.0)
    with pytest.raises(ValueError, match="beta"):
        colored_noise_covariance(4, -1.0)
    with pytest.raises(ValueError, match="horizon"):
        colored_noise_covariance(0, 1.0)
